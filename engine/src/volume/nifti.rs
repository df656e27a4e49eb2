//! NIfTI-1 single files, `.nii` and `.nii.gz`, either byte order (told by
//! `sizeof_hdr` = 348).
//!
//! Types: uint8, int16, uint16 and float32 as they are; int8 widened to
//! int16; int32, uint32 and float64 converted to float32. Others (complex,
//! RGB, 64-bit integers) are refused. The affine is the sform when
//! `sform_code > 0`, else the quaternion qform when `qform_code > 0`, both in
//! NIfTI's RAS+ world and converted to Loupe's LPS by negating x and y; with
//! neither, it is `pixdim` on the axes with the origin at voxel 0, taken as
//! LPS unchanged since it names no anatomical frame. Spatial units (metres,
//! microns) are converted to millimetres. `scl_slope = 0` means no rescale.
//! Data past the voxels the header declares is an error: a `.nii` ends with
//! its voxels.

use std::io::Read;
use std::path::Path;

use flate2::read::MultiGzDecoder;
use glam::{DMat3, DMat4, DVec3, DVec4};

use super::common::{self, Endian, SampleType};
use super::error::{path_str, VolumeError};
use super::model::Volume;
use super::options::LoadOptions;

const HEADER_BYTES: usize = 348;

const TYPES: &str =
    "uint8 (2), int16 (4), uint16 (512), float32 (16); int8 (256), int32 (8), uint32 (768), float64 (64) are converted";

struct Fields<'a> {
    h: &'a [u8],
    endian: Endian,
}

impl Fields<'_> {
    fn i16(&self, at: usize) -> i16 {
        let b = [self.h[at], self.h[at + 1]];
        match self.endian {
            Endian::Little => i16::from_le_bytes(b),
            Endian::Big => i16::from_be_bytes(b),
        }
    }
    fn f32(&self, at: usize) -> f64 {
        let b = [self.h[at], self.h[at + 1], self.h[at + 2], self.h[at + 3]];
        (match self.endian {
            Endian::Little => f32::from_le_bytes(b),
            Endian::Big => f32::from_be_bytes(b),
        }) as f64
    }
}

pub fn load_nifti(path: &Path) -> Result<Volume, VolumeError> {
    load_nifti_with(path, &LoadOptions::default())
}

/// [`load_nifti`] under the caller's [`LoadOptions`] (its size limit).
pub fn load_nifti_with(path: &Path, opts: &LoadOptions) -> Result<Volume, VolumeError> {
    let (file, file_len) = common::open(path)?;
    let gz = path.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    let wrap = |e| VolumeError::Decompress { path: path_str(path), field: "gzip".into(), source: e };
    let mut reader: Box<dyn Read> =
        if gz { Box::new(MultiGzDecoder::new(std::io::BufReader::new(file))) } else { Box::new(file) };

    let mut h = Vec::with_capacity(HEADER_BYTES);
    let read = reader.by_ref().take(HEADER_BYTES as u64).read_to_end(&mut h);
    match read {
        Ok(_) => {}
        Err(e) if gz => return Err(wrap(e)),
        Err(e) => return Err(VolumeError::io(path, e)),
    }
    if h.len() < HEADER_BYTES {
        return Err(VolumeError::Truncated {
            path: path_str(path),
            field: "header".into(),
            expected: HEADER_BYTES as u64,
            found: h.len() as u64,
        });
    }

    let endian = match [h[0], h[1], h[2], h[3]] {
        x if i32::from_le_bytes(x) == 348 => Endian::Little,
        x if i32::from_be_bytes(x) == 348 => Endian::Big,
        x => {
            let n = i32::from_le_bytes(x);
            let what = if n == 540 || i32::from_be_bytes(x) == 540 {
                "540 (NIfTI-2, not supported)".to_string()
            } else {
                n.to_string()
            };
            return Err(VolumeError::BadMagic {
                path: path_str(path),
                field: "sizeof_hdr".into(),
                expected: "348 (NIfTI-1) in either byte order".into(),
                found: what,
            });
        }
    };
    let f = Fields { h: &h, endian };

    let magic = &h[344..348];
    if magic != b"n+1\0" {
        let found = if magic == b"ni1\0" {
            "ni1 (a .hdr/.img pair, not supported)".to_string()
        } else {
            String::from_utf8_lossy(magic).trim_end_matches('\0').escape_debug().to_string()
        };
        return Err(VolumeError::BadMagic {
            path: path_str(path),
            field: "magic".into(),
            expected: "`n+1` (a single-file NIfTI-1)".into(),
            found,
        });
    }

    // dim[0] is the number of dimensions; axes past the third must be 1.
    let dim: Vec<i64> = (0..8).map(|i| f.i16(40 + 2 * i) as i64).collect();
    let dim_text = format!("{:?}", &dim);
    let bad_dim = |expected: &str| VolumeError::BadDims {
        path: path_str(path),
        field: "dim".into(),
        expected: expected.into(),
        found: dim_text.clone(),
    };
    if !(1..=7).contains(&dim[0]) {
        return Err(bad_dim("dim[0] between 1 and 7"));
    }
    let n = dim[0] as usize;
    if dim[4..=n.max(3)].iter().any(|&d| d != 1) {
        return Err(bad_dim("a 3D volume (dim[4..] = 1)"));
    }
    let d3 = [dim[1], if n >= 2 { dim[2] } else { 1 }, if n >= 3 { dim[3] } else { 1 }];
    let dims = common::check_dims(path, "dim", d3, &dim_text)?;

    let datatype = f.i16(70);
    let st = match datatype {
        2 => SampleType::U8,
        4 => SampleType::I16,
        512 => SampleType::U16,
        16 => SampleType::F32,
        256 => SampleType::I8,
        8 => SampleType::I32,
        768 => SampleType::U32,
        64 => SampleType::F64,
        other => {
            return Err(VolumeError::UnsupportedType {
                path: path_str(path),
                field: "datatype".into(),
                found: other.to_string(),
                expected: TYPES,
            })
        }
    };
    let bitpix = f.i16(72);
    if bitpix as usize != st.size() * 8 {
        return Err(VolumeError::bad_value(
            path,
            "bitpix",
            format!("{} for datatype {datatype}", st.size() * 8),
            bitpix.to_string(),
        ));
    }

    let vox_offset = f.f32(108);
    if !vox_offset.is_finite() || vox_offset < 352.0 || vox_offset.fract() != 0.0 {
        return Err(VolumeError::bad_value(path, "vox_offset", "an integer >= 352", vox_offset.to_string()));
    }
    let vox_offset = vox_offset as u64;

    let mut slope = f.f32(112);
    let mut intercept = f.f32(116);
    if !slope.is_finite() {
        return Err(VolumeError::bad_value(path, "scl_slope", "a finite number (0 for no rescale)", slope.to_string()));
    }
    if slope == 0.0 {
        slope = 1.0;
        intercept = 0.0;
    } else if !intercept.is_finite() {
        return Err(VolumeError::bad_value(path, "scl_inter", "a finite number", intercept.to_string()));
    }

    let m = affine(path, &f)?;

    let expected = common::data_bytes(dims, st);
    opts.check_declared(path, "dim", expected)?;
    let bytes = if gz {
        common::check_inflatable(path, "dim", expected.saturating_add(vox_offset), file_len)?;
        // Skip the extensions between the header and the voxels.
        let gap = vox_offset - HEADER_BYTES as u64;
        let skipped = std::io::copy(&mut reader.by_ref().take(gap), &mut std::io::sink()).map_err(wrap)?;
        if skipped < gap {
            return Err(VolumeError::Truncated {
                path: path_str(path),
                field: "vox_offset".into(),
                expected: gap,
                found: skipped,
            });
        }
        common::read_stream_exact(path, "dim", reader, expected, wrap)?
    } else {
        common::check_size(path, "dim", expected, file_len.saturating_sub(vox_offset))?;
        let gap = vox_offset - HEADER_BYTES as u64;
        std::io::copy(&mut reader.by_ref().take(gap), &mut std::io::sink()).map_err(|e| VolumeError::io(path, e))?;
        common::read_exact_vec(path, &mut reader, expected, "dim")?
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

/// The index-to-patient affine in LPS millimetres.
fn affine(path: &Path, f: &Fields) -> Result<DMat4, VolumeError> {
    let pixdim: Vec<f64> = (0..8).map(|i| f.f32(76 + 4 * i)).collect();
    // xyzt_units: the low 3 bits give the spatial unit.
    let unit = match f.h[123] & 0x07 {
        1 => 1000.0,
        3 => 0.001,
        _ => 1.0,
    };
    let qform_code = f.i16(252);
    let sform_code = f.i16(254);
    let ras_to_lps = DVec3::new(-1.0, -1.0, 1.0);

    let spacing = |field: &str| -> Result<[f64; 3], VolumeError> {
        let s = [pixdim[1], pixdim[2], pixdim[3]];
        if s.iter().all(|x| x.is_finite() && *x > 0.0) {
            Ok(s)
        } else {
            Err(VolumeError::BadGeometry {
                path: path_str(path),
                field: field.into(),
                expected: "pixdim[1..=3] positive and finite".into(),
                found: format!("{:?}", &pixdim[1..4]),
            })
        }
    };

    let (m, field) = if sform_code > 0 {
        let row = |at: usize| DVec4::new(f.f32(at), f.f32(at + 4), f.f32(at + 8), f.f32(at + 12));
        let (x, y, z) = (row(280), row(296), row(312));
        let col = |c: usize| DVec3::new(x[c], y[c], z[c]) * ras_to_lps * unit;
        (DMat4::from_cols(col(0).extend(0.0), col(1).extend(0.0), col(2).extend(0.0), col(3).extend(1.0)), "srow_x")
    } else if qform_code > 0 {
        let s = spacing("pixdim")?;
        let (b, c, d) = (f.f32(256), f.f32(260), f.f32(264));
        let offset = DVec3::new(f.f32(268), f.f32(272), f.f32(276));
        if ![b, c, d].iter().all(|x| x.is_finite()) {
            return Err(VolumeError::BadGeometry {
                path: path_str(path),
                field: "quatern_b".into(),
                expected: "finite quaternion components".into(),
                found: format!("{b} {c} {d}"),
            });
        }
        // As nifti1_io: a from the unit norm, renormalizing when b,c,d
        // overshoot it through rounding.
        let sum = b * b + c * c + d * d;
        let (a, b, c, d) = if 1.0 - sum < 1e-7 {
            let s = sum.sqrt();
            (0.0, b / s, c / s, d / s)
        } else {
            ((1.0 - sum).sqrt(), b, c, d)
        };
        let r = DMat3::from_cols(
            DVec3::new(a * a + b * b - c * c - d * d, 2.0 * (b * c + a * d), 2.0 * (b * d - a * c)),
            DVec3::new(2.0 * (b * c - a * d), a * a + c * c - b * b - d * d, 2.0 * (c * d + a * b)),
            DVec3::new(2.0 * (b * d + a * c), 2.0 * (c * d - a * b), a * a + d * d - c * c - b * b),
        );
        let qfac = if pixdim[0] < 0.0 { -1.0 } else { 1.0 };
        let col = |v: DVec3| v * ras_to_lps * unit;
        (
            DMat4::from_cols(
                col(r.x_axis * s[0]).extend(0.0),
                col(r.y_axis * s[1]).extend(0.0),
                col(r.z_axis * s[2] * qfac).extend(0.0),
                col(offset).extend(1.0),
            ),
            "quatern_b",
        )
    } else {
        let s = spacing("pixdim")?;
        (
            DMat4::from_cols(
                DVec4::new(s[0] * unit, 0.0, 0.0, 0.0),
                DVec4::new(0.0, s[1] * unit, 0.0, 0.0),
                DVec4::new(0.0, 0.0, s[2] * unit, 0.0),
                DVec4::W,
            ),
            "pixdim",
        )
    };
    common::check_affine(path, field, &m)?;
    Ok(m)
}
