//! Lens shapes as meshes, for the pre-pass to rasterize: sphere, ellipsoid,
//! cylinder and box tessellated in their local frame, any closed convex OBJ
//! validated and reduced to its face planes, and a `Shape::Convex` rebuilt
//! from its planes, so every shape has a mesh.
//!
//! Every mesh is closed, outward (counter-clockwise seen from outside),
//! convex, with shared vertices lying on the analytic surface: it is
//! inscribed, so it can only fall short of the shape, by at most
//! `lens_tessellation_error`. Plain f64 maths; no GPU code.
//!
//! This file holds the entry points and the checks every shape passes
//! first; `tessellate` builds the meshes, `convex` turns an OBJ into a
//! convex shape, `accuracy` bounds how far a mesh falls short, with the
//! analytic surface distances of `distance`.

mod accuracy;
mod convex;
mod distance;
mod tessellate;
#[cfg(test)]
mod tests;

use glam::DVec3;

use super::{Mesh, MeshError};
use crate::scene::Shape;
use tessellate::{box_lens, cylinder, polytope_mesh, uv_sphere};

pub use accuracy::{lens_tessellation_error, lens_tessellation_for};
pub use convex::{convex_lens, load_convex_obj};

/// Fewest segments around a curved shape; smaller requests are raised to it.
pub const MIN_TESSELLATION: u32 = 8;
/// Most segments around a curved shape (a sphere then has about 2 million
/// vertices): more is refused rather than allocated.
pub const MAX_TESSELLATION: u32 = 2048;

/// The mesh of `shape` in its local frame (see `try_lens_mesh`), for shapes
/// already validated (scene files check their sizes, `convex_lens` its
/// planes). `tessellation` is clamped to the range this engine builds, and a
/// shape that `try_lens_mesh` refuses gives an empty mesh, which encloses
/// nothing, rather than a panic.
pub fn lens_mesh(shape: &Shape, tessellation: u32) -> Mesh {
    try_lens_mesh(shape, tessellation.min(MAX_TESSELLATION)).unwrap_or_default()
}

/// The mesh of `shape` in its local frame. Sphere and ellipsoid: `tessellation`
/// segments around the local z axis and half as many rings; cylinder (axis
/// local z, capped): `tessellation` segments around; box: 8 corners and 12
/// triangles; convex: the polytope of its planes. Box and convex ignore
/// `tessellation`; below `MIN_TESSELLATION` it is raised to it. Refused:
/// sizes that are not finite and positive, a tessellation above
/// `MAX_TESSELLATION`, planes that bound no solid.
pub fn try_lens_mesh(shape: &Shape, tessellation: u32) -> Result<Mesh, MeshError> {
    validate_shape(shape)?;
    let curved = |n: u32| {
        if n > MAX_TESSELLATION {
            Err(MeshError::LensTessellation { value: n, max: MAX_TESSELLATION })
        } else {
            Ok(n.max(MIN_TESSELLATION) as usize)
        }
    };
    match shape {
        Shape::Sphere { radius } => Ok(uv_sphere(DVec3::splat(*radius), curved(tessellation)?)),
        Shape::Ellipsoid { semi_axes } => Ok(uv_sphere(*semi_axes, curved(tessellation)?)),
        Shape::Cylinder { radius, half_height } => Ok(cylinder(*radius, *half_height, curved(tessellation)?)),
        Shape::Box { half_size } => Ok(box_lens(*half_size)),
        Shape::Convex { planes, source } => polytope_mesh(planes, source),
    }
}

pub(super) fn to_f64(p: [f32; 3]) -> DVec3 {
    DVec3::from_array(p.map(f64::from))
}

/// Sizes a lens may have (mm): within them its f32 vertices neither
/// overflow nor collapse onto each other.
const SIZE_RANGE: (f64, f64) = (1e-6, 1e9);

pub(super) fn validate_shape(shape: &Shape) -> Result<(), MeshError> {
    let ok = |x: f64| (SIZE_RANGE.0..=SIZE_RANGE.1).contains(&x);
    let positive = |field: &'static str, value: f64| {
        if ok(value) {
            Ok(())
        } else {
            Err(MeshError::LensShape { field, value: value.to_string(), expected: "a length from 1e-6 to 1e9 mm" })
        }
    };
    let positive3 = |field: &'static str, value: DVec3| {
        if value.to_array().into_iter().all(ok) {
            Ok(())
        } else {
            Err(MeshError::LensShape { field, value: value.to_string(), expected: "lengths from 1e-6 to 1e9 mm" })
        }
    };
    match shape {
        Shape::Sphere { radius } => positive("sphere radius", *radius),
        Shape::Box { half_size } => positive3("box half_size", *half_size),
        Shape::Cylinder { radius, half_height } => {
            positive("cylinder radius", *radius)?;
            positive("cylinder half_height", *half_height)
        }
        Shape::Ellipsoid { semi_axes } => positive3("ellipsoid semi_axes", *semi_axes),
        Shape::Convex { .. } => Ok(()),
    }
}
