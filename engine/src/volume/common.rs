//! What every loader shares: the sample types found in files and their
//! decoding into `Voxels`, the limits on dimensions, the checks on the affine,
//! size-checked reading (nothing is allocated before the file is known to hold
//! what its header declares) and atomic writing.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use glam::{DMat3, DMat4};

use super::error::{path_str, VolumeError};
use super::model::Voxels;

/// Largest accepted size of one axis; 3D textures and every sane scan fit.
pub const MAX_AXIS: u64 = 16384;
/// Largest accepted voxel count (2^31), so a linear index fits an `i32` on the GPU.
pub const MAX_VOXELS: u64 = 1 << 31;

/// A sample type as stored in a file. Loupe keeps u8, i16, u16 and f32 as
/// they are; i8 widens to i16 (lossless), and i32, u32 and f64 become f32
/// (integers beyond 2^24 lose their low bits, which no CT or MRI intensity
/// needs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleType {
    U8,
    I8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl SampleType {
    pub fn size(self) -> usize {
        match self {
            SampleType::U8 | SampleType::I8 => 1,
            SampleType::I16 | SampleType::U16 => 2,
            SampleType::I32 | SampleType::U32 | SampleType::F32 => 4,
            SampleType::F64 => 8,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Endian {
    Little,
    Big,
}

/// Decodes exactly `count` samples from `bytes` (whose length the caller has
/// checked to be `count * st.size()`).
pub fn decode(bytes: &[u8], st: SampleType, endian: Endian) -> Voxels {
    fn each<const N: usize, T>(bytes: &[u8], f: impl Fn([u8; N]) -> T) -> Vec<T> {
        bytes
            .chunks_exact(N)
            .map(|c| {
                let mut a = [0u8; N];
                a.copy_from_slice(c);
                f(a)
            })
            .collect()
    }
    let big = endian == Endian::Big;
    match st {
        SampleType::U8 => Voxels::U8(bytes.to_vec()),
        SampleType::I8 => Voxels::I16(bytes.iter().map(|&b| b as i8 as i16).collect()),
        SampleType::I16 => {
            Voxels::I16(each(bytes, |a| if big { i16::from_be_bytes(a) } else { i16::from_le_bytes(a) }))
        }
        SampleType::U16 => {
            Voxels::U16(each(bytes, |a| if big { u16::from_be_bytes(a) } else { u16::from_le_bytes(a) }))
        }
        SampleType::I32 => {
            Voxels::F32(each(bytes, |a| (if big { i32::from_be_bytes(a) } else { i32::from_le_bytes(a) }) as f32))
        }
        SampleType::U32 => {
            Voxels::F32(each(bytes, |a| (if big { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) }) as f32))
        }
        SampleType::F32 => {
            Voxels::F32(each(bytes, |a| if big { f32::from_be_bytes(a) } else { f32::from_le_bytes(a) }))
        }
        SampleType::F64 => {
            Voxels::F32(each(bytes, |a| (if big { f64::from_be_bytes(a) } else { f64::from_le_bytes(a) }) as f32))
        }
    }
}

/// Little-endian bytes of the voxels, as every Loupe writer stores them.
pub fn encode_le(v: &Voxels) -> Vec<u8> {
    match v {
        Voxels::U8(d) => d.clone(),
        Voxels::I16(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
        Voxels::U16(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
        Voxels::F32(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
    }
}

/// Checks declared dimensions: positive, each at most `MAX_AXIS`, in all at
/// most `MAX_VOXELS`. `found` is the field's text, quoted in the message.
pub fn check_dims(path: &Path, field: &str, dims: [i64; 3], found: &str) -> Result<[u32; 3], VolumeError> {
    let err = |expected: String| VolumeError::BadDims {
        path: path_str(path),
        field: field.to_string(),
        expected,
        found: found.trim().to_string(),
    };
    if dims.iter().any(|&d| d <= 0) {
        return Err(err("3 positive integers".into()));
    }
    let d = dims.map(|d| d as u64);
    if d.iter().any(|&n| n > MAX_AXIS) || d.iter().product::<u64>() > MAX_VOXELS {
        return Err(err(format!("at most {MAX_AXIS} voxels per axis and 2^31 voxels in all")));
    }
    Ok(d.map(|n| n as u32))
}

/// Checks an index-to-patient affine: finite, no zero-length axis, axes not
/// (nearly) coplanar.
pub fn check_affine(path: &Path, field: &str, m: &DMat4) -> Result<(), VolumeError> {
    let shown = || {
        let c = m.to_cols_array();
        format!(
            "({},{},{}) ({},{},{}) ({},{},{}) origin ({},{},{})",
            c[0], c[1], c[2], c[4], c[5], c[6], c[8], c[9], c[10], c[12], c[13], c[14]
        )
    };
    let err = |expected: &str| VolumeError::BadGeometry {
        path: path_str(path),
        field: field.to_string(),
        expected: expected.to_string(),
        found: shown(),
    };
    if !m.to_cols_array().iter().all(|x| x.is_finite()) {
        return Err(err("finite numbers"));
    }
    let r = DMat3::from_mat4(*m);
    let lens = [r.x_axis.length(), r.y_axis.length(), r.z_axis.length()];
    if lens.iter().any(|&l| !l.is_finite() || l <= 0.0) {
        return Err(err("a non-zero spacing on every axis"));
    }
    // The determinant relative to the axis lengths is the volume of the
    // parallelepiped of the unit directions: 1 for orthogonal axes, 0 for
    // coplanar ones.
    let rel = r.determinant().abs() / (lens[0] * lens[1] * lens[2]);
    if rel.is_nan() || rel <= 1e-6 {
        return Err(err("linearly independent axis directions (the determinant is about 0)"));
    }
    Ok(())
}

/// Parses one float, refusing NaN and infinities.
pub fn parse_finite(path: &Path, field: &str, text: &str) -> Result<f64, VolumeError> {
    match text.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(VolumeError::bad_value(path, field, "a finite number", text.trim())),
    }
}

pub fn open(path: &Path) -> Result<(File, u64), VolumeError> {
    let f = File::open(path).map_err(|e| VolumeError::io(path, e))?;
    let len = f.metadata().map_err(|e| VolumeError::io(path, e))?.len();
    Ok((f, len))
}

/// Compares what a file holds with what its header declares.
pub fn check_size(path: &Path, field: &str, expected: u64, found: u64) -> Result<(), VolumeError> {
    let (path, field) = (path_str(path), field.to_string());
    if found < expected {
        Err(VolumeError::Truncated { path, field, expected, found })
    } else if found > expected {
        Err(VolumeError::Oversize { path, field, expected, found })
    } else {
        Ok(())
    }
}

/// Reads `expected` bytes that the caller has checked are there.
pub fn read_exact_vec(path: &Path, r: &mut impl Read, expected: u64, field: &str) -> Result<Vec<u8>, VolumeError> {
    let n = usize::try_from(expected)
        .map_err(|_| VolumeError::bad_value(path, field, "a size that fits in memory", expected.to_string()))?;
    let mut buf = vec![0u8; n];
    r.read_exact(&mut buf).map_err(|e| VolumeError::io(path, e))?;
    Ok(buf)
}

/// Reads a decompressing stream that should hold exactly `expected` bytes.
/// Memory grows with what the stream really yields, never beyond
/// `expected + 1`, so a header declaring a huge size allocates nothing big;
/// a stream that yields more is cut there and refused, unread beyond.
pub fn read_stream_exact(
    path: &Path,
    field: &str,
    mut r: impl Read,
    expected: u64,
    wrap: impl Fn(std::io::Error) -> VolumeError,
) -> Result<Vec<u8>, VolumeError> {
    let mut buf = Vec::new();
    r.by_ref().take(expected.saturating_add(1)).read_to_end(&mut buf).map_err(&wrap)?;
    if buf.len() as u64 > expected {
        return Err(VolumeError::Inflated { path: path_str(path), field: field.to_string(), expected });
    }
    check_size(path, field, expected, buf.len() as u64)?;
    Ok(buf)
}

/// Deflate expands at most 1032 times (RFC 1951's longest match from a
/// 2-bit code); gzip and zlib framing add a few bytes.
const MAX_INFLATE_RATIO: u64 = 1032;

/// Refuses a compressed stream of `compressed` bytes that cannot inflate to
/// the `expected` bytes its header declares, before anything is read.
pub fn check_inflatable(path: &Path, field: &str, expected: u64, compressed: u64) -> Result<(), VolumeError> {
    let most = compressed.saturating_mul(MAX_INFLATE_RATIO);
    if expected > most {
        return Err(VolumeError::bad_value(
            path,
            field,
            format!("compressed data that can inflate to the {expected} bytes the header declares"),
            format!("{compressed} compressed bytes, which inflate to at most {most}"),
        ));
    }
    Ok(())
}

/// Bytes of voxel data that `dims` samples of `st` take.
pub fn data_bytes(dims: [u32; 3], st: SampleType) -> u64 {
    dims.iter().map(|&d| d as u64).product::<u64>() * st.size() as u64
}

/// Writes a file atomically (see [`crate::files`]), so a reader never sees
/// half a volume.
pub fn write_atomic(path: &Path, parts: &[&[u8]]) -> Result<(), VolumeError> {
    if path.file_name().is_none_or(|n| n.is_empty()) {
        return Err(VolumeError::bad_value(path, "path", "a file name", path_str(path)));
    }
    crate::files::write_atomic_with(path, |w| parts.iter().try_for_each(|p| w.write_all(p)))
        .map_err(|e| VolumeError::io(path, e))
}
