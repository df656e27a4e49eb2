//! The gradient volume (`Gradient::Volume`, glsl/gradient.comp): per
//! dataset a shaded region reads, its central differences at the voxel
//! centres, computed on the GPU once at upload from the dataset's texture
//! and stored at 4 bytes a voxel (A2B10G10R10: 10 bits a component, scaled
//! by the dataset's largest |difference|), so a shaded sample takes one
//! trilinear fetch instead of six. Owns those images; the compute objects
//! live only while they are built.
//!
//! Reads: the dataset's texture (sampled by compute). Writes: the image
//! (copied from a slab buffer), left ready for fragment sampling.

use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::compute::ComputeKit;
use crate::gpu::pipeline::buffer_barrier;
use crate::gpu::{Buffer, Context, Destroy, GpuError, Guard, Image, ImageDesc, ImageState};

use super::shaders;

/// 10 bits for each of x, y, z; the 2 alpha bits are unused.
pub const FORMAT: vk::Format = vk::Format::A2B10G10R10_UNORM_PACK32;
/// The workgroup of glsl/gradient.comp: 8 × 8 × 1.
const GROUP: u32 = 8;
/// Voxels a slab of the code buffer holds at most (64 MiB).
const SLAB_VOXELS: u64 = 16 << 20;

/// Push constants of glsl/gradient.comp (`GradientPush`, checked by
/// render/block_layouts.rs): x the slab's first z, y its slices.
#[repr(C)]
#[derive(Clone, Copy, Default)]
pub(super) struct GradientPush {
    pub(super) slab: [i32; 4],
}

/// One dataset's gradient volume.
pub struct GradientVolume {
    pub image: Image,
    /// The largest |texel difference| (texel units, 2 voxels apart): a
    /// code c in [0, 1] decodes to (c · 1023 - 512) / 511 · scale.
    pub scale: f32,
}

impl GradientVolume {
    pub fn bytes(&self) -> u64 {
        let e = self.image.desc.extent;
        e.width as u64 * e.height as u64 * e.depth as u64 * 4
    }
}

impl Destroy for GradientVolume {
    fn destroy(self, ctx: &Context) {
        self.image.destroy(ctx);
    }
}

/// The compute objects of a build, freed when it ends.
struct Builder {
    /// Binding 0 the dataset's texture, 1 the scale, 2 the code slab.
    kit: ComputeKit,
    /// Pass 0 finds the scale, pass 1 writes the codes.
    pipelines: [vk::Pipeline; 2],
}

impl Destroy for Builder {
    fn destroy(self, ctx: &Context) {
        // Destroying a null handle does nothing: a part-built builder frees what exists.
        for p in self.pipelines {
            unsafe { ctx.device.destroy_pipeline(p, None) };
        }
        self.kit.destroy(ctx);
    }
}

impl Builder {
    fn new(ctx: &Context) -> Result<Guard<'_, Builder>, GpuError> {
        let storage = vk::DescriptorType::STORAGE_BUFFER;
        let bindings = [vk::DescriptorType::COMBINED_IMAGE_SAMPLER, storage, storage];
        let push = std::mem::size_of::<GradientPush>() as u32;
        let kit = ComputeKit::new(ctx, "gradient", &bindings, push, "gradient.comp", shaders::GRADIENT_COMP)?;
        let mut b = Guard::new(ctx, Builder { kit, pipelines: [vk::Pipeline::null(); 2] });
        for (pass, name) in ["gradient.scale", "gradient.codes"].into_iter().enumerate() {
            let p = b.kit.pipeline(ctx, &[pass as u32], name)?;
            b.pipelines[pass] = p;
        }
        Ok(b)
    }

    /// Builds the gradient volume of the dataset whose texture is `volume`.
    fn build(&self, ctx: &Context, volume: &Image, name: &str) -> Result<GradientVolume, GpuError> {
        let e = volume.desc.extent;
        let image = Guard::new(
            ctx,
            Image::new(
                ctx,
                name,
                ImageDesc {
                    kind: vk::ImageType::TYPE_3D,
                    view: vk::ImageViewType::TYPE_3D,
                    extent: e,
                    layers: 1,
                    format: FORMAT,
                    usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
                },
            )?,
        );
        let slice = e.width as u64 * e.height as u64;
        let slices = (SLAB_VOXELS / slice.max(1)).clamp(1, e.depth as u64) as u32;
        let scale = Guard::new(
            ctx,
            Buffer::new(
                ctx,
                &format!("{name}.scale"),
                4,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
        );
        let codes = Guard::new(
            ctx,
            Buffer::new(
                ctx,
                &format!("{name}.slab"),
                slice * slices as u64 * 4,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::GpuOnly,
            )?,
        );
        let img = [vk::DescriptorImageInfo::default()
            .image_view(volume.view)
            .sampler(self.kit.sampler)
            .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
        let buf = |b: &Buffer| [vk::DescriptorBufferInfo::default().buffer(b.raw).range(vk::WHOLE_SIZE)];
        let (sb, cb) = (buf(&scale), buf(&codes));
        let w = |i: u32| vk::WriteDescriptorSet::default().dst_set(self.kit.set).dst_binding(i).descriptor_count(1);
        let storage = vk::DescriptorType::STORAGE_BUFFER;
        let writes = [
            w(0).descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&img),
            w(1).descriptor_type(storage).buffer_info(&sb),
            w(2).descriptor_type(storage).buffer_info(&cb),
        ];
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        let target: &Image = &image;
        ctx.submit_tracked(name, &[volume, target], |cmd| {
            let d = &ctx.device;
            let compute = vk::PipelineStageFlags2::COMPUTE_SHADER;
            let copy = vk::PipelineStageFlags2::COPY;
            volume.require(ctx, cmd, ImageState::COMPUTE_SAMPLED);
            target.require_discarding(ctx, cmd, ImageState::COPY_DESTINATION);
            unsafe {
                d.cmd_fill_buffer(cmd, scale.raw, 0, vk::WHOLE_SIZE, 0);
            }
            let rw = vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE;
            buffer_barrier(ctx, cmd, scale.raw, (copy, vk::AccessFlags2::TRANSFER_WRITE), (compute, rw));
            let groups = |n: u32| n.div_ceil(GROUP);
            unsafe {
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    self.kit.layout,
                    0,
                    &[self.kit.set],
                    &[],
                );
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.pipelines[0]);
                d.cmd_dispatch(cmd, groups(e.width), groups(e.height), e.depth);
            }
            buffer_barrier(
                ctx,
                cmd,
                scale.raw,
                (compute, vk::AccessFlags2::SHADER_STORAGE_WRITE),
                (
                    compute | vk::PipelineStageFlags2::HOST,
                    vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::HOST_READ,
                ),
            );
            unsafe { d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.pipelines[1]) };
            let mut z = 0;
            while z < e.depth {
                let n = slices.min(e.depth - z);
                if z > 0 {
                    // The last slab's copy read the buffer this dispatch overwrites.
                    buffer_barrier(
                        ctx,
                        cmd,
                        codes.raw,
                        (copy, vk::AccessFlags2::TRANSFER_READ),
                        (compute, vk::AccessFlags2::SHADER_STORAGE_WRITE),
                    );
                }
                let push = GradientPush { slab: [z as i32, n as i32, 0, 0] };
                let push: Vec<u8> = push.slab.iter().flat_map(|v| v.to_ne_bytes()).collect();
                unsafe {
                    d.cmd_push_constants(cmd, self.kit.layout, vk::ShaderStageFlags::COMPUTE, 0, &push);
                    d.cmd_dispatch(cmd, groups(e.width), groups(e.height), n);
                }
                buffer_barrier(
                    ctx,
                    cmd,
                    codes.raw,
                    (compute, vk::AccessFlags2::SHADER_STORAGE_WRITE),
                    (copy, vk::AccessFlags2::TRANSFER_READ),
                );
                let region = vk::BufferImageCopy::default()
                    .image_subresource(
                        vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
                    )
                    .image_offset(vk::Offset3D { x: 0, y: 0, z: z as i32 })
                    .image_extent(vk::Extent3D { width: e.width, height: e.height, depth: n });
                unsafe {
                    d.cmd_copy_buffer_to_image(
                        cmd,
                        codes.raw,
                        target.raw,
                        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                        &[region],
                    )
                };
                z += n;
            }
            target.require(ctx, cmd, ImageState::FRAGMENT_SAMPLED);
            volume.require(ctx, cmd, ImageState::FRAGMENT_SAMPLED);
        })?;
        let bits = scale.mapped().and_then(|b| b.get(0..4)).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        let scale_value =
            f32::from_bits(bits.ok_or_else(|| GpuError::Unsupported(format!("{name}.scale is not mapped")))?);
        codes.done().destroy(ctx);
        scale.done().destroy(ctx);
        Ok(GradientVolume { image: image.done(), scale: scale_value })
    }
}

/// The gradient volumes of the datasets whose textures are `volumes`
/// (`None`: not needed), named `gradient.{i}`, and the wall time (ms) of
/// building them: pipelines, dispatches, copies and the waits.
pub fn build_all(ctx: &Context, volumes: &[Option<&Image>]) -> Result<(Vec<Option<GradientVolume>>, f64), GpuError> {
    let start = Instant::now();
    let builder = Builder::new(ctx)?;
    let mut out = Guard::new(ctx, Vec::new());
    for (i, v) in volumes.iter().enumerate() {
        let g = match v {
            Some(v) => Some(builder.build(ctx, v, &format!("gradient.{i}"))?),
            None => None,
        };
        out.push(g);
    }
    builder.done().destroy(ctx);
    Ok((out.done(), start.elapsed().as_secs_f64() * 1e3))
}
