//! The built-in demo scene that `loupe` renders when given no scene file.

use super::camera::{camera_for, CameraSpec};
use super::image::DEFAULT_SIZE;
use super::kiosk::KioskSpec;
use super::quality::{Proxy, DEFAULT_HULL_VERTICES};
use super::resolve::Scene;
use crate::scene::quality::{Quality, Shading};
use crate::scene::transfer::{ColorPoint, OpacityPoint, TransferFunction};
use crate::volume::{self, Contrast, DEFAULT_SUPERSAMPLING};

/// The built-in demo: the modified Shepp–Logan phantom (160³ voxels of
/// 1.2 mm, anti-aliased: smooth surfaces, no voxel terraces) seen from the
/// front, with [`demo_transfer_function`] made brighter to read at a glance
/// ([`DEMO_OPACITY_GAIN`]): brain (0.2) as a haze, the small structures (0.3
/// and 0.4) green and orange, the skull shell (1.0) as a bone-white veil,
/// the ventricles (0) clear. Shading is on, with Slicer's defaults.
pub fn default_demo_scene() -> Scene {
    let volume = volume::shepp_logan_smooth([160; 3], [1.2; 3], Contrast::Modified, DEFAULT_SUPERSAMPLING);
    let mut tf = demo_transfer_function();
    for p in &mut tf.opacity {
        p.a = (p.a * DEMO_OPACITY_GAIN).min(1.0);
    }
    let spec = CameraSpec::default();
    let camera = camera_for(&volume, &spec);
    Scene {
        volume,
        tf,
        camera,
        camera_spec: spec,
        quality: Quality { shading: Some(Shading::default()), ..Quality::default() },
        width: DEFAULT_SIZE,
        height: DEFAULT_SIZE,
        proxy: Proxy::Hull { vertices: DEFAULT_HULL_VERTICES },
        datasets: Vec::new(),
        regions: Vec::new(),
        selections: Vec::new(),
        kiosk: KioskSpec::default(),
        source: "demo".into(),
    }
}

/// How much more opaque the demo scene is than [`demo_transfer_function`]
/// (which the tests' bounds were measured with): at 1 its frame is a dim
/// haze.
pub const DEMO_OPACITY_GAIN: f64 = 3.0;

/// The demo's transfer function over the phantom's densities. Its bands
/// are narrow so that the jumps between densities (skull to brain, brain to
/// structure) cross them in a sliver of a voxel and leave little shell; on
/// the point-sampled phantom what is left shows its voxel terraces as faint
/// rings, on the anti-aliased one smooth surfaces.
pub fn demo_transfer_function() -> TransferFunction {
    let c = |x, rgb| ColorPoint { x, rgb };
    let o = |x, a| OpacityPoint { x, a };
    TransferFunction {
        color: vec![
            c(0.0, [0.0, 0.0, 0.0]),
            c(0.2, [0.85, 0.55, 0.5]),
            c(0.3, [0.3, 0.8, 0.4]),
            c(0.4, [1.0, 0.7, 0.2]),
            c(0.6, [1.0, 0.85, 0.6]),
            c(1.0, [0.95, 0.93, 0.88]),
        ],
        opacity: vec![
            o(0.0, 0.0),
            o(0.12, 0.0),
            o(0.19, 0.002),
            o(0.21, 0.002),
            o(0.28, 0.0),
            o(0.29, 0.12),
            o(0.31, 0.12),
            o(0.32, 0.0),
            o(0.38, 0.0),
            o(0.39, 0.15),
            o(0.41, 0.15),
            o(0.42, 0.0),
            o(0.9, 0.0),
            o(0.97, 0.03),
            o(1.0, 0.03),
        ],
    }
}
