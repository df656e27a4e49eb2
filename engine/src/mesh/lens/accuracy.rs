//! How far a lens mesh falls short of its shape: the largest distance from
//! the mesh to the analytic surface (`lens_tessellation_error`), and the
//! fewest segments that keep it under a bound (`lens_tessellation_for`).
//! Plain f64 maths; no GPU code.

use glam::DVec3;

use super::{try_lens_mesh, validate_shape, MAX_TESSELLATION, MIN_TESSELLATION};
use crate::mesh::MeshError;
use crate::scene::Shape;

/// The largest distance (mm) from a point of `lens_mesh(shape, tessellation)`
/// to the analytic surface: how far the rasterized lens boundary can fall
/// inside the true one. Every triangle is sampled on a coarse grid, and the
/// 32 worst are then maximized exactly: the distance to the boundary is
/// concave inside a convex shape, so a nested golden-section search finds
/// each one's maximum. Box and convex shapes give only their f32 rounding.
pub fn lens_tessellation_error(shape: &Shape, tessellation: u32) -> Result<f64, MeshError> {
    const COARSE: usize = 6;
    const REFINE: usize = 32;
    let mesh = try_lens_mesh(shape, tessellation)?;
    let triangles: Vec<[DVec3; 3]> = mesh.triangles().collect();
    let f = |p: DVec3| shape.surface_distance(p);
    let rank = |p: DVec3| approximate_distance(shape, p);
    let mut coarse: Vec<(f64, usize)> =
        triangles.iter().enumerate().map(|(t, tri)| (grid_max(tri, COARSE, &rank), t)).collect();
    let refine = REFINE.min(coarse.len());
    if refine == 0 {
        return Ok(0.0);
    }
    coarse.select_nth_unstable_by(refine - 1, |a, b| b.0.total_cmp(&a.0));
    let mut worst = 0.0f64;
    for &(_, t) in &coarse[..refine] {
        worst = worst.max(refine_max(&triangles[t], &f));
    }
    Ok(worst)
}

/// About the fewest segments around (at least `MIN_TESSELLATION`; within 3 %
/// of the fewest) whose `lens_tessellation_error` is at most `max_error_mm`,
/// e.g. the size of a pixel at the lens's distance. Estimated from the 1/n²
/// law, then checked.
pub fn lens_tessellation_for(shape: &Shape, max_error_mm: f64) -> Result<u32, MeshError> {
    if !(max_error_mm.is_finite() && max_error_mm > 0.0) {
        return Err(MeshError::LensShape {
            field: "max_error_mm",
            value: max_error_mm.to_string(),
            expected: "a finite distance > 0",
        });
    }
    validate_shape(shape)?;
    if matches!(shape, Shape::Box { .. } | Shape::Convex { .. }) {
        return Ok(MIN_TESSELLATION);
    }
    const PROBE: u32 = 32;
    let probe = lens_tessellation_error(shape, PROBE)?;
    let mut n = (PROBE as f64 * (probe / max_error_mm).sqrt()).ceil().max(MIN_TESSELLATION as f64);
    // The estimate is at most a few per cent off; step down while it still
    // holds, then up until it does.
    while n > MIN_TESSELLATION as f64 && n <= MAX_TESSELLATION as f64 {
        let lower = (n * 0.97).floor().max(MIN_TESSELLATION as f64);
        if lower >= n || lens_tessellation_error(shape, lower as u32)? > max_error_mm {
            break;
        }
        n = lower;
    }
    loop {
        if n > MAX_TESSELLATION as f64 {
            return Err(MeshError::LensTessellation { value: n as u32, max: MAX_TESSELLATION });
        }
        if lens_tessellation_error(shape, n as u32)? <= max_error_mm {
            return Ok(n as u32);
        }
        n = (n * 1.03).ceil().max(n + 1.0);
    }
}

/// `surface_distance`, or for the ellipsoid (whose exact distance needs a
/// root search) its first-order estimate |F| / |∇F| with F = |p / e| - 1,
/// good to second order near the surface: enough to rank triangles.
fn approximate_distance(shape: &Shape, p: DVec3) -> f64 {
    match shape {
        Shape::Ellipsoid { semi_axes } => {
            let q = p / *semi_axes;
            let l = q.length();
            let gradient = (q / *semi_axes).length() / l;
            if gradient.is_finite() && gradient > 0.0 {
                (l - 1.0).abs() / gradient
            } else {
                shape.surface_distance(p)
            }
        }
        _ => shape.surface_distance(p),
    }
}

fn grid_max(tri: &[DVec3; 3], k: usize, f: &impl Fn(DVec3) -> f64) -> f64 {
    let mut best = 0.0f64;
    for i in 0..=k {
        for j in 0..=k - i {
            let (u, v) = (i as f64 / k as f64, j as f64 / k as f64);
            best = best.max(f(tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v));
        }
    }
    best
}

/// Maximum of a concave `f` over the triangle: golden-section search over u
/// of the maximum over v (the maximum over v of a concave function is
/// concave in u).
fn refine_max(tri: &[DVec3; 3], f: &impl Fn(DVec3) -> f64) -> f64 {
    let at = |u: f64, v: f64| f(tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v);
    golden_max(0.0, 1.0, |u| golden_max(0.0, (1.0 - u).max(0.0), |v| at(u, v)))
}

/// Largest value of a concave `g` on [lo, hi].
fn golden_max(lo: f64, hi: f64, g: impl Fn(f64) -> f64) -> f64 {
    const STEPS: usize = 40;
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..STEPS {
        if gc < gd {
            (a, c, gc) = (c, d, gd);
            d = a + r * (b - a);
            gd = g(d);
        } else {
            (b, d, gd) = (d, c, gc);
            c = b - r * (b - a);
            gc = g(c);
        }
    }
    gc.max(gd).max(g(lo)).max(g(hi))
}
