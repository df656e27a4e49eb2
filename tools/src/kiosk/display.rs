//! The kiosk's GPU side: the device, the window's swapchain and the
//! renderer, built together and rebuilt together after a device loss from
//! what the CPU keeps (the scene's datasets, the region meshes computed at
//! start, the lens pose, the editing state). One frame: record the 3D view
//! into the renderer's kept view (only what changed, at the controller's
//! level, plus refinement), compose it with the overlay (HUD, slices) onto
//! the swapchain image, present. Each frame-in-flight slot has its own
//! timestamp query pool around every pass, read when that slot's fence
//! has signalled and handed back tagged with what the frame drew.

use anyhow::{Context as _, Result};
use ash::vk;
use loupe_engine::edit::PixelRect;
use loupe_engine::gpu::present::FRAMES_IN_FLIGHT;
use loupe_engine::gpu::present::{compose, surface_extensions, Compose, DirectDisplay, FrameOutcome, Presenter};
use loupe_engine::gpu::{Context, ContextOptions, GpuError, Image, ImageDesc, PassTime, Timestamps};
use loupe_engine::kiosk::controller::FrameCost;
use loupe_engine::kiosk::WindowRect;
use loupe_engine::render::{blit_rect, scene_datasets, Method, RegionDesc, Renderer, ViewLevel, ViewRequest, ViewWork};
use loupe_engine::scene::{Camera, Lens, Quality, Scene};
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::Window;

/// Everything on the GPU. Field order is drop order's opposite: `destroy`
/// frees the renderer and the presenter before the context goes.
pub struct Gpu {
    pub renderer: Renderer,
    pub presenter: Presenter,
    pub ctx: Context,
    /// The largest view the renderer was built for.
    pub capacity: (u32, u32),
    pub direct_display: DirectDisplay,
    /// One query pool per frame-in-flight slot.
    timestamps: Vec<Timestamps>,
    /// Per slot: its last submitted frame's id, level and what it drew, until it is read.
    in_flight: Vec<Option<(u64, usize, ViewWork)>>,
    /// The kept view converted to the swapchain's format, brought up to
    /// date only where a frame drew, and copied onto the swapchain image.
    display: Option<Display>,
}

struct Display {
    image: Image,
    /// It holds the kept view of this size.
    valid: Option<(u32, u32)>,
}

/// An image the size of the renderer in the swapchain's format.
fn display_image(ctx: &Context, (width, height): (u32, u32), format: vk::Format) -> Result<Image, GpuError> {
    let usage = vk::ImageUsageFlags::TRANSFER_SRC | vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::SAMPLED;
    let desc = ImageDesc {
        kind: vk::ImageType::TYPE_2D,
        view: vk::ImageViewType::TYPE_2D,
        extent: vk::Extent3D { width, height, depth: 1 },
        layers: 1,
        format,
        usage,
    };
    Image::new(ctx, "kiosk.display", desc)
}

/// A frame the GPU has finished: what it drew and each pass's GPU time.
pub struct Finished {
    /// The id its [`FrameSpec`] gave it.
    pub id: u64,
    pub passes: Vec<PassTime>,
    pub cost: FrameCost,
}

/// Passes that draw the change at its level, and those that refine.
fn frame_cost(level: usize, work: &ViewWork, passes: &[PassTime]) -> FrameCost {
    let mut c = FrameCost { level, level_px: work.level_px, full_px: work.full_px, ..Default::default() };
    // A pre-pass belongs to the raycast after it.
    let mut prepass = 0.0;
    for p in passes {
        c.total_ms += p.ms;
        match p.pass {
            "prepass" => prepass += p.ms,
            "refine" | "backdrop" => c.full_ms += std::mem::take(&mut prepass) + p.ms,
            "raycast" | "upscale" => c.level_ms += std::mem::take(&mut prepass) + p.ms,
            _ => {}
        }
    }
    c
}

/// What one frame draws.
pub struct FrameSpec<'a> {
    /// The caller's name for the frame, handed back with its GPU times.
    pub id: u64,
    pub camera: &'a Camera,
    pub quality: &'a Quality,
    /// The 3D view on the window, and the size it is rendered at.
    pub view: WindowRect,
    /// The level of the change (its index, for the controller) and the
    /// full-quality pixels the frame may refine.
    pub level: (usize, ViewLevel),
    pub refine_px: u64,
    /// Draw a moving lens's trail at full quality.
    pub trail: bool,
    /// Overlay rectangles and the full-window overlay image (4 bytes a pixel, swapchain order).
    pub overlays: &'a [WindowRect],
    pub overlay: &'a [u8],
}

impl Gpu {
    /// A device that can present to `window`, its swapchain, and a renderer for views up to `capacity`.
    pub fn new(
        window: &Window,
        scene: &Scene,
        regions: &[RegionDesc],
        capacity: (u32, u32),
        inject_device_loss_at: Option<u64>,
    ) -> Result<Gpu> {
        let display = window.display_handle().context("the window's display handle")?.as_raw();
        let handle = window.window_handle().context("the window handle")?.as_raw();
        let opts = ContextOptions {
            surface_extensions: surface_extensions(display)?,
            swapchain: true,
            display: true,
            ..ContextOptions::from_env()
        };
        let ctx = Context::new(&opts).context("creating the Vulkan device")?;
        let direct_display = DirectDisplay::probe(&ctx);
        let size = window.inner_size();
        let mut presenter = match Presenter::new(&ctx, display, handle, (size.width, size.height)) {
            Ok(p) => p,
            Err(e) => return Err(anyhow::Error::new(e).context("creating the window's swapchain")),
        };
        presenter.inject_device_loss_at = inject_device_loss_at;
        let datasets = scene_datasets(scene);
        let timestamps = match (0..FRAMES_IN_FLIGHT)
            .map(|i| Timestamps::new(&ctx, &format!("kiosk.frame.{i}.timestamps"), 10))
            .collect::<Result<Vec<_>, _>>()
        {
            Ok(t) => t,
            Err(e) => {
                presenter.destroy(&ctx);
                return Err(anyhow::Error::new(e).context("creating the frame timestamps"));
            }
        };
        let renderer = match Renderer::with_regions(
            &ctx,
            &datasets,
            regions.to_vec(),
            capacity.0,
            capacity.1,
            Method::Segmented,
        ) {
            Ok(r) => r,
            Err(e) => {
                presenter.destroy(&ctx);
                timestamps.into_iter().for_each(|t| t.destroy(&ctx));
                return Err(anyhow::Error::new(e).context("uploading the scene"));
            }
        };
        let mut gpu = Gpu {
            renderer,
            presenter,
            ctx,
            capacity,
            direct_display,
            timestamps,
            in_flight: vec![None; FRAMES_IN_FLIGHT],
            display: None,
        };
        if let Err(e) = gpu.renderer.keep_view(&gpu.ctx).and_then(|_| gpu.warm_up()) {
            gpu.destroy();
            return Err(anyhow::Error::new(e).context("creating the kept view"));
        }
        Ok(gpu)
    }

    /// The display image, and one run of each blit a frame uses (the
    /// upscale into the kept view, the conversion to the display image,
    /// the scaled conversion a rotation's frame composes): a CPU device
    /// builds each blit's code the first time it runs, which would
    /// otherwise fall on the first frames a hand moves.
    fn warm_up(&mut self) -> Result<(), GpuError> {
        let image = display_image(&self.ctx, self.capacity, self.presenter.format)?;
        let display = self.display.insert(Display { image, valid: None });
        let (Some(kept), output) = (self.renderer.kept_image(), self.renderer.output()) else { return Ok(()) };
        let one = PixelRect { x0: 0, y0: 0, x1: 1, y1: 1 };
        let two = PixelRect { x0: 0, y0: 0, x1: 2, y1: 2 };
        let ctx = &self.ctx;
        ctx.submit_tracked("kiosk.warm_up", &[output, kept, &display.image], |cmd| {
            blit_rect(ctx, cmd, (output, one), (kept, two), vk::Filter::LINEAR);
            blit_rect(ctx, cmd, (kept, two), (&display.image, two), vk::Filter::NEAREST);
            blit_rect(ctx, cmd, (output, one), (&display.image, two), vk::Filter::LINEAR);
        })
    }

    /// Records, composes and presents one frame; returns how it went,
    /// what it draws, and the frame whose slot it reused, if that one's
    /// times were not read yet (it has finished: its fence signalled).
    pub fn frame(&mut self, f: &FrameSpec) -> Result<(FrameOutcome, Option<ViewWork>, Option<Finished>), GpuError> {
        if self.display.as_ref().is_none_or(|d| d.image.desc.format != self.presenter.format) {
            // The swapchain's format changed (or the first frame): the old image may be in flight.
            if let Some(d) = self.display.take() {
                self.wait_idle()?;
                d.image.destroy(&self.ctx);
            }
            let image = display_image(&self.ctx, self.capacity, self.presenter.format)?;
            self.display = Some(Display { image, valid: None });
        }
        let Gpu { renderer, presenter, ctx, timestamps, in_flight, display, .. } = self;
        let Some(display) = display.as_mut() else { return Err(GpuError::Limit("no display image".into())) };
        let (before, mut recorded, mut finished, mut slot) = (presenter.frames(), None, None, 0);
        let request = ViewRequest {
            camera: f.camera,
            quality: f.quality,
            size: (f.view.width, f.view.height),
            level: f.level.1,
            refine_px: f.refine_px,
            trail: f.trail,
        };
        let outcome = presenter.frame(ctx, |io| {
            slot = io.slot;
            let t = &timestamps[slot];
            if let Some((id, level, work)) = in_flight[slot].take() {
                let passes = t.read(ctx)?;
                finished = Some(Finished { id, cost: frame_cost(level, &work, &passes), passes });
            }
            t.reset(ctx, io.cmd);
            let (view, work) = renderer.record_kept_view(ctx, io.cmd, &request, Some(t))?;
            recorded = Some((view, work));
            // Only the rows the overlays cover: the rest of the window image is not shown.
            for r in f.overlays {
                let row = io.extent.width as usize * 4;
                let (a, b) = (r.y as usize * row, ((r.y + r.height) as usize * row).min(f.overlay.len()));
                if a < b && b as u64 <= io.overlay.size {
                    io.overlay.write(a, &f.overlay[a..b])?;
                }
            }
            // A rotation's frame is scaled up straight from the output;
            // otherwise the display image catches up with what was drawn.
            let (source, source_area) = match (work.in_output, renderer.kept_image()) {
                (Some(size), _) => {
                    display.valid = None;
                    (renderer.output(), size)
                }
                (None, Some(kept)) => {
                    let size = request.size;
                    let all = PixelRect::full(size.0, size.1);
                    let rect = if display.valid == Some(size) { work.drawn.intersect(&all) } else { all };
                    t.begin(ctx, io.cmd, "convert");
                    blit_rect(ctx, io.cmd, (kept, rect), (&display.image, rect), vk::Filter::NEAREST);
                    t.end(ctx, io.cmd);
                    display.valid = Some(size);
                    (&display.image, size)
                }
                (None, None) => return Ok(()),
            };
            t.begin(ctx, io.cmd, "compose");
            compose(
                ctx,
                io,
                &Compose { background: [0.0, 0.0, 0.0, 1.0], source, source_area, view: f.view, overlays: f.overlays },
            );
            t.end(ctx, io.cmd);
            Ok(())
        });
        // A frame that failed may have been recorded but not submitted.
        let submitted = presenter.frames() > before;
        if !submitted {
            display.valid = None;
        }
        let work = recorded.map(|(view, work)| {
            renderer.view_submitted(view, submitted);
            work
        });
        if let (true, Some(w)) = (submitted, work) {
            in_flight[slot] = Some((f.id, f.level.0, w));
        }
        Ok((outcome?, work, finished))
    }

    /// Moves the lens region before its frame's change is worked out.
    pub fn set_lens(&mut self, lens: Option<(usize, &Lens)>) -> Result<(), GpuError> {
        match lens {
            Some((region, lens)) => self.renderer.set_lens(region, lens),
            None => Ok(()),
        }
    }

    /// Waits until the frames in flight are done (before the brush moves
    /// the positions they draw from).
    pub fn wait_idle(&self) -> Result<(), GpuError> {
        loupe_engine::gpu::check("vkDeviceWaitIdle", unsafe { self.ctx.device.device_wait_idle() })
    }

    /// Frees everything; returns the validation messages of the device's life.
    pub fn destroy(self) -> Vec<String> {
        let Gpu { renderer, presenter, ctx, timestamps, display, .. } = self;
        unsafe {
            let _ = ctx.device.device_wait_idle();
        }
        if let Some(d) = display {
            d.image.destroy(&ctx);
        }
        renderer.destroy(&ctx);
        presenter.destroy(&ctx);
        for t in timestamps {
            t.destroy(&ctx);
        }
        let store = ctx.message_store();
        drop(ctx);
        let msgs = store.lock().map(|m| m.clone()).unwrap_or_default();
        msgs
    }
}
