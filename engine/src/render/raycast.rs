//! Pass 2, the raycast: one fragment per pixel marches its ray through the
//! interval the pre-pass found (glsl/raycast.frag).
//!
//! Reads: the frame uniforms, the volume texture, the transfer-function LUT,
//! the interval layers (SHADER_READ_ONLY). Writes: `output` (RGBA32F,
//! premultiplied colour and opacity), left in COLOR_ATTACHMENT_OPTIMAL.
//! Shader variants (projection, shading, MIP) are specialization constants,
//! so gradients cost nothing unless shading is on.

use ash::vk;

use crate::gpu::pipeline::{graphics_pipeline, image_barrier, set_viewport, Blend, GraphicsDesc};
use crate::gpu::{check, Buffer, Context, GpuError, Image};

use super::shaders;

pub const OUTPUT_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// What the raycast samples; bound once, rebound only when one changes.
pub struct RaycastInputs<'a> {
    pub uniforms: &'a Buffer,
    pub volume: &'a Image,
    pub lut: &'a Image,
    pub layers: &'a Image,
}

pub struct RaycastPass {
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    linear: vk::Sampler,
    nearest: vk::Sampler,
    pipelines: Vec<([bool; 3], vk::Pipeline)>,
}

fn sampler(ctx: &Context, name: &str, filter: vk::Filter) -> Result<vk::Sampler, GpuError> {
    let info = vk::SamplerCreateInfo::default()
        .mag_filter(filter)
        .min_filter(filter)
        .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
        .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
        .max_lod(0.0);
    let s = check("vkCreateSampler", unsafe { ctx.device.create_sampler(&info, None) })?;
    ctx.name(s, name);
    Ok(s)
}

impl RaycastPass {
    pub fn new(ctx: &Context) -> Result<Self, GpuError> {
        let d = &ctx.device;
        let frag = vk::ShaderStageFlags::FRAGMENT;
        let binding = |b: u32, t: vk::DescriptorType| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(t)
                .descriptor_count(1)
                .stage_flags(frag)
        };
        let bindings = [
            binding(0, vk::DescriptorType::UNIFORM_BUFFER),
            binding(1, vk::DescriptorType::COMBINED_IMAGE_SAMPLER),
            binding(2, vk::DescriptorType::COMBINED_IMAGE_SAMPLER),
            binding(3, vk::DescriptorType::COMBINED_IMAGE_SAMPLER),
        ];
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
        let set_layout = check("vkCreateDescriptorSetLayout", unsafe { d.create_descriptor_set_layout(&info, None) })?;
        ctx.name(set_layout, "raycast.set_layout");
        let layouts = [set_layout];
        let linfo = vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts);
        let layout = check("vkCreatePipelineLayout", unsafe { d.create_pipeline_layout(&linfo, None) })?;
        ctx.name(layout, "raycast.layout");
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 1 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: 3 },
        ];
        let pinfo = vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes);
        let pool = check("vkCreateDescriptorPool", unsafe { d.create_descriptor_pool(&pinfo, None) })?;
        ctx.name(pool, "raycast.descriptors");
        let ainfo = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        let set = check("vkAllocateDescriptorSets", unsafe { d.allocate_descriptor_sets(&ainfo) })?[0];
        ctx.name(set, "raycast.set");
        let linear = sampler(ctx, "raycast.sampler.linear", vk::Filter::LINEAR)?;
        let nearest = sampler(ctx, "raycast.sampler.nearest", vk::Filter::NEAREST)?;
        Ok(RaycastPass { set_layout, layout, pool, set, linear, nearest, pipelines: Vec::new() })
    }

    /// Points the descriptor set at the inputs. Only between frames.
    pub fn bind(&self, ctx: &Context, inputs: &RaycastInputs) {
        let ubo = [vk::DescriptorBufferInfo::default().buffer(inputs.uniforms.raw).range(vk::WHOLE_SIZE)];
        let img = |view: vk::ImageView, sampler: vk::Sampler| {
            [vk::DescriptorImageInfo::default()
                .image_view(view)
                .sampler(sampler)
                .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]
        };
        let vol = img(inputs.volume.view, self.linear);
        let lut = img(inputs.lut.view, self.linear);
        let lay = img(inputs.layers.view, self.nearest);
        let write = |b: u32| vk::WriteDescriptorSet::default().dst_set(self.set).dst_binding(b).descriptor_count(1);
        let writes = [
            write(0).descriptor_type(vk::DescriptorType::UNIFORM_BUFFER).buffer_info(&ubo),
            write(1).descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&vol),
            write(2).descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&lut),
            write(3).descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&lay),
        ];
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
    }

    /// Builds the variant for these flags (ortho, shading, MIP) if needed.
    pub fn prepare(&mut self, ctx: &Context, flags: [bool; 3]) -> Result<(), GpuError> {
        if self.pipelines.iter().any(|(f, _)| *f == flags) {
            return Ok(());
        }
        let name = format!(
            "raycast.{}{}{}",
            if flags[0] { "ortho" } else { "perspective" },
            if flags[1] { ".shaded" } else { "" },
            if flags[2] { ".mip" } else { "" }
        );
        let p = graphics_pipeline(
            ctx,
            &GraphicsDesc {
                name: &name,
                vert: shaders::FULLSCREEN_VERT,
                frag: shaders::RAYCAST_FRAG,
                frag_flags: &flags,
                vert_flags: &[],
                layout: self.layout,
                color_format: OUTPUT_FORMAT,
                position_stride: None,
                blend: Blend::None,
            },
        )?;
        self.pipelines.push((flags, p));
        Ok(())
    }

    /// Records the march. `layers` must hold this frame's pre-pass result in
    /// COLOR_ATTACHMENT_OPTIMAL; it is moved to SHADER_READ_ONLY here.
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, flags: [bool; 3], layers: &Image, output: &Image) {
        let d = &ctx.device;
        let Some(&(_, pipeline)) = self.pipelines.iter().find(|(f, _)| *f == flags) else {
            return;
        };
        image_barrier(
            ctx,
            cmd,
            layers.raw,
            layers.desc.layers,
            (
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_SAMPLED_READ,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            ),
        );
        // The previous frame's readback copied from the output.
        image_barrier(
            ctx,
            cmd,
            output.raw,
            1,
            (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::NONE, vk::ImageLayout::UNDEFINED),
            (
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ),
        );
        let e = output.desc.extent;
        let attachments = [vk::RenderingAttachmentInfo::default()
            .image_view(output.view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::DONT_CARE)
            .store_op(vk::AttachmentStoreOp::STORE)];
        let info = vk::RenderingInfo::default()
            .render_area(vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: vk::Extent2D { width: e.width, height: e.height },
            })
            .layer_count(1)
            .color_attachments(&attachments);
        unsafe {
            d.cmd_begin_rendering(cmd, &info);
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            set_viewport(ctx, cmd, e.width, e.height);
            d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, self.layout, 0, &[self.set], &[]);
            d.cmd_draw(cmd, 3, 1, 0, 0);
            d.cmd_end_rendering(cmd);
        }
    }

    pub fn destroy(self, ctx: &Context) {
        let d = &ctx.device;
        unsafe {
            for (_, p) in self.pipelines {
                d.destroy_pipeline(p, None);
            }
            d.destroy_sampler(self.linear, None);
            d.destroy_sampler(self.nearest, None);
            d.destroy_descriptor_pool(self.pool, None);
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
