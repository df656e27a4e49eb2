//! One image of a series as its header describes it: a single-frame file,
//! or one frame of a multi-frame file (see `enhanced`). Reading a header
//! checks every field the volume needs, so a bad file is refused naming
//! its field before any pixel is decoded.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec3;

use super::attrs::{self as a, Reader};
use super::enhanced;
use crate::volume::error::VolumeError;

/// How the stored samples of a file are laid out and what they mean.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct PixelFormat {
    pub bits_allocated: u16,
    pub bits_stored: u16,
    pub high_bit: u16,
    pub signed: bool,
    /// MONOCHROME1: the lowest value is shown white; Loupe inverts it.
    pub inverted: bool,
    /// Stored values that mean "no data" (Pixel Padding Value, up to its
    /// Range Limit), inclusive.
    pub padding: Option<(i64, i64)>,
}

impl PixelFormat {
    /// The stored values the format can hold.
    pub fn stored_range(&self) -> (i64, i64) {
        let bits = self.bits_stored as u32;
        if self.signed {
            (-(1i64 << (bits - 1)), (1i64 << (bits - 1)) - 1)
        } else {
            (0, (1i64 << bits) - 1)
        }
    }
}

/// What a file says about the whole of it (shared by its frames).
#[derive(Clone, Debug, Default)]
pub(super) struct FileInfo {
    pub series_uid: String,
    pub modality: String,
    pub series_description: String,
    pub study_description: String,
    pub study_date: String,
    pub series_date: String,
    pub series_number: Option<i64>,
    pub transfer_syntax: String,
    pub patient_name: String,
    pub patient_id: String,
    pub patient_birth_date: String,
    pub frames: u32,
    /// A file with several frames (Enhanced CT/MR or another multi-frame).
    pub multi_frame: bool,
}

/// One image: a frame of a file.
#[derive(Clone, Debug)]
pub(super) struct Image {
    pub file: Arc<PathBuf>,
    pub info: Arc<FileInfo>,
    pub frame: u32,
    pub instance: Option<i64>,
    pub rows: u32,
    pub cols: u32,
    pub format: PixelFormat,
    pub localizer: bool,
    pub position: Option<DVec3>,
    /// Row and column direction cosines (unit, orthogonal).
    pub orientation: Option<[DVec3; 2]>,
    /// Pixel Spacing as DICOM orders it: between rows, between columns.
    pub pixel_spacing: Option<[f64; 2]>,
    pub slice_thickness: Option<f64>,
    pub spacing_between_slices: Option<f64>,
    pub slope: f64,
    pub intercept: f64,
    pub window: Option<(f64, f64)>,
}

/// The transfer syntaxes Loupe decodes, with their names for messages.
pub(super) const SYNTAXES: [(&str, &str); 8] = [
    ("1.2.840.10008.1.2", "Implicit VR Little Endian"),
    ("1.2.840.10008.1.2.1", "Explicit VR Little Endian"),
    ("1.2.840.10008.1.2.2", "Explicit VR Big Endian"),
    ("1.2.840.10008.1.2.1.99", "Deflated Explicit VR Little Endian"),
    ("1.2.840.10008.1.2.5", "RLE Lossless"),
    ("1.2.840.10008.1.2.4.70", "JPEG Lossless, Non-Hierarchical, First-Order Prediction (Process 14, SV1)"),
    ("1.2.840.10008.1.2.4.90", "JPEG 2000 Image Compression (Lossless Only)"),
    ("1.2.840.10008.1.2.4.91", "JPEG 2000 Image Compression"),
];

const SYNTAX_LIST: &str = "implicit or explicit VR little endian, explicit VR big endian, deflated, RLE lossless, \
                           JPEG lossless process 14 SV1 (1.2.840.10008.1.2.4.70) or JPEG 2000 (.4.90, .4.91)";

pub(super) fn check_syntax(path: &Path, uid: &str) -> Result<(), VolumeError> {
    if SYNTAXES.iter().any(|(u, _)| *u == uid) {
        return Ok(());
    }
    use dicom_encoding::TransferSyntaxIndex;
    let name = dicom_transfer_syntax_registry::TransferSyntaxRegistry
        .get(uid)
        .map(|ts| ts.name().to_string())
        .unwrap_or_else(|| "unknown".into());
    Err(VolumeError::UnknownEncoding {
        path: path.display().to_string(),
        field: a::TRANSFER_SYNTAX.to_string(),
        found: format!("{uid} ({name})"),
        expected: SYNTAX_LIST,
    })
}

fn pixel_format(r: &Reader) -> Result<PixelFormat, VolumeError> {
    let samples = r.int(a::SAMPLES_PER_PIXEL, 0..=65535)?.unwrap_or(1);
    if samples != 1 {
        return Err(r.bad(a::SAMPLES_PER_PIXEL, "1 (a grey-scale image)", samples.to_string()));
    }
    let photometric = r.text(a::PHOTOMETRIC).ok_or_else(|| r.missing(a::PHOTOMETRIC))?;
    let inverted = match photometric.as_str() {
        "MONOCHROME2" => false,
        "MONOCHROME1" => true,
        other => return Err(r.bad(a::PHOTOMETRIC, "MONOCHROME1 or MONOCHROME2", other)),
    };
    let allocated = r.required_int(a::BITS_ALLOCATED, 0..=65535)?;
    if ![8, 16, 32].contains(&allocated) {
        return Err(r.bad(a::BITS_ALLOCATED, "8, 16 or 32", allocated.to_string()));
    }
    let stored = r.required_int(a::BITS_STORED, 0..=65535)?;
    if stored < 1 || stored > allocated {
        return Err(r.bad(a::BITS_STORED, format!("1 to {allocated} (BitsAllocated)"), stored.to_string()));
    }
    let high = r.int(a::HIGH_BIT, 0..=65535)?.unwrap_or(stored - 1);
    if high < stored - 1 || high >= allocated {
        return Err(r.bad(
            a::HIGH_BIT,
            format!("{} to {} (BitsStored - 1 to BitsAllocated - 1)", stored - 1, allocated - 1),
            high.to_string(),
        ));
    }
    let rep = r.required_int(a::PIXEL_REPRESENTATION, 0..=65535)?;
    if rep > 1 {
        return Err(r.bad(a::PIXEL_REPRESENTATION, "0 (unsigned) or 1 (signed)", rep.to_string()));
    }
    let mut format = PixelFormat {
        bits_allocated: allocated as u16,
        bits_stored: stored as u16,
        high_bit: high as u16,
        signed: rep == 1,
        inverted,
        padding: None,
    };
    let (lo, hi) = format.stored_range();
    // Padding values are compared with the stored values; one outside
    // what BitsStored can hold could never match and is a mistake.
    let wide = i64::MIN / 2..=i64::MAX / 2;
    let check = |attr, v: i64| {
        if v < lo || v > hi {
            Err(r.bad(attr, format!("a stored value in {lo}..={hi} (BitsStored {stored})"), v.to_string()))
        } else {
            Ok(v)
        }
    };
    if let Some(p) = r.int(a::PIXEL_PADDING_VALUE, wide.clone())? {
        let p = check(a::PIXEL_PADDING_VALUE, p)?;
        let limit = match r.int(a::PIXEL_PADDING_RANGE_LIMIT, wide)? {
            Some(l) => check(a::PIXEL_PADDING_RANGE_LIMIT, l)?,
            None => p,
        };
        format.padding = Some((p.min(limit), p.max(limit)));
    }
    Ok(format)
}

/// Image Orientation (Patient) as two unit, orthogonal directions.
pub(super) fn orientation(r: &Reader) -> Result<Option<[DVec3; 2]>, VolumeError> {
    let Some(v) = r.floats(a::ORIENTATION, 6)? else { return Ok(None) };
    let (row, col) = (DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5]));
    let shown = || format!("{v:?}");
    // Written with a few decimals, the cosines are unit and orthogonal to
    // about 1e-4; anything further off is not an orientation.
    if (row.length() - 1.0).abs() > 1e-3 || (col.length() - 1.0).abs() > 1e-3 {
        return Err(r.bad(a::ORIENTATION, "two unit direction vectors (row, column)", shown()));
    }
    if row.normalize().dot(col.normalize()).abs() > 1e-3 {
        return Err(r.bad(a::ORIENTATION, "orthogonal row and column directions", shown()));
    }
    let row = row.normalize();
    // Gram-Schmidt, so the affine is exactly orthogonal in-plane.
    let col = (col - row * row.dot(col)).normalize();
    Ok(Some([row, col]))
}

pub(super) fn position(r: &Reader) -> Result<Option<DVec3>, VolumeError> {
    Ok(r.floats(a::POSITION, 3)?.map(|v| DVec3::new(v[0], v[1], v[2])))
}

pub(super) fn pixel_spacing(r: &Reader) -> Result<Option<[f64; 2]>, VolumeError> {
    match r.floats(a::PIXEL_SPACING, 2)? {
        None => Ok(None),
        Some(v) if v.iter().all(|&s| s > 0.0) => Ok(Some([v[0], v[1]])),
        Some(v) => {
            Err(r.bad(a::PIXEL_SPACING, "two positive numbers (mm between rows, between columns)", format!("{v:?}")))
        }
    }
}

pub(super) fn positive(r: &Reader, attr: a::Attr) -> Result<Option<f64>, VolumeError> {
    match r.float(attr)? {
        Some(x) if x <= 0.0 => Err(r.bad(attr, "a positive number (mm)", x.to_string())),
        other => Ok(other),
    }
}

/// Rescale Slope and Intercept (defaults 1 and 0); a zero or negative slope
/// would turn the value scale over and is refused.
pub(super) fn rescale(r: &Reader) -> Result<Option<(f64, f64)>, VolumeError> {
    let slope = r.float(a::RESCALE_SLOPE)?;
    let intercept = r.float(a::RESCALE_INTERCEPT)?;
    if slope.is_none() && intercept.is_none() {
        return Ok(None);
    }
    let slope = slope.unwrap_or(1.0);
    if slope <= 0.0 {
        return Err(r.bad(a::RESCALE_SLOPE, "a positive number", slope.to_string()));
    }
    Ok(Some((slope, intercept.unwrap_or(0.0))))
}

pub(super) fn window(r: &Reader) -> Option<(f64, f64)> {
    let c = r.first_float(a::WINDOW_CENTER)?;
    let w = r.first_float(a::WINDOW_WIDTH)?;
    (w > 0.0).then_some((c, w))
}

/// The images of one file (one per frame), from its header. `syntax` is
/// the file's transfer syntax UID, already trimmed.
pub(super) fn images_of(
    path: &Path,
    obj: &dicom_object::InMemDicomObject,
    syntax: &str,
) -> Result<Vec<Image>, VolumeError> {
    let r = Reader::new(path, obj);
    check_syntax(path, syntax)?;
    if r.has(a::MODALITY_LUT) {
        return Err(r.bad(a::MODALITY_LUT, "RescaleSlope/RescaleIntercept (a modality LUT is not supported)", "a LUT"));
    }
    let rows = r.required_int(a::ROWS, 1..=crate::volume::common::MAX_AXIS as i64)? as u32;
    let cols = r.required_int(a::COLUMNS, 1..=crate::volume::common::MAX_AXIS as i64)? as u32;
    let frames = r.int(a::NUMBER_OF_FRAMES, 1..=crate::volume::common::MAX_AXIS as i64)?.unwrap_or(1) as u32;
    let format = pixel_format(&r)?;
    let series_uid = r.text(a::SERIES_UID).ok_or_else(|| r.missing(a::SERIES_UID))?;
    let info = Arc::new(FileInfo {
        series_uid,
        modality: r.text(a::MODALITY).unwrap_or_default(),
        series_description: r.text(a::SERIES_DESCRIPTION).unwrap_or_default(),
        study_description: r.text(a::STUDY_DESCRIPTION).unwrap_or_default(),
        study_date: r.text(a::STUDY_DATE).unwrap_or_default(),
        series_date: r.text(a::SERIES_DATE).unwrap_or_default(),
        series_number: r.int(a::SERIES_NUMBER, i64::MIN..=i64::MAX).ok().flatten(),
        transfer_syntax: syntax.to_string(),
        patient_name: r.text(a::PATIENT_NAME).unwrap_or_default(),
        patient_id: r.text(a::PATIENT_ID).unwrap_or_default(),
        patient_birth_date: r.text(a::PATIENT_BIRTH_DATE).unwrap_or_default(),
        frames,
        multi_frame: frames > 1 || r.has(a::PER_FRAME) || r.has(a::SHARED),
    });
    let image_type = r.texts(a::IMAGE_TYPE);
    let base = Image {
        file: Arc::new(path.to_path_buf()),
        info: info.clone(),
        frame: 0,
        instance: r.int(a::INSTANCE_NUMBER, i64::MIN..=i64::MAX).ok().flatten(),
        rows,
        cols,
        format,
        localizer: image_type.iter().any(|t| t == "LOCALIZER"),
        position: position(&r)?,
        orientation: orientation(&r)?,
        pixel_spacing: pixel_spacing(&r)?,
        slice_thickness: positive(&r, a::SLICE_THICKNESS)?,
        spacing_between_slices: positive(&r, a::SPACING_BETWEEN_SLICES)?,
        slope: 1.0,
        intercept: 0.0,
        window: window(&r),
    };
    let (slope, intercept) = rescale(&r)?.unwrap_or((1.0, 0.0));
    let base = Image { slope, intercept, ..base };
    if info.multi_frame {
        enhanced::frames(&r, base, frames)
    } else {
        Ok(vec![base])
    }
}
