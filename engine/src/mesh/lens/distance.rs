//! The analytic distance from a point to a lens shape's surface
//! (`Shape::surface_distance`): closed forms for sphere, box and cylinder,
//! D. Eberly's root search for the ellipsoid. Plain f64 maths; no GPU code.

use glam::DVec3;

use crate::scene::Shape;

impl Shape {
    /// Unsigned distance (mm) from `p` (local frame) to the shape's surface.
    /// Exact for the primitives; for `Convex` exact inside and a lower bound
    /// outside (the largest plane distance).
    pub fn surface_distance(&self, p: DVec3) -> f64 {
        match self {
            Shape::Sphere { radius } => (p.length() - radius).abs(),
            Shape::Box { half_size } => box_sdf(p.abs() - *half_size).abs(),
            Shape::Cylinder { radius, half_height } => {
                // The 2D box distance in (radial, axial).
                let (qr, qz) = (p.x.hypot(p.y) - radius, p.z.abs() - half_height);
                (qr.max(0.0).hypot(qz.max(0.0)) + qr.max(qz).min(0.0)).abs()
            }
            Shape::Ellipsoid { semi_axes } => ellipsoid_distance(*semi_axes, p),
            Shape::Convex { planes, .. } => {
                planes.iter().map(|(n, d)| n.dot(p) - d).fold(f64::NEG_INFINITY, f64::max).abs()
            }
        }
    }
}

/// Signed distance to an axis-aligned box, given q = |p| - half size.
fn box_sdf(q: DVec3) -> f64 {
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
}

/// Distance from `p` to the ellipsoid surface with the given semi-axes, by
/// D. Eberly's bisection ("Distance from a Point to an Ellipse, an
/// Ellipsoid, or a Hyperellipsoid"): reduce to the first octant with the
/// axes in decreasing order, then find the root of a monotone function.
fn ellipsoid_distance(semi_axes: DVec3, p: DVec3) -> f64 {
    let mut axes = [(semi_axes.x, p.x.abs()), (semi_axes.y, p.y.abs()), (semi_axes.z, p.z.abs())];
    axes.sort_by(|a, b| b.0.total_cmp(&a.0));
    let [(e0, y0), (e1, y1), (e2, y2)] = axes;
    if y2 > 0.0 {
        if y1 > 0.0 {
            if y0 > 0.0 {
                let z = [y0 / e0, y1 / e1, y2 / e2];
                let g = z[0] * z[0] + z[1] * z[1] + z[2] * z[2] - 1.0;
                if g == 0.0 {
                    return 0.0;
                }
                let r = [(e0 / e2).powi(2), (e1 / e2).powi(2)];
                let s = ellipsoid_root(r, z, g);
                let x = DVec3::new(r[0] * y0 / (s + r[0]), r[1] * y1 / (s + r[1]), y2 / (s + 1.0));
                (x - DVec3::new(y0, y1, y2)).length()
            } else {
                ellipse_distance(e1, e2, y1, y2)
            }
        } else if y0 > 0.0 {
            ellipse_distance(e0, e2, y0, y2)
        } else {
            (y2 - e2).abs()
        }
    } else {
        let (d0, d1) = (e0 * e0 - e2 * e2, e1 * e1 - e2 * e2);
        let (n0, n1) = (e0 * y0, e1 * y1);
        if n0 < d0 && n1 < d1 {
            let (a, b) = (n0 / d0, n1 / d1);
            let disc = 1.0 - a * a - b * b;
            if disc > 0.0 {
                let x = DVec3::new(e0 * a, e1 * b, e2 * disc.sqrt());
                return (x - DVec3::new(y0, y1, 0.0)).length();
            }
        }
        ellipse_distance(e0, e1, y0, y1)
    }
}

/// Distance from (y0, y1), both >= 0, to the ellipse with semi-axes e0 >= e1.
fn ellipse_distance(e0: f64, e1: f64, y0: f64, y1: f64) -> f64 {
    if y1 > 0.0 {
        if y0 > 0.0 {
            let (z0, z1) = (y0 / e0, y1 / e1);
            let g = z0 * z0 + z1 * z1 - 1.0;
            if g == 0.0 {
                return 0.0;
            }
            let r0 = (e0 / e1).powi(2);
            let s = bisect(z1 - 1.0, if g < 0.0 { 0.0 } else { (r0 * z0).hypot(z1) - 1.0 }, |s| {
                (r0 * z0 / (s + r0)).powi(2) + (z1 / (s + 1.0)).powi(2) - 1.0
            });
            let (x0, x1) = (r0 * y0 / (s + r0), y1 / (s + 1.0));
            (x0 - y0).hypot(x1 - y1)
        } else {
            (y1 - e1).abs()
        }
    } else {
        let (n0, d0) = (e0 * y0, e0 * e0 - e1 * e1);
        if n0 < d0 {
            let a = n0 / d0;
            (e0 * a - y0).hypot(e1 * (1.0 - a * a).sqrt())
        } else {
            (y0 - e0).abs()
        }
    }
}

fn ellipsoid_root(r: [f64; 2], z: [f64; 3], g: f64) -> f64 {
    let n = [r[0] * z[0], r[1] * z[1]];
    let hi = if g < 0.0 { 0.0 } else { DVec3::new(n[0], n[1], z[2]).length() - 1.0 };
    bisect(z[2] - 1.0, hi, |s| {
        (n[0] / (s + r[0])).powi(2) + (n[1] / (s + r[1])).powi(2) + (z[2] / (s + 1.0)).powi(2) - 1.0
    })
}

/// Root of a decreasing `g` on [lo, hi]. The root only enters the closest
/// point as s + r with r >= 1, so it is needed to an absolute precision of
/// one ulp of 1 + |s|: stopping there (not at s == lo or hi) saves the
/// thousand halvings a root near zero would otherwise take.
fn bisect(mut lo: f64, mut hi: f64, g: impl Fn(f64) -> f64) -> f64 {
    let mut s = 0.5 * (lo + hi);
    for _ in 0..200 {
        s = 0.5 * (lo + hi);
        if hi - lo <= f64::EPSILON * (1.0 + s.abs()) {
            break;
        }
        let v = g(s);
        if v > 0.0 {
            lo = s;
        } else if v < 0.0 {
            hi = s;
        } else {
            break;
        }
    }
    s
}
