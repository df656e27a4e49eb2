//! InVesalius 3 projects (`.inv3`): a gzipped tar holding `main.plist` (an
//! XML property list) and the raw voxel matrix it names (`matrix.dat`).
//!
//! From `main.plist` Loupe reads `matrix.dtype` (a numpy dtype name such as
//! `int16`, or a code such as `<i2`), `matrix.shape` (numpy order: slices,
//! rows, columns = z, y, x), `matrix.filename` and `spacing` (x, y, z, mm).
//! The matrix is C-ordered, x fastest, little-endian unless the dtype code
//! says otherwise: Loupe's own layout. InVesalius keeps its masks with one
//! extra leading slice, row and column (shape + 1) holding bookkeeping; a
//! matrix stored that way is accepted and the extra planes dropped.
//!
//! A project records no patient orientation or origin. InVesalius builds an
//! axial matrix from DICOM slices with each slice's rows reversed
//! (`dcm2memmap`: `im_array[::-1]`), so row index j runs anterior-ward: Loupe
//! maps i to +x (left), j to -y (anterior) and k to +z (superior, as seen in
//! Cranium.inv3), with voxel 0 at the patient origin. The affine is thus a
//! reflection (determinant < 0) of the index grid, as in many NIfTI files.

use std::io::Read;
use std::path::Path;

use flate2::read::GzDecoder;

use super::common::{self, Endian, SampleType};
use super::error::{path_str, VolumeError};
use super::model::Volume;
use super::options::LoadOptions;

/// `main.plist` is a few kilobytes.
const MAX_PLIST_BYTES: u64 = 16 << 20;

const TYPES: &str = "uint8, int8, int16, uint16, int32, uint32, float32, float64 (or numpy codes like <i2)";

#[derive(Debug, PartialEq)]
enum PValue {
    Dict(Vec<(String, PValue)>),
    Array(Vec<PValue>),
    Str(String),
    Int(i64),
    Real(f64),
    Bool(bool),
    /// `<date>`, `<data>`: kept out of the way, never needed.
    Other,
}

impl PValue {
    fn get(&self, key: &str) -> Option<&PValue> {
        match self {
            PValue::Dict(kv) => kv.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    fn as_f64(&self) -> Option<f64> {
        match self {
            PValue::Int(i) => Some(*i as f64),
            PValue::Real(r) => Some(*r),
            _ => None,
        }
    }

    fn describe(&self) -> String {
        match self {
            PValue::Dict(_) => "a dict".into(),
            PValue::Array(a) => {
                let items: Vec<String> = a.iter().map(|v| v.describe()).collect();
                format!("[{}]", items.join(", "))
            }
            PValue::Str(s) => s.clone(),
            PValue::Int(i) => i.to_string(),
            PValue::Real(r) => r.to_string(),
            PValue::Bool(b) => b.to_string(),
            PValue::Other => "data".into(),
        }
    }
}

/// A minimal reader for the XML property lists InVesalius writes: no
/// attributes are needed, only the element names and their text.
struct PlistParser<'a> {
    s: &'a str,
    pos: usize,
}

enum Tag<'a> {
    Open(&'a str),
    Close(&'a str),
    Empty(&'a str),
}

const MAX_DEPTH: usize = 64;

impl<'a> PlistParser<'a> {
    fn next_tag(&mut self) -> Option<Tag<'a>> {
        loop {
            let start = self.pos + self.s[self.pos..].find('<')?;
            let rest = &self.s[start..];
            // Prolog, doctype and comments carry nothing a volume needs.
            let skip_to = if rest.starts_with("<?") {
                Some("?>")
            } else if rest.starts_with("<!--") {
                Some("-->")
            } else if rest.starts_with("<!") {
                Some(">")
            } else {
                None
            };
            if let Some(end) = skip_to {
                self.pos = start + rest.find(end)? + end.len();
                continue;
            }
            let close = rest.find('>')?;
            self.pos = start + close + 1;
            let inner = rest[1..close].trim();
            return Some(if let Some(name) = inner.strip_prefix('/') {
                Tag::Close(name.trim())
            } else if let Some(name) = inner.strip_suffix('/') {
                Tag::Empty(name.split_whitespace().next().unwrap_or(""))
            } else {
                Tag::Open(inner.split_whitespace().next().unwrap_or(""))
            });
        }
    }

    fn text_until_close(&mut self, name: &str) -> Option<String> {
        let end_tag = format!("</{name}>");
        let end = self.s[self.pos..].find(&end_tag)?;
        let raw = &self.s[self.pos..self.pos + end];
        self.pos += end + end_tag.len();
        Some(
            raw.replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&apos;", "'")
                .replace("&amp;", "&"),
        )
    }

    fn value(&mut self, tag: Tag<'a>, depth: usize) -> Option<PValue> {
        if depth > MAX_DEPTH {
            return None;
        }
        match tag {
            Tag::Empty("true") => Some(PValue::Bool(true)),
            Tag::Empty("false") => Some(PValue::Bool(false)),
            Tag::Empty("dict") => Some(PValue::Dict(Vec::new())),
            Tag::Empty("array") => Some(PValue::Array(Vec::new())),
            Tag::Empty("string") => Some(PValue::Str(String::new())),
            Tag::Empty(_) => Some(PValue::Other),
            Tag::Open("dict") => {
                let mut kv = Vec::new();
                loop {
                    match self.next_tag()? {
                        Tag::Close("dict") => return Some(PValue::Dict(kv)),
                        Tag::Open("key") => {
                            let key = self.text_until_close("key")?;
                            let t = self.next_tag()?;
                            kv.push((key, self.value(t, depth + 1)?));
                        }
                        _ => return None,
                    }
                }
            }
            Tag::Open("array") => {
                let mut items = Vec::new();
                loop {
                    match self.next_tag()? {
                        Tag::Close("array") => return Some(PValue::Array(items)),
                        t => items.push(self.value(t, depth + 1)?),
                    }
                }
            }
            Tag::Open("string") => Some(PValue::Str(self.text_until_close("string")?)),
            Tag::Open("integer") => self.text_until_close("integer")?.trim().parse().ok().map(PValue::Int),
            Tag::Open("real") => self.text_until_close("real")?.trim().parse().ok().map(PValue::Real),
            Tag::Open(name) if name == "date" || name == "data" => {
                self.text_until_close(name)?;
                Some(PValue::Other)
            }
            _ => None,
        }
    }

    fn parse(s: &'a str) -> Option<PValue> {
        let mut p = PlistParser { s, pos: 0 };
        match p.next_tag()? {
            Tag::Open("plist") => {
                let t = p.next_tag()?;
                p.value(t, 0)
            }
            _ => None,
        }
    }
}

fn dtype(name: &str) -> Option<(SampleType, Endian)> {
    let st = |s: &str| {
        Some(match s {
            "uint8" | "u1" => SampleType::U8,
            "int8" | "i1" => SampleType::I8,
            "int16" | "i2" => SampleType::I16,
            "uint16" | "u2" => SampleType::U16,
            "int32" | "i4" => SampleType::I32,
            "uint32" | "u4" => SampleType::U32,
            "float32" | "f4" => SampleType::F32,
            "float64" | "f8" => SampleType::F64,
            _ => return None,
        })
    };
    let n = name.trim();
    match n.as_bytes().first() {
        Some(b'>') => st(&n[1..]).map(|t| (t, Endian::Big)),
        Some(b'<' | b'|' | b'=') => st(&n[1..]).map(|t| (t, Endian::Little)),
        _ => st(n).map(|t| (t, Endian::Little)),
    }
}

/// What `main.plist` says about the matrix.
struct MatrixInfo {
    file: String,
    st: SampleType,
    endian: Endian,
    dims: [u32; 3],
    spacing: [f64; 3],
}

fn matrix_info(path: &Path, text: &str) -> Result<MatrixInfo, VolumeError> {
    let plist = PlistParser::parse(text).ok_or_else(|| {
        VolumeError::bad_value(path, "main.plist", "a well-formed XML property list", "unparseable XML")
    })?;
    let matrix = plist.get("matrix").ok_or_else(|| VolumeError::missing(path, "main.plist: matrix"))?;

    let dtype_v = matrix.get("dtype").ok_or_else(|| VolumeError::missing(path, "main.plist: matrix.dtype"))?;
    let dtype_s = match dtype_v {
        PValue::Str(s) => s.as_str(),
        other => return Err(VolumeError::bad_value(path, "matrix.dtype", "a string", other.describe())),
    };
    let (st, endian) = dtype(dtype_s).ok_or_else(|| VolumeError::UnsupportedType {
        path: path_str(path),
        field: "matrix.dtype".into(),
        found: dtype_s.into(),
        expected: TYPES,
    })?;

    let shape_v = matrix.get("shape").ok_or_else(|| VolumeError::missing(path, "main.plist: matrix.shape"))?;
    let bad_shape = || VolumeError::BadDims {
        path: path_str(path),
        field: "matrix.shape".into(),
        expected: "3 positive integers (z, y, x)".into(),
        found: shape_v.describe(),
    };
    let shape = match shape_v {
        PValue::Array(a) if a.len() == 3 => {
            let mut s = [0i64; 3];
            for (o, v) in s.iter_mut().zip(a) {
                *o = match v {
                    PValue::Int(i) => *i,
                    _ => return Err(bad_shape()),
                };
            }
            s
        }
        _ => return Err(bad_shape()),
    };
    let dims = common::check_dims(path, "matrix.shape", [shape[2], shape[1], shape[0]], &shape_v.describe())?;

    let file = match matrix.get("filename") {
        Some(PValue::Str(s)) if !s.is_empty() => s.clone(),
        Some(other) => return Err(VolumeError::bad_value(path, "matrix.filename", "a file name", other.describe())),
        None => "matrix.dat".into(),
    };

    let sp_v = plist.get("spacing").ok_or_else(|| VolumeError::missing(path, "main.plist: spacing"))?;
    let bad_sp = || VolumeError::BadGeometry {
        path: path_str(path),
        field: "spacing".into(),
        expected: "3 positive finite numbers".into(),
        found: sp_v.describe(),
    };
    let spacing = match sp_v {
        PValue::Array(a) if a.len() == 3 => {
            let mut s = [0.0; 3];
            for (o, v) in s.iter_mut().zip(a) {
                *o = v.as_f64().filter(|x| x.is_finite() && *x > 0.0).ok_or_else(bad_sp)?;
            }
            s
        }
        _ => return Err(bad_sp()),
    };
    Ok(MatrixInfo { file, st, endian, dims, spacing })
}

/// Matrix bytes as stored, or with InVesalius' extra leading planes.
fn check_matrix_size(path: &Path, info: &MatrixInfo, found: u64) -> Result<bool, VolumeError> {
    let plus_one = info.dims.map(|d| d + 1);
    let padded = common::data_bytes(plus_one, info.st);
    if found == padded {
        return Ok(true);
    }
    let expected = common::data_bytes(info.dims, info.st);
    common::check_size(path, &info.file, expected, found)?;
    Ok(false)
}

/// Drops the leading slice, row and column of a (z+1, y+1, x+1) matrix.
fn strip_padding(bytes: &[u8], dims: [u32; 3], size: usize) -> Vec<u8> {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let (px, py) = (nx + 1, ny + 1);
    let mut out = Vec::with_capacity(nx * ny * nz * size);
    for k in 1..=nz {
        for j in 1..=ny {
            let start = ((k * py + j) * px + 1) * size;
            out.extend_from_slice(&bytes[start..start + nx * size]);
        }
    }
    out
}

pub fn load_inv3(path: &Path) -> Result<Volume, VolumeError> {
    load_inv3_with(path, &LoadOptions::default())
}

/// [`load_inv3`] under the caller's [`LoadOptions`] (its size limit).
///
/// The matrix is read only once `main.plist` has said how big it is, so a
/// member's own size field can never make Loupe read more: when the matrix
/// comes first in the archive, the archive is read a second time for it.
pub fn load_inv3_with(path: &Path, opts: &LoadOptions) -> Result<Volume, VolumeError> {
    let file_len = common::open(path)?.1;
    let mut info: Option<MatrixInfo> = None;
    let mut seen_before_plist: Vec<String> = Vec::new();
    let mut matrix = None;
    read_members(path, |name, entry| {
        if name == "main.plist" && info.is_none() {
            if entry.size() > MAX_PLIST_BYTES {
                return Err(VolumeError::bad_value(
                    path,
                    "main.plist",
                    "a property list under 16 MiB",
                    format!("{} bytes", entry.size()),
                ));
            }
            let mut text = String::new();
            entry.read_to_string(&mut text).map_err(|e| archive_error(path, e))?;
            let i = matrix_info(path, &text)?;
            opts.check_declared(path, "matrix.shape", common::data_bytes(i.dims, i.st))?;
            info = Some(i);
        } else if let Some(i) = &info {
            if name == i.file && matrix.is_none() {
                matrix = Some(read_matrix(path, i, entry, file_len)?);
            }
        } else {
            seen_before_plist.push(name.to_string());
        }
        Ok(())
    })?;
    let info = info.ok_or_else(|| VolumeError::missing(path, "main.plist"))?;
    if matrix.is_none() && seen_before_plist.contains(&info.file) {
        read_members(path, |name, entry| {
            if name == info.file && matrix.is_none() {
                matrix = Some(read_matrix(path, &info, entry, file_len)?);
            }
            Ok(())
        })?;
    }
    let (bytes, padded) = matrix.ok_or_else(|| VolumeError::missing(path, &info.file))?;
    let bytes = if padded { strip_padding(&bytes, info.dims, info.st.size()) } else { bytes };

    let voxels = common::decode(&bytes, info.st, info.endian);
    let mut v = Volume::axis_aligned(info.dims, info.spacing, [0.0; 3], voxels);
    v.index_to_patient.y_axis = -v.index_to_patient.y_axis;
    v.source = path_str(path);
    Ok(v)
}

fn archive_error(path: &Path, e: std::io::Error) -> VolumeError {
    VolumeError::Decompress { path: path_str(path), field: "archive".into(), source: e }
}

type Entry<'a> = tar::Entry<'a, GzDecoder<std::io::BufReader<std::fs::File>>>;

/// Calls `each` with every member's file name, in archive order.
fn read_members(
    path: &Path,
    mut each: impl FnMut(&str, &mut Entry) -> Result<(), VolumeError>,
) -> Result<(), VolumeError> {
    let (file, _) = common::open(path)?;
    let mut archive = tar::Archive::new(GzDecoder::new(std::io::BufReader::new(file)));
    for entry in archive.entries().map_err(|e| archive_error(path, e))? {
        let mut entry = entry.map_err(|e| archive_error(path, e))?;
        let name = match entry.path() {
            Ok(p) => p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            Err(_) => continue,
        };
        each(&name, &mut entry)?;
    }
    Ok(())
}

/// Reads the matrix member after checking, from its tar header, that it
/// holds what `main.plist` declares; the member yields no more than that.
fn read_matrix(
    path: &Path,
    info: &MatrixInfo,
    entry: &mut Entry,
    file_len: u64,
) -> Result<(Vec<u8>, bool), VolumeError> {
    let declared = entry.size();
    let padded = check_matrix_size(path, info, declared)?;
    common::check_inflatable(path, &info.file, declared, file_len)?;
    let bytes = common::read_stream_exact(path, &info.file, entry, declared, |e| archive_error(path, e))?;
    Ok((bytes, padded))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plist_parses_nested_values_and_entities() {
        let text = r#"<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE plist PUBLIC "-//Apple Computer//DTD PLIST 1.0//EN" "x">
<plist version="1.0"><dict>
  <!-- a comment -->
  <key>name</key><string>A &amp; B</string>
  <key>list</key><array><integer>-3</integer><real>1.5</real><true/><dict/></array>
  <key>empty</key><dict></dict>
</dict></plist>"#;
        let p = PlistParser::parse(text).expect("parses");
        assert_eq!(p.get("name"), Some(&PValue::Str("A & B".into())));
        assert_eq!(
            p.get("list"),
            Some(&PValue::Array(vec![PValue::Int(-3), PValue::Real(1.5), PValue::Bool(true), PValue::Dict(vec![])]))
        );
        assert_eq!(p.get("empty"), Some(&PValue::Dict(vec![])));
    }

    #[test]
    fn plist_rejects_unbalanced_xml() {
        assert!(PlistParser::parse("<plist><dict><key>a</key><string>x</string>").is_none());
        assert!(PlistParser::parse("<plist><dict><key>a</key><integer>x1</integer></dict></plist>").is_none());
    }

    #[test]
    fn numpy_dtype_names_and_codes() {
        assert_eq!(dtype("int16"), Some((SampleType::I16, Endian::Little)));
        assert_eq!(dtype(">i2"), Some((SampleType::I16, Endian::Big)));
        assert_eq!(dtype("|u1"), Some((SampleType::U8, Endian::Little)));
        assert_eq!(dtype("complex64"), None);
    }

    #[test]
    fn padding_strip_keeps_the_inner_block() {
        // A 2x2x2 volume stored as 3x3x3, values = linear index of the padded grid.
        let padded: Vec<u8> = (0..27u8).collect();
        let out = strip_padding(&padded, [2, 2, 2], 1);
        // Inner voxel (i,j,k) sits at padded (i+1, j+1, k+1).
        let want: Vec<u8> =
            (0..8).map(|n| ((n & 1) + 1 + 3 * (((n >> 1) & 1) + 1) + 9 * (((n >> 2) & 1) + 1)) as u8).collect();
        assert_eq!(out, want);
    }
}
