//! Shader modules and graphics pipelines for dynamic rendering (no render
//! pass objects), with specialization constants for shader variants.

use std::io::Cursor;

use ash::vk;

use super::context::Context;
use super::error::{check, GpuError};

pub fn shader_module(ctx: &Context, name: &str, spirv: &[u8]) -> Result<vk::ShaderModule, GpuError> {
    let words = ash::util::read_spv(&mut Cursor::new(spirv))
        .map_err(|e| GpuError::Unsupported(format!("shader {name} is not valid SPIR-V: {e}")))?;
    let info = vk::ShaderModuleCreateInfo::default().code(&words);
    let m = check("vkCreateShaderModule", unsafe { ctx.device.create_shader_module(&info, None) })?;
    ctx.name(m, name);
    Ok(m)
}

/// Blending of the single colour attachment.
#[derive(Clone, Copy, Debug)]
pub enum Blend {
    None,
    /// MIN on colour, MAX on alpha: the pre-pass's nearest/farthest t.
    MinColorMaxAlpha,
}

/// What differs between Loupe's graphics pipelines.
pub struct GraphicsDesc<'a> {
    pub name: &'a str,
    pub vert: &'a [u8],
    pub frag: &'a [u8],
    /// Specialization constants of the fragment shader, by constant_id
    /// (booleans as 0 / 1: both are 32-bit in SPIR-V).
    pub frag_constants: &'a [u32],
    pub vert_constants: &'a [u32],
    pub layout: vk::PipelineLayout,
    pub color_format: vk::Format,
    /// Stride in bytes of one vec3 position stream, or None for no vertex input.
    pub position_stride: Option<u32>,
    pub blend: Blend,
    /// A stencil attachment of this format, and the draw's test on it.
    pub stencil: Option<(vk::Format, Stencil)>,
}

/// A draw's use of the stencil attachment (its front and back faces alike).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stencil {
    /// Writes `reference` where its fragments survive, and no colour.
    Mark { reference: u32 },
    /// Draws only where the stencil equals `reference`; writes nothing to it.
    Equal { reference: u32 },
}

pub fn graphics_pipeline(ctx: &Context, desc: &GraphicsDesc) -> Result<vk::Pipeline, GpuError> {
    let d = &ctx.device;
    let vert = shader_module(ctx, &format!("{}.vert", desc.name), desc.vert)?;
    let frag = match shader_module(ctx, &format!("{}.frag", desc.name), desc.frag) {
        Ok(f) => f,
        Err(e) => {
            unsafe { d.destroy_shader_module(vert, None) };
            return Err(e);
        }
    };
    let spec_data = |values: &[u32]| -> (Vec<u32>, Vec<vk::SpecializationMapEntry>) {
        let data: Vec<u32> = values.to_vec();
        let entries = (0..values.len() as u32)
            .map(|i| vk::SpecializationMapEntry::default().constant_id(i).offset(i * 4).size(4))
            .collect();
        (data, entries)
    };
    let (vdata, ventries) = spec_data(desc.vert_constants);
    let (fdata, fentries) = spec_data(desc.frag_constants);
    let vbytes: Vec<u8> = vdata.iter().flat_map(|w| w.to_ne_bytes()).collect();
    let fbytes: Vec<u8> = fdata.iter().flat_map(|w| w.to_ne_bytes()).collect();
    let vspec = vk::SpecializationInfo::default().map_entries(&ventries).data(&vbytes);
    let fspec = vk::SpecializationInfo::default().map_entries(&fentries).data(&fbytes);
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vert)
            .name(c"main")
            .specialization_info(&vspec),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(frag)
            .name(c"main")
            .specialization_info(&fspec),
    ];
    let bindings: Vec<vk::VertexInputBindingDescription> = desc
        .position_stride
        .map(|stride| vk::VertexInputBindingDescription::default().binding(0).stride(stride))
        .into_iter()
        .collect();
    let attrs: Vec<vk::VertexInputAttributeDescription> = desc
        .position_stride
        .map(|_| {
            vk::VertexInputAttributeDescription::default().location(0).binding(0).format(vk::Format::R32G32B32_SFLOAT)
        })
        .into_iter()
        .collect();
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attrs);
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample =
        vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = match desc.stencil.map(|s| s.1) {
        None => vk::PipelineDepthStencilStateCreateInfo::default(),
        Some(test) => {
            let (compare, pass, write, reference) = match test {
                Stencil::Mark { reference } => (vk::CompareOp::ALWAYS, vk::StencilOp::REPLACE, !0, reference),
                Stencil::Equal { reference } => (vk::CompareOp::EQUAL, vk::StencilOp::KEEP, 0, reference),
            };
            let face = vk::StencilOpState::default()
                .fail_op(vk::StencilOp::KEEP)
                .pass_op(pass)
                .depth_fail_op(vk::StencilOp::KEEP)
                .compare_op(compare)
                .compare_mask(!0)
                .write_mask(write)
                .reference(reference);
            vk::PipelineDepthStencilStateCreateInfo::default().stencil_test_enable(true).front(face).back(face)
        }
    };
    let writes = match desc.stencil {
        Some((_, Stencil::Mark { .. })) => vk::ColorComponentFlags::empty(),
        _ => vk::ColorComponentFlags::RGBA,
    };
    let attachment = match desc.blend {
        Blend::None => vk::PipelineColorBlendAttachmentState::default().color_write_mask(writes),
        Blend::MinColorMaxAlpha => vk::PipelineColorBlendAttachmentState::default()
            .blend_enable(true)
            .color_blend_op(vk::BlendOp::MIN)
            .alpha_blend_op(vk::BlendOp::MAX)
            .src_color_blend_factor(vk::BlendFactor::ONE)
            .dst_color_blend_factor(vk::BlendFactor::ONE)
            .src_alpha_blend_factor(vk::BlendFactor::ONE)
            .dst_alpha_blend_factor(vk::BlendFactor::ONE)
            .color_write_mask(writes),
    };
    let attachments = [attachment];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&attachments);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let formats = [desc.color_format];
    let mut rendering = vk::PipelineRenderingCreateInfo::default()
        .color_attachment_formats(&formats)
        .stencil_attachment_format(desc.stencil.map_or(vk::Format::UNDEFINED, |s| s.0));
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(desc.layout)
        .push_next(&mut rendering);
    let result = unsafe { d.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) };
    unsafe {
        d.destroy_shader_module(vert, None);
        d.destroy_shader_module(frag, None);
    }
    let pipeline = check("vkCreateGraphicsPipelines", result.map_err(|(_, e)| e))?[0];
    ctx.name(pipeline, desc.name);
    Ok(pipeline)
}

/// Sets a full-target viewport and scissor.
pub fn set_viewport(ctx: &Context, cmd: vk::CommandBuffer, width: u32, height: u32) {
    let vp =
        vk::Viewport { x: 0.0, y: 0.0, width: width as f32, height: height as f32, min_depth: 0.0, max_depth: 1.0 };
    let sc = vk::Rect2D { offset: vk::Offset2D { x: 0, y: 0 }, extent: vk::Extent2D { width, height } };
    unsafe {
        ctx.device.cmd_set_viewport(cmd, 0, &[vp]);
        ctx.device.cmd_set_scissor(cmd, 0, &[sc]);
    }
}

/// A global memory barrier: what `src` (stages, accesses) did is made
/// visible to `dst`.
pub fn memory_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let m = [vk::MemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)];
    unsafe { ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&m)) };
}

/// A barrier on all of `buffer`: what `src` (stages, accesses) did to it is
/// made visible to `dst`.
pub fn buffer_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    buffer: vk::Buffer,
    src: (vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let b = [vk::BufferMemoryBarrier2::default()
        .src_stage_mask(src.0)
        .src_access_mask(src.1)
        .dst_stage_mask(dst.0)
        .dst_access_mask(dst.1)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(buffer)
        .size(vk::WHOLE_SIZE)];
    unsafe { ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().buffer_memory_barriers(&b)) };
}

/// A layout transition with the stages and accesses on both sides.
#[allow(clippy::too_many_arguments)]
pub fn image_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    layers: u32,
    from: (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
    to: (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
) {
    image_range_barrier(ctx, cmd, image, super::resources::Image::full_range(layers), from, to);
}

/// A layout transition of `range` (an aspect other than colour: a stencil).
pub fn image_range_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    from: (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
    to: (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
) {
    let b = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(from.0)
        .src_access_mask(from.1)
        .old_layout(from.2)
        .dst_stage_mask(to.0)
        .dst_access_mask(to.1)
        .new_layout(to.2)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(range)];
    let dep = vk::DependencyInfo::default().image_memory_barriers(&b);
    unsafe { ctx.device.cmd_pipeline_barrier2(cmd, &dep) };
}
