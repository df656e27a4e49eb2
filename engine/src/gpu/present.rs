//! Presentation: a window surface (ash-window over raw-window-handle), its
//! swapchain, and frames in flight, each with its own command buffer, fence,
//! acquire semaphore and host-visible overlay buffer. A frame waits only for
//! the fence of the frame that used its slot `FRAMES_IN_FLIGHT` frames ago.
//!
//! Handles a zero-sized (minimised) window, `ERROR_OUT_OF_DATE_KHR` and
//! `SUBOPTIMAL_KHR` by rebuilding the swapchain, and reports
//! `ERROR_DEVICE_LOST` as `GpuError::DeviceLost` for the caller to rebuild
//! the device. `inject_device_loss_at` makes the submit of one frame report
//! it, so that recovery can be tested on a device that never loses itself.
//! Also answers whether the device drives a display through VK_KHR_display.

use std::ffi::CStr;

use ash::{khr, vk};
use gpu_allocator::MemoryLocation;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};

use super::context::Context;
use super::error::{check, GpuError};
use super::pipeline::image_barrier;
use super::resources::{Buffer, Image};
use super::sync::{ImageState, PassImages};
use crate::screen::WindowRect;

/// Frames the CPU may record ahead of the GPU.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// The instance extensions a surface on this display needs.
pub fn surface_extensions(display: RawDisplayHandle) -> Result<Vec<&'static CStr>, GpuError> {
    let names = check("ash_window::enumerate_required_extensions", ash_window::enumerate_required_extensions(display))?;
    // SAFETY: ash-window returns pointers to its static extension-name constants.
    Ok(names.iter().map(|&p| unsafe { CStr::from_ptr(p) }).collect())
}

/// Whether the device can show images on a display with no window system.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DirectDisplay {
    /// The loader does not offer VK_KHR_display.
    NoExtension,
    /// The extension is there, but this device lists no display (lavapipe).
    NoDisplays,
    /// Displays the device drives, by name.
    Displays(Vec<String>),
}

impl DirectDisplay {
    /// Asks the device (VK_KHR_display must have been enabled, `ContextOptions::display`).
    pub fn probe(ctx: &Context) -> DirectDisplay {
        if !ctx.caps.display_enabled {
            return DirectDisplay::NoExtension;
        }
        let d = khr::display::Instance::new(ctx.entry(), &ctx.instance);
        match unsafe { d.get_physical_device_display_properties(ctx.physical) } {
            Ok(list) if !list.is_empty() => DirectDisplay::Displays(
                list.iter()
                    .map(|p| {
                        if p.display_name.is_null() {
                            "(unnamed)".to_string()
                        } else {
                            unsafe { CStr::from_ptr(p.display_name) }.to_string_lossy().into_owned()
                        }
                    })
                    .collect(),
            ),
            _ => DirectDisplay::NoDisplays,
        }
    }

    /// A sentence for the log.
    pub fn describe(&self, device: &str) -> String {
        match self {
            DirectDisplay::NoExtension => {
                "VK_KHR_display: not offered by the Vulkan loader; presenting through a window".into()
            }
            DirectDisplay::NoDisplays => {
                format!("VK_KHR_display: offered, but {device} drives no display; presenting through a window")
            }
            DirectDisplay::Displays(names) => format!(
                "VK_KHR_display: {device} drives {} ({}); Loupe presents through a window all the same",
                names.len(),
                names.join(", ")
            ),
        }
    }
}

/// What a frame's recording gets: its command buffer (begun), the
/// swapchain image (in TRANSFER_DST_OPTIMAL, contents undefined: clear or
/// cover all of it) and the slot's mapped overlay buffer, as large as the
/// image at 4 bytes a pixel in the swapchain's format.
pub struct FrameIo<'a> {
    pub cmd: vk::CommandBuffer,
    /// The frame-in-flight slot (0..FRAMES_IN_FLIGHT): its previous
    /// recording, `FRAMES_IN_FLIGHT` frames ago, has finished on the GPU.
    pub slot: usize,
    pub image: vk::Image,
    pub extent: vk::Extent2D,
    pub format: vk::Format,
    pub overlay: &'a mut Buffer,
}

/// How a frame went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameOutcome {
    Presented {
        /// The swapchain no longer matches the surface; rebuilt before the next frame.
        suboptimal: bool,
    },
    /// The swapchain was out of date: rebuilt, nothing drawn.
    Rebuilt,
    /// The window has no area (minimised): nothing drawn.
    Minimised,
}

struct Slot {
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    acquired: vk::Semaphore,
    overlay: Buffer,
}

pub struct Presenter {
    surface_fn: khr::surface::Instance,
    swapchain_fn: khr::swapchain::Device,
    surface: vk::SurfaceKHR,
    swapchain: vk::SwapchainKHR,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    images: Vec<vk::Image>,
    /// One per swapchain image: a present may still wait on it when its slot comes round again.
    rendered: Vec<vk::Semaphore>,
    pool: vk::CommandPool,
    slots: Vec<Slot>,
    next_slot: usize,
    /// The window's size, for surfaces that leave the extent to the swapchain.
    wanted: vk::Extent2D,
    rebuild: bool,
    frame: u64,
    /// Report ERROR_DEVICE_LOST at the submit of this frame (counted from 0).
    pub inject_device_loss_at: Option<u64>,
    /// Where the host spent the last [`Presenter::frame`] call.
    pub last_host: HostTimes,
}

/// The host's time in one [`Presenter::frame`] call, in milliseconds: the
/// wait for the slot's older frame, the image acquire, the recording (the
/// caller's), the submit and the present (on a CPU device the present
/// waits for the frame to finish and copies it to the window).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HostTimes {
    pub fence_wait_ms: f64,
    pub acquire_ms: f64,
    pub record_ms: f64,
    pub submit_ms: f64,
    pub present_ms: f64,
}

impl Presenter {
    /// A surface on the window and a swapchain of `size` (where the surface lets the swapchain choose).
    pub fn new(
        ctx: &Context,
        display: RawDisplayHandle,
        window: RawWindowHandle,
        size: (u32, u32),
    ) -> Result<Presenter, GpuError> {
        let surface_fn = khr::surface::Instance::new(ctx.entry(), &ctx.instance);
        let surface = check("vkCreate*SurfaceKHR", unsafe {
            ash_window::create_surface(ctx.entry(), &ctx.instance, display, window, None)
        })?;
        // Not named: naming a VkSurfaceKHR through the device crashes Mesa
        // 22.3's lavapipe (it frees a pointer it never allocated).
        let supported =
            unsafe { surface_fn.get_physical_device_surface_support(ctx.physical, ctx.queue_family, surface) };
        if !matches!(supported, Ok(true)) {
            unsafe { surface_fn.destroy_surface(surface, None) };
            return Err(GpuError::Unsupported(format!(
                "{}'s graphics queue cannot present to this window",
                ctx.caps.device_name
            )));
        }
        let swapchain_fn = khr::swapchain::Device::new(&ctx.instance, &ctx.device);
        let mut p = Presenter {
            surface_fn,
            swapchain_fn,
            surface,
            swapchain: vk::SwapchainKHR::null(),
            format: vk::Format::UNDEFINED,
            extent: vk::Extent2D::default(),
            images: Vec::new(),
            rendered: Vec::new(),
            pool: vk::CommandPool::null(),
            slots: Vec::new(),
            next_slot: 0,
            wanted: vk::Extent2D { width: size.0, height: size.1 },
            rebuild: false,
            frame: 0,
            last_host: HostTimes::default(),
            inject_device_loss_at: None,
        };
        match p.build_slots(ctx).and_then(|_| p.build_swapchain(ctx)) {
            Ok(_) => Ok(p),
            Err(e) => {
                p.destroy(ctx);
                Err(e)
            }
        }
    }

    fn build_slots(&mut self, ctx: &Context) -> Result<(), GpuError> {
        let d = &ctx.device;
        let info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(ctx.queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        self.pool = check("vkCreateCommandPool", unsafe { d.create_command_pool(&info, None) })?;
        ctx.name(self.pool, "kiosk.commands");
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(FRAMES_IN_FLIGHT as u32);
        let cmds = check("vkAllocateCommandBuffers", unsafe { d.allocate_command_buffers(&alloc) })?;
        for (i, cmd) in cmds.into_iter().enumerate() {
            ctx.name(cmd, &format!("kiosk.frame.{i}"));
            // Signalled: the first wait on a slot returns at once.
            let finfo = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
            let fence = check("vkCreateFence", unsafe { d.create_fence(&finfo, None) })?;
            ctx.name(fence, &format!("kiosk.frame.{i}.fence"));
            let acquired = match check("vkCreateSemaphore", unsafe {
                d.create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }) {
                Ok(s) => s,
                Err(e) => {
                    unsafe { d.destroy_fence(fence, None) };
                    return Err(e);
                }
            };
            ctx.name(acquired, &format!("kiosk.frame.{i}.acquired"));
            // Grown with the window in `build_swapchain`.
            let overlay = match Buffer::new(
                ctx,
                &format!("kiosk.frame.{i}.overlay"),
                4,
                vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::CpuToGpu,
            ) {
                Ok(b) => b,
                Err(e) => {
                    unsafe {
                        d.destroy_fence(fence, None);
                        d.destroy_semaphore(acquired, None);
                    }
                    return Err(e);
                }
            };
            self.slots.push(Slot { cmd, fence, acquired, overlay });
        }
        Ok(())
    }

    /// (Re)creates the swapchain for the surface's current extent; waits for
    /// the device first, since the old images may still be in use.
    fn build_swapchain(&mut self, ctx: &Context) -> Result<bool, GpuError> {
        let d = &ctx.device;
        let caps = check("vkGetPhysicalDeviceSurfaceCapabilitiesKHR", unsafe {
            self.surface_fn.get_physical_device_surface_capabilities(ctx.physical, self.surface)
        })?;
        let extent = if caps.current_extent.width == u32::MAX {
            vk::Extent2D {
                width: self.wanted.width.clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: self.wanted.height.clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        } else {
            caps.current_extent
        };
        if extent.width == 0 || extent.height == 0 {
            self.rebuild = true;
            return Ok(false);
        }
        if !caps.supported_usage_flags.contains(vk::ImageUsageFlags::TRANSFER_DST) {
            return Err(GpuError::Unsupported("the surface's images cannot be transfer destinations".into()));
        }
        let formats = check("vkGetPhysicalDeviceSurfaceFormatsKHR", unsafe {
            self.surface_fn.get_physical_device_surface_formats(ctx.physical, self.surface)
        })?;
        // UNORM, not SRGB: the window then shows the same 8-bit values as a
        // headless render written to PNG.
        let pick = [vk::Format::B8G8R8A8_UNORM, vk::Format::R8G8B8A8_UNORM]
            .into_iter()
            .find_map(|f| formats.iter().find(|s| s.format == f).copied())
            .ok_or_else(|| {
                GpuError::Unsupported(format!("the surface offers no 8-bit UNORM format (it offers {formats:?})"))
            })?;
        let count =
            (caps.min_image_count + 1).min(if caps.max_image_count == 0 { u32::MAX } else { caps.max_image_count });
        let modes = unsafe { self.surface_fn.get_physical_device_surface_present_modes(ctx.physical, self.surface) }
            .unwrap_or_default();
        // MAILBOX never blocks the CPU on the display; FIFO is always there.
        let mode = if modes.contains(&vk::PresentModeKHR::MAILBOX) {
            vk::PresentModeKHR::MAILBOX
        } else {
            vk::PresentModeKHR::FIFO
        };
        let composite = if caps.supported_composite_alpha.contains(vk::CompositeAlphaFlagsKHR::OPAQUE) {
            vk::CompositeAlphaFlagsKHR::OPAQUE
        } else {
            vk::CompositeAlphaFlagsKHR::INHERIT
        };
        unsafe {
            let _ = d.device_wait_idle();
        }
        let old = self.swapchain;
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface)
            .min_image_count(count)
            .image_format(pick.format)
            .image_color_space(pick.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(vk::ImageUsageFlags::TRANSFER_DST)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(composite)
            .present_mode(mode)
            .clipped(true)
            .old_swapchain(old);
        let swapchain = check("vkCreateSwapchainKHR", unsafe { self.swapchain_fn.create_swapchain(&info, None) })?;
        self.release_swapchain(ctx);
        self.swapchain = swapchain;
        ctx.name(swapchain, "kiosk.swapchain");
        self.images = check("vkGetSwapchainImagesKHR", unsafe { self.swapchain_fn.get_swapchain_images(swapchain) })?;
        for (i, &img) in self.images.iter().enumerate() {
            ctx.name(img, &format!("kiosk.swapchain.{i}"));
            let s =
                check("vkCreateSemaphore", unsafe { d.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) })?;
            ctx.name(s, &format!("kiosk.swapchain.{i}.rendered"));
            self.rendered.push(s);
        }
        self.format = pick.format;
        self.extent = extent;
        let bytes = extent.width as u64 * extent.height as u64 * 4;
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if slot.overlay.size < bytes {
                let b = Buffer::new(
                    ctx,
                    &format!("kiosk.frame.{i}.overlay"),
                    bytes,
                    vk::BufferUsageFlags::TRANSFER_SRC,
                    MemoryLocation::CpuToGpu,
                )?;
                std::mem::replace(&mut slot.overlay, b).destroy(ctx);
            }
        }
        self.rebuild = false;
        Ok(true)
    }

    /// Destroys the swapchain and its semaphores (the device must be idle).
    fn release_swapchain(&mut self, ctx: &Context) {
        unsafe {
            for s in self.rendered.drain(..) {
                ctx.device.destroy_semaphore(s, None);
            }
            if self.swapchain != vk::SwapchainKHR::null() {
                self.swapchain_fn.destroy_swapchain(self.swapchain, None);
            }
        }
        self.swapchain = vk::SwapchainKHR::null();
        self.images.clear();
    }

    /// The window changed size: the swapchain follows before the next frame.
    pub fn resize(&mut self, size: (u32, u32)) {
        self.wanted = vk::Extent2D { width: size.0, height: size.1 };
        self.rebuild = true;
    }

    /// Rebuilds a swapchain marked stale (resize, SUBOPTIMAL) now, so the
    /// caller lays out the frame for the extent it will draw. False while
    /// the window has no area.
    pub fn ensure(&mut self, ctx: &Context) -> Result<bool, GpuError> {
        if self.rebuild {
            return self.build_swapchain(ctx);
        }
        Ok(true)
    }

    /// Frames submitted so far.
    pub fn frames(&self) -> u64 {
        self.frame
    }

    /// Waits until the next frame's slot is free (its frame from
    /// `FRAMES_IN_FLIGHT` frames ago has finished), so that a caller can
    /// sample its input after the wait rather than before it: the frame's
    /// own wait in [`Presenter::frame`] then returns at once.
    pub fn wait_for_slot(&self, ctx: &Context) -> Result<(), GpuError> {
        let fence = self.slots[self.next_slot].fence;
        check("vkWaitForFences", unsafe { ctx.device.wait_for_fences(&[fence], true, u64::MAX) })
    }

    /// Records and presents one frame. `record` fills the begun command
    /// buffer; the swapchain image must end in TRANSFER_DST_OPTIMAL, written
    /// at ALL_TRANSFER (the move to PRESENT_SRC is recorded here).
    pub fn frame(
        &mut self,
        ctx: &Context,
        record: impl FnOnce(&mut FrameIo) -> Result<(), GpuError>,
    ) -> Result<FrameOutcome, GpuError> {
        if self.rebuild && !self.build_swapchain(ctx)? {
            return Ok(FrameOutcome::Minimised);
        }
        let d = &ctx.device;
        let slot = &mut self.slots[self.next_slot];
        let mut clock = Clock::start();
        self.last_host = HostTimes::default();
        check("vkWaitForFences", unsafe { d.wait_for_fences(&[slot.fence], true, u64::MAX) })?;
        self.last_host.fence_wait_ms = clock.lap();
        let acquired =
            unsafe { self.swapchain_fn.acquire_next_image(self.swapchain, u64::MAX, slot.acquired, vk::Fence::null()) };
        self.last_host.acquire_ms = clock.lap();
        let index = match acquired {
            Ok((i, _)) => i,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.build_swapchain(ctx)?;
                return Ok(FrameOutcome::Rebuilt);
            }
            Err(e) => return check("vkAcquireNextImageKHR", Err(e)),
        };
        let image = self.images[index as usize];
        check("vkResetCommandBuffer", unsafe {
            d.reset_command_buffer(slot.cmd, vk::CommandBufferResetFlags::empty())
        })?;
        let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        check("vkBeginCommandBuffer", unsafe { d.begin_command_buffer(slot.cmd, &begin) })?;
        let transfer = vk::PipelineStageFlags2::ALL_TRANSFER;
        image_barrier(
            ctx,
            slot.cmd,
            image,
            1,
            // Chained to the acquire semaphore's wait at ALL_TRANSFER.
            (transfer, vk::AccessFlags2::NONE, vk::ImageLayout::UNDEFINED),
            (transfer, vk::AccessFlags2::TRANSFER_WRITE, vk::ImageLayout::TRANSFER_DST_OPTIMAL),
        );
        let mut io = FrameIo {
            cmd: slot.cmd,
            slot: self.next_slot,
            image,
            extent: self.extent,
            format: self.format,
            overlay: &mut slot.overlay,
        };
        let recorded = record(&mut io);
        image_barrier(
            ctx,
            slot.cmd,
            image,
            1,
            (transfer, vk::AccessFlags2::TRANSFER_WRITE, vk::ImageLayout::TRANSFER_DST_OPTIMAL),
            (vk::PipelineStageFlags2::NONE, vk::AccessFlags2::NONE, vk::ImageLayout::PRESENT_SRC_KHR),
        );
        check("vkEndCommandBuffer", unsafe { d.end_command_buffer(slot.cmd) })?;
        self.last_host.record_ms = clock.lap();
        // A failed recording leaves the slot's fence signalled (it was not
        // reset), so whoever handles the error can still wait for the device
        // and destroy everything.
        recorded?;
        let waits = [vk::SemaphoreSubmitInfo::default().semaphore(slot.acquired).stage_mask(transfer)];
        let rendered = self.rendered[index as usize];
        let signals =
            [vk::SemaphoreSubmitInfo::default().semaphore(rendered).stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(slot.cmd)];
        let submit = [vk::SubmitInfo2::default()
            .wait_semaphore_infos(&waits)
            .command_buffer_infos(&cmds)
            .signal_semaphore_infos(&signals)];
        check("vkResetFences", unsafe { d.reset_fences(&[slot.fence]) })?;
        check("vkQueueSubmit2", unsafe { d.queue_submit2(ctx.queue, &submit, slot.fence) })?;
        self.last_host.submit_ms = clock.lap();
        self.next_slot = (self.next_slot + 1) % self.slots.len();
        self.frame += 1;
        if self.inject_device_loss_at == Some(self.frame - 1) {
            // As a lost device answers the present: the frame never shows.
            return check("vkQueuePresentKHR (injected)", Err(vk::Result::ERROR_DEVICE_LOST));
        }
        let swapchains = [self.swapchain];
        let indices = [index];
        let wait = [rendered];
        let present =
            vk::PresentInfoKHR::default().wait_semaphores(&wait).swapchains(&swapchains).image_indices(&indices);
        let presented = unsafe { self.swapchain_fn.queue_present(ctx.queue, &present) };
        self.last_host.present_ms = clock.lap();
        match presented {
            Ok(false) => Ok(FrameOutcome::Presented { suboptimal: false }),
            Ok(true) | Err(vk::Result::SUBOPTIMAL_KHR) => {
                self.rebuild = true;
                Ok(FrameOutcome::Presented { suboptimal: true })
            }
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.rebuild = true;
                Ok(FrameOutcome::Presented { suboptimal: true })
            }
            Err(e) => check("vkQueuePresentKHR", Err(e)),
        }
    }

    /// Waits for the device, then frees everything (the surface last).
    pub fn destroy(mut self, ctx: &Context) {
        let d = &ctx.device;
        unsafe {
            let _ = d.device_wait_idle();
        }
        self.release_swapchain(ctx);
        unsafe {
            for s in self.slots.drain(..) {
                d.destroy_fence(s.fence, None);
                d.destroy_semaphore(s.acquired, None);
                s.overlay.destroy(ctx);
            }
            if self.pool != vk::CommandPool::null() {
                d.destroy_command_pool(self.pool, None);
            }
            self.surface_fn.destroy_surface(self.surface, None);
        }
    }
}

/// Milliseconds between laps.
struct Clock(std::time::Instant);

impl Clock {
    fn start() -> Clock {
        Clock(std::time::Instant::now())
    }

    fn lap(&mut self) -> f64 {
        let now = std::time::Instant::now();
        let ms = (now - self.0).as_secs_f64() * 1e3;
        self.0 = now;
        ms
    }
}

/// What goes on the swapchain image: a background, the renderer's output
/// (its top-left `source_area`) scaled into `view`, and rectangles of the
/// overlay buffer (already written, laid out as the window) copied as they are.
pub struct Compose<'a> {
    pub background: [f32; 4],
    pub source: &'a Image,
    pub source_area: (u32, u32),
    pub view: WindowRect,
    pub overlays: &'a [WindowRect],
}

/// Records the composition (see `Compose`) into a frame. The source moves
/// from the state its last user left to a blit's source.
pub fn compose(ctx: &Context, io: &FrameIo, c: &Compose) {
    let d = &ctx.device;
    let range = [Image::full_range(1)];
    // Clear, then blit and copies into the same image: writes after writes.
    let ww = [vk::MemoryBarrier2::default()
        .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
        .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
        .dst_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
        .dst_access_mask(vk::AccessFlags2::TRANSFER_WRITE)];
    // Only what the view and the overlays leave uncovered needs the background.
    if !tiles_extent(io.extent, &c.view, c.overlays) {
        let clear = vk::ClearColorValue { float32: c.background };
        unsafe { d.cmd_clear_color_image(io.cmd, io.image, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &clear, &range) };
        unsafe { d.cmd_pipeline_barrier2(io.cmd, &vk::DependencyInfo::default().memory_barriers(&ww)) };
    }
    let src = c.source;
    let (sw, sh) = c.source_area;
    // A source in the swapchain's own format at the view's size is copied,
    // byte for byte, instead of converted.
    let copy = src.desc.format == io.format && (sw, sh) == (c.view.width, c.view.height);
    // From whatever its renderer left; the renderer's next frame asks for
    // its own state from this one.
    let state = if copy { ImageState::COPY_SOURCE } else { ImageState::BLIT_SOURCE };
    PassImages::new("compose").read(src, state).require(ctx, io.cmd);
    let layers = vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1);
    // Never past the image, whatever the caller laid out.
    let mut v = c.view;
    v.x = v.x.min(io.extent.width - 1);
    v.y = v.y.min(io.extent.height - 1);
    v.width = v.width.clamp(1, io.extent.width - v.x);
    v.height = v.height.clamp(1, io.extent.height - v.y);
    let same_size = sw == v.width && sh == v.height;
    let blit = vk::ImageBlit::default()
        .src_subresource(layers)
        .src_offsets([vk::Offset3D::default(), vk::Offset3D { x: sw as i32, y: sh as i32, z: 1 }])
        .dst_subresource(layers)
        .dst_offsets([
            vk::Offset3D { x: v.x as i32, y: v.y as i32, z: 0 },
            vk::Offset3D { x: (v.x + v.width) as i32, y: (v.y + v.height) as i32, z: 1 },
        ]);
    // One to one, NEAREST copies each pixel exactly; scaled up, LINEAR hides the blocks.
    let filter = if same_size { vk::Filter::NEAREST } else { vk::Filter::LINEAR };
    if copy && same_size {
        let region = vk::ImageCopy::default()
            .src_subresource(layers)
            .dst_subresource(layers)
            .dst_offset(vk::Offset3D { x: v.x as i32, y: v.y as i32, z: 0 })
            .extent(vk::Extent3D { width: v.width, height: v.height, depth: 1 });
        let (s, t) = (vk::ImageLayout::TRANSFER_SRC_OPTIMAL, vk::ImageLayout::TRANSFER_DST_OPTIMAL);
        unsafe { d.cmd_copy_image(io.cmd, src.raw, s, io.image, t, &[region]) };
    } else {
        unsafe {
            d.cmd_blit_image(
                io.cmd,
                src.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                io.image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[blit],
                filter,
            )
        };
    }
    // The overlays may cover part of the view: write after write again.
    unsafe { d.cmd_pipeline_barrier2(io.cmd, &vk::DependencyInfo::default().memory_barriers(&ww)) };
    let width = io.extent.width;
    let regions: Vec<vk::BufferImageCopy> = c
        .overlays
        .iter()
        .filter(|r| r.width > 0 && r.height > 0 && r.x + r.width <= width && r.y + r.height <= io.extent.height)
        .map(|r| {
            vk::BufferImageCopy::default()
                .buffer_offset((r.y as u64 * width as u64 + r.x as u64) * 4)
                .buffer_row_length(width)
                .buffer_image_height(io.extent.height)
                .image_subresource(layers)
                .image_offset(vk::Offset3D { x: r.x as i32, y: r.y as i32, z: 0 })
                .image_extent(vk::Extent3D { width: r.width, height: r.height, depth: 1 })
        })
        .collect();
    if !regions.is_empty() {
        // The host wrote the overlay before submit; submission makes host writes visible.
        unsafe {
            d.cmd_copy_buffer_to_image(
                io.cmd,
                io.overlay.raw,
                io.image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &regions,
            )
        };
    }
}

/// Whether `view` and `overlays` together cover every pixel of `extent`,
/// none overlapping another (the kiosk's layouts tile the window).
fn tiles_extent(extent: vk::Extent2D, view: &WindowRect, overlays: &[WindowRect]) -> bool {
    let rects: Vec<&WindowRect> = std::iter::once(view).chain(overlays).collect();
    let inside = |r: &WindowRect| r.x + r.width <= extent.width && r.y + r.height <= extent.height;
    let apart = |a: &WindowRect, b: &WindowRect| {
        a.x + a.width <= b.x || b.x + b.width <= a.x || a.y + a.height <= b.y || b.y + b.height <= a.y
    };
    let area: u64 = rects.iter().map(|r| r.width as u64 * r.height as u64).sum();
    rects.iter().all(|r| inside(r))
        && rects.iter().enumerate().all(|(i, a)| rects[i + 1..].iter().all(|b| apart(a, b)))
        && area == extent.width as u64 * extent.height as u64
}
