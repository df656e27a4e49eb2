//! NRRD (teem's "nearly raw raster data"): attached `.nrrd` and detached
//! `.nhdr` headers, raw and gzip encodings, three spatial axes.
//!
//! Read: `type` (all of teem's spellings), `dimension` (must be 3), `sizes`,
//! `encoding`, `endian`, `space`, `space dimension`, `space directions`,
//! `space origin`, `spacings` (when there are no space directions),
//! `data file`, `byte skip`, `line skip` (0 only). Other fields (`kinds`,
//! `units`, `centerings`, ...) are accepted and ignored. The affine is taken
//! into Loupe's patient space (LPS): RAS and LAS files are converted; the
//! non-anatomical spaces (`scanner-xyz`, `3D-right-handed`, `3D-left-handed`)
//! are taken as LPS as they are.
//!
//! NRRD has no rescale field; Loupe writes its slope and intercept as the
//! key/value pairs `loupe_slope:=` and `loupe_intercept:=` and reads them back.

use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use flate2::read::MultiGzDecoder;
use glam::{DMat4, DVec3, DVec4};

use super::common::{self, Endian, SampleType};
use super::error::{path_str, VolumeError};
use super::model::{Volume, Voxels};
use super::options::LoadOptions;

/// A header is text; past this the file is not a NRRD header.
const MAX_HEADER_BYTES: u64 = 1 << 20;

/// How `save_nrrd` stores the voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NrrdEncoding {
    Raw,
    Gzip,
}

const TYPES: &str = "uchar, signed char, short, ushort, int, uint, float, double (and their aliases)";

fn sample_type(name: &str) -> Option<SampleType> {
    let n = name.split_whitespace().collect::<Vec<_>>().join(" ").to_ascii_lowercase();
    Some(match n.as_str() {
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => SampleType::U8,
        "signed char" | "int8" | "int8_t" => SampleType::I8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => SampleType::I16,
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => SampleType::U16,
        "int" | "signed int" | "int32" | "int32_t" => SampleType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => SampleType::U32,
        "float" => SampleType::F32,
        "double" => SampleType::F64,
        _ => return None,
    })
}

/// The header's fields in file order, with the line each came from.
struct Header {
    path: PathBuf,
    fields: Vec<(String, String, usize)>,
    keyvalues: Vec<(String, String)>,
}

impl Header {
    fn get(&self, name: &str) -> Option<&str> {
        // Field names are case-sensitive in the spec but some writers
        // capitalize them; the last occurrence wins, as in teem.
        self.fields.iter().rev().find(|(k, _, _)| k.eq_ignore_ascii_case(name)).map(|(_, v, _)| v.as_str())
    }

    fn require(&self, name: &str) -> Result<&str, VolumeError> {
        self.get(name).ok_or_else(|| VolumeError::missing(&self.path, name))
    }
}

/// Reads the header lines. Returns the header and the number of bytes it
/// took (where attached data starts).
fn read_header(path: &Path, r: &mut impl BufRead) -> Result<(Header, u64), VolumeError> {
    let mut consumed = 0u64;
    let mut limited = r.take(MAX_HEADER_BYTES);
    let mut line = Vec::new();
    let mut lineno = 0usize;
    let mut header = Header { path: path.to_path_buf(), fields: Vec::new(), keyvalues: Vec::new() };
    loop {
        line.clear();
        let n = limited.read_until(b'\n', &mut line).map_err(|e| VolumeError::io(path, e))?;
        if n == 0 {
            if lineno == 0 {
                return Err(VolumeError::BadMagic {
                    path: path_str(path),
                    field: "magic".into(),
                    expected: "`NRRD0001` to `NRRD0005`".into(),
                    found: String::new(),
                });
            }
            if limited.limit() == 0 {
                return Err(VolumeError::bad_value(path, "header", "a header under 1 MiB", "a longer header"));
            }
            // End of file: a detached header may end without a blank line.
            break;
        }
        consumed += n as u64;
        lineno += 1;
        let text = String::from_utf8_lossy(&line);
        let text = text.trim_end_matches(['\n', '\r']);
        if lineno == 1 {
            let ok = text.len() == 8 && text.starts_with("NRRD000") && matches!(text.as_bytes()[7], b'1'..=b'5');
            if !ok {
                return Err(VolumeError::BadMagic {
                    path: path_str(path),
                    field: "magic".into(),
                    expected: "`NRRD0001` to `NRRD0005`".into(),
                    found: text.chars().take(16).collect(),
                });
            }
            continue;
        }
        if text.is_empty() {
            break;
        }
        if text.starts_with('#') {
            continue;
        }
        if let Some((k, v)) = text.split_once(":=") {
            if !k.contains(": ") {
                header.keyvalues.push((k.to_string(), v.to_string()));
                continue;
            }
        }
        match text.split_once(": ") {
            Some((k, v)) => header.fields.push((k.trim().to_string(), v.trim().to_string(), lineno)),
            None => {
                return Err(VolumeError::MalformedLine {
                    path: path_str(path),
                    line: lineno,
                    text: text.chars().take(80).collect(),
                    expected: "`field: value`, `key:=value`, a `#` comment or a blank line",
                })
            }
        }
    }
    Ok((header, consumed))
}

/// Parses `(x,y,z)` groups and `none` tokens.
fn parse_vectors(path: &Path, field: &str, text: &str) -> Result<Vec<Option<DVec3>>, VolumeError> {
    let bad = || VolumeError::bad_value(path, field, "vectors like `(1,0,0)` of 3 finite numbers", text);
    let mut out = Vec::new();
    let mut rest = text.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r.trim_start();
            continue;
        }
        let r = rest.strip_prefix('(').ok_or_else(bad)?;
        let close = r.find(')').ok_or_else(bad)?;
        let comps: Vec<&str> = r[..close].split(',').collect();
        if comps.len() != 3 {
            return Err(bad());
        }
        let mut v = [0.0; 3];
        for (o, c) in v.iter_mut().zip(&comps) {
            *o = common::parse_finite(path, field, c).map_err(|_| bad())?;
        }
        out.push(Some(DVec3::from_array(v)));
        rest = r[close + 1..].trim_start();
    }
    Ok(out)
}

pub fn load_nrrd(path: &Path) -> Result<Volume, VolumeError> {
    load_nrrd_with(path, &LoadOptions::default())
}

/// [`load_nrrd`] under the caller's [`LoadOptions`] (where `data file` may point).
pub fn load_nrrd_with(path: &Path, opts: &LoadOptions) -> Result<Volume, VolumeError> {
    let (file, file_len) = common::open(path)?;
    let mut reader = BufReader::new(file);
    let (h, header_len) = read_header(path, &mut reader)?;

    let dimension = h.require("dimension")?;
    if dimension.trim() != "3" {
        return Err(VolumeError::BadDims {
            path: path_str(path),
            field: "dimension".into(),
            expected: "3".into(),
            found: dimension.into(),
        });
    }

    let ty = h.require("type")?;
    let st = sample_type(ty).ok_or_else(|| VolumeError::UnsupportedType {
        path: path_str(path),
        field: "type".into(),
        found: ty.into(),
        expected: TYPES,
    })?;

    let sizes_text = h.require("sizes")?;
    let sizes_bad = || VolumeError::BadDims {
        path: path_str(path),
        field: "sizes".into(),
        expected: "3 positive integers".into(),
        found: sizes_text.into(),
    };
    let parts: Vec<&str> = sizes_text.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(sizes_bad());
    }
    let mut d = [0i64; 3];
    for (o, p) in d.iter_mut().zip(&parts) {
        *o = p.parse::<i64>().map_err(|_| sizes_bad())?;
    }
    let dims = common::check_dims(path, "sizes", d, sizes_text)?;

    let encoding_text = h.require("encoding")?;
    let encoding = match encoding_text.to_ascii_lowercase().as_str() {
        "raw" => NrrdEncoding::Raw,
        "gzip" | "gz" => NrrdEncoding::Gzip,
        _ => {
            return Err(VolumeError::UnknownEncoding {
                path: path_str(path),
                field: "encoding".into(),
                found: encoding_text.into(),
                expected: "`raw` or `gzip` (ascii, hex, bzip2 and zstd are not supported)",
            })
        }
    };

    let endian = match h.get("endian").map(|e| e.to_ascii_lowercase()) {
        None => Endian::Little,
        Some(e) if e == "little" => Endian::Little,
        Some(e) if e == "big" => Endian::Big,
        Some(e) => return Err(VolumeError::bad_value(path, "endian", "`little` or `big`", e)),
    };

    let m = affine(&h)?;
    let slope = keyvalue_number(&h, "loupe_slope", 1.0)?;
    let intercept = keyvalue_number(&h, "loupe_intercept", 0.0)?;
    if slope == 0.0 {
        return Err(VolumeError::bad_value(path, "loupe_slope", "a non-zero finite number", "0"));
    }

    if let Some(ls) = h.get("line skip").or_else(|| h.get("lineskip")) {
        if ls.trim() != "0" {
            return Err(VolumeError::bad_value(path, "line skip", "0 (line skip is not supported)", ls));
        }
    }
    let byte_skip_text = h.get("byte skip").or_else(|| h.get("byteskip")).unwrap_or("0");
    let byte_skip: i64 = byte_skip_text
        .trim()
        .parse()
        .ok()
        .filter(|&b| b >= -1)
        .ok_or_else(|| VolumeError::bad_value(path, "byte skip", "an integer >= -1", byte_skip_text))?;
    if byte_skip == -1 && encoding != NrrdEncoding::Raw {
        return Err(VolumeError::bad_value(path, "byte skip", "-1 only with raw encoding", byte_skip_text));
    }

    let expected = common::data_bytes(dims, st);
    opts.check_declared(path, "sizes", expected)?;
    let bytes = match h.get("data file").or_else(|| h.get("datafile")) {
        Some(name) => {
            let name = name.trim();
            if name.starts_with("LIST") || name.contains('%') || name.split_whitespace().count() > 1 {
                return Err(VolumeError::bad_value(path, "data file", "a single file name", name));
            }
            let data_path = opts.data_path(path, "data file", name)?;
            let (f, len) = common::open(&data_path)?;
            read_data(&data_path, BufReader::new(f), 0, len, encoding, byte_skip, expected)?
        }
        None => read_data(path, reader, header_len, file_len, encoding, byte_skip, expected)?,
    };

    Ok(Volume {
        dims,
        voxels: common::decode(&bytes, st, endian),
        index_to_patient: m,
        slope,
        intercept,
        source: path_str(path),
    })
}

/// Reads the voxel data that starts at `start` of a file of `len` bytes.
fn read_data<R: Read + Seek>(
    path: &Path,
    mut r: R,
    start: u64,
    len: u64,
    encoding: NrrdEncoding,
    byte_skip: i64,
    expected: u64,
) -> Result<Vec<u8>, VolumeError> {
    let available = len.saturating_sub(start);
    match encoding {
        NrrdEncoding::Raw => {
            let offset = if byte_skip == -1 {
                // The data are the file's last bytes, whatever precedes them.
                if available < expected {
                    return Err(VolumeError::Truncated {
                        path: path_str(path),
                        field: "sizes".into(),
                        expected,
                        found: available,
                    });
                }
                len - expected
            } else {
                let skip = byte_skip as u64;
                common::check_size(path, "sizes", expected, available.saturating_sub(skip))?;
                start + skip
            };
            r.seek(SeekFrom::Start(offset)).map_err(|e| VolumeError::io(path, e))?;
            common::read_exact_vec(path, &mut r, expected, "sizes")
        }
        NrrdEncoding::Gzip => {
            common::check_inflatable(path, "sizes", expected.saturating_add(byte_skip.max(0) as u64), available)?;
            r.seek(SeekFrom::Start(start)).map_err(|e| VolumeError::io(path, e))?;
            let wrap = |e| VolumeError::Decompress { path: path_str(path), field: "encoding".into(), source: e };
            let mut gz = MultiGzDecoder::new(r);
            // For compressed data the skip applies to the decompressed bytes.
            let skip = byte_skip as u64;
            let skipped = std::io::copy(&mut gz.by_ref().take(skip), &mut std::io::sink()).map_err(wrap)?;
            if skipped < skip {
                return Err(VolumeError::Truncated { path: path_str(path), field: "sizes".into(), expected, found: 0 });
            }
            common::read_stream_exact(path, "sizes", gz, expected, wrap)
        }
    }
}

fn keyvalue_number(h: &Header, key: &str, default: f64) -> Result<f64, VolumeError> {
    match h.keyvalues.iter().rev().find(|(k, _)| k == key) {
        Some((_, v)) => common::parse_finite(&h.path, key, v),
        None => Ok(default),
    }
}

/// The index-to-patient affine in LPS, from `space directions` and
/// `space origin`, else from `spacings`, else unit spacing.
fn affine(h: &Header) -> Result<DMat4, VolumeError> {
    let path = h.path.as_path();
    // Signs that take the file's space to LPS.
    let flip = match h.get("space").map(|s| s.to_ascii_lowercase()) {
        None => DVec3::ONE,
        Some(s) => match s.as_str() {
            "left-posterior-superior" | "lps" => DVec3::ONE,
            "right-anterior-superior" | "ras" => DVec3::new(-1.0, -1.0, 1.0),
            "left-anterior-superior" | "las" => DVec3::new(1.0, -1.0, 1.0),
            "scanner-xyz" | "3d-right-handed" | "3d-left-handed" => DVec3::ONE,
            _ => {
                return Err(VolumeError::bad_value(
                    path,
                    "space",
                    "a 3D space: left-posterior-superior, right-anterior-superior, left-anterior-superior, \
                     scanner-xyz, 3D-right-handed or 3D-left-handed",
                    s,
                ))
            }
        },
    };
    if let Some(sd) = h.get("space dimension") {
        if sd.trim() != "3" {
            return Err(VolumeError::bad_value(path, "space dimension", "3", sd));
        }
    }

    let (cols, field) = if let Some(text) = h.get("space directions") {
        let v = parse_vectors(path, "space directions", text)?;
        if v.len() != 3 || v.iter().any(|c| c.is_none()) {
            return Err(VolumeError::BadGeometry {
                path: path_str(path),
                field: "space directions".into(),
                expected: "3 vectors (one per axis), none of them `none`".into(),
                found: text.into(),
            });
        }
        let c: Vec<DVec3> = v.into_iter().flatten().collect();
        ([c[0], c[1], c[2]], "space directions")
    } else if let Some(text) = h.get("spacings") {
        let parts: Vec<&str> = text.split_whitespace().collect();
        let bad = || VolumeError::BadGeometry {
            path: path_str(path),
            field: "spacings".into(),
            expected: "3 positive finite numbers".into(),
            found: text.into(),
        };
        if parts.len() != 3 {
            return Err(bad());
        }
        let mut s = [0.0; 3];
        for (o, p) in s.iter_mut().zip(&parts) {
            *o = p.parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0).ok_or_else(bad)?;
        }
        ([DVec3::X * s[0], DVec3::Y * s[1], DVec3::Z * s[2]], "spacings")
    } else {
        ([DVec3::X, DVec3::Y, DVec3::Z], "space directions")
    };

    let origin = match h.get("space origin") {
        Some(text) => {
            let v = parse_vectors(path, "space origin", text)?;
            match v.as_slice() {
                [Some(o)] => *o,
                _ => return Err(VolumeError::bad_value(path, "space origin", "one vector like `(0,0,0)`", text)),
            }
        }
        None => DVec3::ZERO,
    };

    let m = DMat4::from_cols(
        (cols[0] * flip).extend(0.0),
        (cols[1] * flip).extend(0.0),
        (cols[2] * flip).extend(0.0),
        (origin * flip).extend(1.0),
    );
    common::check_affine(path, field, &m)?;
    Ok(m)
}

fn nrrd_type(v: &Voxels) -> &'static str {
    match v {
        Voxels::U8(_) => "uchar",
        Voxels::I16(_) => "short",
        Voxels::U16(_) => "ushort",
        Voxels::F32(_) => "float",
    }
}

/// Writes an attached NRRD in LPS, atomically.
pub fn save_nrrd(v: &Volume, path: &Path, encoding: NrrdEncoding) -> Result<(), VolumeError> {
    let m = v.index_to_patient;
    let vec = |c: DVec4| format!("({},{},{})", c.x, c.y, c.z);
    let mut header = String::from("NRRD0004\n# Written by Loupe\n");
    header += &format!("type: {}\n", nrrd_type(&v.voxels));
    header += "dimension: 3\n";
    header += "space: left-posterior-superior\n";
    header += &format!("sizes: {} {} {}\n", v.dims[0], v.dims[1], v.dims[2]);
    header += &format!("space directions: {} {} {}\n", vec(m.x_axis), vec(m.y_axis), vec(m.z_axis));
    header += "kinds: domain domain domain\n";
    header += "endian: little\n";
    header += match encoding {
        NrrdEncoding::Raw => "encoding: raw\n",
        NrrdEncoding::Gzip => "encoding: gzip\n",
    };
    header += &format!("space origin: {}\n", vec(m.w_axis));
    if v.slope != 1.0 || v.intercept != 0.0 {
        header += &format!("loupe_slope:={}\nloupe_intercept:={}\n", v.slope, v.intercept);
    }
    header += "\n";
    let raw = common::encode_le(&v.voxels);
    let data = match encoding {
        NrrdEncoding::Raw => raw,
        NrrdEncoding::Gzip => {
            use std::io::Write;
            let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::new(6));
            enc.write_all(&raw).and_then(|_| enc.finish()).map_err(|e| VolumeError::io(path, e))?
        }
    };
    common::write_atomic(path, &[header.as_bytes(), &data])
}
