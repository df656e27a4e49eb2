//! What is rendered: camera, transfer functions, quality settings, regions,
//! and the TOML files that name them: the scene file (`file/`, one module a
//! table, [`load_scene`]) and the animation file ([`load_animation`]).
//! Plain data; no GPU code here. `file/`'s field checker ([`FieldError`])
//! and lens-table checker are shared with `edit`'s stroke files.

mod animation;
mod camera;
mod file;
mod paraview;
mod presets;
mod quality;
mod region;
mod slicer_presets;
mod slicer_vp;
mod transfer;

pub use animation::{load_animation, parse_animation, AnimationSpec, KeyframeSpec, DEFAULT_FPS, FPS_LIMITS};
pub use camera::{Basis, Camera, Projection};
pub use file::{
    camera_for, default_demo_scene, demo_transfer_function, load_scene, load_scene_with, parse_lens_arg, parse_scene,
    parse_scene_spec, parse_scene_spec_in, CameraSpec, DatasetEntry, DatasetSpec, FieldError, KioskSpec, LensShapeSpec,
    Placement, ProjectionSpec, Proxy, RegionSourceSpec, RegionSpec, Scene, SceneError, SceneSpec, ViewPreset,
    CONTEXT_DATASET_NAME, HULL_VERTEX_LIMITS, IMAGE_SIZE_LIMITS, MAX_REGION_TABLES, OBJ_TOLERANCE_MM, PHANTOM_SIDE_MAX,
    PHANTOM_VOXELS_MAX, STEP_LIMITS,
};
pub(crate) use file::{lens_shape, lens_table, one_of, Checker, Field, LensKeys};
pub use paraview::{load_color_map, parse_color_map};
pub use presets::{preset, preset_info, Interpolation, Preset, PRESET_NAMES};
pub use quality::{corrected_opacity, Gradient, Mode, Quality, Shading};
pub use region::{transparent, IntervalSource, Lens, Region, Selection, Shape, MAX_DATASETS, MAX_REGIONS};
pub use slicer_vp::{load_slicer_vp, parse_slicer_vp, VolumeProperty};
pub use transfer::{ColorPoint, OpacityPoint, TransferFunction, LUT_SIZE};
