//! Pass 2, the raycast: one fragment per pixel marches its ray through the
//! interval the pre-pass found (glsl/raycast.frag; an edited frame's
//! marking draw is glsl/raycast_mark.frag).
//!
//! Reads: the frame uniforms, up to four dataset textures, the transfer
//! functions (one LUT layer per region), the interval layers
//! (sampled), and for the baselines a label volume or the convex lenses'
//! planes (for the roofline: each pixel's sample budget), and the
//! empty-space skipping buffers (render/bricks.rs), and the gradient
//! volumes (render/gradient.rs; placeholders unless built). Writes: `output`
//! (RGBA32F, premultiplied colour and opacity; the sample-count variant
//! writes its samples to R, the roofline the sums of its lookups to RGB and
//! its samples to A), as a colour attachment. [`RaycastIo::images`] names
//! the state it needs each image in; whoever reads the output asks for its
//! own. Shader
//! variants (projection, shading, MIP, region and dataset counts, method)
//! are specialization constants, so gradients cost nothing unless shading
//! is on and a one-region scene runs the one-region code. An edited
//! frame's draws are routed by a stencil (see [`Route`]): the stencil is
//! cleared, used and dropped inside the pass.

use std::cell::Cell;

use ash::vk;

use crate::gpu::pipeline::{graphics_pipeline, set_viewport, Blend, GraphicsDesc, Stencil};
use crate::gpu::{check, Buffer, Context, Destroy, GpuError, Image, ImageState, PassImages};

use super::shaders;
use super::uniforms::{FrameUniforms, LookUniforms, Route, Variant, LOOKS_OFFSET};
use crate::codes::RaycastMode;

pub const OUTPUT_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// The roofline's per-pixel sample budgets as the shader reads them from
/// the planes binding: four pixels per vec4, row-major. Counts are floats,
/// exact up to 2^24, which is also the march's own bound.
pub fn roofline_budget(counts: &[u32]) -> Vec<[f32; 4]> {
    counts.chunks(4).map(|c| std::array::from_fn(|i| c.get(i).map_or(0.0, |&n| n.min(1 << 24) as f32))).collect()
}

/// What the raycast samples; bound once, rebound only when one changes.
/// Unused dataset slots point at a 1-voxel placeholder.
pub struct RaycastInputs<'a> {
    pub uniforms: &'a Buffer,
    pub volumes: [&'a Image; 4],
    /// Each dataset's gradient volume (`Gradient::Volume`).
    pub gradients: [&'a Image; 4],
    pub luts: &'a Image,
    pub layers: &'a Image,
    pub mask: &'a Image,
    pub planes: &'a Buffer,
    pub bricks: &'a Buffer,
    pub visible: &'a Buffer,
}

impl RaycastInputs<'_> {
    /// The images the raycast samples.
    fn sampled(&self) -> impl Iterator<Item = &Image> {
        self.volumes.into_iter().chain([self.luts, self.layers, self.mask]).chain(self.gradients)
    }
}

/// One raycast recording: what it samples (as bound), the draws (each
/// piece's variant over its rectangle; the pieces tile the area), and what
/// it writes. Routed pieces need `stencil` (at least `area` large, of the
/// device's stencil format).
pub struct RaycastIo<'a> {
    pub inputs: &'a RaycastInputs<'a>,
    pub pieces: &'a [(Variant, vk::Rect2D)],
    pub output: &'a Image,
    pub stencil: Option<&'a Image>,
    /// The pixels drawn: the top-left part of `output`.
    pub area: vk::Extent2D,
    /// Keep the output's pixels that no piece draws (a kept view), and
    /// render only inside `bounds` (the pieces' bounds) when given.
    pub keep: bool,
    pub bounds: Option<vk::Rect2D>,
}

impl RaycastIo<'_> {
    fn routed(&self) -> bool {
        self.pieces.iter().any(|(v, _)| v.route != Route::All)
    }

    /// The images the raycast uses: it samples its inputs, overwrites the
    /// output (every pixel of `area`; the rest is not kept) and, routed,
    /// the stencil, which it clears, uses and drops.
    pub fn images(&self) -> PassImages<'_> {
        let mut images = PassImages::new("raycast");
        for image in self.inputs.sampled() {
            images = images.read(image, ImageState::FRAGMENT_SAMPLED);
        }
        images = if self.keep {
            images.write(self.output, ImageState::COLOR_READ_WRITE)
        } else {
            images.overwrite(self.output, ImageState::COLOR_WRITE)
        };
        match self.stencil {
            Some(s) if self.routed() => images.overwrite(s, ImageState::DEPTH_STENCIL),
            _ => images,
        }
    }
}

pub struct RaycastPass {
    set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    linear: vk::Sampler,
    nearest: vk::Sampler,
    pipelines: Vec<(Variant, vk::Pipeline)>,
    /// The images the descriptor set samples and the layout it names for
    /// each, for the debug check that a recording declares them.
    sampled: Cell<[(vk::Image, vk::ImageLayout); SAMPLED]>,
}

/// Images the descriptor set samples: four datasets, the LUTs, the layers,
/// the mask, four gradient volumes.
const SAMPLED: usize = 11;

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
        let sampled = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
        let bindings = [
            binding(0, vk::DescriptorType::STORAGE_BUFFER),
            binding(1, sampled),
            binding(2, sampled),
            binding(3, sampled),
            binding(4, sampled),
            binding(5, sampled),
            binding(6, sampled),
            binding(7, sampled),
            binding(8, vk::DescriptorType::STORAGE_BUFFER),
            binding(9, vk::DescriptorType::STORAGE_BUFFER),
            binding(10, vk::DescriptorType::STORAGE_BUFFER),
            binding(11, sampled),
            binding(12, sampled),
            binding(13, sampled),
            binding(14, sampled),
            binding(15, vk::DescriptorType::UNIFORM_BUFFER),
        ];
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
        let set_layout = check("vkCreateDescriptorSetLayout", unsafe { d.create_descriptor_set_layout(&info, None) })?;
        ctx.name(set_layout, "raycast.set_layout");
        let layouts = [set_layout];
        let linfo = vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts);
        let layout = check("vkCreatePipelineLayout", unsafe { d.create_pipeline_layout(&linfo, None) })?;
        ctx.name(layout, "raycast.layout");
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: SAMPLED as u32 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 4 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 1 },
        ];
        let pinfo = vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes);
        let pool = check("vkCreateDescriptorPool", unsafe { d.create_descriptor_pool(&pinfo, None) })?;
        ctx.name(pool, "raycast.descriptors");
        let ainfo = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        let set = check("vkAllocateDescriptorSets", unsafe { d.allocate_descriptor_sets(&ainfo) })?[0];
        ctx.name(set, "raycast.set");
        let linear = sampler(ctx, "raycast.sampler.linear", vk::Filter::LINEAR)?;
        let nearest = sampler(ctx, "raycast.sampler.nearest", vk::Filter::NEAREST)?;
        Ok(RaycastPass {
            set_layout,
            layout,
            pool,
            set,
            linear,
            nearest,
            pipelines: Vec::new(),
            sampled: Cell::new([Default::default(); SAMPLED]),
        })
    }

    /// Points the descriptor set at the inputs. Only between frames.
    pub fn bind(&self, ctx: &Context, inputs: &RaycastInputs) {
        let layout = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
        let mut sampled = inputs.sampled();
        self.sampled.set(std::array::from_fn(|_| (sampled.next().map_or(vk::Image::null(), |i| i.raw), layout)));
        let size = std::mem::size_of::<FrameUniforms>() as u64;
        let frame = [vk::DescriptorBufferInfo::default().buffer(inputs.uniforms.raw).range(size)];
        let looks = [vk::DescriptorBufferInfo::default()
            .buffer(inputs.uniforms.raw)
            .offset(LOOKS_OFFSET)
            .range(std::mem::size_of::<LookUniforms>() as u64)];
        let img = |view: vk::ImageView, sampler: vk::Sampler| {
            [vk::DescriptorImageInfo::default().image_view(view).sampler(sampler).image_layout(layout)]
        };
        let vols = inputs.volumes.map(|v| img(v.view, self.linear));
        let grads = inputs.gradients.map(|v| img(v.view, self.linear));
        let luts = img(inputs.luts.view, self.linear);
        let lay = img(inputs.layers.view, self.nearest);
        let mask = img(inputs.mask.view, self.nearest);
        let storage = |b: &Buffer| [vk::DescriptorBufferInfo::default().buffer(b.raw).range(vk::WHOLE_SIZE)];
        let (planes, bricks, visible) = (storage(inputs.planes), storage(inputs.bricks), storage(inputs.visible));
        let write = |b: u32| vk::WriteDescriptorSet::default().dst_set(self.set).dst_binding(b).descriptor_count(1);
        let sampled = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
        let writes = [
            write(0).descriptor_type(vk::DescriptorType::STORAGE_BUFFER).buffer_info(&frame),
            write(1).descriptor_type(sampled).image_info(&vols[0]),
            write(2).descriptor_type(sampled).image_info(&vols[1]),
            write(3).descriptor_type(sampled).image_info(&vols[2]),
            write(4).descriptor_type(sampled).image_info(&vols[3]),
            write(5).descriptor_type(sampled).image_info(&luts),
            write(6).descriptor_type(sampled).image_info(&lay),
            write(7).descriptor_type(sampled).image_info(&mask),
            write(8).descriptor_type(vk::DescriptorType::STORAGE_BUFFER).buffer_info(&planes),
            write(9).descriptor_type(vk::DescriptorType::STORAGE_BUFFER).buffer_info(&bricks),
            write(10).descriptor_type(vk::DescriptorType::STORAGE_BUFFER).buffer_info(&visible),
            write(11).descriptor_type(sampled).image_info(&grads[0]),
            write(12).descriptor_type(sampled).image_info(&grads[1]),
            write(13).descriptor_type(sampled).image_info(&grads[2]),
            write(14).descriptor_type(sampled).image_info(&grads[3]),
            write(15).descriptor_type(vk::DescriptorType::UNIFORM_BUFFER).buffer_info(&looks),
        ];
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
    }

    /// Builds the shader variant if needed.
    pub fn prepare(&mut self, ctx: &Context, variant: Variant) -> Result<(), GpuError> {
        if self.pipelines.iter().any(|(v, _)| *v == variant) {
            return Ok(());
        }
        let test = match variant.route {
            Route::All => None,
            Route::Mark => Some(Stencil::Mark { reference: 1 }),
            Route::Marked => Some(Stencil::Equal { reference: 1 }),
            Route::Unmarked => Some(Stencil::Equal { reference: 0 }),
        };
        let stencil = match (test, ctx.caps.stencil_format) {
            (None, _) => None,
            (Some(t), Some(f)) => Some((f, t)),
            (Some(_), None) => {
                return Err(GpuError::Unsupported(format!("{} has no stencil attachment format", ctx.caps.device_name)))
            }
        };
        let p = graphics_pipeline(
            ctx,
            &GraphicsDesc {
                name: &variant.name(),
                vert: shaders::FULLSCREEN_VERT,
                frag: if variant.mode == RaycastMode::Mark {
                    shaders::RAYCAST_MARK_FRAG
                } else {
                    shaders::RAYCAST_FRAG
                },
                frag_constants: &variant.constants(),
                vert_constants: &[],
                layout: self.layout,
                color_format: OUTPUT_FORMAT,
                position_stride: None,
                blend: Blend::None,
                stencil,
            },
        )?;
        self.pipelines.push((variant, p));
        Ok(())
    }

    /// Records the march (see [`RaycastIo`]).
    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, io: &RaycastIo) {
        let d = &ctx.device;
        let pipelines: Vec<(vk::Pipeline, vk::Rect2D)> = io
            .pieces
            .iter()
            .filter_map(|(variant, rect)| self.pipelines.iter().find(|(v, _)| v == variant).map(|&(_, p)| (p, *rect)))
            .collect();
        let routed = io.routed();
        if pipelines.len() != io.pieces.len() || (routed && io.stencil.is_none()) {
            return;
        };
        let images = io.images();
        images.require(ctx, cmd);
        images.check_sampled(&self.sampled.get());
        let stencil_attachment = io.stencil.filter(|_| routed).map(|s| {
            vk::RenderingAttachmentInfo::default()
                .image_view(s.view)
                .image_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::DONT_CARE)
                .clear_value(vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } })
        });
        let (output, e) = (io.output, io.area);
        let attachments = [vk::RenderingAttachmentInfo::default()
            .image_view(output.view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(if io.keep { vk::AttachmentLoadOp::LOAD } else { vk::AttachmentLoadOp::DONT_CARE })
            .store_op(vk::AttachmentStoreOp::STORE)];
        let full =
            vk::Rect2D { offset: vk::Offset2D::default(), extent: vk::Extent2D { width: e.width, height: e.height } };
        let area = io.bounds.unwrap_or(full);
        if area.extent.width == 0 || area.extent.height == 0 {
            return;
        }
        let mut info = vk::RenderingInfo::default().render_area(area).layer_count(1).color_attachments(&attachments);
        if let Some(s) = &stencil_attachment {
            info = info.stencil_attachment(s);
        }
        unsafe {
            d.cmd_begin_rendering(cmd, &info);
            set_viewport(ctx, cmd, e.width, e.height);
            d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, self.layout, 0, &[self.set], &[]);
            for (pipeline, rect) in pipelines {
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
                d.cmd_set_scissor(cmd, 0, &[rect]);
                d.cmd_draw(cmd, 3, 1, 0, 0);
            }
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

impl Destroy for RaycastPass {
    fn destroy(self, ctx: &Context) {
        RaycastPass::destroy(self, ctx);
    }
}
