//! DICOM series in: a folder the scanner wrote, a DICOMDIR, or one file of
//! a series, read through dicom-rs (`dicom-object` parses, `dicom-pixeldata`
//! decodes); the series assembly is Loupe's own. Plain data; no GPU code.
//!
//! The steps, one module each:
//! - `lengths`: element lengths checked against the file before dicom-rs
//!   allocates them.
//! - `scan`: which files, their headers (in parallel, without pixels);
//!   DICOMDIR references confined to its folder.
//! - `image` / `enhanced`: one `Image` per frame, every field the volume
//!   needs checked (errors name the file and the attribute).
//! - `group`: series by Series Instance UID, the pick (`series = "UID" | N`),
//!   localizers and odd-sized images left out and counted.
//! - `geometry`: sorting, spacing from positions, tilt as a shear, gaps.
//! - `values`: decoding, bits stored and sign, padding, MONOCHROME1, rescale.
//! - `info`: what `loupe info` prints; patient identity only on request.
//! - `synth`: a DICOM writer, for the tests and the fuzzer's corpus.
//!
//! Patient space is LPS, as in DICOM: the affine needs no conversion.

mod attrs;
mod enhanced;
mod geometry;
mod group;
mod image;
mod info;
mod lengths;
mod par;
mod scan;
pub mod synth;
mod values;

use std::path::Path;

pub use group::{SeriesPick, SeriesSummary};
pub use info::describe;
pub use par::{set_progress, ProgressFn};
pub use scan::is_dicom;

use super::common;
use super::error::{path_str, VolumeError};
use super::model::Volume;
use super::options::LoadOptions;
use image::FileInfo;

/// What a scene's `[dataset]` (or `loupe info`) says about a DICOM path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DicomOptions {
    /// Which series of several; one alone is taken without it.
    pub series: Option<SeriesPick>,
    /// Resample unevenly spaced slices onto a uniform grid instead of
    /// refusing them.
    pub allow_irregular: bool,
    /// What the command line allows: a DICOMDIR's references outside its
    /// folder (`--allow-outside-data`), the declared-size limit.
    pub load: LoadOptions,
}

/// A loaded series and what was learnt on the way, for `loupe info`.
pub struct DicomSeries {
    pub volume: Volume,
    info: std::sync::Arc<FileInfo>,
    /// Its place in the listing, and the listing.
    number: usize,
    list: Vec<SeriesSummary>,
    images: usize,
    left_out: usize,
    skipped: usize,
    padded: usize,
    notes: Vec<String>,
    window: Option<(f64, f64)>,
}

/// Loads the one series `path` holds (a folder, DICOMDIR or file): the
/// loader entry point with the shape of the other formats'.
pub fn load_dicom(path: &Path) -> Result<Volume, VolumeError> {
    load_dicom_with(path, &DicomOptions::default())
}

pub fn load_dicom_with(path: &Path, opts: &DicomOptions) -> Result<Volume, VolumeError> {
    Ok(open_series(path, opts)?.volume)
}

/// The series `path` holds, in listing order (what `series = N` counts).
pub fn list_series(path: &Path) -> Result<Vec<SeriesSummary>, VolumeError> {
    let mut scan = scan::scan(path, &LoadOptions::default())?;
    Ok(group::list(&mut scan))
}

pub fn open_series(path: &Path, opts: &DicomOptions) -> Result<DicomSeries, VolumeError> {
    let mut scan = scan::scan(path, &opts.load)?;
    let list = group::list(&mut scan);
    open_scanned(path, scan, list, opts)
}

/// The chosen series of a scan already listed.
fn open_scanned(
    path: &Path,
    mut scan: scan::Scan,
    list: Vec<SeriesSummary>,
    opts: &DicomOptions,
) -> Result<DicomSeries, VolumeError> {
    let idx = group::choose(path, &scan, &list, opts.series.as_ref())?;
    let uid = list[idx].uid.clone();
    if let Some(e) = scan.errors.remove(&uid) {
        return Err(e);
    }
    let images = std::mem::take(&mut scan.series[idx].1);
    let (kept, left_out) = group::keep_volume_images(images);
    let geo = geometry::build(path, &kept, opts.allow_irregular)?;
    let d = geo.dims.map(|x| x as i64);
    let dims = common::check_dims(path, "Rows/Columns/slices", d, &format!("{} x {} x {}", d[0], d[1], d[2]))?;
    let bytes = kept[0].format.bits_allocated as u64 / 8 * dims.iter().map(|&n| n as u64).product::<u64>();
    opts.load.check_declared(path, "Rows/Columns/slices", bytes)?;
    let v = values::read(path, &kept, &geo)?;
    let window = geo.order.iter().find_map(|&i| kept[i].window);
    let volume = Volume {
        dims,
        voxels: v.voxels,
        index_to_patient: geo.index_to_patient,
        slope: v.slope,
        intercept: v.intercept,
        source: path_str(path),
    };
    Ok(DicomSeries {
        volume,
        info: kept[0].info.clone(),
        number: idx + 1,
        list,
        images: kept.len(),
        left_out,
        skipped: scan.skipped,
        padded: v.padded,
        notes: geo.notes,
        window,
    })
}

#[cfg(test)]
mod tests;
