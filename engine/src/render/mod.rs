//! The passes, one file each, and the renderer that records them:
//! pre-pass (proxy mesh → interval layers), raycast (layers → image),
//! readback, and the brush (edit pass) with the editing on top of it.
//! Built on `gpu`; reads `scene`, `volume`, meshes and `edit`. The integer
//! codes it shares with the shaders are `crate::codes`; the structs that
//! fill the shaders' uniform blocks are checked against the SPIR-V by
//! `block_layouts` (a test).

#[cfg(test)]
mod block_layouts;
pub mod brush;
mod editing;
pub mod frame;
mod mask;
pub mod prepass;
pub mod proxy;
pub mod raycast;
mod renderer;
pub mod shaders;
pub mod textures;

pub use brush::InsideTest;
pub use editing::{EditError, StrokeReport};
pub use proxy::{hull_for, proxy_mesh, region_descs, scene_datasets, LENS_TESSELLATION};
pub use renderer::{write_png_rgb8, Deformable, Frame, Method, RegionDesc, RegionMemory, Renderer};
