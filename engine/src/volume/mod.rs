//! Volume data: the model (`Volume`), its loaders and the built-in phantom.
//! Plain data; no GPU code here.

mod model;

pub use model::{Volume, Voxels};
