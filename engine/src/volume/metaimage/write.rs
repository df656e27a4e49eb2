//! Writes MetaImage as ITK writes it: `.mha` with the data after the header
//! (`ElementDataFile = LOCAL`), `.mhd` with the data in `<stem>.raw` (or
//! `.zraw` when compressed) beside it, written first so the header never
//! names a missing file. Both files are replaced atomically.
//!
//! MetaImage has no rescale: ITK tools read the stored values as the
//! physical ones. A volume whose rescale is not the identity is therefore
//! written as MET_FLOAT physical values (f32, exact for every i16/u16 CT).

use std::io::Write;
use std::path::Path;

use glam::DVec3;

use crate::volume::common;
use crate::volume::error::VolumeError;
use crate::volume::model::{Volume, Voxels};

fn element_type(v: &Voxels) -> &'static str {
    match v {
        Voxels::U8(_) => "MET_UCHAR",
        Voxels::I16(_) => "MET_SHORT",
        Voxels::U16(_) => "MET_USHORT",
        Voxels::F32(_) => "MET_FLOAT",
    }
}

/// ITK's orientation code of the directions: for each axis the side it
/// comes from along its dominant patient axis.
fn orientation_code(dirs: [DVec3; 3]) -> String {
    dirs.iter()
        .map(|d| {
            let a = d.abs();
            if a.x >= a.y && a.x >= a.z {
                if d.x >= 0.0 {
                    'R'
                } else {
                    'L'
                }
            } else if a.y >= a.z {
                if d.y >= 0.0 {
                    'A'
                } else {
                    'P'
                }
            } else if d.z >= 0.0 {
                'I'
            } else {
                'S'
            }
        })
        .collect()
}

/// Writes `v` as `.mha` (one file) or `.mhd` + data file, by `path`'s
/// ending; `compress` stores the data zlib-compressed.
pub fn save_metaimage(v: &Volume, path: &Path, compress: bool) -> Result<(), VolumeError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let detached = if name.ends_with(".mhd") {
        true
    } else if name.ends_with(".mha") {
        false
    } else {
        return Err(VolumeError::bad_value(path, "path", "a name ending in .mha or .mhd", name));
    };
    let physical = v.slope != 1.0 || v.intercept != 0.0;
    let voxels = if physical {
        Voxels::F32((0..v.voxels.len()).map(|i| (v.voxels.raw(i) * v.slope + v.intercept) as f32).collect())
    } else {
        v.voxels.clone()
    };
    let raw = common::encode_le(&voxels);
    let data = if compress {
        let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::new(6));
        enc.write_all(&raw).and_then(|_| enc.finish()).map_err(|e| VolumeError::io(path, e))?
    } else {
        raw
    };

    let d = v.directions();
    let dirs = [d.x_axis, d.y_axis, d.z_axis];
    let sp = v.spacing();
    let o = v.origin();
    let mut h = String::from("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n");
    h += &format!("CompressedData = {}\n", if compress { "True" } else { "False" });
    if compress {
        h += &format!("CompressedDataSize = {}\n", data.len());
    }
    // Adding 0 turns -0 into 0, so a flipped axis writes "0", not "-0".
    let v3 = |a: DVec3| format!("{} {} {}", a.x + 0.0, a.y + 0.0, a.z + 0.0);
    h += &format!("TransformMatrix = {}\n", dirs.map(v3).join(" "));
    h += &format!("Offset = {}\n", v3(o));
    h += "CenterOfRotation = 0 0 0\n";
    h += &format!("AnatomicalOrientation = {}\n", orientation_code(dirs));
    h += &format!("ElementSpacing = {} {} {}\n", sp[0], sp[1], sp[2]);
    h += &format!("DimSize = {} {} {}\n", v.dims[0], v.dims[1], v.dims[2]);
    h += &format!("ElementType = {}\n", element_type(&voxels));
    if detached {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let data_name = format!("{stem}.{}", if compress { "zraw" } else { "raw" });
        common::write_atomic(&path.with_file_name(&data_name), &[&data])?;
        h += &format!("ElementDataFile = {data_name}\n");
        common::write_atomic(path, &[h.as_bytes()])
    } else {
        h += "ElementDataFile = LOCAL\n";
        common::write_atomic(path, &[h.as_bytes(), &data])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orientation_codes_follow_itk() {
        assert_eq!(orientation_code([DVec3::X, DVec3::Y, DVec3::Z]), "RAI");
        assert_eq!(orientation_code([-DVec3::X, -DVec3::Y, DVec3::Z]), "LPI");
        assert_eq!(orientation_code([DVec3::X, DVec3::Z, -DVec3::Y]), "RIP");
    }
}
