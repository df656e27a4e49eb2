//! The passes, one file each, and the renderer that records them:
//! pre-pass (proxy mesh → interval layers), raycast (layers → image),
//! readback, and the brush (edit pass) with the editing on top of it.
//! Built on `gpu`; reads `scene`, `volume`, meshes and `edit`.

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
pub use renderer::{write_png_rgb8, Deformable, Frame, Method, RecordedView, RegionDesc, RegionMemory, Renderer};
