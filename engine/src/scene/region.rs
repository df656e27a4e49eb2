//! Regions and lenses: what part of the ray shows which dataset, with which
//! transfer function and style. Regions are in priority order (the first
//! overwrites the rest); the scene's own volume and transfer function, over
//! the proxy hull, are the lowest-priority "context" region.
//!
//! Shapes are plain data with an exact f64 inside test, used by the CPU
//! reference and the branching baseline; the GPU sees their meshes.

use glam::{DMat4, DQuat, DVec3};

use super::quality::Shading;
use super::transfer::TransferFunction;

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

/// Most regions in one pass, the context included (a specialization
/// constant of the raycast picks the variant for the scene's count).
pub const MAX_REGIONS: usize = 8;
/// Most datasets in one scene, the context's included.
pub const MAX_DATASETS: usize = 4;
