//! The mesh module's one error type: what went wrong, in which file or at
//! which edge, and what was expected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}: not a readable OBJ file: {source}", path.display())]
    ObjParse {
        path: PathBuf,
        #[source]
        source: tobj::LoadError,
    },

    #[error("{}: vertex {vertex} has a non-finite coordinate; expected finite x, y, z", path.display())]
    ObjNonFinite { path: PathBuf, vertex: usize },

    #[error("{}: face index {index} refers past the {vertex_count} vertices", path.display())]
    ObjIndex { path: PathBuf, index: u64, vertex_count: usize },

    #[error("{}: the mesh's {count} vertices do not fit 32-bit indices", path.display())]
    ObjTooLarge { path: PathBuf, count: usize },

    #[error("{}: not a readable OFF file: {reason}", path.display())]
    OffParse { path: PathBuf, reason: String },

    #[error("voxelizer: {value}; expected {expected}")]
    Voxelize { value: String, expected: &'static str },

    #[error("mesh indices: {len} entries, expected a multiple of 3 (triangles)")]
    IndicesNotTriangles { len: usize },

    #[error("mesh triangle {triangle}: index {index} is out of range; the mesh has {vertex_count} vertices")]
    IndexOutOfRange { triangle: usize, index: u32, vertex_count: usize },

    #[error("mesh triangle {triangle}: vertex {index} appears twice; expected three distinct vertices")]
    RepeatedIndex { triangle: usize, index: u32 },

    #[error(
        "mesh edge ({a}, {b}) of triangle {triangle}: used {forward} time(s) as {a}->{b} and {backward} \
         time(s) as {b}->{a}; a closed, consistently oriented mesh uses every edge exactly once each way"
    )]
    OpenEdge { triangle: usize, a: u32, b: u32, forward: u32, backward: u32 },

    #[error("scalar grid: dims {dims:?} need {expected} values, got {got}")]
    GridSize { dims: [usize; 3], expected: usize, got: usize },

    #[error("scalar grid: {field} is {value:?}; expected finite values, cell sizes > 0")]
    GridGeometry { field: &'static str, value: [f64; 3] },

    #[error("lens shape: {field} is {value}; expected {expected}")]
    LensShape { field: &'static str, value: String, expected: &'static str },

    #[error("lens shape: tessellation {value} is above {max}, the most segments around this engine builds")]
    LensTessellation { value: u32, max: u32 },

    #[error("{file}: the lens planes do not bound a solid: {reason}")]
    LensPlanes { file: String, reason: String },

    #[error("{file}: lens convexity tolerance is {value} mm; expected a finite value >= 0")]
    LensTolerance { file: String, value: f64 },

    #[error("{file}: not a valid lens mesh: {cause}")]
    LensInvalid {
        file: String,
        #[source]
        cause: Box<MeshError>,
    },

    #[error("{file}: lens mesh is open: {cause}")]
    LensOpen {
        file: String,
        #[source]
        cause: Box<MeshError>,
    },

    #[error(
        "{file}: lens mesh is inside-out: its signed volume is {} mm³, negative; reverse the winding of \
         every triangle so that it runs counter-clockwise seen from outside",
        as_f32(.volume)
    )]
    LensInsideOut { file: String, volume: f64 },

    #[error("{file}: lens mesh is degenerate: {reason}; expected a solid with positive volume")]
    LensDegenerate { file: String, reason: String },

    #[error(
        "{file}: lens mesh is not convex: vertex {vertex} at {position:?} lies {} mm outside the plane \
         of the face through triangle {triangle} (outward normal {normal:?}), more than the tolerance {tolerance} mm",
        as_f32(.distance)
    )]
    LensNotConvex {
        file: String,
        vertex: usize,
        position: [f32; 3],
        triangle: usize,
        normal: [f32; 3],
        distance: f64,
        tolerance: f64,
    },
}

/// Lengths measured on f32 vertices, printed without the f64 digits that
/// the f32 rounding made up.
fn as_f32(x: &f64) -> f32 {
    *x as f32
}
