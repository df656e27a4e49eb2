//! The kiosk's GPU side: the device, the window's swapchain and the
//! renderer, built together and rebuilt together after a device loss from
//! what the CPU keeps (the scene's datasets, the region meshes computed at
//! start, the lens pose, the editing state). One frame: record the 3D view
//! at the controller's resolution, compose it with the overlay (HUD, slices)
//! onto the swapchain image, present.

use anyhow::{Context as _, Result};
use loupe_engine::gpu::present::{compose, surface_extensions, Compose, DirectDisplay, FrameOutcome, Presenter};
use loupe_engine::gpu::{Context, ContextOptions, GpuError};
use loupe_engine::kiosk::WindowRect;
use loupe_engine::render::{scene_datasets, Method, RegionDesc, Renderer};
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
}

/// What one frame draws.
pub struct FrameSpec<'a> {
    pub camera: &'a Camera,
    pub quality: &'a Quality,
    /// The lens region's index and pose.
    pub lens: Option<(usize, &'a Lens)>,
    /// The 3D view on the window, and the size it is rendered at.
    pub view: WindowRect,
    pub render_size: (u32, u32),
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
                return Err(anyhow::Error::new(e).context("uploading the scene"));
            }
        };
        Ok(Gpu { renderer, presenter, ctx, capacity, direct_display })
    }

    /// Records, composes and presents one frame.
    pub fn frame(&mut self, f: &FrameSpec) -> Result<FrameOutcome, GpuError> {
        if let Some((region, lens)) = f.lens {
            self.renderer.set_lens(region, lens)?;
        }
        let (renderer, ctx) = (&mut self.renderer, &self.ctx);
        let (before, mut recorded) = (self.presenter.frames(), None);
        let outcome = self.presenter.frame(ctx, |io| {
            recorded = Some(renderer.record_view(ctx, io.cmd, f.camera, f.quality, f.render_size)?);
            let n = f.overlay.len().min(io.overlay.size as usize);
            io.overlay.write(0, &f.overlay[..n])?;
            compose(
                ctx,
                io,
                &Compose {
                    background: [0.0, 0.0, 0.0, 1.0],
                    source: renderer.output(),
                    source_area: f.render_size,
                    view: f.view,
                    overlays: f.overlays,
                },
            );
            Ok(())
        });
        // A frame that failed may have been recorded but not submitted.
        if let Some(view) = recorded {
            renderer.view_submitted(view, self.presenter.frames() > before);
        }
        outcome
    }

    /// Waits until the frames in flight are done (before the brush moves
    /// the positions they draw from).
    pub fn wait_idle(&self) -> Result<(), GpuError> {
        loupe_engine::gpu::check("vkDeviceWaitIdle", unsafe { self.ctx.device.device_wait_idle() })
    }

    /// Frees everything; returns the validation messages of the device's life.
    pub fn destroy(self) -> Vec<String> {
        let Gpu { renderer, presenter, ctx, .. } = self;
        renderer.destroy(&ctx);
        presenter.destroy(&ctx);
        let store = ctx.message_store();
        drop(ctx);
        let msgs = store.lock().map(|m| m.clone()).unwrap_or_default();
        msgs
    }
}
