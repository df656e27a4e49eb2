//! Pass 3, the edit pass (glsl/brush.comp): the lens as a brush on a
//! selection's deformable mesh. Every vertex inside the lens moves along
//! its view ray to the lens's back face; the old positions of the moved
//! vertices come back for the undo log.
//!
//! Reads: the brush uniforms, the lens's interval layer (depth test) or its
//! shape (analytic test). Writes: the deformable positions (then read as
//! vertex input by the pre-pass and by the host) and the undo entries.

use ash::vk;
use glam::DMat4;
use gpu_allocator::MemoryLocation;

pub use crate::edit::InsideTest;
use crate::gpu::compute::ComputeKit;
use crate::gpu::pipeline::memory_barrier;
use crate::gpu::{Buffer, Context, Destroy, GpuError, Guard, Image, ImageState, PassImages, Timestamps};
use crate::scene::{Camera, Lens, Projection, Shape};

use super::shaders;
use super::uniforms::{shape_uniform, view_from_patient};
use crate::codes::{ShapeKind, BRUSH_GROUP, BRUSH_PER_INVOCATION};

/// std140 layout of `Brush` in glsl/brush.comp (checked by
/// render/block_layouts.rs).
#[repr(C)]
#[derive(Clone, Copy, Default)]
pub(super) struct BrushUniforms {
    pub(super) mesh_to_view: [[f32; 4]; 4],
    pub(super) view_to_mesh: [[f32; 4]; 4],
    pub(super) view_to_local: [[f32; 4]; 4],
    pub(super) local_to_view: [[f32; 4]; 4],
    pub(super) shape: [f32; 4],
    pub(super) extent: [f32; 4],
    pub(super) counts: [u32; 4],
    pub(super) layer: [f32; 4],
    pub(super) bound: [f32; 4],
}

/// Pipelines: 2 projections × (the depth test, or the analytic test on one
/// of 5 shapes, slots 1..=5), with slot 0 of the shapes unused by the
/// analytic test.
const PIPELINES: usize = 24;

/// One brush application.
pub struct BrushIo<'a> {
    pub positions: &'a Buffer,
    pub vertex_count: u32,
    pub mesh_to_patient: DMat4,
    pub lens: &'a Lens,
    pub camera: &'a Camera,
    pub test: InsideTest,
    pub layers: &'a Image,
    pub lens_layer: u32,
}

impl BrushIo<'_> {
    /// The images the brush uses: the depth test samples the lens's layer.
    pub fn images(&self) -> PassImages<'_> {
        PassImages::new("brush").read(self.layers, ImageState::COMPUTE_SAMPLED)
    }
}

pub struct BrushPass {
    /// Binding 0 the uniforms, 1 the positions, 2 the undo entries, 3 the
    /// lens's layers, 4 the planes.
    kit: ComputeKit,
    /// Indexed by [`BrushPass::slot`], built on first use.
    pipelines: [vk::Pipeline; PIPELINES],
    uniforms: Buffer,
    undo: Option<Buffer>,
    planes: Option<Buffer>,
    timestamps: Timestamps,
    /// GPU time of the last application, in milliseconds.
    pub last_ms: Option<f64>,
}

impl BrushPass {
    pub fn new(ctx: &Context) -> Result<Self, GpuError> {
        let uniforms = Guard::new(
            ctx,
            Buffer::new(
                ctx,
                "brush.uniforms",
                std::mem::size_of::<BrushUniforms>() as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )?,
        );
        let timestamps = Guard::new(ctx, Timestamps::new(ctx, "brush.timestamps", 1)?);
        let storage = vk::DescriptorType::STORAGE_BUFFER;
        let bindings =
            [vk::DescriptorType::UNIFORM_BUFFER, storage, storage, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, storage];
        let kit = ComputeKit::new(ctx, "brush", &bindings, 0, "brush.comp", shaders::BRUSH_COMP)?;
        Ok(BrushPass {
            kit,
            pipelines: [vk::Pipeline::null(); PIPELINES],
            uniforms: uniforms.done(),
            undo: None,
            planes: None,
            timestamps: timestamps.done(),
            last_ms: None,
        })
    }

    /// Pipeline slot: projection, inside test and (analytic test) shape.
    fn slot(ortho: bool, test: InsideTest, shape: ShapeKind) -> usize {
        let shape = if test == InsideTest::Depth { 0 } else { shape.code() as usize };
        ortho as usize + 2 * (test == InsideTest::Depth) as usize + 4 * shape
    }

    /// The pipeline for one projection, inside test and lens shape, built
    /// on first use: the shape is a specialization constant, so no branch
    /// depends on a uniform alone.
    fn pipeline(
        &mut self,
        ctx: &Context,
        ortho: bool,
        test: InsideTest,
        shape: ShapeKind,
    ) -> Result<vk::Pipeline, GpuError> {
        let slot = Self::slot(ortho, test, shape);
        if self.pipelines[slot] != vk::Pipeline::null() {
            return Ok(self.pipelines[slot]);
        }
        let depth = test == InsideTest::Depth;
        let data: [u32; 3] = [ortho as u32, depth as u32, if depth { ShapeKind::None.code() } else { shape.code() }];
        let shape_name = if depth { "any".to_string() } else { format!("{shape:?}").to_lowercase() };
        let name = format!(
            "brush.{}.{}.{shape_name}",
            ["perspective", "ortho"][ortho as usize],
            ["analytic", "depth"][depth as usize]
        );
        let p = self.kit.pipeline(ctx, &data, &name)?;
        self.pipelines[slot] = p;
        Ok(p)
    }

    /// Applies the brush once and returns the moved vertices' old positions.
    pub fn apply(&mut self, ctx: &Context, io: &BrushIo) -> Result<Vec<(u32, [f32; 3])>, GpuError> {
        let n = io.vertex_count as u64;
        let undo_size = 16 + 16 * n.max(1);
        if self.undo.as_ref().map(|b| b.size < undo_size).unwrap_or(true) {
            if let Some(b) = self.undo.take() {
                b.destroy(ctx);
            }
            let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
            self.undo = Some(Buffer::new(ctx, "brush.undo", undo_size, usage, MemoryLocation::GpuToCpu)?);
        }
        let planes: Vec<[f32; 4]> = match &io.lens.shape {
            Shape::Convex { planes, .. } => {
                planes.iter().map(|(n, d)| [n.x as f32, n.y as f32, n.z as f32, *d as f32]).collect()
            }
            _ => vec![[0.0; 4]],
        };
        let plane_bytes: Vec<u8> = planes.iter().flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes())).collect();
        if let Some(b) = self.planes.take() {
            b.destroy(ctx);
        }
        self.planes = Some(Buffer::with_data(ctx, "brush.planes", &plane_bytes, vk::BufferUsageFlags::STORAGE_BUFFER)?);
        let view = view_from_patient(io.camera);
        let mesh_to_view = view * io.mesh_to_patient;
        let local_to_view = view * io.lens.to_patient();
        // The lens's bounding sphere, a little larger so that rounding in
        // f32 never rejects a vertex the exact tests would take.
        let centre = local_to_view.transform_point3(glam::DVec3::ZERO);
        // (A convex mesh keeps only its planes: no bound, no early reject.)
        let radius = match &io.lens.shape {
            Shape::Convex { .. } => f64::INFINITY,
            s => s.bounding_radius(),
        };
        let bound = if radius.is_finite() { (radius * (1.0 + 1e-4) + 1e-3).powi(2) } else { f64::MAX };
        let (hx, hy) = io.camera.half_extents(io.layers.desc.extent.width, io.layers.desc.extent.height);
        let m = |x: DMat4| x.as_mat4().to_cols_array_2d();
        let (kind, shape) = shape_uniform(&io.lens.shape);
        let u = BrushUniforms {
            mesh_to_view: m(mesh_to_view),
            view_to_mesh: m(mesh_to_view.inverse()),
            view_to_local: m(local_to_view.inverse()),
            local_to_view: m(local_to_view),
            shape,
            extent: [hx as f32, hy as f32, io.layers.desc.extent.width as f32, io.layers.desc.extent.height as f32],
            counts: [io.vertex_count, io.vertex_count, 0, 0],
            layer: [io.lens_layer as f32, 0.0, 0.0, 0.0],
            bound: [centre.x as f32, centre.y as f32, centre.z as f32, bound as f32],
        };
        // SAFETY: plain 4-byte scalars, repr(C), no padding.
        let ub = unsafe {
            std::slice::from_raw_parts(&u as *const BrushUniforms as *const u8, std::mem::size_of::<BrushUniforms>())
        };
        self.uniforms.write(0, ub)?;
        let ortho = matches!(io.camera.projection, Projection::Orthographic { .. });
        let pipeline = self.pipeline(ctx, ortho, io.test, kind)?;
        let undo = self.undo.as_mut().expect("created above");
        undo.write(0, &[0u8; 16])?;
        let planes_buf = self.planes.as_ref().expect("created above");
        let ubo = [vk::DescriptorBufferInfo::default().buffer(self.uniforms.raw).range(vk::WHOLE_SIZE)];
        let pos = [vk::DescriptorBufferInfo::default().buffer(io.positions.raw).range(vk::WHOLE_SIZE)];
        let und = [vk::DescriptorBufferInfo::default().buffer(undo.raw).range(vk::WHOLE_SIZE)];
        let pla = [vk::DescriptorBufferInfo::default().buffer(planes_buf.raw).range(vk::WHOLE_SIZE)];
        let img = [vk::DescriptorImageInfo::default()
            .image_view(io.layers.view)
            .sampler(self.kit.sampler)
            .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
        let w = |b: u32| vk::WriteDescriptorSet::default().dst_set(self.kit.set).dst_binding(b).descriptor_count(1);
        let storage = vk::DescriptorType::STORAGE_BUFFER;
        let writes = [
            w(0).descriptor_type(vk::DescriptorType::UNIFORM_BUFFER).buffer_info(&ubo),
            w(1).descriptor_type(storage).buffer_info(&pos),
            w(2).descriptor_type(storage).buffer_info(&und),
            w(3).descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&img),
            w(4).descriptor_type(storage).buffer_info(&pla),
        ];
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        let (set, layout, undo_raw) = (self.kit.set, self.kit.layout, undo.raw);
        let timestamps = &self.timestamps;
        let images = io.images();
        ctx.submit_tracked("brush", &[io.layers], |cmd| {
            let d = &ctx.device;
            timestamps.reset(ctx, cmd);
            timestamps.begin(ctx, cmd, "edit");
            images.require(ctx, cmd);
            images.check_sampled(&[(io.layers.raw, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]);
            let barrier = |src, dst| memory_barrier(ctx, cmd, src, dst);
            // The last frame's pre-pass read the positions as vertices.
            barrier(
                (vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT, vk::AccessFlags2::NONE),
                (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
            );
            unsafe {
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
                d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, layout, 0, &[set], &[]);
                d.cmd_dispatch(cmd, io.vertex_count.div_ceil(BRUSH_GROUP * BRUSH_PER_INVOCATION).max(1), 1, 1);
            }
            // Later frames draw the moved vertices; the host reads both buffers.
            barrier(
                (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE),
                (
                    vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT | vk::PipelineStageFlags2::HOST,
                    vk::AccessFlags2::VERTEX_ATTRIBUTE_READ | vk::AccessFlags2::HOST_READ,
                ),
            );
            timestamps.end(ctx, cmd);
        })?;
        self.last_ms = self.timestamps.read(ctx)?.first().map(|t| t.ms);
        let bytes = self.undo.as_ref().and_then(|b| b.mapped()).unwrap_or(&[]);
        let _ = undo_raw;
        let count = bytes.get(0..4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).unwrap_or(0) as usize;
        let count = count.min(io.vertex_count as usize);
        let f = |c: &[u8], i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
        Ok(bytes[16..16 + 16 * count]
            .chunks_exact(16)
            .map(|c| (u32::from_le_bytes([c[0], c[1], c[2], c[3]]), [f(c, 4), f(c, 8), f(c, 12)]))
            .collect())
    }

    pub fn destroy(self, ctx: &Context) {
        let d = &ctx.device;
        unsafe {
            for p in self.pipelines {
                if p != vk::Pipeline::null() {
                    d.destroy_pipeline(p, None);
                }
            }
        }
        self.kit.destroy(ctx);
        self.uniforms.destroy(ctx);
        self.timestamps.destroy(ctx);
        if let Some(b) = self.undo {
            b.destroy(ctx);
        }
        if let Some(b) = self.planes {
            b.destroy(ctx);
        }
    }
}
