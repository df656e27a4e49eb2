//! The headless renderer: owns the GPU resources of one scene (the scene's
//! textures, the frame's targets, the regions, the passes) and its entry
//! points. A frame is planned (`plan.rs`), recorded by one function
//! (`record.rs`) and committed once its submit succeeded; editing on top
//! of it lives in `editing.rs`.
//!
//! Entry points: [`Renderer::render`] (a frame read back to the host),
//! [`Renderer::record_view`] (a view recorded into a display's command
//! buffer), the pre-pass alone for the depth brush, and
//! [`Renderer::read_intervals`] for tests.

use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::{Buffer, Context, Destroy, GpuError, Guard, Image, SavedStates, Timestamps};
use crate::mesh::Mesh;
use crate::scene::{Camera, Gradient, Lens, Mode, Quality, Scene, TransferFunction, MAX_DATASETS, MAX_REGIONS};
use crate::volume::Volume;

use super::brush::BrushPass;
use super::plan::FramePlan;
use super::prepass::PrePass;
use super::proxy::{region_descs, scene_datasets};
use super::raycast::{roofline_budget, RaycastPass};
use super::readback::{decode_rgba32f, record_copy_to_host, Frame};
use super::regions::{RegionDesc, RegionGpu, RegionMemory};
use super::scene_textures::SceneTextures;
use super::targets::FrameTargets;
use super::textures::write_lut;
use crate::codes::RaycastMode;

/// How the raycast decides which region owns each part of the ray.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Loupe's method: ordered segments from the interval layers.
    Segmented,
    /// Baseline: a per-sample inside test against each region's shape.
    Branching,
    /// Baseline: a label volume at this many voxels along its longest side,
    /// looked up per sample.
    Mask { resolution: u32 },
    /// Diagnostic: the segmented march, writing per pixel the number of
    /// samples it took (R) instead of a colour.
    SampleCount,
    /// The limit: as many samples as the segmented raycast takes, each only
    /// a fetch and a transfer-function lookup; [`Renderer::fit_roofline`]
    /// sets how many (until then, every sample of the ray's interval).
    Roofline,
}

impl Method {
    pub(super) fn mode(self) -> RaycastMode {
        match self {
            Method::Segmented => RaycastMode::Segmented,
            Method::Branching => RaycastMode::Branching,
            Method::Mask { .. } => RaycastMode::Mask,
            Method::SampleCount => RaycastMode::Samples,
            Method::Roofline => RaycastMode::Roofline,
        }
    }
}

/// A view [`Renderer::record_view`] recorded, until the caller says
/// whether it submitted it ([`Renderer::view_submitted`]).
#[must_use = "tell the renderer whether the recording was submitted"]
pub struct RecordedView {
    pub(super) saved: SavedStates,
    /// In the order they were recorded.
    pub(super) plans: Vec<FramePlan>,
    /// What the kept view holds once the recording ran.
    pub(super) kept: Option<super::incremental::KeptState>,
}

pub struct Renderer {
    pub(super) scene: SceneTextures,
    pub(super) targets: FrameTargets,
    pub(super) regions: Vec<RegionGpu>,
    pub(super) prepass: PrePass,
    pub(super) raycast: RaycastPass,
    /// Built on the first stroke: a scene that never edits never pays for it.
    pub(super) brush: Option<BrushPass>,
    /// The last brush application, when it moved nothing.
    pub(super) idle_brush: Option<super::editing::IdleBrush>,
    pub(super) timestamps: Timestamps,
    pub(super) method: Method,
    /// Whether edited frames route their raycast by the stencil.
    pub(super) routing: bool,
    /// The last rebuild of a region's skipping mask (ms), see `skip_times`.
    skip_update_ms: Option<f64>,
    /// The kiosk's kept full-size view, once asked for ([`Renderer::keep_view`]).
    pub(super) kept: Option<super::incremental::Kept>,
    /// Per region: its transfer function or dataset changed since the
    /// kept view last drew it.
    pub(super) changed: Vec<bool>,
    /// Pre-passes recorded so far: a kept view reuses its layers only while
    /// no other pre-pass has been recorded since its own.
    pub(super) prepass_serial: std::cell::Cell<u64>,
    width: u32,
    height: u32,
}

impl Renderer {
    /// One volume, one transfer function, one proxy mesh (`positions` in
    /// the volume's index space): the plain raycaster.
    pub fn new(
        ctx: &Context,
        volume: &Volume,
        tf: &TransferFunction,
        positions: &[[f32; 3]],
        indices: &[u32],
        width: u32,
        height: u32,
    ) -> Result<Self, GpuError> {
        let context = RegionDesc {
            name: "context".into(),
            mesh: Mesh { positions: positions.to_vec(), indices: indices.to_vec() },
            coarse: None,
            mesh_to_patient: volume.index_to_patient,
            dataset: 0,
            tf: tf.clone(),
            shading: None,
            lens: None,
            deformed: None,
        };
        Renderer::with_regions(ctx, &[volume], vec![context], width, height, Method::Segmented)
    }

    /// Uploads the scene's datasets, transfer functions and meshes.
    pub fn for_scene(ctx: &Context, scene: &Scene, progress: &dyn Fn(u64, u64)) -> Result<Renderer, GpuError> {
        Renderer::for_scene_with(ctx, scene, Method::Segmented, progress)
    }

    /// As `for_scene`, with a chosen region method (the baselines).
    pub fn for_scene_with(
        ctx: &Context,
        scene: &Scene,
        method: Method,
        progress: &dyn Fn(u64, u64),
    ) -> Result<Renderer, GpuError> {
        let regions = region_descs(scene, progress);
        let mut r = Renderer::with_regions(ctx, &scene_datasets(scene), regions, scene.width, scene.height, method)?;
        // The scene's gradient volumes are built at upload, not at its first frame.
        if let Err(e) = r.ensure_gradients(ctx, &scene.quality) {
            r.destroy(ctx);
            return Err(e);
        }
        Ok(r)
    }

    /// Regions in priority order, the context last; `datasets[0]` is the
    /// context's volume.
    pub fn with_regions(
        ctx: &Context,
        datasets: &[&Volume],
        regions: Vec<RegionDesc>,
        width: u32,
        height: u32,
        method: Method,
    ) -> Result<Self, GpuError> {
        let max2d = ctx.caps.max_image_dimension_2d;
        if width == 0 || height == 0 || width > max2d || height > max2d {
            return Err(GpuError::Limit(format!(
                "image size {width}×{height} is outside 1..={max2d} pixels per side on {}",
                ctx.caps.device_name
            )));
        }
        if datasets.is_empty() || datasets.len() > MAX_DATASETS {
            return Err(GpuError::Limit(format!("a scene has 1 to {MAX_DATASETS} datasets, not {}", datasets.len())));
        }
        if regions.is_empty() || regions.len() > MAX_REGIONS {
            return Err(GpuError::Limit(format!("a scene has 1 to {MAX_REGIONS} regions, not {}", regions.len())));
        }
        if let Some(r) = regions.iter().find(|r| r.dataset >= datasets.len()) {
            return Err(GpuError::Limit(format!(
                "region {} uses dataset {} but the scene has {}",
                r.name,
                r.dataset,
                datasets.len()
            )));
        }
        let size = (width, height);
        let scene = Guard::new(ctx, SceneTextures::new(ctx, datasets, &regions, size, method)?);
        // An edited frame routes its segmented raycast by a stencil: only
        // scenes with selections, drawn with segments, have one.
        let segmented = matches!(method, Method::Segmented | Method::SampleCount | Method::Roofline);
        let stencil = segmented && regions.iter().any(|r| r.deformed.is_some());
        let targets = Guard::new(ctx, FrameTargets::new(ctx, size, regions.len() as u32, stencil)?);
        let regions = Guard::new(ctx, RegionGpu::build_all(ctx, regions, &scene.plane_ranges)?);
        let prepass = Guard::new(ctx, PrePass::new(ctx)?);
        let raycast = Guard::new(ctx, RaycastPass::new(ctx)?);
        let timestamps = Timestamps::new(ctx, "frame.timestamps", 4)?;
        let n_regions = regions.len();
        let r = Renderer {
            scene: scene.done(),
            targets: targets.done(),
            regions: regions.done(),
            prepass: prepass.done(),
            raycast: raycast.done(),
            brush: None,
            idle_brush: None,
            timestamps,
            method,
            routing: true,
            skip_update_ms: None,
            kept: None,
            changed: vec![false; n_regions],
            prepass_serial: std::cell::Cell::new(0),
            width,
            height,
        };
        r.bind(ctx);
        Ok(r)
    }

    fn bind(&self, ctx: &Context) {
        self.raycast.bind(ctx, &self.scene.raycast_inputs(&self.targets.uniforms, &self.targets.layers));
    }

    /// Every image the renderer holds, whose recorded states a recording
    /// that never runs puts back.
    pub(super) fn images(&self) -> Vec<&Image> {
        let kept = self.kept.as_ref().map(|k| std::iter::once(&k.image).chain(k.backdrop.as_ref()));
        self.scene.images().chain(self.targets.images()).chain(kept.into_iter().flatten()).collect()
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    pub fn region_count(&self) -> usize {
        self.regions.len()
    }

    /// GPU memory the region machinery holds (meshes, interval layers, mask).
    pub fn region_memory(&self) -> RegionMemory {
        RegionMemory {
            mesh_bytes: self
                .regions
                .iter()
                .flat_map(|r| std::iter::once(&r.buffers).chain(&r.coarse))
                .map(|b| b.vertices.size + b.indices.size)
                .sum(),
            layer_bytes: self.width as u64 * self.height as u64 * 16 * self.regions.len() as u64,
            mask_bytes: if matches!(self.method, Method::Mask { .. }) { self.scene.mask_bytes } else { 0 },
        }
    }

    /// Changes the context's transfer function without rebuilding anything.
    pub fn set_transfer_function(&mut self, ctx: &Context, tf: &TransferFunction) -> Result<(), GpuError> {
        let last = self.regions.len() - 1;
        self.set_region_transfer_function(ctx, last, tf)
    }

    /// Changes a region's transfer function: one LUT layer and its visible
    /// entries for empty-space skipping are rewritten; no pipeline or
    /// descriptor changes.
    pub fn set_region_transfer_function(
        &mut self,
        ctx: &Context,
        region: usize,
        tf: &TransferFunction,
    ) -> Result<(), GpuError> {
        let Some(r) = self.regions.get_mut(region) else {
            return Err(GpuError::Limit(format!("no region {region}")));
        };
        write_lut(ctx, &self.scene.luts, region as u32, tf, "regions.luts")?;
        self.skip_update_ms = Some(self.scene.skip.set_region(ctx, region, tf)?);
        r.desc.tf = tf.clone();
        self.changed[region] = true;
        Ok(())
    }

    /// Shows another loaded dataset in a region: a uniform changes, nothing else.
    pub fn set_region_dataset(&mut self, region: usize, dataset: usize) -> Result<(), GpuError> {
        let n = self.scene.datasets.len();
        match self.regions.get_mut(region) {
            Some(r) if dataset < n => {
                r.desc.dataset = dataset;
                self.changed[region] = true;
                Ok(())
            }
            _ => Err(GpuError::Limit(format!("no region {region} or no dataset {dataset} (the scene has {n})"))),
        }
    }

    /// Moves a lens region: its mesh is redrawn at the new pose next frame.
    /// A lens whose shape is the last one's scaled uniformly (the kiosk's
    /// grow and shrink) scales the mesh with it.
    pub fn set_lens(&mut self, region: usize, lens: &Lens) -> Result<(), GpuError> {
        match self.regions.get_mut(region) {
            Some(r) if r.desc.lens.is_some() => {
                let last = r.desc.lens.as_ref().expect("a lens");
                let k = lens.shape.scale_from(&last.shape).unwrap_or(1.0);
                let scale = r.desc.mesh_to_patient.x_axis.truncate().length() * k;
                // Rigid (to the bit) unless scaled: the headless renders compare exactly.
                r.desc.mesh_to_patient = if (scale - 1.0).abs() < 1e-9 {
                    lens.to_patient()
                } else {
                    lens.to_patient() * glam::DMat4::from_scale(glam::DVec3::splat(scale))
                };
                r.desc.lens = Some(lens.clone());
                Ok(())
            }
            _ => Err(GpuError::Limit(format!("region {region} is not a lens"))),
        }
    }

    /// Routing on (the default), an edited frame's raycast draws each pixel
    /// with the variant that covers only what is open there; off, the full
    /// variant draws every pixel: the image routing must leave unchanged,
    /// and the cost it saves.
    pub fn set_routing(&mut self, on: bool) {
        self.routing = on;
    }

    /// For a frame with `Gradient::Volume`: builds the gradient volumes of
    /// the datasets its shaded regions read that have none yet (once
    /// each), and points the raycast's descriptors at them.
    /// Called by every frame's plan; a scene's are built at upload
    /// ([`Renderer::for_scene`]), so a display never rebinds mid-recording.
    pub fn ensure_gradients(&mut self, ctx: &Context, quality: &Quality) -> Result<(), GpuError> {
        if quality.gradient != Gradient::Volume || quality.mode != Mode::Composite {
            return Ok(());
        }
        let last = self.regions.len() - 1;
        let mut needed = vec![false; self.scene.datasets.len()];
        for (i, r) in self.regions.iter().enumerate() {
            let shaded = if i == last { quality.shading.is_some() } else { r.desc.shading.is_some() };
            if shaded && r.desc.dataset < needed.len() {
                needed[r.desc.dataset] = true;
            }
        }
        if self.scene.ensure_gradients(ctx, &needed)? {
            // Frames still in flight (a display's) may use the descriptor set.
            unsafe {
                let _ = ctx.device.device_wait_idle();
            }
            self.bind(ctx);
        }
        Ok(())
    }

    /// The gradient volumes' GPU memory (bytes) and the wall time (ms) of
    /// their last build (`None` before any was built).
    pub fn gradient_info(&self) -> (u64, Option<f64>) {
        (self.scene.gradient_bytes(), self.scene.gradient_ms)
    }

    /// Empty-space skipping's costs (ms): building the brick ranges at
    /// upload, and the last transfer-function change's mask rebuild (once
    /// one happened).
    pub fn skip_times(&self) -> (f64, Option<f64>) {
        (self.scene.skip.build_ms, self.skip_update_ms)
    }

    /// The raycast's RGBA32F output image (premultiplied, row 0 at the top).
    pub fn output(&self) -> &Image {
        &self.targets.output
    }

    /// Records `plan` (timed) into a submit of its own, waits, and commits it.
    fn submit(&mut self, ctx: &Context, name: &str, plan: FramePlan, readback: bool) -> Result<(), GpuError> {
        ctx.submit_tracked(name, &self.images(), |cmd| {
            self.timestamps.reset(ctx, cmd);
            self.record(ctx, cmd, &plan, readback, Some(&self.timestamps), "raycast")
        })?;
        self.commit(plan);
        Ok(())
    }

    /// Renders a frame and reads it back, with the GPU time of each pass.
    pub fn render(&mut self, ctx: &Context, camera: &Camera, quality: &Quality) -> Result<Frame, GpuError> {
        let start = Instant::now();
        let plan = self.plan(ctx, camera, Some(quality), self.size())?;
        self.submit(ctx, "frame", plan, true)?;
        let times = self.timestamps.read(ctx)?;
        let bytes =
            self.targets.readback.mapped().ok_or_else(|| GpuError::Unsupported("readback is not mapped".into()))?;
        let pixels = decode_rgba32f(bytes);
        let (width, height) = self.size();
        Ok(Frame { width, height, pixels, times, cpu_ms: start.elapsed().as_secs_f64() * 1e3 })
    }

    /// Records pre-pass and raycast into `cmd`, for a display that submits
    /// and presents itself (the kiosk), which then hands the returned
    /// [`RecordedView`] to [`Renderer::view_submitted`]: only the top-left
    /// `width`×`height` pixels of the output are drawn (at most the
    /// renderer's size), and the uniforms are written in the command
    /// stream, so frames still in flight keep theirs. Whoever reads
    /// `output()` next asks for the state it needs (`gpu::Image::require`).
    pub fn record_view(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        camera: &Camera,
        quality: &Quality,
        size: (u32, u32),
    ) -> Result<RecordedView, GpuError> {
        let plan = self.plan(ctx, camera, Some(quality), size)?;
        let saved = SavedStates::of(&self.images());
        self.record(ctx, cmd, &plan, false, None, "raycast");
        Ok(RecordedView { saved, plans: vec![plan], kept: None })
    }

    /// Whether the command buffer `record_view` recorded into was
    /// submitted: if so, the selections' layers hold what it drew; if not,
    /// the images' recorded states go back to what they were before it.
    pub fn view_submitted(&mut self, view: RecordedView, submitted: bool) {
        if submitted {
            for plan in view.plans {
                self.commit(plan);
            }
            if let (Some(k), Some(state)) = (self.kept.as_mut(), view.kept) {
                k.state = Some(state);
                self.changed.iter_mut().for_each(|c| *c = false);
            }
        } else {
            view.saved.restore(&self.images());
        }
    }

    /// Only the pre-pass: the interval layers for `camera`, as a frame would
    /// leave them (the depth inside test reads the lens's layer), without
    /// the raycast. Returns its GPU time (ms) where timestamps are supported.
    pub(super) fn prepass_only(&mut self, ctx: &Context, camera: &Camera) -> Result<Option<f64>, GpuError> {
        let plan = self.plan(ctx, camera, None, self.size())?;
        self.submit(ctx, "prepass_only", plan, false)?;
        Ok(self.timestamps.read(ctx)?.iter().find(|t| t.pass == "prepass").map(|t| t.ms))
    }

    /// The interval layers of the last frame, layer after layer (R nearest
    /// front face, G nearest back face, A farthest; 3e38 / -3e38 where
    /// nothing was drawn), for tests and diagnostics.
    pub fn read_intervals(&self, ctx: &Context) -> Result<Vec<[f32; 4]>, GpuError> {
        let (w, h) = (self.width, self.height);
        let layers = &self.targets.layers;
        let buf = Buffer::new(
            ctx,
            "raycast.layers.readback",
            w as u64 * h as u64 * 16 * layers.desc.layers as u64,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let result = ctx.submit_tracked("read_intervals", &[layers], |cmd| record_copy_to_host(ctx, cmd, layers, &buf));
        let pixels = result.and_then(|_| {
            buf.mapped().map(decode_rgba32f).ok_or_else(|| GpuError::Unsupported("readback is not mapped".into()))
        });
        buf.destroy(ctx);
        pixels
    }

    /// Roofline renderers: renders the sample-count variant with this camera
    /// and quality, and makes the roofline take as many samples per pixel
    /// from then on. Returns the samples per frame.
    pub fn fit_roofline(&mut self, ctx: &Context, camera: &Camera, quality: &Quality) -> Result<u64, GpuError> {
        if self.method != Method::Roofline {
            return Err(GpuError::Limit("fit_roofline needs a renderer built with Method::Roofline".into()));
        }
        self.method = Method::SampleCount;
        let frame = self.render(ctx, camera, quality);
        self.method = Method::Roofline;
        let counts: Vec<u32> = frame?.pixels.iter().map(|p| p[0] as u32).collect();
        let bytes: Vec<u8> =
            roofline_budget(&counts).iter().flat_map(|v| v.iter().flat_map(|c| c.to_le_bytes())).collect();
        self.scene.planes.write(0, &bytes)?;
        Ok(counts.iter().map(|&c| c as u64).sum())
    }

    pub fn destroy(self, ctx: &Context) {
        unsafe {
            let _ = ctx.device.device_wait_idle();
        }
        self.prepass.destroy(ctx);
        self.raycast.destroy(ctx);
        if let Some(b) = self.brush {
            b.destroy(ctx);
        }
        self.timestamps.destroy(ctx);
        if let Some(k) = self.kept {
            k.image.destroy(ctx);
            if let Some(b) = k.backdrop {
                b.destroy(ctx);
            }
        }
        self.regions.destroy(ctx);
        self.scene.destroy(ctx);
        self.targets.destroy(ctx);
    }
}
