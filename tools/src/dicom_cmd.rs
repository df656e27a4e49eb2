//! `loupe info` for DICOM paths, and the progress bar every command shows
//! while a DICOM series loads (headers, then pixel data). The kiosk gets
//! the same bar on its terminal; nothing here prints patient identity
//! unless `--show-identity` asks for it.

use std::path::Path;
use std::sync::Mutex;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use loupe_engine::volume::{self, dicom, DicomOptions, SeriesPick};

/// `--series` as `loupe info` takes it: a listing number or a UID.
pub fn parse_series(s: &str) -> Result<SeriesPick, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(SeriesPick::Number(n)),
        Ok(_) => Err("series numbers start at 1".into()),
        Err(_) if !s.trim().is_empty() => Ok(SeriesPick::Uid(s.trim().to_string())),
        Err(_) => Err("expected a series number or a Series Instance UID".into()),
    }
}

/// Prints what `loupe info` shows for `file`: a DICOM path's series and
/// summary, any other volume's summary.
pub fn info(file: &Path, series: Option<SeriesPick>, show_identity: bool, load: &volume::LoadOptions) -> Result<()> {
    if dicom::is_dicom(file) {
        let opts = DicomOptions { series, load: *load, ..DicomOptions::default() };
        print!("{}", dicom::describe(file, &opts, show_identity)?);
    } else {
        let v = volume::load_with(file, load)?;
        println!("{}", volume::summary(&v));
    }
    Ok(())
}

/// Draws DICOM loading progress on stderr (hidden when it is no terminal).
pub fn install_progress() {
    let bar: Mutex<Option<(String, ProgressBar)>> = Mutex::new(None);
    dicom::set_progress(Box::new(move |stage, done, total| {
        let mut slot = bar.lock().unwrap_or_else(|p| p.into_inner());
        if slot.as_ref().is_none_or(|(s, _)| s != stage) {
            if let Some((_, old)) = slot.take() {
                old.finish_and_clear();
            }
            let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} files {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            b.set_message(stage.to_string());
            *slot = Some((stage.to_string(), b));
        }
        if let Some((_, b)) = slot.as_ref() {
            b.set_position(done);
            if done >= total {
                b.finish_and_clear();
            }
        }
    }));
}
