//! The primitives synthetic scenes are built from (spheres, capsules,
//! rotated ellipsoids and boxes) with their ray intersections, and the small
//! deterministic random generator the scenes and the sensor model draw from.
//! Pure geometry; only `synthetic` and `population` use it.

use glam::{DMat3, DVec3};

/// A solid in camera space (mm); rays start at the camera's origin.
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    Sphere {
        c: DVec3,
        r: f64,
    },
    Capsule {
        a: DVec3,
        b: DVec3,
        r: f64,
    },
    /// Semi-axes along the columns of `rot`.
    Ellipsoid {
        c: DVec3,
        axes: DVec3,
        rot: DMat3,
    },
    /// Half-extents along the columns of `rot`.
    Cuboid {
        c: DVec3,
        half: DVec3,
        rot: DMat3,
    },
}

impl Shape {
    /// A bounding sphere (centre, radius).
    pub fn bounds(&self) -> (DVec3, f64) {
        match *self {
            Shape::Sphere { c, r } => (c, r),
            Shape::Capsule { a, b, r } => ((a + b) * 0.5, (a - b).length() * 0.5 + r),
            Shape::Ellipsoid { c, axes, .. } => (c, axes.max_element()),
            Shape::Cuboid { c, half, .. } => (c, half.length()),
        }
    }

    /// Nearest positive hit distance along the unit ray `d` from the origin.
    pub fn hit(&self, d: DVec3) -> Option<f64> {
        match *self {
            Shape::Sphere { c, r } => sphere_hit(DVec3::ZERO, d, c, r),
            Shape::Ellipsoid { c, axes, rot } => {
                // In the ellipsoid's frame, scaled so that it becomes the unit sphere.
                let inv = rot.transpose();
                let o = inv * -c / axes;
                let ds = inv * d / axes;
                let len = ds.length();
                sphere_hit(o, ds / len, DVec3::ZERO, 1.0).map(|t| t / len)
            }
            Shape::Capsule { a, b, r } => capsule_hit(d, a, b, r),
            Shape::Cuboid { c, half, rot } => {
                let inv = rot.transpose();
                let (o, dl) = (inv * -c, inv * d);
                let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
                for i in 0..3 {
                    if dl[i].abs() < 1e-12 {
                        if o[i].abs() > half[i] {
                            return None;
                        }
                        continue;
                    }
                    let (a, b) = ((-half[i] - o[i]) / dl[i], (half[i] - o[i]) / dl[i]);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
                (t0 <= t1 && t0 > 0.0).then_some(t0)
            }
        }
    }
}

pub fn sphere_hit(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<f64> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

/// Ray (origin 0, unit `d`) against a capsule (Quilez's closed form).
pub fn capsule_hit(d: DVec3, a: DVec3, b: DVec3, r: f64) -> Option<f64> {
    let ba = b - a;
    let oa = -a;
    let baba = ba.dot(ba);
    let bard = ba.dot(d);
    let baoa = ba.dot(oa);
    let rdoa = d.dot(oa);
    let oaoa = oa.dot(oa);
    let qa = baba - bard * bard;
    let qb = baba * rdoa - baoa * bard;
    let qc = baba * oaoa - baoa * baoa - r * r * baba;
    let h = qb * qb - qa * qc;
    if h >= 0.0 && qa > 1e-12 {
        let t = (-qb - h.sqrt()) / qa;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba && t > 0.0 {
            return Some(t);
        }
    }
    // The body was missed: the ray can only meet the rounded ends.
    match (sphere_hit(DVec3::ZERO, d, a, r), sphere_hit(DVec3::ZERO, d, b, r)) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    }
}

/// Scenes and sensor noise draw from the project's one seeded generator.
pub use crate::rng::SplitMix64 as Rng;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capsule_hit_matches_its_sphere_ends() {
        let a = DVec3::new(0.0, 0.0, 1000.0);
        let b = DVec3::new(0.0, 200.0, 1000.0);
        let t = capsule_hit(DVec3::Z, a, b, 50.0).unwrap();
        assert!((t - 950.0).abs() < 1e-9);
        let d = DVec3::new(0.0, 0.1, 1.0).normalize();
        let t = capsule_hit(d, a, b, 50.0).unwrap();
        assert!((t * d.z - 950.0).abs() < 1.0, "cylinder body at 950: {}", t * d.z);
        assert!(capsule_hit(DVec3::new(1.0, 0.0, 1.0).normalize(), a, b, 50.0).is_none());
    }

    #[test]
    fn rotated_ellipsoid_and_cuboid_are_hit_at_their_front() {
        let rot = DMat3::from_rotation_y(0.5);
        let e = Shape::Ellipsoid { c: DVec3::new(0.0, 0.0, 2000.0), axes: DVec3::new(100.0, 100.0, 100.0), rot };
        assert!((e.hit(DVec3::Z).unwrap() - 1900.0).abs() < 1e-9, "a sphere turns into itself");
        let b = Shape::Cuboid {
            c: DVec3::new(0.0, 0.0, 2000.0),
            half: DVec3::new(300.0, 900.0, 200.0),
            rot: DMat3::IDENTITY,
        };
        assert!((b.hit(DVec3::Z).unwrap() - 1800.0).abs() < 1e-9);
        assert!(b.hit(DVec3::new(1.0, 0.0, 1.0).normalize()).is_none());
        let turned = Shape::Cuboid {
            c: DVec3::new(0.0, 0.0, 2000.0),
            half: DVec3::new(300.0, 900.0, 200.0),
            rot: DMat3::from_rotation_y(std::f64::consts::FRAC_PI_2),
        };
        assert!((turned.hit(DVec3::Z).unwrap() - 1700.0).abs() < 1e-6, "turned 90 degrees its width faces the camera");
    }
}
