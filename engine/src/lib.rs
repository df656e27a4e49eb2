//! Loupe's engine: a Vulkan (ash) volume raycaster for focus+context
//! visualization, checked against a double-precision CPU reference.
//!
//! Design rules:
//! - `gpu` is the only module that calls Vulkan; `render` builds the passes on
//!   it. `volume`, `mesh`, `scene`, `reference`, `edit`, `kinect`, `input`, `screen`,
//!   `kiosk` and `fuzz` (the loaders' fuzzer) are plain data and maths, testable
//!   without a GPU, and import nothing from `gpu` or `render`; `kinect` runs
//!   on its own thread and hands poses over through a lock-free ring.
//! - A number the shaders must agree on (a mode, a shape kind, a limit) is
//!   written once, in `codes`, which `build.rs` turns into the shaders'
//!   `codes.glsl`.
//! - Geometry is in patient millimetres, f64 on the CPU. What reaches the GPU
//!   is made relative to the eye first, so far-from-origin scenes keep their
//!   f32 precision.
//! - Errors are `thiserror` enums that name the file, the field and what was
//!   expected; nothing in the library panics on bad input.

pub mod codes;
pub mod edit;
pub mod files;
pub mod fuzz;
pub mod gpu;
pub mod input;
pub mod kinect;
pub mod kiosk;
#[cfg(test)]
mod layering;
pub mod mesh;
pub mod reference;
pub mod render;
pub mod rng;
pub mod scene;
pub mod screen;
pub mod volume;
