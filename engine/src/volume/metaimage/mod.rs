//! ITK's MetaImage: `.mha` (header and data in one file) and `.mhd` (a text
//! header whose `ElementDataFile` names the data: one file, `LOCAL`, a `LIST`
//! of slice files after the header, or a `%d` pattern with min, max, step).
//!
//! Read: `ObjectType` (Image), `NDims` (3, or 2 for one slice),
//! `DimSize`, `ElementType` (MET_UCHAR, MET_CHAR, MET_SHORT, MET_USHORT,
//! MET_INT, MET_UINT, MET_LONG, MET_ULONG (4 bytes in MetaIO), MET_FLOAT,
//! MET_DOUBLE), `ElementNumberOfChannels` (1), `ElementSpacing` (else
//! `ElementSize`), `Offset`/`Origin`/`Position`,
//! `TransformMatrix`/`Orientation`/`Rotation`, `AnatomicalOrientation` (the
//! directions when no matrix is given; `???` is unknown), `BinaryData`
//! (True only), `BinaryDataByteOrderMSB`/`ElementByteOrderMSB`,
//! `CompressedData` (zlib, or gzip as MetaIO's inflate also takes),
//! `CompressedDataSize`, `HeaderSize` (bytes skipped at the start of each
//! data file; -1: the data are each file's last bytes). Other keys (`Comment`,
//! `ElementMin`, `CenterOfRotation`, ...) are accepted and ignored.
//!
//! MetaImage's world is ITK's, LPS, as Loupe's. `TransformMatrix` lists the
//! direction of index axis 0, then 1, then 2 (ITK's `MetaImageIO` reads
//! `direction[axis] = matrix[3 * axis ..]`).

mod write;

use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use glam::{DMat4, DVec3};

use super::common::{self, Endian, SampleType};
use super::error::{path_str, VolumeError};
use super::model::Volume;
use super::options::LoadOptions;

pub use write::save_metaimage;

/// A header is text; past this it is not a MetaImage header. A `.mhd` whose
/// LIST names thousands of slices still fits.
const MAX_HEADER_BYTES: u64 = 4 << 20;

const TYPES: &str = "MET_UCHAR, MET_CHAR, MET_SHORT, MET_USHORT, MET_INT, MET_UINT, MET_LONG, MET_ULONG, MET_FLOAT, \
                     MET_DOUBLE";

fn sample_type(name: &str) -> Option<SampleType> {
    Some(match name.trim().to_ascii_uppercase().as_str() {
        "MET_UCHAR" => SampleType::U8,
        "MET_CHAR" => SampleType::I8,
        "MET_SHORT" => SampleType::I16,
        "MET_USHORT" => SampleType::U16,
        "MET_INT" | "MET_LONG" => SampleType::I32,
        "MET_UINT" | "MET_ULONG" => SampleType::U32,
        "MET_FLOAT" => SampleType::F32,
        "MET_DOUBLE" => SampleType::F64,
        _ => return None,
    })
}

/// The header's `key = value` lines up to and including `ElementDataFile`,
/// and what follows it.
struct Header {
    path: PathBuf,
    fields: Vec<(String, String)>,
    /// Where LOCAL data start in the header's file.
    data_start: u64,
    /// The lines after `ElementDataFile = LIST`: the slice file names.
    rest: String,
}

impl Header {
    fn get(&self, names: &[&str]) -> Option<(&str, &str)> {
        self.fields
            .iter()
            .rev()
            .find(|(k, _)| names.iter().any(|n| k.eq_ignore_ascii_case(n)))
            .map(|(k, v)| (k.as_str(), v.as_str()))
    }

    fn require(&self, name: &str) -> Result<&str, VolumeError> {
        self.get(&[name]).map(|(_, v)| v).ok_or_else(|| VolumeError::missing(&self.path, name))
    }

    fn bad(&self, field: &str, expected: impl Into<String>, found: &str) -> VolumeError {
        VolumeError::bad_value(&self.path, field, expected, found)
    }

    /// `True`/`False` (MetaIO also writes `1`/`0`); `default` when absent.
    fn flag(&self, names: &[&str], default: bool) -> Result<bool, VolumeError> {
        match self.get(names) {
            None => Ok(default),
            Some((k, v)) => match v.trim().to_ascii_lowercase().as_str() {
                "true" | "1" | "yes" => Ok(true),
                "false" | "0" | "no" => Ok(false),
                _ => Err(self.bad(k, "True or False", v)),
            },
        }
    }

    /// Exactly `n` finite numbers.
    fn numbers(&self, field: &str, text: &str, n: usize) -> Result<Vec<f64>, VolumeError> {
        let parts: Vec<&str> = text.split_whitespace().collect();
        let bad = || self.bad(field, format!("{n} finite numbers"), text);
        if parts.len() != n {
            return Err(bad());
        }
        parts.iter().map(|p| p.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(bad)).collect()
    }
}

fn read_header(path: &Path, r: &mut impl BufRead) -> Result<Header, VolumeError> {
    let mut limited = r.take(MAX_HEADER_BYTES);
    let mut header = Header { path: path.to_path_buf(), fields: Vec::new(), data_start: 0, rest: String::new() };
    let mut line = Vec::new();
    let mut lineno = 0;
    loop {
        line.clear();
        let n = limited.read_until(b'\n', &mut line).map_err(|e| VolumeError::io(path, e))?;
        if n == 0 {
            if limited.limit() == 0 {
                return Err(header.bad("header", "a header under 4 MiB", "a longer header"));
            }
            return Err(VolumeError::missing(path, "ElementDataFile"));
        }
        header.data_start += n as u64;
        lineno += 1;
        let text = String::from_utf8_lossy(&line);
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        let key = text.split('=').next().unwrap_or("").trim();
        if header.fields.is_empty() && !(key.eq_ignore_ascii_case("ObjectType") || key.eq_ignore_ascii_case("NDims")) {
            return Err(VolumeError::BadMagic {
                path: path_str(path),
                field: "ObjectType".into(),
                expected: "a MetaImage header starting with `ObjectType = Image` or `NDims = ...`".into(),
                found: text.chars().take(32).collect(),
            });
        }
        let Some((k, v)) = text.split_once('=') else {
            return Err(VolumeError::MalformedLine {
                path: path_str(path),
                line: lineno,
                text: text.chars().take(80).collect(),
                expected: "`Key = Value` (the data follow `ElementDataFile`)",
            });
        };
        let (k, v) = (k.trim().to_string(), v.trim().to_string());
        let last = k.eq_ignore_ascii_case("ElementDataFile");
        header.fields.push((k, v));
        if last {
            break;
        }
    }
    let (_, data_file) = header.get(&["ElementDataFile"]).unwrap_or_default();
    if data_file.split_whitespace().next().is_some_and(|w| w.eq_ignore_ascii_case("LIST")) {
        limited.read_to_string(&mut header.rest).map_err(|_| {
            header.bad("ElementDataFile", "slice file names as text after `ElementDataFile = LIST`", "binary data")
        })?;
        if limited.limit() == 0 {
            return Err(header.bad("header", "a header under 4 MiB", "a longer list of slices"));
        }
    }
    Ok(header)
}

/// Where the voxel data are.
enum DataSource {
    /// In the header's own file, right after the header.
    Local,
    /// One file per entry, each holding `count` whole slices (all of them
    /// for a single file).
    Files(Vec<PathBuf>),
}

pub fn load_metaimage(path: &Path) -> Result<Volume, VolumeError> {
    load_metaimage_with(path, &LoadOptions::default())
}

/// [`load_metaimage`] under the caller's [`LoadOptions`] (where
/// `ElementDataFile` may point, the size limit).
pub fn load_metaimage_with(path: &Path, opts: &LoadOptions) -> Result<Volume, VolumeError> {
    let (file, file_len) = common::open(path)?;
    let mut reader = BufReader::new(file);
    let h = read_header(path, &mut reader)?;

    if let Some((k, v)) = h.get(&["ObjectType"]) {
        if !v.eq_ignore_ascii_case("Image") {
            return Err(h.bad(k, "Image", v));
        }
    }
    let ndims_text = h.require("NDims")?;
    let ndims = match ndims_text.trim() {
        "3" => 3,
        "2" => 2,
        _ => {
            return Err(VolumeError::BadDims {
                path: path_str(path),
                field: "NDims".into(),
                expected: "3 (or 2, one slice)".into(),
                found: ndims_text.into(),
            })
        }
    };
    let dims_text = h.require("DimSize")?;
    let dims_bad = || VolumeError::BadDims {
        path: path_str(path),
        field: "DimSize".into(),
        expected: format!("{ndims} positive integers"),
        found: dims_text.into(),
    };
    let parts: Vec<&str> = dims_text.split_whitespace().collect();
    if parts.len() != ndims {
        return Err(dims_bad());
    }
    let mut d = [1i64; 3];
    for (o, p) in d.iter_mut().zip(&parts) {
        *o = p.parse::<i64>().map_err(|_| dims_bad())?;
    }
    let dims = common::check_dims(path, "DimSize", d, dims_text)?;

    let ty = h.require("ElementType")?;
    let st = sample_type(ty).ok_or_else(|| VolumeError::UnsupportedType {
        path: path_str(path),
        field: "ElementType".into(),
        found: ty.into(),
        expected: TYPES,
    })?;
    if let Some((k, v)) = h.get(&["ElementNumberOfChannels"]) {
        if v.trim() != "1" {
            return Err(h.bad(k, "1 (one scalar per voxel)", v));
        }
    }
    if !h.flag(&["BinaryData"], true)? {
        return Err(h.bad("BinaryData", "True (ASCII voxel data are not supported)", "False"));
    }
    let endian =
        if h.flag(&["BinaryDataByteOrderMSB", "ElementByteOrderMSB"], false)? { Endian::Big } else { Endian::Little };
    let compressed = h.flag(&["CompressedData"], false)?;
    let m = affine(&h, ndims)?;

    let header_size = match h.get(&["HeaderSize"]) {
        None => 0,
        Some((k, v)) => {
            v.trim().parse::<i64>().ok().filter(|&n| n >= -1).ok_or_else(|| h.bad(k, "an integer >= -1", v))?
        }
    };
    if header_size == -1 && compressed {
        return Err(h.bad("HeaderSize", "0 or more with CompressedData = True (-1 needs raw data)", "-1"));
    }
    let compressed_size = match h.get(&["CompressedDataSize"]) {
        Some((k, v)) if compressed => {
            Some(v.trim().parse::<u64>().ok().filter(|&n| n > 0).ok_or_else(|| h.bad(k, "a positive integer", v))?)
        }
        _ => None,
    };

    let expected = common::data_bytes(dims, st);
    opts.check_declared(path, "DimSize", expected)?;
    let source = data_source(&h, opts, ndims, dims)?;
    let mut read = DataRead { header_size, compressed, compressed_size };
    let bytes = match source {
        DataSource::Local => {
            if header_size != 0 {
                return Err(h.bad(
                    "HeaderSize",
                    "0 with ElementDataFile = LOCAL (the data follow the header)",
                    &header_size.to_string(),
                ));
            }
            read.one(path, reader, h.data_start, file_len, expected)?
        }
        DataSource::Files(files) => {
            if files.len() > 1 {
                // One size cannot describe several streams; MetaIO ignores it too.
                read.compressed_size = None;
            }
            let each = expected / files.len() as u64;
            let mut bytes = Vec::new();
            for f in &files {
                let (file, len) = common::open(f)?;
                bytes.extend(read.one(f, BufReader::new(file), 0, len, each)?);
            }
            bytes
        }
    };

    Ok(Volume {
        dims,
        voxels: common::decode(&bytes, st, endian),
        index_to_patient: m,
        slope: 1.0,
        intercept: 0.0,
        source: path_str(path),
    })
}

/// The data files `ElementDataFile` names, each confined by `opts`.
fn data_source(h: &Header, opts: &LoadOptions, ndims: usize, dims: [u32; 3]) -> Result<DataSource, VolumeError> {
    let field = "ElementDataFile";
    let value = h.require(field)?.trim();
    let words: Vec<&str> = value.split_whitespace().collect();
    if value.eq_ignore_ascii_case("LOCAL") {
        return Ok(DataSource::Local);
    }
    let names: Vec<String> = if words.first().is_some_and(|w| w.eq_ignore_ascii_case("LIST")) {
        // `LIST [N]D`: each file holds an (N)-dimensional part; only slices
        // (N = NDims - 1) are read.
        match words.get(1) {
            None => {}
            Some(w) if w.eq_ignore_ascii_case(&format!("{}D", ndims - 1)) => {}
            Some(_) => return Err(h.bad(field, format!("LIST or LIST {}D (one slice per file)", ndims - 1), value)),
        }
        h.rest.split_whitespace().map(str::to_string).collect()
    } else if words.len() == 4 && words[0].contains('%') {
        pattern_names(h, words[0], &words[1..])?
    } else {
        // One file; its name may hold spaces.
        vec![value.to_string()]
    };
    let slices = if ndims == 3 { dims[2] as usize } else { 1 };
    if names.len() != 1 && names.len() != slices {
        return Err(h.bad(
            field,
            format!("one data file or one per slice ({slices})"),
            &format!("{} file names", names.len()),
        ));
    }
    let files = names.iter().map(|n| opts.data_path(&h.path, field, n)).collect::<Result<Vec<_>, _>>()?;
    Ok(DataSource::Files(files))
}

/// The names of `pattern min max step` (`slice%03d.raw 1 40 1`).
fn pattern_names(h: &Header, pattern: &str, range: &[&str]) -> Result<Vec<String>, VolumeError> {
    let field = "ElementDataFile";
    let bad = || {
        h.bad(
            field,
            "`pattern%d min max step` with integers, step > 0, one %d",
            &format!("{pattern} {}", range.join(" ")),
        )
    };
    let n: Vec<i64> = range.iter().map(|w| w.parse::<i64>().map_err(|_| bad())).collect::<Result<_, _>>()?;
    let (lo, hi, step) = (n[0], n[1], n[2]);
    let at = pattern.find('%').ok_or_else(bad)?;
    let spec_end = pattern[at + 1..].find('d').map(|e| at + 1 + e).ok_or_else(bad)?;
    let spec = &pattern[at + 1..spec_end];
    if step <= 0 || hi < lo || pattern[spec_end + 1..].contains('%') || !spec.chars().all(|c| c.is_ascii_digit()) {
        return Err(bad());
    }
    // More names than any volume has slices is no pattern worth following.
    if (hi - lo) / step >= common::MAX_AXIS as i64 {
        return Err(bad());
    }
    let zero = spec.starts_with('0');
    let width: usize = spec.parse().unwrap_or(0);
    Ok((lo..=hi)
        .step_by(step as usize)
        .map(|i| {
            let num = if zero { format!("{i:0width$}") } else { format!("{i:width$}") };
            format!("{}{num}{}", &pattern[..at], &pattern[spec_end + 1..])
        })
        .collect())
}

/// How each data file is read.
struct DataRead {
    header_size: i64,
    compressed: bool,
    compressed_size: Option<u64>,
}

impl DataRead {
    /// Reads `expected` bytes of voxel data that start at `start` of a file
    /// of `len` bytes.
    fn one<R: Read + Seek>(
        &self,
        path: &Path,
        mut r: R,
        start: u64,
        len: u64,
        expected: u64,
    ) -> Result<Vec<u8>, VolumeError> {
        let available = len.saturating_sub(start);
        let offset = if self.header_size == -1 {
            if available < expected {
                return Err(VolumeError::Truncated {
                    path: path_str(path),
                    field: "DimSize".into(),
                    expected,
                    found: available,
                });
            }
            len - expected
        } else {
            start + self.header_size as u64
        };
        let left = len.saturating_sub(offset);
        if offset > len {
            return Err(VolumeError::Truncated {
                path: path_str(path),
                field: "HeaderSize".into(),
                expected: offset - start,
                found: available,
            });
        }
        r.seek(SeekFrom::Start(offset)).map_err(|e| VolumeError::io(path, e))?;
        if !self.compressed {
            common::check_size(path, "DimSize", expected, left)?;
            return common::read_exact_vec(path, &mut r, expected, "DimSize");
        }
        if let Some(size) = self.compressed_size {
            common::check_size(path, "CompressedDataSize", size, left)?;
        }
        common::check_inflatable(path, "CompressedData", expected, left)?;
        let wrap = |e| VolumeError::Decompress { path: path_str(path), field: "CompressedData".into(), source: e };
        let mut magic = [0u8; 2];
        let mut peek = BufReader::new(r);
        let buf = peek.fill_buf().map_err(|e| VolumeError::io(path, e))?;
        magic.iter_mut().zip(buf).for_each(|(m, b)| *m = *b);
        let stream = peek.take(left);
        if magic == [0x1f, 0x8b] {
            common::read_stream_exact(path, "DimSize", flate2::read::MultiGzDecoder::new(stream), expected, wrap)
        } else {
            common::read_stream_exact(path, "DimSize", flate2::read::ZlibDecoder::new(stream), expected, wrap)
        }
    }
}

/// The index-to-patient affine (LPS, mm).
fn affine(h: &Header, ndims: usize) -> Result<DMat4, VolumeError> {
    let pad = |v: Vec<f64>, fill: f64| {
        let mut out = [fill; 3];
        out[..v.len()].copy_from_slice(&v);
        out
    };
    let spacing = match h.get(&["ElementSpacing", "ElementSize"]) {
        None => [1.0; 3],
        Some((k, v)) => {
            let s = pad(h.numbers(k, v, ndims)?, 1.0);
            if s.iter().any(|&x| x <= 0.0) {
                return Err(VolumeError::BadGeometry {
                    path: path_str(&h.path),
                    field: k.into(),
                    expected: format!("{ndims} positive numbers"),
                    found: v.into(),
                });
            }
            s
        }
    };
    let origin = match h.get(&["Offset", "Origin", "Position"]) {
        None => [0.0; 3],
        Some((k, v)) => pad(h.numbers(k, v, ndims)?, 0.0),
    };
    let (dirs, field) = match h.get(&["TransformMatrix", "Orientation", "Rotation"]) {
        Some((k, v)) => {
            let n = h.numbers(k, v, ndims * ndims)?;
            let axis = |a: usize| {
                if a < ndims {
                    DVec3::from_array(pad(n[a * ndims..(a + 1) * ndims].to_vec(), 0.0))
                } else {
                    DVec3::Z
                }
            };
            ([axis(0), axis(1), axis(2)], k.to_string())
        }
        None => match h.get(&["AnatomicalOrientation"]) {
            Some((k, v)) => (anatomical(h, k, v, ndims)?, k.to_string()),
            None => ([DVec3::X, DVec3::Y, DVec3::Z], "TransformMatrix".to_string()),
        },
    };
    let mut cols = [DVec3::ZERO; 3];
    for (c, (d, s)) in cols.iter_mut().zip(dirs.iter().zip(spacing)) {
        let l = d.length();
        if !(l.is_finite() && l > 0.0) {
            return Err(VolumeError::BadGeometry {
                path: path_str(&h.path),
                field: field.clone(),
                expected: "a non-zero direction for every axis".into(),
                found: h.get(&[field.as_str()]).map(|(_, v)| v).unwrap_or_default().into(),
            });
        }
        *c = *d / l * s;
    }
    let m = DMat4::from_cols(
        cols[0].extend(0.0),
        cols[1].extend(0.0),
        cols[2].extend(0.0),
        DVec3::from_array(origin).extend(1.0),
    );
    common::check_affine(&h.path, &field, &m)?;
    Ok(m)
}

/// ITK's orientation code: each letter is the side an index axis comes
/// from (`RAI`: i runs right to left, j anterior to posterior, k inferior
/// to superior, the identity in LPS). `?` letters leave the axis as is.
fn anatomical(h: &Header, field: &str, text: &str, ndims: usize) -> Result<[DVec3; 3], VolumeError> {
    let bad = || h.bad(field, format!("{ndims} letters from R/L, A/P, I/S, one of each pair (e.g. RAI), or ?"), text);
    let t = text.trim().to_ascii_uppercase();
    if t.chars().all(|c| c == '?') {
        return Ok([DVec3::X, DVec3::Y, DVec3::Z]);
    }
    if t.len() != ndims {
        return Err(bad());
    }
    let mut out = [DVec3::X, DVec3::Y, DVec3::Z];
    let mut used = [false; 3];
    for (o, c) in out.iter_mut().zip(t.chars()) {
        let (axis, sign) = match c {
            'R' => (0, 1.0),
            'L' => (0, -1.0),
            'A' => (1, 1.0),
            'P' => (1, -1.0),
            'I' => (2, 1.0),
            'S' => (2, -1.0),
            _ => return Err(bad()),
        };
        if std::mem::replace(&mut used[axis], true) {
            return Err(bad());
        }
        let mut d = DVec3::ZERO;
        d[axis] = sign;
        *o = d;
    }
    if ndims == 2 {
        // The slice normal completes a right-handed frame.
        out[2] = out[0].cross(out[1]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
