//! What every ray of one image shares, sanitized once: the datasets ready
//! to sample, the layers with their transfer functions and shading, and the
//! global sample grid (step, offset, and the cell of each `t`).
//! Plain f64 maths on the scene and volume types; no GPU code.

use super::sampler::Sampler;
use super::{Layer, Owner, STEP_VOXELS_LIMITS};
use crate::scene::{Gradient, Mode, Quality, Shading, TransferFunction};
use crate::volume::Volume;

/// Everything per image that the rays share, already sanitized.
pub(super) struct Setup<'a> {
    pub(super) datasets: Vec<Sampler<'a>>,
    pub(super) layers: Vec<LayerSetup<'a>>,
    /// Whether any layer is a hull, whose span needs a first pass per ray.
    pub(super) any_hull: bool,
    /// Step h in mm.
    step: f64,
    /// Grid offset j in [0, 1).
    offset: f64,
    pub(super) near: f64,
    pub(super) ert: f64,
    pub(super) opacity_unit: f64,
    pub(super) mode: Mode,
    pub(super) gradient: Gradient,
    /// The image weight below which a sample is left unshaded.
    pub(super) shade_floor: f64,
}

pub(super) struct LayerSetup<'a> {
    pub(super) dataset: usize,
    pub(super) tf: &'a TransferFunction,
    pub(super) owner: Owner<'a>,
    pub(super) shading: Option<Shading>,
    /// |g| (value per mm) below which a sample is left unshaded.
    pub(super) gradient_floor: f64,
    pub(super) domain: (f64, f64),
    /// Hull layers: the value at or above which a sample is inside the
    /// iso-surface; `None` when the function is transparent everywhere.
    pub(super) iso: Option<f64>,
}

impl<'a> Setup<'a> {
    pub(super) fn new(
        volumes: &[&'a Volume],
        layers: &[Layer<'a>],
        quality: &Quality,
        near: f64,
        grid_offset: f64,
    ) -> Option<Self> {
        let context = volumes.first()?;
        let mut datasets = Vec::with_capacity(volumes.len());
        for (i, v) in volumes.iter().enumerate() {
            match Sampler::new(v) {
                Some(s) => datasets.push(s),
                // Only the datasets that some layer reads must be usable.
                None if layers.iter().any(|l| l.dataset == i) => return None,
                None => datasets.push(Sampler::unused()),
            }
        }
        if quality.gradient == Gradient::Volume {
            // Built at upload on the GPU for every dataset a shaded region reads.
            for l in layers.iter().filter(|l| l.shading.is_some()) {
                if let Some(s) = datasets.get_mut(l.dataset) {
                    s.build_gradient_volume();
                }
            }
        }
        let mut out_layers = Vec::with_capacity(layers.len());
        for l in layers {
            // `eval` and `domain` need a point of each kind; the fields are
            // public, so an empty function can reach us.
            if l.tf.color.is_empty() || l.tf.opacity.is_empty() || l.dataset >= volumes.len() {
                return None;
            }
            let domain = l.tf.domain();
            out_layers.push(LayerSetup {
                dataset: l.dataset,
                tf: l.tf,
                owner: l.owner,
                shading: l.shading.map(sanitize_shading),
                gradient_floor: 1e-3 * (domain.1 - domain.0),
                domain,
                iso: l.tf.transparent_below(),
            });
        }
        let step_voxels = if quality.step_voxels > 0.0 { quality.step_voxels } else { STEP_VOXELS_LIMITS.0 };
        let step = step_voxels.clamp(STEP_VOXELS_LIMITS.0, STEP_VOXELS_LIMITS.1) * context.min_spacing();
        if !step.is_finite() || step <= 0.0 {
            return None;
        }
        let offset = if grid_offset.is_finite() { grid_offset - grid_offset.floor() } else { 0.0 };
        // `fract` of a tiny negative number rounds up to exactly 1.0.
        let offset = if offset < 1.0 { offset } else { 0.0 };
        Some(Setup {
            datasets,
            any_hull: out_layers.iter().any(|l| matches!(l.owner, Owner::Hull | Owner::Selection { .. })),
            layers: out_layers,
            step,
            offset,
            near: if near.is_finite() { near } else { 0.0 },
            ert: quality.ert_threshold,
            opacity_unit: quality.opacity_unit_mm,
            mode: quality.mode,
            gradient: quality.gradient,
            shade_floor: if quality.shade_floor.is_finite() { quality.shade_floor } else { 0.0 },
        })
    }

    /// Lower edge of cell k: cell k is [edge(k), edge(k + 1)], so
    /// consecutive pieces meet exactly.
    #[inline]
    pub(super) fn edge(&self, k: f64) -> f64 {
        (k + self.offset - 0.5) * self.step
    }

    #[inline]
    pub(super) fn sample_t(&self, k: f64) -> f64 {
        (k + self.offset) * self.step
    }

    /// The cell holding `t`.
    #[inline]
    pub(super) fn cell(&self, t: f64) -> f64 {
        (t / self.step - self.offset + 0.5).floor()
    }
}

/// Non-finite parameters would make NaN in the shading sum; a negative
/// shininess would make 0^-s infinite.
fn sanitize_shading(s: Shading) -> Shading {
    let finite_or_zero = |x: f64| if x.is_finite() { x } else { 0.0 };
    Shading {
        ambient: finite_or_zero(s.ambient),
        diffuse: finite_or_zero(s.diffuse),
        specular: finite_or_zero(s.specular),
        shininess: finite_or_zero(s.shininess).max(0.0),
    }
}
