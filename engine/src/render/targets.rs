//! What a frame draws into and reads back, built together and freed
//! together: the interval layers (one per region, with a 2D view of each
//! for the pre-pass), the raycast's output, its routing stencil (scenes
//! with selections drawn with segments), the readback buffer and the
//! frame's uniform buffer.

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::{check, Buffer, Context, Destroy, GpuError, Guard, Image, ImageDesc};

use super::prepass::LAYER_FORMAT;
use super::raycast::OUTPUT_FORMAT;
use super::uniforms::UNIFORMS_SIZE;

pub(super) struct FrameTargets {
    pub(super) layers: Image,
    /// Region i's layer, for its pre-pass draws.
    pub(super) layer_views: LayerViews,
    pub(super) output: Image,
    pub(super) stencil: Option<Image>,
    pub(super) readback: Buffer,
    pub(super) uniforms: Buffer,
}

/// One 2D view per layer of the interval image.
pub(super) struct LayerViews(pub(super) Vec<vk::ImageView>);

impl Destroy for LayerViews {
    fn destroy(self, ctx: &Context) {
        for v in self.0 {
            unsafe { ctx.device.destroy_image_view(v, None) };
        }
    }
}

impl FrameTargets {
    /// Targets of `width`×`height` pixels for `regions` layers, with a
    /// routing stencil if `stencil`.
    pub(super) fn new(
        ctx: &Context,
        (width, height): (u32, u32),
        regions: u32,
        stencil: bool,
    ) -> Result<FrameTargets, GpuError> {
        let extent = vk::Extent3D { width, height, depth: 1 };
        let image = |name: &str, view, layers, format, usage| {
            Image::new(ctx, name, ImageDesc { kind: vk::ImageType::TYPE_2D, view, extent, layers, format, usage })
        };
        let usage =
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
        let layers =
            Guard::new(ctx, image("raycast.layers", vk::ImageViewType::TYPE_2D_ARRAY, regions, LAYER_FORMAT, usage)?);
        let mut layer_views = Guard::new(ctx, LayerViews(Vec::new()));
        for i in 0..regions {
            let vinfo = vk::ImageViewCreateInfo::default()
                .image(layers.raw)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(LAYER_FORMAT)
                .subresource_range(Image::full_range(1).base_array_layer(i));
            let view = check("vkCreateImageView", unsafe { ctx.device.create_image_view(&vinfo, None) })?;
            ctx.name(view, &format!("raycast.layers.{i}"));
            layer_views.0.push(view);
        }
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC;
        let output = Guard::new(ctx, image("raycast.output", vk::ImageViewType::TYPE_2D, 1, OUTPUT_FORMAT, usage)?);
        let stencil = if stencil {
            let format = ctx.caps.stencil_format.ok_or_else(|| {
                GpuError::Unsupported(format!("{} has no stencil attachment format", ctx.caps.device_name))
            })?;
            let usage = vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT;
            Some(image("raycast.stencil", vk::ImageViewType::TYPE_2D, 1, format, usage)?)
        } else {
            None
        };
        let stencil = Guard::new(ctx, stencil);
        let readback = Guard::new(
            ctx,
            Buffer::new(
                ctx,
                "readback",
                width as u64 * height as u64 * 16,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
        );
        let uniforms = Buffer::new(
            ctx,
            "frame.uniforms",
            UNIFORMS_SIZE,
            // `Frame` a storage buffer and `Looks` a uniform block (see
            // glsl/common.glsl); TRANSFER_DST: the recording writes them in
            // the command stream.
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::UNIFORM_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::CpuToGpu,
        )?;
        Ok(FrameTargets {
            layers: layers.done(),
            layer_views: layer_views.done(),
            output: output.done(),
            stencil: stencil.done(),
            readback: readback.done(),
            uniforms,
        })
    }

    pub(super) fn images(&self) -> impl Iterator<Item = &Image> {
        [&self.layers, &self.output].into_iter().chain(self.stencil.as_ref())
    }
}

impl Destroy for FrameTargets {
    fn destroy(self, ctx: &Context) {
        self.layer_views.destroy(ctx);
        self.layers.destroy(ctx);
        self.output.destroy(ctx);
        self.stencil.destroy(ctx);
        self.readback.destroy(ctx);
        self.uniforms.destroy(ctx);
    }
}
