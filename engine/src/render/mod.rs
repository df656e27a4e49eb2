//! The passes, one file each, and the renderer that records them:
//! pre-pass (proxy mesh → interval layers), raycast (layers → image),
//! readback. Built on `gpu`; reads `scene`, `volume` and meshes.

pub mod frame;
pub mod prepass;
pub mod proxy;
pub mod raycast;
mod renderer;
pub mod shaders;
pub mod textures;

pub use proxy::proxy_mesh;
pub use renderer::{write_png_rgb8, Frame, Renderer};
