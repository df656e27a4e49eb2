//! Pass 1, the pre-pass: rasterizes each region's mesh into its own layer
//! of the interval image, keeping per pixel the nearest front-face t (R),
//! the nearest back-face t (G) and the farthest t (A), with blending and no
//! depth test. One draw per region; the image has one layer per region.
//!
//! A selection's layer may be drawn only in part ([`PartialDraw`]): the pixels
//! of a rectangle are cleared and drawn with the triangles that cover them,
//! and the rest keeps what earlier frames drew (`edit::Footprint` decides).
//!
//! Reads: each mesh's vertex and index buffers, its push constants.
//! Writes: the layers of `layers` it draws, contents kept elsewhere (it
//! asks for them as colour attachments, from whatever state their last
//! user left; whoever samples them next asks for that); the partial
//! draws' index buffers, written in the command stream.

use ash::vk;

use crate::gpu::pipeline::{graphics_pipeline, memory_barrier, set_viewport, Blend, GraphicsDesc};
use crate::gpu::{check, Buffer, Context, Destroy, GpuError, Image, ImageState, PassImages};

use super::shaders;
use super::uniforms::PrepassPush;
use crate::codes::{PrepassRole, FAR_T};

pub const LAYER_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// A proxy mesh on the GPU.
pub struct MeshBuffers {
    pub vertices: Buffer,
    pub indices: Buffer,
    pub index_count: u32,
}

impl MeshBuffers {
    pub fn new(ctx: &Context, name: &str, positions: &[[f32; 3]], indices: &[u32]) -> Result<Self, GpuError> {
        let vb: Vec<u8> = positions.iter().flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes())).collect();
        let ib: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let vertices = Buffer::with_data(ctx, &format!("{name}.vertices"), &vb, vk::BufferUsageFlags::VERTEX_BUFFER)?;
        let indices_buf =
            match Buffer::with_data(ctx, &format!("{name}.indices"), &ib, vk::BufferUsageFlags::INDEX_BUFFER) {
                Ok(b) => b,
                Err(e) => {
                    vertices.destroy(ctx);
                    return Err(e);
                }
            };
        Ok(MeshBuffers { vertices, indices: indices_buf, index_count: indices.len() as u32 })
    }

    pub fn destroy(self, ctx: &Context) {
        self.vertices.destroy(ctx);
        self.indices.destroy(ctx);
    }
}

impl Destroy for MeshBuffers {
    fn destroy(self, ctx: &Context) {
        MeshBuffers::destroy(self, ctx);
    }
}

/// One region's draw.
pub struct PrepassDraw<'a> {
    pub mesh: &'a MeshBuffers,
    pub push: PrepassPush,
    /// The mesh-to-patient transform has a negative determinant.
    pub reflected: bool,
    /// A 2D view of this region's layer.
    pub layer_view: vk::ImageView,
    /// A region's mesh, a selection's kept mesh, or its deformed mesh
    /// (drawn into the same layer as the kept one, if that is drawn,
    /// without clearing it).
    pub role: PrepassRole,
    /// Vertex positions to draw instead of the mesh's own (a deformed mesh
    /// shares its kept mesh's indices).
    pub vertices: Option<vk::Buffer>,
    /// Only part of the layer; `None` draws all of it.
    pub partial: Option<PartialDraw<'a>>,
    /// Clear the layer and draw nothing (a region left out of the frame).
    pub empty: bool,
}

/// Clear and draw only the pixels of `rect`, with the triangles `indices`
/// (written into `buffer` at byte `offset` in the command stream, so frames
/// in flight keep theirs) instead of the whole mesh.
pub struct PartialDraw<'a> {
    pub rect: vk::Rect2D,
    pub indices: &'a [u32],
    pub buffer: vk::Buffer,
    pub offset: u64,
}

/// vkCmdUpdateBuffer writes at most this many bytes at once.
const UPDATE_LIMIT: usize = 65536;

/// Inputs and outputs of one pre-pass recording.
pub struct PrepassIo<'a> {
    pub draws: &'a [PrepassDraw<'a>],
    pub orthographic: bool,
    pub layers: &'a Image,
    /// The pixels drawn: the top-left part of each layer.
    pub area: vk::Extent2D,
    /// Whole-mesh draws clear and draw only this part of `area` (a kept
    /// view's changed pixels; the raycast reads no others this frame).
    pub bounds: Option<vk::Rect2D>,
}

impl PrepassIo<'_> {
    /// The images the pre-pass uses: it blends into the layers it draws
    /// and keeps the others.
    pub fn images(&self) -> PassImages<'_> {
        PassImages::new("prepass").write(self.layers, ImageState::COLOR_READ_WRITE)
    }
}

pub struct PrePass {
    layout: vk::PipelineLayout,
    /// Indexed by `orthographic + 2 * reflected + 4 * role`, built on first use.
    pipelines: [vk::Pipeline; 12],
}

impl PrePass {
    pub fn new(ctx: &Context) -> Result<Self, GpuError> {
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX)
            .size(std::mem::size_of::<PrepassPush>() as u32)];
        let info = vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&ranges);
        let layout = check("vkCreatePipelineLayout", unsafe { ctx.device.create_pipeline_layout(&info, None) })?;
        ctx.name(layout, "prepass.layout");
        Ok(PrePass { layout, pipelines: [vk::Pipeline::null(); 12] })
    }

    fn slot(ortho: bool, reflected: bool, role: PrepassRole) -> usize {
        ortho as usize + 2 * reflected as usize + 4 * role.code() as usize
    }

    fn pipeline(
        &mut self,
        ctx: &Context,
        ortho: bool,
        reflected: bool,
        role: PrepassRole,
    ) -> Result<vk::Pipeline, GpuError> {
        let slot = &mut self.pipelines[Self::slot(ortho, reflected, role)];
        if *slot == vk::Pipeline::null() {
            *slot = graphics_pipeline(
                ctx,
                &GraphicsDesc {
                    name: &format!(
                        "prepass.{}{}{}",
                        if ortho { "ortho" } else { "perspective" },
                        if reflected { ".reflected" } else { "" },
                        match role {
                            PrepassRole::Mesh => "",
                            PrepassRole::Kept => ".kept",
                            PrepassRole::Deformed => ".deformed",
                        }
                    ),
                    vert: shaders::PREPASS_VERT,
                    frag: shaders::PREPASS_FRAG,
                    frag_constants: &[ortho as u32, reflected as u32, role.code()],
                    vert_constants: &[],
                    layout: self.layout,
                    color_format: LAYER_FORMAT,
                    position_stride: Some(12),
                    blend: Blend::MinColorMaxAlpha,
                    stencil: None,
                },
            )?;
        }
        Ok(*slot)
    }

    /// Builds the pipeline this recording will need, before recording starts.
    pub fn prepare(
        &mut self,
        ctx: &Context,
        orthographic: bool,
        reflected: bool,
        role: PrepassRole,
    ) -> Result<(), GpuError> {
        self.pipeline(ctx, orthographic, reflected, role).map(|_| ())
    }

    pub fn record(&self, ctx: &Context, cmd: vk::CommandBuffer, io: &PrepassIo) {
        let d = &ctx.device;
        let e = io.area;
        // Whoever used the layers last, their contents stay (a partial
        // draw keeps the rest).
        io.images().require(ctx, cmd);
        self.upload_partial_indices(ctx, cmd, io.draws);
        let mut previous: Option<vk::ImageView> = None;
        for draw in io.draws {
            // A layer's first draw clears it; a later one (a selection's
            // deformed mesh after its kept one) blends into it.
            let first = previous != Some(draw.layer_view);
            previous = Some(draw.layer_view);
            if !first {
                // The deformed mesh blends into what the kept mesh just wrote.
                io.layers.require(ctx, cmd, ImageState::COLOR_READ_WRITE);
            }
            let attachments = [vk::RenderingAttachmentInfo::default()
                .image_view(draw.layer_view)
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(if first { vk::AttachmentLoadOp::CLEAR } else { vk::AttachmentLoadOp::LOAD })
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: [FAR_T, FAR_T, FAR_T, -FAR_T] } })];
            let full = vk::Rect2D {
                offset: vk::Offset2D::default(),
                extent: vk::Extent2D { width: e.width, height: e.height },
            };
            // A partial draw clears and draws only its rectangle.
            let area = draw.partial.as_ref().map_or(io.bounds.unwrap_or(full), |p| p.rect);
            if area.extent.width == 0 || area.extent.height == 0 {
                continue;
            }
            let (index_buffer, index_offset, index_count) = match &draw.partial {
                Some(p) => (p.buffer, p.offset, p.indices.len() as u32),
                None => (draw.mesh.indices.raw, 0, draw.mesh.index_count),
            };
            let index_count = if draw.empty { 0 } else { index_count };
            let info = vk::RenderingInfo::default().render_area(area).layer_count(1).color_attachments(&attachments);
            unsafe {
                d.cmd_begin_rendering(cmd, &info);
                if index_count > 0 {
                    let pipeline = self.pipelines[Self::slot(io.orthographic, draw.reflected, draw.role)];
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
                    set_viewport(ctx, cmd, e.width, e.height);
                    d.cmd_set_scissor(cmd, 0, &[area]);
                    d.cmd_push_constants(cmd, self.layout, vk::ShaderStageFlags::VERTEX, 0, draw.push.as_bytes());
                    let vertices = draw.vertices.unwrap_or(draw.mesh.vertices.raw);
                    d.cmd_bind_vertex_buffers(cmd, 0, &[vertices], &[0]);
                    d.cmd_bind_index_buffer(cmd, index_buffer, index_offset, vk::IndexType::UINT32);
                    d.cmd_draw_indexed(cmd, index_count, 1, 0, 0, 0);
                }
                d.cmd_end_rendering(cmd);
            }
        }
    }

    /// Writes the partial draws' index lists into their buffers, after the
    /// previous frame's draws read them and before this one's do.
    fn upload_partial_indices(&self, ctx: &Context, cmd: vk::CommandBuffer, draws: &[PrepassDraw]) {
        if !draws.iter().any(|d| d.partial.as_ref().is_some_and(|p| !p.indices.is_empty())) {
            return;
        }
        let d = &ctx.device;
        let barrier = |src, dst| memory_barrier(ctx, cmd, src, dst);
        let write = (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_WRITE);
        let read = (vk::PipelineStageFlags2::INDEX_INPUT, vk::AccessFlags2::INDEX_READ);
        barrier((read.0, vk::AccessFlags2::NONE), write);
        for p in draws.iter().filter_map(|d| d.partial.as_ref()) {
            let bytes: Vec<u8> = p.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
            for (k, chunk) in bytes.chunks(UPDATE_LIMIT).enumerate() {
                let at = p.offset + (k * UPDATE_LIMIT) as u64;
                unsafe { d.cmd_update_buffer(cmd, p.buffer, at, chunk) };
            }
        }
        barrier(write, read);
    }

    pub fn destroy(self, ctx: &Context) {
        unsafe {
            for p in self.pipelines {
                if p != vk::Pipeline::null() {
                    ctx.device.destroy_pipeline(p, None);
                }
            }
            ctx.device.destroy_pipeline_layout(self.layout, None);
        }
    }
}

impl Destroy for PrePass {
    fn destroy(self, ctx: &Context) {
        PrePass::destroy(self, ctx);
    }
}
