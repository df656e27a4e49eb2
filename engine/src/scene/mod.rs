//! What is rendered: camera, transfer functions, quality settings, and the
//! TOML scene file that names them. Plain data; no GPU code here.

mod camera;
mod file;
mod presets;
mod quality;
mod transfer;

pub use camera::{Basis, Camera, Projection};
pub use file::{
    camera_for, default_demo_scene, demo_transfer_function, load_scene, parse_scene, parse_scene_spec, CameraSpec,
    DatasetSpec, Placement, ProjectionSpec, Proxy, Scene, SceneError, SceneSpec, View, HULL_VERTEX_LIMITS,
    IMAGE_SIZE_LIMITS, PHANTOM_SIDE_MAX, PHANTOM_VOXELS_MAX, STEP_LIMITS,
};
pub use presets::{preset, preset_info, Preset, PRESET_NAMES};
pub use quality::{corrected_opacity, Mode, Quality, Shading};
pub use transfer::{ColorPoint, OpacityPoint, TransferFunction, LUT_SIZE};
