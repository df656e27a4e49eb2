//! The thin ash layer: instance and device (Vulkan 1.3, dynamic rendering,
//! synchronization2), memory through gpu-allocator, buffers and images that
//! are freed explicitly, one-shot command submission, timestamp queries, and
//! the validation messages of a run; `present` adds window surfaces and
//! swapchains for the kiosk. Images remember their last use, and passes
//! ask for the state they need (`sync`).
//!
//! It owns every Vulkan object it creates and counts them: `Context` refuses
//! to shut down quietly with objects alive (the validation layer then names
//! them). Driver facts live in `Capabilities`, read by whoever needs them.

pub mod compute;
mod context;
mod error;
mod owned;
pub mod pipeline;
pub mod present;
mod resources;
mod sync;
mod timestamps;

pub use context::{Capabilities, Context, ContextOptions};
pub use error::{check, GpuError};
pub use owned::{Destroy, Guard};
pub use resources::{aspect_of, Buffer, Image, ImageDesc};
pub use sync::{ImageState, PassImages, SavedStates};
pub use timestamps::{PassTime, Timestamps};
