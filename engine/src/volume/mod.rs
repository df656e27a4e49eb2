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
//! - DICOM (a folder, a DICOMDIR or one file of a series): LPS already.
//!
//! Loaders never panic on bad input and allocate voxel memory only after the
//! file is known to hold what its header declares; dimensions are limited to
//! 16384 per axis and 2^31 voxels in all. Writers replace files atomically.

mod common;
pub mod dicom;
mod error;
mod info;
mod inv3;
mod model;
mod nifti;
mod nrrd;
mod phantom;
mod raw_json;
#[cfg(test)]
mod tests;

use std::path::Path;

pub use dicom::{load_dicom, load_dicom_with, DicomOptions, SeriesPick};
pub use error::VolumeError;
pub use info::summary;
pub use inv3::load_inv3;
pub use model::{Volume, Voxels};
pub use nifti::load_nifti;
pub use nrrd::{load_nrrd, save_nrrd, NrrdEncoding};
pub use phantom::{
    density_at, ellipsoids, shepp_logan, shepp_logan_with, Contrast, Ellipsoid, KAK_SLANEY_DENSITY, MODIFIED_DENSITY,
    PHANTOM_SLOPE,
};
pub use raw_json::{load_raw_json, save_raw_json};

/// Loads a volume, choosing the reader by the file name's ending: `.json`
/// (raw + JSON header), `.nrrd`/`.nhdr`, `.nii`/`.nii.gz`, `.inv3`; a
/// folder, a DICOMDIR, a `.dcm` or any file with the DICOM preamble is DICOM.
pub fn load(path: &Path) -> Result<Volume, VolumeError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if name.ends_with(".json") {
        load_raw_json(path)
    } else if name.ends_with(".nrrd") || name.ends_with(".nhdr") {
        load_nrrd(path)
    } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        load_nifti(path)
    } else if name.ends_with(".inv3") {
        load_inv3(path)
    } else if dicom::is_dicom(path) {
        load_dicom(path)
    } else {
        Err(VolumeError::UnknownFormat { path: error::path_str(path) })
    }
}
