//! The one error type of the volume loaders and writers. Every variant names
//! the file; those about header contents also name the field and say what
//! was expected, so a person can fix the file without reading our code.

use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum VolumeError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },

    #[error("{path}: field `{field}`: expected {expected} bytes, found {found} (file truncated)")]
    Truncated { path: String, field: String, expected: u64, found: u64 },

    #[error(
        "{path}: field `{field}`: the file lies about its size: the header declares {expected} bytes of voxel data, \
         found {found}"
    )]
    Oversize { path: String, field: String, expected: u64, found: u64 },

    #[error("{path}: field `{field}`: unsupported voxel type `{found}`; expected one of {expected}")]
    UnsupportedType { path: String, field: String, found: String, expected: &'static str },

    #[error("{path}: field `{field}`: expected {expected}, found `{found}`")]
    BadDims { path: String, field: String, expected: String, found: String },

    /// Spacing, directions or affine that are non-finite, zero or singular.
    #[error("{path}: field `{field}`: expected {expected}, found `{found}`")]
    BadGeometry { path: String, field: String, expected: String, found: String },

    #[error("{path}: field `{field}`: unknown encoding `{found}`; expected {expected}")]
    UnknownEncoding { path: String, field: String, found: String, expected: &'static str },

    #[error("{path}: field `{field}`: bad magic: expected {expected}, found `{found}`")]
    BadMagic { path: String, field: String, expected: String, found: String },

    #[error("{path}: line {line}: malformed header line `{text}`; expected {expected}")]
    MalformedLine { path: String, line: usize, text: String, expected: &'static str },

    #[error("{path}: missing required field `{field}`")]
    MissingField { path: String, field: String },

    /// A field that is present but whose value cannot be used (not a number,
    /// NaN slope, unsupported option).
    #[error("{path}: field `{field}`: expected {expected}, found `{found}`")]
    BadValue { path: String, field: String, expected: String, found: String },

    #[error("{path}: field `{field}`: decompression failed: {source}")]
    Decompress {
        path: String,
        field: String,
        #[source]
        source: std::io::Error,
    },

    /// A JSON header that serde rejects; serde's message names the key
    /// (unknown field `x`, missing field `dims`).
    #[error("{path}: invalid JSON header: {message}")]
    Json { path: String, message: String },

    /// A compressed stream that yields more than its header declares: it is
    /// cut at the declared size and not read further.
    #[error(
        "{path}: field `{field}`: the compressed data inflate past the {expected} bytes the header declares \
         (cut there)"
    )]
    Inflated { path: String, field: String, expected: u64 },

    /// A data-file field naming a file outside the header's folder.
    #[error(
        "{path}: field `{field}`: `{found}` lies outside the header's folder; expected a file name relative to \
         it (pass --allow-outside-data to allow)"
    )]
    OutsideFolder { path: String, field: String, found: String },

    #[error(
        "{path}: unknown volume format; expected a name ending in .json, .nrrd, .nhdr, .nii, .nii.gz, .inv3, .mha \
         or .mhd, or a DICOM folder, DICOMDIR or file"
    )]
    UnknownFormat { path: String },
}

/// How every loader spells a path in its messages.
pub(crate) fn path_str(path: &Path) -> String {
    path.display().to_string()
}

impl VolumeError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        VolumeError::Io { path: path_str(path), source }
    }

    pub(crate) fn bad_value(path: &Path, field: &str, expected: impl Into<String>, found: impl Into<String>) -> Self {
        VolumeError::BadValue {
            path: path_str(path),
            field: field.to_string(),
            expected: expected.into(),
            found: found.into(),
        }
    }

    pub(crate) fn missing(path: &Path, field: &str) -> Self {
        VolumeError::MissingField { path: path_str(path), field: field.to_string() }
    }
}
