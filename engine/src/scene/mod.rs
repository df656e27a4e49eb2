//! What is rendered: camera, transfer functions, quality settings, and the
//! TOML scene file that names them. Plain data; no GPU code here.

mod camera;
mod quality;
mod transfer;

pub use camera::{Basis, Camera, Projection};
pub use quality::{corrected_opacity, Mode, Quality, Shading};
pub use transfer::{ColorPoint, OpacityPoint, TransferFunction, LUT_SIZE};
