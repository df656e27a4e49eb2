//! Regions and lenses: what part of the ray shows which dataset, with which
//! transfer function and style. Regions are in priority order (the first
//! overwrites the rest); the scene's own volume and transfer function, over
//! the proxy hull, are the lowest-priority "context" region.
//!
//! Shapes are plain data with an exact f64 inside test, used by the CPU
//! reference and the branching baseline; the GPU sees their meshes.

use glam::{DMat4, DQuat, DVec3};

use super::quality::Shading;
use super::transfer::{ColorPoint, OpacityPoint, TransferFunction};
use crate::edit::EditMode;

/// A lens shape in its own local frame (centred at the origin).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere {
        radius: f64,
    },
    /// Half the edge lengths along local x, y, z.
    Box {
        half_size: DVec3,
    },
    /// Axis along local z.
    Cylinder {
        radius: f64,
        half_height: f64,
    },
    Ellipsoid {
        semi_axes: DVec3,
    },
    /// A closed convex mesh (e.g. from OBJ): its outward face planes
    /// (unit normal n, offset d: inside where n·p <= d), local frame.
    Convex {
        planes: Vec<(DVec3, f64)>,
        source: String,
    },
}

impl Shape {
    /// Exact inside test in the local frame (boundary counts as inside).
    pub fn contains_local(&self, p: DVec3) -> bool {
        match self {
            Shape::Sphere { radius } => p.length_squared() <= radius * radius,
            Shape::Box { half_size } => p.abs().cmple(*half_size).all(),
            Shape::Cylinder { radius, half_height } => {
                p.x * p.x + p.y * p.y <= radius * radius && p.z.abs() <= *half_height
            }
            Shape::Ellipsoid { semi_axes } => (p / *semi_axes).length_squared() <= 1.0,
            Shape::Convex { planes, .. } => planes.iter().all(|(n, d)| n.dot(p) <= *d),
        }
    }

    /// The shape's size scale (mm), for tolerances: the radius of a sphere
    /// around the local origin holding the primitive; for `Convex`, the
    /// largest plane offset (its vertices may lie farther out).
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Shape::Sphere { radius } => *radius,
            Shape::Box { half_size } => half_size.length(),
            Shape::Cylinder { radius, half_height } => (radius * radius + half_height * half_height).sqrt(),
            Shape::Ellipsoid { semi_axes } => semi_axes.max_element(),
            Shape::Convex { planes, .. } => planes.iter().map(|(_, d)| d.abs()).fold(0.0, f64::max),
        }
    }

    /// The shape grown `k` times about its local origin (the kiosk's lens size control).
    pub fn scaled(&self, k: f64) -> Shape {
        match self {
            Shape::Sphere { radius } => Shape::Sphere { radius: radius * k },
            Shape::Box { half_size } => Shape::Box { half_size: *half_size * k },
            Shape::Cylinder { radius, half_height } => {
                Shape::Cylinder { radius: radius * k, half_height: half_height * k }
            }
            Shape::Ellipsoid { semi_axes } => Shape::Ellipsoid { semi_axes: *semi_axes * k },
            Shape::Convex { planes, source } => {
                Shape::Convex { planes: planes.iter().map(|&(n, d)| (n, d * k)).collect(), source: source.clone() }
            }
        }
    }

    /// `k` where `self` is `base.scaled(k)` (within 1e-9 relative), else `None`.
    pub fn scale_from(&self, base: &Shape) -> Option<f64> {
        let (a, b) = (self.bounding_radius(), base.bounding_radius());
        if !(a > 0.0 && b > 0.0) {
            return None;
        }
        let k = a / b;
        let same = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-12);
        let ok = match (self, &base.scaled(k)) {
            (Shape::Sphere { radius: x }, Shape::Sphere { radius: y }) => same(*x, *y),
            (Shape::Box { half_size: x }, Shape::Box { half_size: y })
            | (Shape::Ellipsoid { semi_axes: x }, Shape::Ellipsoid { semi_axes: y }) => {
                (0..3).all(|i| same(x[i], y[i]))
            }
            (Shape::Cylinder { radius: r, half_height: h }, Shape::Cylinder { radius: r2, half_height: h2 }) => {
                same(*r, *r2) && same(*h, *h2)
            }
            (Shape::Convex { planes: p, .. }, Shape::Convex { planes: q, .. }) => {
                p.len() == q.len() && p.iter().zip(q).all(|(a, b)| a.0 == b.0 && same(a.1, b.1))
            }
            _ => false,
        };
        ok.then_some(k)
    }
}

/// A lens: a convex shape placed in patient space.
#[derive(Clone, Debug, PartialEq)]
pub struct Lens {
    pub shape: Shape,
    pub center: DVec3,
    pub rotation: DQuat,
}

impl Lens {
    /// Local frame to patient space.
    pub fn to_patient(&self) -> DMat4 {
        DMat4::from_rotation_translation(self.rotation, self.center)
    }

    /// Exact inside test in patient space.
    pub fn contains(&self, p: DVec3) -> bool {
        self.shape.contains_local(self.rotation.inverse() * (p - self.center))
    }

    /// Where the ray `o + t·d` (patient space) is inside the lens: the
    /// interval of t, the shape being convex; `None` if it misses.
    pub fn ray_interval(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        let inv = self.rotation.inverse();
        self.shape.ray_interval_local(inv * (o - self.center), inv * d)
    }
}

impl Shape {
    /// As [`Lens::ray_interval`], in the local frame.
    pub fn ray_interval_local(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        // A quadratic |o + t d|² = 1 in scaled coordinates.
        let unit_sphere = |o: DVec3, d: DVec3| {
            let a = d.length_squared();
            let b = o.dot(d);
            let c = o.length_squared() - 1.0;
            let disc = b * b - a * c;
            (a > 0.0 && disc >= 0.0).then(|| ((-b - disc.sqrt()) / a, (-b + disc.sqrt()) / a))
        };
        // Inside where n·(o + t d) <= off, for each plane.
        let clip = |planes: &mut dyn Iterator<Item = (DVec3, f64)>| {
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for (n, off) in planes {
                let den = n.dot(d);
                let num = off - n.dot(o);
                if den == 0.0 {
                    if num < 0.0 {
                        return None;
                    }
                } else if den > 0.0 {
                    hi = hi.min(num / den);
                } else {
                    lo = lo.max(num / den);
                }
            }
            (lo <= hi).then_some((lo, hi))
        };
        let out = match self {
            Shape::Sphere { radius } => unit_sphere(o / *radius, d / *radius),
            Shape::Ellipsoid { semi_axes } => unit_sphere(o / *semi_axes, d / *semi_axes),
            Shape::Box { half_size } => {
                let h = *half_size;
                clip(
                    &mut [
                        (DVec3::X, h.x),
                        (-DVec3::X, h.x),
                        (DVec3::Y, h.y),
                        (-DVec3::Y, h.y),
                        (DVec3::Z, h.z),
                        (-DVec3::Z, h.z),
                    ]
                    .into_iter(),
                )
            }
            Shape::Cylinder { radius, half_height } => {
                let slab = clip(&mut [(DVec3::Z, *half_height), (-DVec3::Z, *half_height)].into_iter())?;
                let flat = DVec3::new(1.0, 1.0, 0.0) / *radius;
                let side = if d.x == 0.0 && d.y == 0.0 {
                    ((o * flat).length_squared() <= 1.0).then_some((f64::NEG_INFINITY, f64::INFINITY))
                } else {
                    unit_sphere(o * flat, d * flat)
                }?;
                let (lo, hi) = (slab.0.max(side.0), slab.1.min(side.1));
                (lo <= hi).then_some((lo, hi))
            }
            Shape::Convex { planes, .. } => clip(&mut planes.iter().copied()),
        };
        out.filter(|(lo, hi)| !lo.is_nan() && !hi.is_nan())
    }
}

/// Where a region's ray intervals come from.
#[derive(Clone, Debug, PartialEq)]
pub enum IntervalSource {
    Lens(Lens),
    /// The proxy hull of the region's dataset at the iso value below which
    /// the region's transfer function is transparent (the box if it is
    /// visible everywhere); its interval is clipped to the dataset's box.
    Hull {
        vertices: u32,
    },
}

/// A region above the context: interval source, dataset, transfer function
/// and style.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub name: String,
    pub source: IntervalSource,
    /// 0: the scene's own volume; i ≥ 1: `Scene::datasets[i - 1]`.
    pub dataset: usize,
    pub tf: TransferFunction,
    pub shading: Option<Shading>,
}

/// An editing selection: the part of the context the brush carves from its
/// current front surface, stored as two copies of the context's proxy hull
/// (one kept, one the brush deforms); the region is the ray between their
/// nearest surfaces. Selections come before every other region, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    pub name: String,
    pub mode: EditMode,
    /// Select mode: the dataset shown inside (0 the context's); erase: 0.
    pub dataset: usize,
    /// Select mode: the transfer function inside; erase: transparent.
    pub tf: TransferFunction,
    pub shading: Option<Shading>,
    /// Vertex budget of the two meshes (marching cubes on the context).
    pub vertices: u32,
}

impl Selection {
    /// An erase selection: transparent inside, so rays start behind it.
    pub fn erase(name: &str, vertices: u32) -> Selection {
        Selection { name: name.into(), mode: EditMode::Erase, dataset: 0, tf: transparent(), shading: None, vertices }
    }
}

/// The transfer function that shows nothing.
pub fn transparent() -> TransferFunction {
    TransferFunction {
        color: vec![ColorPoint { x: 0.0, rgb: [0.0; 3] }],
        opacity: vec![OpacityPoint { x: 0.0, a: 0.0 }],
    }
}

// The shaders size their arrays with these too.
pub use crate::codes::{MAX_DATASETS, MAX_REGIONS};

#[cfg(test)]
mod tests {
    use super::*;

    /// The interval agrees with the inside test sampled densely along rays
    /// through and past every shape, at odd poses.
    #[test]
    fn ray_intervals_agree_with_the_inside_test() {
        let shapes = [
            Shape::Sphere { radius: 3.0 },
            Shape::Box { half_size: DVec3::new(1.0, 2.0, 3.0) },
            Shape::Cylinder { radius: 2.0, half_height: 1.5 },
            Shape::Ellipsoid { semi_axes: DVec3::new(1.0, 2.5, 4.0) },
            // An octahedron |x| + |y| + |z| <= 2.
            Shape::Convex {
                planes: (0..8)
                    .map(|i| {
                        let s = |b: i32| if i & b == 0 { 1.0 } else { -1.0 };
                        (DVec3::new(s(1), s(2), s(4)).normalize(), 2.0 / 3f64.sqrt())
                    })
                    .collect(),
                source: "octahedron".into(),
            },
        ];
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for shape in shapes {
            let lens = Lens {
                shape,
                center: DVec3::new(10.0, -3.0, 2.0),
                rotation: DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1),
            };
            let mut hits = 0;
            for ray in 0..300 {
                let o = lens.center + DVec3::new(rand(), rand(), rand()) * 4.0;
                // Some rays along a local axis, where a slab has no slope.
                let d = if ray % 7 == 0 {
                    lens.rotation * DVec3::Z
                } else {
                    DVec3::new(rand(), rand(), rand()).normalize_or(DVec3::X)
                };
                let interval = lens.ray_interval(o, d);
                let ts: Vec<f64> = (-4000..4000).map(|i| i as f64 * 0.005).collect();
                let inside: Vec<f64> = ts.iter().copied().filter(|t| lens.contains(o + d * t)).collect();
                match (interval, inside.first(), inside.last()) {
                    (Some((a, b)), Some(&lo), Some(&hi)) => {
                        hits += 1;
                        assert!(
                            (a - lo).abs() <= 0.006 && (b - hi).abs() <= 0.006,
                            "{:?}: {a}..{b} vs {lo}..{hi}",
                            lens.shape
                        );
                    }
                    (Some((a, b)), None, None) => assert!(b - a < 0.011, "{:?}: {a}..{b} unsampled", lens.shape),
                    (None, Some(_), _) => panic!("{:?}: missed a ray that passes inside", lens.shape),
                    _ => {}
                }
            }
            assert!(hits > 30, "{:?}: only {hits} rays hit", lens.shape);
        }
    }

    #[test]
    fn a_scaled_shape_knows_its_scale() {
        let shapes = [
            Shape::Sphere { radius: 10.0 },
            Shape::Box { half_size: DVec3::new(1.0, 2.0, 3.0) },
            Shape::Cylinder { radius: 4.0, half_height: 9.0 },
            Shape::Ellipsoid { semi_axes: DVec3::new(3.0, 5.0, 7.0) },
        ];
        for s in &shapes {
            let k = s.scaled(1.15).scale_from(s).unwrap();
            assert!((k - 1.15).abs() < 1e-12, "{s:?}");
            assert!(s.scaled(0.5).contains_local(DVec3::ZERO));
        }
        let cyl = Shape::Cylinder { radius: 4.0, half_height: 9.0 };
        assert_eq!(Shape::Cylinder { radius: 5.0, half_height: 9.0 }.scale_from(&cyl), None, "not uniform");
        assert_eq!(Shape::Sphere { radius: 5.0 }.scale_from(&cyl), None, "another kind");
    }
}
