//! Lens tables (`lens = { shape = ..., ... }`): the one checker of a lens's
//! shape keys, for scene files' regions and stroke files alike
//! ([`lens_shape`]), the region's placement keys, and the Euler-angle
//! convention every lens rotation uses ([`rotation_xyz_deg`]).

use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use toml::Spanned;

use super::check::{fmt_list, one_of, Checker, FieldError};
use super::raw::{Field, RawLens};
use super::region::RegionSourceSpec;
use crate::mesh::MeshError;
use crate::scene::region::Shape;

/// A lens's shape as its table gives it; an OBJ is loaded later, relative
/// to the file's folder ([`LensShapeSpec::load`]).
#[derive(Clone, Debug, PartialEq)]
pub enum LensShapeSpec {
    /// An analytic shape, already checked.
    Shape(Shape),
    /// A closed convex OBJ, as written in the file (relative to the file's
    /// folder), loaded with this convexity tolerance.
    Obj { path: PathBuf, tolerance: f64 },
}

impl LensShapeSpec {
    /// The shape; an OBJ is loaded from `base_dir` as its face planes
    /// (`mesh::lens_mesh` rebuilds its mesh from them).
    pub fn load(self, base_dir: &Path) -> Result<Shape, MeshError> {
        match self {
            LensShapeSpec::Shape(shape) => Ok(shape),
            LensShapeSpec::Obj { path, tolerance } => {
                crate::mesh::load_convex_obj(&base_dir.join(path), tolerance).map(|(_, shape)| shape)
            }
        }
    }
}

/// Default convexity tolerance of an OBJ lens (mm): how far a vertex may
/// lie outside a face plane. OBJ files written with 6 decimals are exact to
/// about 1e-6 of their size.
pub const OBJ_TOLERANCE_MM: f64 = 1e-3;

const LENS_SHAPES: [&str; 5] = ["sphere", "box", "cylinder", "ellipsoid", "obj"];

/// A region's `lens` table: its shape and its placement.
pub(super) fn lens_spec(cx: &Checker, raw: Spanned<RawLens>, key: &str) -> Result<RegionSourceSpec, FieldError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let shape = lens_shape(cx, &raw.shape_keys(), span, key)?;
    let center = raw.center.as_ref().map(|c| cx.point(c, &format!("{key}.center"))).transpose()?;
    let rotation = match &raw.rotation_deg {
        None => DQuat::IDENTITY,
        Some(r) => cx.rotation_deg(r, &format!("{key}.rotation_deg"))?,
    };
    Ok(RegionSourceSpec::Lens { shape, center, rotation })
}

/// A lens table's shape keys, as serde read them (see `lens_table!`): what
/// scene files and stroke files spell alike.
pub(crate) struct LensKeys<'r> {
    pub shape: &'r Field<String>,
    pub radius: &'r Field<f64>,
    pub size: &'r Field<Vec<f64>>,
    pub height: &'r Field<f64>,
    pub semi_axes: &'r Field<Vec<f64>>,
    pub path: &'r Field<String>,
    pub tolerance: &'r Field<f64>,
}

/// Checks a lens table's shape (`span` is the table's, `key` its path):
/// the shape's own size keys, and no others.
pub(crate) fn lens_shape(
    cx: &Checker,
    raw: &LensKeys,
    span: Range<usize>,
    key: &str,
) -> Result<LensShapeSpec, FieldError> {
    let Some(shape_name) = raw.shape else {
        return Err(cx.error(Some(span), &format!("{key}.shape"), one_of(&LENS_SHAPES), "nothing"));
    };
    let kind = cx.choice(shape_name, &format!("{key}.shape"), &LENS_SHAPES)?;
    // Each shape takes its own size keys and refuses the others, so a
    // `size` left on a sphere is not silently ignored.
    let given: [(&str, Option<Range<usize>>); 6] = [
        ("radius", raw.radius.as_ref().map(Spanned::span)),
        ("size", raw.size.as_ref().map(Spanned::span)),
        ("height", raw.height.as_ref().map(Spanned::span)),
        ("semi_axes", raw.semi_axes.as_ref().map(Spanned::span)),
        ("path", raw.path.as_ref().map(Spanned::span)),
        ("tolerance", raw.tolerance.as_ref().map(Spanned::span)),
    ];
    let takes: &[&str] = match kind {
        "sphere" => &["radius"],
        "box" => &["size"],
        "cylinder" => &["radius", "height"],
        "ellipsoid" => &["semi_axes"],
        _ => &["path", "tolerance"],
    };
    for (name, at) in &given {
        if let (Some(at), false) = (at, takes.contains(name)) {
            let expected = format!("no `{name}` for shape = {kind:?} (it takes {})", takes.join(", "));
            return Err(cx.error(Some(at.clone()), &format!("{key}.{name}"), expected, "one"));
        }
    }
    let missing = |name: &str, what: &str| {
        cx.error(Some(span.clone()), &format!("{key}.{name}"), format!("{what} for shape = {kind:?}"), "nothing")
    };
    let length = |v: &Field<f64>, name: &str| match v {
        None => Err(missing(name, "a positive number (mm)")),
        Some(v) => cx.positive(v, &format!("{key}.{name}")),
    };
    let three = |v: &Field<Vec<f64>>, name: &str| match v {
        None => Err(missing(name, "three positive numbers (mm)")),
        Some(v) => match v.get_ref().as_slice() {
            &[x, y, z] if [x, y, z].iter().all(|s| s.is_finite() && *s > 0.0) => Ok(DVec3::new(x, y, z)),
            other => Err(cx.at(v, &format!("{key}.{name}"), "three positive numbers (mm)", fmt_list(other))),
        },
    };
    Ok(match kind {
        "sphere" => LensShapeSpec::Shape(Shape::Sphere { radius: length(raw.radius, "radius")? }),
        "box" => LensShapeSpec::Shape(Shape::Box { half_size: three(raw.size, "size")? * 0.5 }),
        "cylinder" => LensShapeSpec::Shape(Shape::Cylinder {
            radius: length(raw.radius, "radius")?,
            half_height: length(raw.height, "height")? * 0.5,
        }),
        "ellipsoid" => LensShapeSpec::Shape(Shape::Ellipsoid { semi_axes: three(raw.semi_axes, "semi_axes")? }),
        _ => {
            let path = match raw.path {
                None => return Err(missing("path", "an OBJ file name")),
                Some(p) if p.get_ref().is_empty() => {
                    return Err(cx.at(p, &format!("{key}.path"), "an OBJ file name", "\"\""))
                }
                Some(p) => PathBuf::from(p.get_ref()),
            };
            let tolerance = match raw.tolerance {
                None => OBJ_TOLERANCE_MM,
                Some(t) => cx.number(t, &format!("{key}.tolerance"), "a number >= 0 (mm)", |x| x >= 0.0)?,
            };
            LensShapeSpec::Obj { path, tolerance }
        }
    })
}

/// XYZ Euler angles in degrees, extrinsic: about the patient's x first,
/// then y, then z (R = Rz · Ry · Rx).
pub(super) fn rotation_xyz_deg(deg: [f64; 3]) -> DQuat {
    let [x, y, z] = deg.map(f64::to_radians);
    DQuat::from_rotation_z(z) * DQuat::from_rotation_y(y) * DQuat::from_rotation_x(x)
}
