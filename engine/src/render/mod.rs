//! The passes, one file each, and the renderer that records them:
//! pre-pass (proxy mesh → interval layers), raycast (layers → image),
//! readback, and the brush (edit pass) with the editing on top of it.
//! Built on `gpu`; reads `scene`, `volume`, meshes and `edit`. The integer
//! codes it shares with the shaders are `crate::codes`; the structs that
//! fill the shaders' uniform blocks are checked against the SPIR-V by
//! `block_layouts` (a test).
//!
//! `Renderer` (renderer.rs: construction and entry points) owns three
//! groups that build and free themselves: `SceneTextures` (what the
//! raycast samples of the scene), `FrameTargets` (what a frame draws into
//! and reads back) and the regions (`RegionGpu`). A frame is planned
//! without side effects (plan.rs), recorded by one function for every
//! caller (record.rs), and its plan committed once the submit succeeded.
//! Each pass declares the images it uses (`gpu::PassImages`) and asks them
//! for the state it needs.

mod backdrop;
#[cfg(test)]
mod block_layouts;
mod bricks;
pub mod brush;
mod editing;
pub mod gradient;
mod incremental;
mod mask;
mod plan;
pub mod prepass;
pub mod proxy;
pub mod raycast;
mod readback;
mod record;
mod regions;
mod renderer;
mod scene_textures;
pub mod shaders;
mod targets;
pub mod textures;
pub mod uniforms;

pub use bricks::visible_before;
pub use brush::InsideTest;
pub use editing::{EditError, OldPositions, Repeat, StrokeReport};
pub use incremental::{blit_rect, ViewChange, ViewLevel, ViewRequest, ViewWork, TILE};
pub use proxy::{hull_for, proxy_mesh, region_descs, scene_datasets, LENS_TESSELLATION};
pub use readback::{write_png_rgb8, Frame};
pub use regions::{Deformable, RegionDesc, RegionMemory};
pub use renderer::{Method, RecordedView, Renderer};
