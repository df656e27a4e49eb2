//! What the raycast samples of the scene, built together and freed
//! together: each dataset's texture (with its geometry on the host), a
//! placeholder for unused dataset slots, the regions' transfer-function
//! tables, the baselines' label mask, the planes buffer (convex lenses'
//! planes, or the roofline's sample budgets), the empty-space skipping
//! buffers and, once a frame asks for them, the datasets' gradient volumes
//! (render/gradient.rs).

use ash::vk;

use crate::gpu::{Buffer, Context, Destroy, GpuError, Guard, Image};
use crate::scene::{Lens, Shape, TransferFunction};
use crate::volume::Volume;

use super::bricks::SkipBuffers;
use super::gradient::{build_all, GradientVolume};
use super::mask::build_mask;
use super::raycast::{roofline_budget, RaycastInputs};
use super::regions::RegionDesc;
use super::renderer::Method;
use super::textures::{create_3d, create_luts, upload_volume, VolumeTexture};

pub(super) struct SceneTextures {
    /// Datasets' geometry (dims, affine); their voxels live on the GPU only.
    pub(super) datasets: Vec<(Volume, VolumeTexture)>,
    pub(super) placeholder: Image,
    pub(super) luts: Image,
    pub(super) mask: Image,
    pub(super) mask_bytes: u64,
    pub(super) planes: Buffer,
    /// Per region: its convex lens's planes in `planes` (first, count).
    pub(super) plane_ranges: Vec<(i32, i32)>,
    pub(super) skip: SkipBuffers,
    /// Per dataset: its gradient volume, once a shaded frame with
    /// `Gradient::Volume` needed it.
    pub(super) gradients: Vec<Option<GradientVolume>>,
    /// The wall time (ms) of the last gradient-volume build.
    pub(super) gradient_ms: Option<f64>,
}

impl SceneTextures {
    pub(super) fn new(
        ctx: &Context,
        datasets: &[&Volume],
        regions: &[RegionDesc],
        (width, height): (u32, u32),
        method: Method,
    ) -> Result<SceneTextures, GpuError> {
        let mut textures = Guard::new(ctx, Vec::new());
        for (i, v) in datasets.iter().enumerate() {
            let t = upload_volume(ctx, v, &format!("volume.{i}"))?;
            textures.push(t);
        }
        let placeholder = Guard::new(ctx, create_3d(ctx, "volume.placeholder", [1, 1, 1], vk::Format::R8_UNORM, &[0])?);
        let tfs: Vec<&TransferFunction> = regions.iter().map(|r| &r.tf).collect();
        let luts = Guard::new(ctx, create_luts(ctx, &tfs, "regions.luts")?);
        let (mask_dims, mask_data) = match method {
            Method::Mask { resolution } => build_mask(datasets, regions, resolution),
            _ => ([1, 1, 1], vec![0u8]),
        };
        let mask = Guard::new(ctx, create_3d(ctx, "raycast.mask", mask_dims, vk::Format::R8_UINT, &mask_data)?);
        let (planes, plane_ranges) = lens_planes(regions);
        let planes = if method == Method::Roofline {
            roofline_budget(&vec![u32::MAX; width as usize * height as usize])
        } else {
            planes
        };
        let planes = if planes.is_empty() { vec![[0.0; 4]] } else { planes };
        let plane_bytes: Vec<u8> = planes.iter().flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes())).collect();
        let planes = Guard::new(
            ctx,
            Buffer::with_data(ctx, "raycast.planes", &plane_bytes, vk::BufferUsageFlags::STORAGE_BUFFER)?,
        );
        let skip = SkipBuffers::new(ctx, datasets, &tfs)?;
        let gradients = (0..datasets.len()).map(|_| None).collect();
        let datasets = datasets.iter().map(|v| v.clone_geometry()).zip(textures.done()).collect();
        Ok(SceneTextures {
            datasets,
            placeholder: placeholder.done(),
            luts: luts.done(),
            mask: mask.done(),
            mask_bytes: mask_data.len() as u64,
            planes: planes.done(),
            plane_ranges,
            skip,
            gradients,
            gradient_ms: None,
        })
    }

    /// Builds the gradient volumes of the datasets `needed` marks that have
    /// none yet; returns whether it built any (the descriptors must then be
    /// pointed at them).
    pub(super) fn ensure_gradients(&mut self, ctx: &Context, needed: &[bool]) -> Result<bool, GpuError> {
        let missing: Vec<Option<&Image>> = self
            .datasets
            .iter()
            .enumerate()
            .map(|(i, (_, t))| {
                (needed.get(i).copied().unwrap_or(false) && self.gradients[i].is_none()).then_some(&t.image)
            })
            .collect();
        if missing.iter().all(Option::is_none) {
            return Ok(false);
        }
        let (built, ms) = build_all(ctx, &missing)?;
        for (slot, g) in self.gradients.iter_mut().zip(built) {
            if g.is_some() {
                *slot = g;
            }
        }
        self.gradient_ms = Some(ms);
        Ok(true)
    }

    /// Each dataset's gradient-volume scale (0 where it has none).
    pub(super) fn gradient_scales(&self) -> Vec<f32> {
        self.gradients.iter().map(|g| g.as_ref().map_or(0.0, |g| g.scale)).collect()
    }

    /// Bytes the gradient volumes hold on the GPU.
    pub(super) fn gradient_bytes(&self) -> u64 {
        self.gradients.iter().flatten().map(GradientVolume::bytes).sum()
    }

    /// What the raycast samples: these and the frame's `uniforms` and
    /// `layers` (unused dataset slots: the placeholder).
    pub(super) fn raycast_inputs<'a>(&'a self, uniforms: &'a Buffer, layers: &'a Image) -> RaycastInputs<'a> {
        let vol = |i: usize| self.datasets.get(i).map(|d| &d.1.image).unwrap_or(&self.placeholder);
        let grad = |i: usize| self.gradients.get(i).and_then(|g| g.as_ref()).map_or(&self.placeholder, |g| &g.image);
        RaycastInputs {
            uniforms,
            volumes: [vol(0), vol(1), vol(2), vol(3)],
            gradients: [grad(0), grad(1), grad(2), grad(3)],
            luts: &self.luts,
            layers,
            mask: &self.mask,
            planes: &self.planes,
            bricks: &self.skip.bricks,
            visible: &self.skip.visible,
        }
    }

    pub(super) fn images(&self) -> impl Iterator<Item = &Image> {
        self.datasets
            .iter()
            .map(|(_, t)| &t.image)
            .chain([&self.placeholder, &self.luts, &self.mask])
            .chain(self.gradients.iter().flatten().map(|g| &g.image))
    }
}

impl Destroy for SceneTextures {
    fn destroy(self, ctx: &Context) {
        for (_, t) in self.datasets {
            t.destroy(ctx);
        }
        self.placeholder.destroy(ctx);
        self.luts.destroy(ctx);
        self.mask.destroy(ctx);
        self.planes.destroy(ctx);
        self.skip.destroy(ctx);
        self.gradients.destroy(ctx);
    }
}

/// Convex lenses' planes in their local frames, for the branching
/// baseline, and each region's range of them.
fn lens_planes(regions: &[RegionDesc]) -> (Vec<[f32; 4]>, Vec<(i32, i32)>) {
    let mut planes: Vec<[f32; 4]> = Vec::new();
    let mut ranges = Vec::new();
    for r in regions {
        let first = planes.len() as i32;
        if let Some(Lens { shape: Shape::Convex { planes: p, .. }, .. }) = &r.lens {
            planes.extend(p.iter().map(|(n, d)| [n.x as f32, n.y as f32, n.z as f32, *d as f32]));
        }
        ranges.push((first, planes.len() as i32 - first));
    }
    (planes, ranges)
}
