//! The command line's lens (`loupe render --lens ...`), [`parse_lens_arg`]:
//! a one-line grammar for what a scene file's lens table says, with the
//! same rotation convention.

use glam::{DQuat, DVec3};

use super::lens::rotation_xyz_deg;
use crate::scene::region::{Lens, Shape};

/// Parses a lens written on the command line (`loupe render --lens ...`):
///
/// ```text
/// LENS     = SHAPE ":" SIZES "@" X "," Y "," Z [ "/" RX "," RY "," RZ ]
/// sphere:R               radius R
/// box:SX,SY,SZ           edge lengths along the lens's x, y, z
/// cylinder:R,H           radius and height; the axis is the lens's z
/// ellipsoid:A,B,C        semi-axes along the lens's x, y, z
/// ```
///
/// Sizes are positive millimetres; `@X,Y,Z` is the centre in patient mm
/// (LPS); the optional `/RX,RY,RZ` rotates the lens by XYZ Euler angles in
/// degrees, about the patient's x, then y, then z (as `rotation_deg` in a
/// scene file). Spaces around the numbers are allowed. Examples:
/// `sphere:30@0,0,40`, `box:40,20,10@0,-50,0/0,0,45`.
///
/// The message of an error says which part is wrong and what was expected.
pub fn parse_lens_arg(text: &str) -> Result<Lens, String> {
    const GRAMMAR: &str = "SHAPE:SIZES@X,Y,Z[/RX,RY,RZ], e.g. sphere:30@0,0,40";
    let (kind, rest) = text
        .split_once(':')
        .ok_or_else(|| format!("lens: expected {GRAMMAR}, found {text:?} (no `:` after the shape)"))?;
    let kind = kind.trim();
    let (sizes, placement) = rest
        .split_once('@')
        .ok_or_else(|| format!("lens: expected {GRAMMAR}, found {text:?} (no `@` before the centre)"))?;
    let (center, rotation) = match placement.split_once('/') {
        Some((c, r)) => (c, Some(r)),
        None => (placement, None),
    };
    let numbers = |part: &str, what: &str| -> Result<Vec<f64>, String> {
        part.split(',')
            .map(|n| {
                let n = n.trim();
                n.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                    format!("lens {what}: expected finite numbers separated by commas, found {n:?} in {part:?}")
                })
            })
            .collect()
    };
    let sizes_of = |count: usize, names: &str| -> Result<Vec<f64>, String> {
        let v = numbers(sizes, &format!("{kind} sizes"))?;
        if v.len() != count || v.iter().any(|s| *s <= 0.0) {
            return Err(format!("lens {kind} sizes: expected {names}, positive mm, found {:?}", sizes.trim()));
        }
        Ok(v)
    };
    let shape = match kind {
        "sphere" => Shape::Sphere { radius: sizes_of(1, "R")?[0] },
        "box" => Shape::Box { half_size: DVec3::from_slice(&sizes_of(3, "SX,SY,SZ")?) * 0.5 },
        "cylinder" => {
            let v = sizes_of(2, "R,H")?;
            Shape::Cylinder { radius: v[0], half_height: v[1] * 0.5 }
        }
        "ellipsoid" => Shape::Ellipsoid { semi_axes: DVec3::from_slice(&sizes_of(3, "A,B,C")?) },
        other => {
            return Err(format!(
                "lens shape: expected one of \"sphere\", \"box\", \"cylinder\", \"ellipsoid\", found {other:?}"
            ))
        }
    };
    let three = |part: &str, what: &str| -> Result<[f64; 3], String> {
        match numbers(part, what)?.as_slice() {
            &[x, y, z] => Ok([x, y, z]),
            _ => Err(format!("lens {what}: expected three numbers X,Y,Z, found {:?}", part.trim())),
        }
    };
    let center = DVec3::from_array(three(center, "centre")?);
    let rotation = match rotation {
        None => DQuat::IDENTITY,
        Some(r) => rotation_xyz_deg(three(r, "rotation")?),
    };
    Ok(Lens { shape, center, rotation })
}
