//! What `loupe info` prints for DICOM: the series listing when a path holds
//! several, else the chosen series' modality, descriptions, dates, images
//! kept and left out, geometry notes and a window suggestion from Window
//! Center/Width, then the volume summary. Patient name, ID and birth date
//! are printed only when asked for (`--show-identity`): they are the
//! patient's, and a screen or log is no place for them by default.

use std::fmt::Write;
use std::path::Path;

use super::image::SYNTAXES;
use super::{group, open_scanned, scan, DicomOptions, DicomSeries};
use crate::volume::error::VolumeError;
use crate::volume::info::summary;

/// `YYYYMMDD` as `YYYY-MM-DD`; anything else as written.
fn date(d: &str) -> String {
    if d.len() == 8 && d.bytes().all(|b| b.is_ascii_digit()) {
        format!("{}-{}-{}", &d[..4], &d[4..6], &d[6..])
    } else if d.is_empty() {
        "-".into()
    } else {
        d.to_string()
    }
}

fn syntax_name(uid: &str) -> String {
    SYNTAXES.iter().find(|(u, _)| *u == uid).map(|(_, n)| format!("{n} ({uid})")).unwrap_or_else(|| uid.into())
}

/// The text of `loupe info` for a DICOM path.
pub fn describe(path: &Path, opts: &DicomOptions, show_identity: bool) -> Result<String, VolumeError> {
    let mut s = String::new();
    let mut scan = scan::scan(path, &opts.load)?;
    let list = group::list(&mut scan);
    if opts.series.is_none() && list.len() > 1 && scan.named_series.is_none() {
        let _ = writeln!(s, "{}: {} DICOM series", path.display(), list.len());
        for l in &list {
            let _ = writeln!(s, "  {l}");
        }
        let _ = writeln!(s, "pick one with `loupe info --series N` (or `series = N` / `series = \"UID\"` in a scene)");
        return Ok(s);
    }
    let d = open_scanned(path, scan, list, opts)?;
    series_text(&mut s, &d, show_identity);
    s.push_str(&summary(&d.volume));
    Ok(s)
}

fn series_text(s: &mut String, d: &DicomSeries, show_identity: bool) {
    let i = &d.info;
    let _ = writeln!(
        s,
        "DICOM:      series {} of {}: {} \"{}\", Series Number {}",
        d.number,
        d.list.len(),
        if i.modality.is_empty() { "?" } else { &i.modality },
        i.series_description,
        i.series_number.map(|n| n.to_string()).unwrap_or_else(|| "-".into())
    );
    let _ = writeln!(s, "series UID: {}", i.series_uid);
    let _ = writeln!(
        s,
        "study:      \"{}\", study date {}, series date {}",
        i.study_description,
        date(&i.study_date),
        date(&i.series_date)
    );
    let _ = writeln!(
        s,
        "images:     {} used{}{}",
        d.images,
        if d.left_out > 0 {
            format!(", {} left out (localizers or another orientation or size)", d.left_out)
        } else {
            String::new()
        },
        if d.skipped > 0 { format!(", {} other files skipped", d.skipped) } else { String::new() }
    );
    let _ = writeln!(s, "syntax:     {}", syntax_name(&i.transfer_syntax));
    for n in &d.notes {
        let _ = writeln!(s, "geometry:   {n}");
    }
    if d.padded > 0 {
        let _ = writeln!(s, "padding:    {} voxels held Pixel Padding Value (set to the lowest value)", d.padded);
    }
    if let Some((c, w)) = d.window {
        let _ = writeln!(
            s,
            "window:     center {c}, width {w} (Window Center/Width): suggested range [{}, {}]",
            c - w / 2.0,
            c + w / 2.0
        );
    }
    if show_identity {
        let _ = writeln!(
            s,
            "patient:    name \"{}\", ID \"{}\", birth date {}",
            i.patient_name,
            i.patient_id,
            date(&i.patient_birth_date)
        );
    } else {
        let _ = writeln!(s, "patient:    identity hidden (--show-identity prints name, ID and birth date)");
    }
}
