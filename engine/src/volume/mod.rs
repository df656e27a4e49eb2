//! Volume data: the model (`Volume`), its loaders and writers, the built-in
//! Shepp–Logan phantom and the text summary. Plain data; no GPU code here.
//!
//! Patient space is LPS (+x left, +y posterior, +z superior), in millimetres,
//! as in DICOM and ITK. Every loader brings its file's frame into it:
//! - NRRD: `space` RAS and LAS are converted by negating x (RAS) and y;
//!   LPS and the non-anatomical spaces are kept as they are.
//! - NIfTI: its sform/qform world is RAS+, so x and y are negated.
//! - raw + JSON: already LPS by definition (Loupe's own format).
//! - InVesalius `.inv3`: no orientation recorded; its rows are stored
//!   flipped from DICOM's, so j maps to -y (anterior), i to +x, k to +z.
//! - MetaImage `.mha`/`.mhd`: ITK's LPS, kept as it is.
//! - DICOM (a folder, a DICOMDIR or one file of a series): LPS already.
//!
//! Loaders never panic on bad input and allocate voxel memory only after the
//! file is known to hold what its header declares; dimensions are limited to
//! 16384 per axis and 2^31 voxels in all. A compressed stream is read no
//! further than its header declares. A file named inside a header stays in
//! the header's folder unless [`LoadOptions`] allow otherwise. Writers
//! replace files atomically.

pub mod bricks;
mod common;
pub mod dicom;
mod error;
mod info;
mod inv3;
mod metaimage;
mod model;
mod nifti;
mod nrrd;
mod options;
mod phantom;
mod raw_json;
#[cfg(test)]
mod tests;

use std::path::Path;

pub use dicom::{load_dicom, load_dicom_with, DicomOptions, SeriesPick};
pub use error::VolumeError;
pub use info::summary;
pub use inv3::{load_inv3, load_inv3_with};
pub use metaimage::{load_metaimage, load_metaimage_with, save_metaimage};
pub use model::{Volume, Voxels};
pub use nifti::{load_nifti, load_nifti_with};
pub use nrrd::{load_nrrd, load_nrrd_with, save_nrrd, NrrdEncoding};
pub use options::LoadOptions;
pub use phantom::{
    density_at, ellipsoids, shepp_logan, shepp_logan_smooth, shepp_logan_with, Contrast, Ellipsoid,
    DEFAULT_SUPERSAMPLING, KAK_SLANEY_DENSITY, MAX_SUPERSAMPLING, MODIFIED_DENSITY, PHANTOM_SLOPE,
};
pub use raw_json::{load_raw_json, load_raw_json_with, save_raw_json};

/// Loads a volume, choosing the reader by the file name's ending: `.json`
/// (raw + JSON header), `.nrrd`/`.nhdr`, `.nii`/`.nii.gz`, `.inv3`,
/// `.mha`/`.mhd`; a folder, a DICOMDIR, a `.dcm` or any file with the DICOM
/// preamble is DICOM. Data files named in headers (a DICOMDIR's references
/// too) must lie in the header's folder.
pub fn load(path: &Path) -> Result<Volume, VolumeError> {
    load_with(path, &LoadOptions::default())
}

/// [`load`] under the caller's [`LoadOptions`].
pub fn load_with(path: &Path, opts: &LoadOptions) -> Result<Volume, VolumeError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if name.ends_with(".json") {
        load_raw_json_with(path, opts)
    } else if name.ends_with(".nrrd") || name.ends_with(".nhdr") {
        load_nrrd_with(path, opts)
    } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        load_nifti_with(path, opts)
    } else if name.ends_with(".inv3") {
        load_inv3_with(path, opts)
    } else if name.ends_with(".mha") || name.ends_with(".mhd") {
        load_metaimage_with(path, opts)
    } else if dicom::is_dicom(path) {
        load_dicom_with(path, &DicomOptions { load: *opts, ..DicomOptions::default() })
    } else {
        Err(VolumeError::UnknownFormat { path: error::path_str(path) })
    }
}

/// Writes a volume in the format its name ends with: `.mha`/`.mhd`
/// (MetaImage, zlib when `compress`), `.nrrd` (gzip when `compress`) or
/// `.json` (raw + JSON, never compressed).
pub fn save(v: &Volume, path: &Path, compress: bool) -> Result<(), VolumeError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if name.ends_with(".mha") || name.ends_with(".mhd") {
        save_metaimage(v, path, compress)
    } else if name.ends_with(".nrrd") {
        save_nrrd(v, path, if compress { NrrdEncoding::Gzip } else { NrrdEncoding::Raw })
    } else if name.ends_with(".json") && !compress {
        save_raw_json(v, path)
    } else {
        Err(VolumeError::bad_value(
            path,
            "path",
            "a name ending in .mha, .mhd, .nrrd or .json (raw + JSON cannot be compressed)",
            error::path_str(path),
        ))
    }
}
