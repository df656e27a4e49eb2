//! The render settings that trade speed for accuracy, and the image size.

/// How the ray's samples are combined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Front-to-back emission-absorption compositing.
    Composite,
    /// Maximum intensity projection: the largest value along the ray, shown
    /// as a grey level over the transfer function's domain.
    Mip,
}

/// Blinn–Phong shading from the central-difference gradient, with a
/// headlight at the eye.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shading {
    pub ambient: f64,
    pub diffuse: f64,
    pub specular: f64,
    pub shininess: f64,
}

impl Default for Shading {
    fn default() -> Self {
        // 3D Slicer's defaults for its CT presets.
        Shading { ambient: 0.1, diffuse: 0.9, specular: 0.2, shininess: 10.0 }
    }
}

/// How a shaded sample's gradient is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Gradient {
    /// Central differences at ±1 voxel on each axis: six more fetches.
    Central,
    /// Forward differences, reusing the sample's own fetch: three more.
    Forward,
    /// The gradient volume built on the GPU at upload (render/gradient.rs):
    /// central differences at the voxel centres, stored at 10 bits per
    /// component, read with one trilinear fetch. The default: on the
    /// shaded head CT at 512² on lavapipe it made the shaded frame 1.56 and
    /// 1.59× the unshaded one in two interleaved `loupe sweep` runs (median
    /// of the per-round ratios; 1.68 and 1.58 as ratios of the median
    /// frames) against central differences' 2.74 and 2.86×, at an RMSE
    /// against the f64 reference of 4.73e-3 against their 4.70e-3, for 4
    /// bytes a voxel of GPU memory.
    #[default]
    Volume,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quality {
    /// Sample step in voxels of the volume's smallest spacing.
    pub step_voxels: f64,
    /// Rays stop once accumulated opacity reaches this (1.0 disables it).
    pub ert_threshold: f64,
    /// Offset each ray's first sample by a per-pixel hash in [0, 1) steps.
    pub jitter: bool,
    /// `None`: unshaded emission-absorption.
    pub shading: Option<Shading>,
    pub mode: Mode,
    /// Ray length (mm) over which a transfer-function opacity applies as is.
    pub opacity_unit_mm: f64,
    /// Leap over the bricks (`volume::bricks`) the transfer function shows
    /// nothing of. The samples kept stay on the same grid, so the image is
    /// the same either way: only the cost differs.
    pub skip: bool,
    /// The gradient of shaded samples.
    pub gradient: Gradient,
    /// A sample whose weight in the image, (1 - accumulated opacity) ×
    /// its opacity, is below this is left unshaded: no gradient is
    /// fetched for what hardly shows. 0 shades every visible sample.
    pub shade_floor: f64,
}

impl Default for Quality {
    fn default() -> Self {
        Quality {
            step_voxels: 0.5,
            ert_threshold: 0.99,
            jitter: true,
            shading: None,
            mode: Mode::Composite,
            opacity_unit_mm: 1.0,
            skip: true,
            gradient: Gradient::Volume,
            shade_floor: 0.0,
        }
    }
}

/// Opacity of a step of length `len` for a transfer-function opacity `a`
/// given per `unit` mm: 1 - (1 - a)^(len / unit), never NaN.
pub fn corrected_opacity(a: f64, len: f64, unit: f64) -> f64 {
    let a = a.clamp(0.0, 1.0);
    if a >= 1.0 {
        return if len > 0.0 { 1.0 } else { 0.0 };
    }
    let e = (len / unit.max(1e-12)).max(0.0);
    1.0 - (1.0 - a).powf(e)
}
