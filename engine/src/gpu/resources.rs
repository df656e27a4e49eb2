//! Buffers and images with their memory. Each is freed explicitly through
//! `destroy(&Context)`; the context counts the ones still alive. An image
//! also carries the state of its last use (`gpu::sync`).

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::context::Context;
use super::error::{check, GpuError};
use super::sync::{ImageState, Tracked};

pub struct Buffer {
    pub raw: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
}

impl Buffer {
    pub fn new(
        ctx: &Context,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self, GpuError> {
        let d = &ctx.device;
        let info = vk::BufferCreateInfo::default().size(size.max(4)).usage(usage);
        let raw = check("vkCreateBuffer", unsafe { d.create_buffer(&info, None) })?;
        let req = unsafe { d.get_buffer_memory_requirements(raw) };
        let alloc = ctx.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements: req,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match alloc {
            Ok(a) => a,
            Err(e) => {
                unsafe { d.destroy_buffer(raw, None) };
                return Err(GpuError::Alloc { name: name.into(), message: e.to_string() });
            }
        };
        if let Err(e) =
            check("vkBindBufferMemory", unsafe { d.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) })
        {
            let _ = ctx.allocator().free(allocation);
            unsafe { d.destroy_buffer(raw, None) };
            return Err(e);
        }
        ctx.name(raw, name);
        ctx.track(1);
        Ok(Buffer { raw, size, allocation: Some(allocation) })
    }

    /// A host-visible buffer filled with `data`.
    pub fn with_data(ctx: &Context, name: &str, data: &[u8], usage: vk::BufferUsageFlags) -> Result<Self, GpuError> {
        let mut b = Buffer::new(ctx, name, data.len() as u64, usage, MemoryLocation::CpuToGpu)?;
        b.write(0, data)?;
        Ok(b)
    }

    /// The mapped memory of a host-visible buffer.
    pub fn mapped(&self) -> Option<&[u8]> {
        self.allocation.as_ref().and_then(|a| a.mapped_slice()).map(|s| &s[..self.size as usize])
    }

    pub fn write(&mut self, offset: usize, data: &[u8]) -> Result<(), GpuError> {
        let size = self.size as usize;
        let slice = self
            .allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| GpuError::Unsupported("write to a buffer that is not host-visible".into()))?;
        if offset + data.len() > size {
            return Err(GpuError::Limit(format!(
                "write of {} bytes at {offset} overflows a {size}-byte buffer",
                data.len()
            )));
        }
        slice[offset..offset + data.len()].copy_from_slice(data);
        Ok(())
    }

    pub fn destroy(mut self, ctx: &Context) {
        if let Some(a) = self.allocation.take() {
            let _ = ctx.allocator().free(a);
        }
        unsafe { ctx.device.destroy_buffer(self.raw, None) };
        ctx.track(-1);
    }
}

/// What an image is: its type, size, format, layers and use.
#[derive(Clone, Copy, Debug)]
pub struct ImageDesc {
    pub kind: vk::ImageType,
    pub view: vk::ImageViewType,
    pub extent: vk::Extent3D,
    pub layers: u32,
    pub format: vk::Format,
    pub usage: vk::ImageUsageFlags,
}

/// The aspects an image of `format` has: colour, or its depth and stencil.
pub fn aspect_of(format: vk::Format) -> vk::ImageAspectFlags {
    match format {
        vk::Format::S8_UINT => vk::ImageAspectFlags::STENCIL,
        vk::Format::D16_UNORM | vk::Format::X8_D24_UNORM_PACK32 | vk::Format::D32_SFLOAT => vk::ImageAspectFlags::DEPTH,
        vk::Format::D16_UNORM_S8_UINT | vk::Format::D24_UNORM_S8_UINT | vk::Format::D32_SFLOAT_S8_UINT => {
            vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL
        }
        _ => vk::ImageAspectFlags::COLOR,
    }
}

pub struct Image {
    pub raw: vk::Image,
    pub view: vk::ImageView,
    pub desc: ImageDesc,
    allocation: Option<Allocation>,
    /// Its last use in recording order (see `gpu::sync`).
    pub(super) state: Tracked,
}

impl Image {
    pub fn new(ctx: &Context, name: &str, desc: ImageDesc) -> Result<Self, GpuError> {
        let d = &ctx.device;
        let info = vk::ImageCreateInfo::default()
            .image_type(desc.kind)
            .extent(desc.extent)
            .mip_levels(1)
            .array_layers(desc.layers)
            .format(desc.format)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .samples(vk::SampleCountFlags::TYPE_1)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let raw = check("vkCreateImage", unsafe { d.create_image(&info, None) })?;
        let req = unsafe { d.get_image_memory_requirements(raw) };
        let alloc = ctx.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements: req,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match alloc {
            Ok(a) => a,
            Err(e) => {
                unsafe { d.destroy_image(raw, None) };
                return Err(GpuError::Alloc { name: name.into(), message: e.to_string() });
            }
        };
        let bound =
            check("vkBindImageMemory", unsafe { d.bind_image_memory(raw, allocation.memory(), allocation.offset()) });
        let view = bound.and_then(|_| {
            let vinfo = vk::ImageViewCreateInfo::default()
                .image(raw)
                .view_type(desc.view)
                .format(desc.format)
                .subresource_range(Self::full_range(desc.layers).aspect_mask(aspect_of(desc.format)));
            check("vkCreateImageView", unsafe { d.create_image_view(&vinfo, None) })
        });
        let view = match view {
            Ok(v) => v,
            Err(e) => {
                let _ = ctx.allocator().free(allocation);
                unsafe { d.destroy_image(raw, None) };
                return Err(e);
            }
        };
        ctx.name(raw, name);
        ctx.name(view, &format!("{name}.view"));
        ctx.track(1);
        Ok(Image { raw, view, desc, allocation: Some(allocation), state: Tracked::new(ImageState::UNDEFINED) })
    }

    pub fn full_range(layers: u32) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .base_mip_level(0)
            .level_count(1)
            .base_array_layer(0)
            .layer_count(layers)
    }

    pub fn destroy(mut self, ctx: &Context) {
        unsafe { ctx.device.destroy_image_view(self.view, None) };
        if let Some(a) = self.allocation.take() {
            let _ = ctx.allocator().free(a);
        }
        unsafe { ctx.device.destroy_image(self.raw, None) };
        ctx.track(-1);
    }
}
