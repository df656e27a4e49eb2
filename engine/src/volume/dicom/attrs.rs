//! Typed reading of DICOM attributes from a dicom-rs object, with every
//! failure a [`VolumeError`] that names the file and the attribute (keyword
//! and tag), so a person can find the field in any DICOM dump.

use std::fmt;
use std::path::Path;

use dicom_core::Tag;
use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;

use crate::volume::error::VolumeError;

/// An attribute as messages name it: `ImagePositionPatient (0020,0032)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Attr(pub &'static str, pub Tag);

impl fmt::Display for Attr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({:04X},{:04X})", self.0, self.1 .0, self.1 .1)
    }
}

macro_rules! attrs {
    ($($name:ident = $kw:literal, $tag:ident;)*) => {
        $(pub(super) const $name: Attr = Attr($kw, tags::$tag);)*
    };
}

attrs! {
    SERIES_UID = "SeriesInstanceUID", SERIES_INSTANCE_UID;
    MODALITY = "Modality", MODALITY;
    SERIES_DESCRIPTION = "SeriesDescription", SERIES_DESCRIPTION;
    STUDY_DESCRIPTION = "StudyDescription", STUDY_DESCRIPTION;
    STUDY_DATE = "StudyDate", STUDY_DATE;
    SERIES_DATE = "SeriesDate", SERIES_DATE;
    SERIES_NUMBER = "SeriesNumber", SERIES_NUMBER;
    INSTANCE_NUMBER = "InstanceNumber", INSTANCE_NUMBER;
    IMAGE_TYPE = "ImageType", IMAGE_TYPE;
    PATIENT_NAME = "PatientName", PATIENT_NAME;
    PATIENT_ID = "PatientID", PATIENT_ID;
    PATIENT_BIRTH_DATE = "PatientBirthDate", PATIENT_BIRTH_DATE;
    ROWS = "Rows", ROWS;
    COLUMNS = "Columns", COLUMNS;
    NUMBER_OF_FRAMES = "NumberOfFrames", NUMBER_OF_FRAMES;
    SAMPLES_PER_PIXEL = "SamplesPerPixel", SAMPLES_PER_PIXEL;
    PHOTOMETRIC = "PhotometricInterpretation", PHOTOMETRIC_INTERPRETATION;
    BITS_ALLOCATED = "BitsAllocated", BITS_ALLOCATED;
    BITS_STORED = "BitsStored", BITS_STORED;
    HIGH_BIT = "HighBit", HIGH_BIT;
    PIXEL_REPRESENTATION = "PixelRepresentation", PIXEL_REPRESENTATION;
    PIXEL_PADDING_VALUE = "PixelPaddingValue", PIXEL_PADDING_VALUE;
    PIXEL_PADDING_RANGE_LIMIT = "PixelPaddingRangeLimit", PIXEL_PADDING_RANGE_LIMIT;
    RESCALE_SLOPE = "RescaleSlope", RESCALE_SLOPE;
    RESCALE_INTERCEPT = "RescaleIntercept", RESCALE_INTERCEPT;
    MODALITY_LUT = "ModalityLUTSequence", MODALITY_LUT_SEQUENCE;
    WINDOW_CENTER = "WindowCenter", WINDOW_CENTER;
    WINDOW_WIDTH = "WindowWidth", WINDOW_WIDTH;
    POSITION = "ImagePositionPatient", IMAGE_POSITION_PATIENT;
    ORIENTATION = "ImageOrientationPatient", IMAGE_ORIENTATION_PATIENT;
    PIXEL_SPACING = "PixelSpacing", PIXEL_SPACING;
    SLICE_THICKNESS = "SliceThickness", SLICE_THICKNESS;
    SPACING_BETWEEN_SLICES = "SpacingBetweenSlices", SPACING_BETWEEN_SLICES;
    GRID_FRAME_OFFSETS = "GridFrameOffsetVector", GRID_FRAME_OFFSET_VECTOR;
    PER_FRAME = "PerFrameFunctionalGroupsSequence", PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE;
    SHARED = "SharedFunctionalGroupsSequence", SHARED_FUNCTIONAL_GROUPS_SEQUENCE;
    PLANE_POSITION = "PlanePositionSequence", PLANE_POSITION_SEQUENCE;
    PLANE_ORIENTATION = "PlaneOrientationSequence", PLANE_ORIENTATION_SEQUENCE;
    PIXEL_MEASURES = "PixelMeasuresSequence", PIXEL_MEASURES_SEQUENCE;
    VALUE_TRANSFORM = "PixelValueTransformationSequence", PIXEL_VALUE_TRANSFORMATION_SEQUENCE;
    FRAME_VOI_LUT = "FrameVOILUTSequence", FRAME_VOILUT_SEQUENCE;
    PIXEL_DATA = "PixelData", PIXEL_DATA;
    TRANSFER_SYNTAX = "TransferSyntaxUID", TRANSFER_SYNTAX_UID;
    DIRECTORY_RECORDS = "DirectoryRecordSequence", DIRECTORY_RECORD_SEQUENCE;
    REFERENCED_FILE_ID = "ReferencedFileID", REFERENCED_FILE_ID;
}

/// One object (a file's data set, or a functional group item) and the file
/// it came from.
#[derive(Clone, Copy)]
pub(super) struct Reader<'a> {
    pub path: &'a Path,
    pub obj: &'a InMemDicomObject,
}

impl<'a> Reader<'a> {
    pub fn new(path: &'a Path, obj: &'a InMemDicomObject) -> Self {
        Reader { path, obj }
    }

    pub fn bad(&self, a: Attr, expected: impl Into<String>, found: impl Into<String>) -> VolumeError {
        VolumeError::bad_value(self.path, &a.to_string(), expected, found)
    }

    pub fn missing(&self, a: Attr) -> VolumeError {
        VolumeError::missing(self.path, &a.to_string())
    }

    pub fn has(&self, a: Attr) -> bool {
        self.obj.get(a.1).is_some()
    }

    /// The text of an attribute (multiple values joined by `\`), trimmed;
    /// `None` when absent or empty.
    pub fn text(&self, a: Attr) -> Option<String> {
        let e = self.obj.get(a.1)?;
        let s = e.to_str().ok()?;
        let s = s.trim_matches(|c: char| c == '\0' || c.is_whitespace());
        (!s.is_empty()).then(|| s.to_string())
    }

    /// Every value of a multi-valued text attribute (`ImageType`).
    pub fn texts(&self, a: Attr) -> Vec<String> {
        self.text(a).map(|s| s.split('\\').map(|p| p.trim().to_string()).collect()).unwrap_or_default()
    }

    /// `n` finite numbers, or `None` when the attribute is absent or empty.
    pub fn floats(&self, a: Attr, n: usize) -> Result<Option<Vec<f64>>, VolumeError> {
        let Some(e) = self.obj.get(a.1) else { return Ok(None) };
        if e.value().primitive().is_some_and(|p| p.multiplicity() == 0) {
            return Ok(None);
        }
        let shown = || e.to_str().map(|s| s.trim().to_string()).unwrap_or_else(|_| "unreadable".into());
        let expected = || if n == 1 { "a finite number".to_string() } else { format!("{n} finite numbers") };
        let v = e.to_multi_float64().map_err(|_| self.bad(a, expected(), shown()))?;
        if v.len() != n || !v.iter().all(|x| x.is_finite()) {
            return Err(self.bad(a, expected(), shown()));
        }
        Ok(Some(v))
    }

    pub fn float(&self, a: Attr) -> Result<Option<f64>, VolumeError> {
        Ok(self.floats(a, 1)?.map(|v| v[0]))
    }

    /// The first value of a possibly multi-valued number (`WindowCenter`
    /// may hold several windows; the first is the scanner's default).
    pub fn first_float(&self, a: Attr) -> Option<f64> {
        let v = self.obj.get(a.1)?.to_multi_float64().ok()?;
        v.first().copied().filter(|x| x.is_finite())
    }

    /// An integer in `range`, or `None` when absent.
    pub fn int(&self, a: Attr, range: std::ops::RangeInclusive<i64>) -> Result<Option<i64>, VolumeError> {
        let Some(e) = self.obj.get(a.1) else { return Ok(None) };
        if e.value().primitive().is_some_and(|p| p.multiplicity() == 0) {
            return Ok(None);
        }
        let expected = || format!("an integer in {}..={}", range.start(), range.end());
        let shown = || e.to_str().map(|s| s.trim().to_string()).unwrap_or_else(|_| "unreadable".into());
        match e.to_int::<i64>() {
            Ok(v) if range.contains(&v) => Ok(Some(v)),
            _ => Err(self.bad(a, expected(), shown())),
        }
    }

    pub fn required_int(&self, a: Attr, range: std::ops::RangeInclusive<i64>) -> Result<i64, VolumeError> {
        self.int(a, range)?.ok_or_else(|| self.missing(a))
    }

    /// The items of a sequence attribute (empty when absent).
    pub fn items(&self, a: Attr) -> &'a [InMemDicomObject] {
        self.obj.get(a.1).and_then(|e| e.items()).unwrap_or(&[])
    }

    /// The first item of a sequence, as a reader of the same file.
    pub fn item(&self, a: Attr) -> Option<Reader<'a>> {
        self.items(a).first().map(|obj| Reader { path: self.path, obj })
    }
}
