//! Raw voxels described by a small JSON header, Loupe's own simplest format:
//!
//! ```json
//! { "data": "head.raw", "dims": [256, 256, 108], "type": "i16",
//!   "spacing": [0.957, 0.957, 1.5], "origin": [0, 0, 0],
//!   "directions": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
//!   "endian": "little", "slope": 1, "intercept": 0 }
//! ```
//!
//! `data` is relative to the JSON file. `origin` (default 0), `directions`
//! (default identity), `endian` (default little), `slope` (default 1) and
//! `intercept` (default 0) are optional; any other key is an error.
//! `directions` is the 3×3 direction matrix written row by row: its column
//! `c` is the patient-space (LPS) direction of index axis `c`, so
//! `patient = origin + directions · (spacing ⊙ ijk)`. Columns are normalized.

use std::io::Read;
use std::path::Path;

use glam::{DMat4, DVec3, DVec4};
use serde::Deserialize;
use serde_json::Value;

use super::common::{self, Endian, SampleType};
use super::error::{path_str, VolumeError};
use super::model::Volume;
use super::options::LoadOptions;

/// A JSON header is a few hundred bytes; anything past this is not one.
const MAX_HEADER_BYTES: u64 = 1 << 20;

// Fields are kept as JSON values so that a wrong type is reported with the
// field's name (serde alone would say only "invalid type at column 12").
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    data: Value,
    dims: Value,
    #[serde(rename = "type")]
    ty: Value,
    spacing: Value,
    #[serde(default)]
    origin: Option<Value>,
    #[serde(default)]
    directions: Option<Value>,
    #[serde(default)]
    endian: Option<Value>,
    #[serde(default)]
    slope: Option<Value>,
    #[serde(default)]
    intercept: Option<Value>,
}

const TYPES: &str = "u8, i16, u16, f32 (i8, i32, u32, f64 are converted)";

fn sample_type(name: &str) -> Option<SampleType> {
    Some(match name {
        "u8" => SampleType::U8,
        "i8" => SampleType::I8,
        "i16" => SampleType::I16,
        "u16" => SampleType::U16,
        "i32" => SampleType::I32,
        "u32" => SampleType::U32,
        "f32" => SampleType::F32,
        "f64" => SampleType::F64,
        _ => return None,
    })
}

fn type_name(st: SampleType) -> &'static str {
    match st {
        SampleType::U8 => "u8",
        SampleType::I8 => "i8",
        SampleType::I16 => "i16",
        SampleType::U16 => "u16",
        SampleType::I32 => "i32",
        SampleType::U32 => "u32",
        SampleType::F32 => "f32",
        SampleType::F64 => "f64",
    }
}

fn numbers<const N: usize>(path: &Path, field: &str, v: &Value) -> Result<[f64; N], VolumeError> {
    let bad = || VolumeError::bad_value(path, field, format!("an array of {N} finite numbers"), v.to_string());
    let arr = v.as_array().ok_or_else(bad)?;
    if arr.len() != N {
        return Err(bad());
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(arr) {
        *o = x.as_f64().filter(|x| x.is_finite()).ok_or_else(bad)?;
    }
    Ok(out)
}

fn number(path: &Path, field: &str, v: &Value) -> Result<f64, VolumeError> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| VolumeError::bad_value(path, field, "a finite number", v.to_string()))
}

fn string<'a>(path: &Path, field: &str, v: &'a Value) -> Result<&'a str, VolumeError> {
    v.as_str().ok_or_else(|| VolumeError::bad_value(path, field, "a string", v.to_string()))
}

pub fn load_raw_json(path: &Path) -> Result<Volume, VolumeError> {
    load_raw_json_with(path, &LoadOptions::default())
}

/// [`load_raw_json`] under the caller's [`LoadOptions`] (where `data` may point).
pub fn load_raw_json_with(path: &Path, opts: &LoadOptions) -> Result<Volume, VolumeError> {
    let (file, len) = common::open(path)?;
    if len > MAX_HEADER_BYTES {
        return Err(VolumeError::bad_value(path, "header", "a JSON header under 1 MiB", format!("{len} bytes")));
    }
    let mut text = String::new();
    file.take(MAX_HEADER_BYTES).read_to_string(&mut text).map_err(|e| VolumeError::io(path, e))?;
    let h: Header =
        serde_json::from_str(&text).map_err(|e| VolumeError::Json { path: path_str(path), message: e.to_string() })?;

    let dims_bad = || VolumeError::BadDims {
        path: path_str(path),
        field: "dims".into(),
        expected: "3 positive integers".into(),
        found: h.dims.to_string(),
    };
    let arr = h.dims.as_array().filter(|a| a.len() == 3).ok_or_else(dims_bad)?;
    let mut d = [0i64; 3];
    for (o, x) in d.iter_mut().zip(arr) {
        *o = x.as_i64().ok_or_else(dims_bad)?;
    }
    let dims = common::check_dims(path, "dims", d, &h.dims.to_string())?;

    let ty = string(path, "type", &h.ty)?;
    let st = sample_type(ty).ok_or_else(|| VolumeError::UnsupportedType {
        path: path_str(path),
        field: "type".into(),
        found: ty.to_string(),
        expected: TYPES,
    })?;

    let spacing = numbers::<3>(path, "spacing", &h.spacing)?;
    if spacing.iter().any(|&s| s <= 0.0) {
        return Err(VolumeError::BadGeometry {
            path: path_str(path),
            field: "spacing".into(),
            expected: "3 positive finite numbers".into(),
            found: h.spacing.to_string(),
        });
    }
    let origin = match &h.origin {
        Some(v) => numbers::<3>(path, "origin", v)?,
        None => [0.0; 3],
    };
    let mut cols = [DVec3::X, DVec3::Y, DVec3::Z];
    if let Some(v) = &h.directions {
        let bad = || VolumeError::bad_value(path, "directions", "3 rows of 3 finite numbers", v.to_string());
        let rows = v.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
        let mut m = [[0.0; 3]; 3];
        for (r, row) in rows.iter().enumerate() {
            m[r] = numbers::<3>(path, "directions", row).map_err(|_| bad())?;
        }
        for (c, col) in cols.iter_mut().enumerate() {
            let d = DVec3::new(m[0][c], m[1][c], m[2][c]);
            let l = d.length();
            if !l.is_finite() || l <= 0.0 {
                return Err(VolumeError::BadGeometry {
                    path: path_str(path),
                    field: "directions".into(),
                    expected: "non-zero columns".into(),
                    found: v.to_string(),
                });
            }
            *col = d / l;
        }
    }
    let endian = match &h.endian {
        None => Endian::Little,
        Some(v) => match string(path, "endian", v)? {
            "little" => Endian::Little,
            "big" => Endian::Big,
            other => return Err(VolumeError::bad_value(path, "endian", "`little` or `big`", other)),
        },
    };
    let slope = match &h.slope {
        Some(v) => number(path, "slope", v)?,
        None => 1.0,
    };
    if slope == 0.0 {
        return Err(VolumeError::bad_value(path, "slope", "a non-zero finite number", "0"));
    }
    let intercept = match &h.intercept {
        Some(v) => number(path, "intercept", v)?,
        None => 0.0,
    };

    let m = DMat4::from_cols(
        (cols[0] * spacing[0]).extend(0.0),
        (cols[1] * spacing[1]).extend(0.0),
        (cols[2] * spacing[2]).extend(0.0),
        DVec4::new(origin[0], origin[1], origin[2], 1.0),
    );
    common::check_affine(path, "directions", &m)?;

    let data_name = string(path, "data", &h.data)?;
    let expected = common::data_bytes(dims, st);
    opts.check_declared(path, "dims", expected)?;
    let data_path = opts.data_path(path, "data", data_name)?;
    let (mut data_file, data_len) = common::open(&data_path)?;
    common::check_size(&data_path, "data", expected, data_len)?;
    let bytes = common::read_exact_vec(&data_path, &mut data_file, expected, "data")?;

    Ok(Volume {
        dims,
        voxels: common::decode(&bytes, st, endian),
        index_to_patient: m,
        slope,
        intercept,
        source: path_str(path),
    })
}

/// Writes `<stem>.raw` beside `json_path` and the header at `json_path`,
/// both atomically, the data first so the header never names a missing file.
pub fn save_raw_json(v: &Volume, json_path: &Path) -> Result<(), VolumeError> {
    let stem = json_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    if stem.is_empty() {
        return Err(VolumeError::bad_value(json_path, "path", "a file name", path_str(json_path)));
    }
    let raw_name = format!("{stem}.raw");
    let raw_path = json_path.with_file_name(&raw_name);
    common::write_atomic(&raw_path, &[&common::encode_le(&v.voxels)])?;

    let d = v.directions();
    let o = v.origin();
    let st = match v.voxels {
        super::model::Voxels::U8(_) => SampleType::U8,
        super::model::Voxels::I16(_) => SampleType::I16,
        super::model::Voxels::U16(_) => SampleType::U16,
        super::model::Voxels::F32(_) => SampleType::F32,
    };
    let header = serde_json::json!({
        "data": raw_name,
        "dims": v.dims,
        "type": type_name(st),
        "spacing": v.spacing(),
        "origin": [o.x, o.y, o.z],
        "directions": [
            [d.x_axis.x, d.y_axis.x, d.z_axis.x],
            [d.x_axis.y, d.y_axis.y, d.z_axis.y],
            [d.x_axis.z, d.y_axis.z, d.z_axis.z],
        ],
        "endian": "little",
        "slope": v.slope,
        "intercept": v.intercept,
    });
    let mut text = serde_json::to_string_pretty(&header)
        .map_err(|e| VolumeError::Json { path: path_str(json_path), message: e.to_string() })?;
    text.push('\n');
    common::write_atomic(json_path, &[text.as_bytes()])
}
