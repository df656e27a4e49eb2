//! The headless renderer: owns the GPU resources of one scene (volume
//! texture, LUT, proxy mesh, interval layers, output, readback) and records
//! a frame as pre-pass → raycast → readback, with a timestamp around each.

use std::path::Path;
use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::pipeline::image_barrier;
use crate::gpu::{check, Buffer, Context, GpuError, Image, ImageDesc, PassTime, Timestamps};
use crate::scene::{Camera, Projection, Quality, TransferFunction};
use crate::volume::Volume;

use super::frame::{frame_uniforms, prepass_push, raycast_flags, FrameUniforms};
use super::prepass::{MeshBuffers, PrePass, PrepassIo, LAYER_FORMAT};
use super::raycast::{RaycastInputs, RaycastPass, OUTPUT_FORMAT};
use super::textures::{create_lut, upload_volume, write_lut, VolumeTexture};

/// One rendered frame, read back to the host.
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Premultiplied RGBA, row 0 at the top.
    pub pixels: Vec<[f32; 4]>,
    /// GPU time of each pass.
    pub times: Vec<PassTime>,
    /// Wall-clock time from recording to readback, in milliseconds.
    pub cpu_ms: f64,
}

impl Frame {
    /// Pixels with a NaN or infinite channel (must be 0).
    pub fn nonfinite_count(&self) -> usize {
        self.pixels.iter().filter(|p| p.iter().any(|c| !c.is_finite())).count()
    }

    pub fn time(&self, pass: &str) -> Option<f64> {
        self.times.iter().find(|t| t.pass == pass).map(|t| t.ms)
    }

    /// 8-bit RGB over a black background.
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .flat_map(|p| {
                let c = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                [c(p[0]), c(p[1]), c(p[2])]
            })
            .collect()
    }

    /// Writes an 8-bit RGB PNG, atomically (temporary file, then rename).
    pub fn write_png(&self, path: &Path) -> std::io::Result<()> {
        write_png_rgb8(path, self.width, self.height, &self.to_rgb8())
    }
}

/// Writes an RGB PNG through a temporary file renamed into place, so a
/// failure never leaves a half-written image.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("png.tmp");
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(rgb).map_err(std::io::Error::other)?;
        w.finish().map_err(std::io::Error::other)?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn decode_rgba32f(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(16)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8), f(12)]
        })
        .collect()
}

pub struct Renderer {
    /// The volume's geometry (dims, affine); its voxels live on the GPU only.
    geometry: Volume,
    volume: VolumeTexture,
    lut: Image,
    tf: TransferFunction,
    proxy: MeshBuffers,
    layers: Image,
    layer_view: vk::ImageView,
    output: Image,
    readback: Buffer,
    uniforms: Buffer,
    prepass: PrePass,
    raycast: RaycastPass,
    timestamps: Timestamps,
    width: u32,
    height: u32,
}

/// Frees what was built so far when a later step of `Renderer::new` fails.
struct Partial<'a> {
    ctx: &'a Context,
    images: Vec<Image>,
    buffers: Vec<Buffer>,
}

impl Drop for Partial<'_> {
    fn drop(&mut self) {
        for i in self.images.drain(..) {
            i.destroy(self.ctx);
        }
        for b in self.buffers.drain(..) {
            b.destroy(self.ctx);
        }
    }
}

impl Renderer {
    /// `positions` are the proxy mesh's vertices in the volume's index space.
    pub fn new(
        ctx: &Context,
        volume: &Volume,
        tf: &TransferFunction,
        positions: &[[f32; 3]],
        indices: &[u32],
        width: u32,
        height: u32,
    ) -> Result<Self, GpuError> {
        let max2d = ctx.caps.max_image_dimension_2d;
        if width == 0 || height == 0 || width > max2d || height > max2d {
            return Err(GpuError::Limit(format!(
                "image size {width}×{height} is outside 1..={max2d} pixels per side on {}",
                ctx.caps.device_name
            )));
        }
        let mut partial = Partial { ctx, images: Vec::new(), buffers: Vec::new() };
        let vt = upload_volume(ctx, volume, "volume.0")?;
        partial.images.push(vt.image);
        partial.images.push(create_lut(ctx, tf, "lut.0")?);
        let proxy = MeshBuffers::new(ctx, "proxy.0", positions, indices)?;
        partial.buffers.push(proxy.vertices);
        partial.buffers.push(proxy.indices);
        let extent = vk::Extent3D { width, height, depth: 1 };
        partial.images.push(Image::new(
            ctx,
            "raycast.layers",
            ImageDesc {
                kind: vk::ImageType::TYPE_2D,
                view: vk::ImageViewType::TYPE_2D_ARRAY,
                extent,
                layers: 1,
                format: LAYER_FORMAT,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT
                    | vk::ImageUsageFlags::SAMPLED
                    | vk::ImageUsageFlags::TRANSFER_SRC,
            },
        )?);
        partial.images.push(Image::new(
            ctx,
            "raycast.output",
            ImageDesc {
                kind: vk::ImageType::TYPE_2D,
                view: vk::ImageViewType::TYPE_2D,
                extent,
                layers: 1,
                format: OUTPUT_FORMAT,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            },
        )?);
        partial.buffers.push(Buffer::new(
            ctx,
            "readback",
            width as u64 * height as u64 * 16,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?);
        partial.buffers.push(Buffer::new(
            ctx,
            "frame.uniforms",
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?);
        let prepass = PrePass::new(ctx)?;
        let raycast = match RaycastPass::new(ctx) {
            Ok(r) => r,
            Err(e) => {
                prepass.destroy(ctx);
                return Err(e);
            }
        };
        let timestamps = Timestamps::new(ctx, "frame.timestamps", 4);
        let timestamps = match timestamps {
            Ok(t) => t,
            Err(e) => {
                prepass.destroy(ctx);
                raycast.destroy(ctx);
                return Err(e);
            }
        };
        let mut buffers = std::mem::take(&mut partial.buffers).into_iter();
        let mut images = std::mem::take(&mut partial.images).into_iter();
        let (vol_img, lut, layers, output) = (
            images.next().expect("pushed above"),
            images.next().expect("pushed above"),
            images.next().expect("pushed above"),
            images.next().expect("pushed above"),
        );
        let (pv, pi, readback, uniforms) = (
            buffers.next().expect("pushed above"),
            buffers.next().expect("pushed above"),
            buffers.next().expect("pushed above"),
            buffers.next().expect("pushed above"),
        );
        let vinfo = vk::ImageViewCreateInfo::default()
            .image(layers.raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(LAYER_FORMAT)
            .subresource_range(Image::full_range(1));
        let layer_view = check("vkCreateImageView", unsafe { ctx.device.create_image_view(&vinfo, None) });
        let mut r = Renderer {
            geometry: volume.clone_geometry(),
            volume: VolumeTexture { image: vol_img, map: vt.map },
            lut,
            tf: tf.clone(),
            proxy: MeshBuffers { vertices: pv, indices: pi, index_count: proxy.index_count },
            layers,
            layer_view: vk::ImageView::null(),
            output,
            readback,
            uniforms,
            prepass,
            raycast,
            timestamps,
            width,
            height,
        };
        match layer_view {
            Ok(v) => {
                ctx.name(v, "raycast.layers.0");
                r.layer_view = v;
            }
            Err(e) => {
                r.destroy(ctx);
                return Err(e);
            }
        }
        r.raycast.bind(
            ctx,
            &RaycastInputs { uniforms: &r.uniforms, volume: &r.volume.image, lut: &r.lut, layers: &r.layers },
        );
        // The layers are sampled before the first pre-pass could have run if
        // nothing is recorded; give them a defined layout now.
        Ok(r)
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Changes the transfer function without rebuilding any pipeline.
    pub fn set_transfer_function(&mut self, ctx: &Context, tf: &TransferFunction) -> Result<(), GpuError> {
        write_lut(ctx, &self.lut, tf, "lut.0")?;
        self.tf = tf.clone();
        Ok(())
    }

    pub fn render(&mut self, ctx: &Context, camera: &Camera, quality: &Quality) -> Result<Frame, GpuError> {
        let start = Instant::now();
        let ortho = matches!(camera.projection, Projection::Orthographic { .. });
        let flags = raycast_flags(camera, quality);
        let reflected = glam::DMat3::from_mat4(self.geometry.index_to_patient).determinant() < 0.0;
        self.prepass.prepare(ctx, ortho, reflected)?;
        self.raycast.prepare(ctx, flags)?;
        let u = frame_uniforms(&self.geometry, self.volume.map, &self.tf, camera, quality, self.width, self.height);
        self.uniforms.write(0, u.as_bytes())?;
        let push = prepass_push(&self.geometry, camera, self.width, self.height);
        let (w, h) = (self.width, self.height);
        let this = &mut *self;
        ctx.submit_and_wait("frame", |cmd| {
            this.timestamps.reset(ctx, cmd);
            this.timestamps.begin(ctx, cmd, "prepass");
            this.prepass.record(
                ctx,
                cmd,
                &PrepassIo {
                    mesh: &this.proxy,
                    push,
                    orthographic: ortho,
                    reflected,
                    layers: &this.layers,
                    layer: 0,
                    layer_view: this.layer_view,
                },
            );
            this.timestamps.end(ctx, cmd);
            this.timestamps.begin(ctx, cmd, "raycast");
            this.raycast.record(ctx, cmd, flags, &this.layers, &this.output);
            this.timestamps.end(ctx, cmd);
            this.timestamps.begin(ctx, cmd, "readback");
            image_barrier(
                ctx,
                cmd,
                this.output.raw,
                1,
                (
                    vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                    vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                    vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                ),
                (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ, vk::ImageLayout::TRANSFER_SRC_OPTIMAL),
            );
            let region = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
                )
                .image_extent(vk::Extent3D { width: w, height: h, depth: 1 });
            unsafe {
                ctx.device.cmd_copy_image_to_buffer(
                    cmd,
                    this.output.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    this.readback.raw,
                    &[region],
                )
            };
            let bb = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::COPY)
                .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                .dst_access_mask(vk::AccessFlags2::HOST_READ)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .buffer(this.readback.raw)
                .size(vk::WHOLE_SIZE)];
            unsafe {
                ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().buffer_memory_barriers(&bb))
            };
            this.timestamps.end(ctx, cmd);
        })?;
        let times = self.timestamps.read(ctx)?;
        let bytes = self.readback.mapped().ok_or_else(|| GpuError::Unsupported("readback is not mapped".into()))?;
        let pixels = decode_rgba32f(bytes);
        Ok(Frame { width: w, height: h, pixels, times, cpu_ms: start.elapsed().as_secs_f64() * 1e3 })
    }

    /// The interval layer of the last frame (R nearest front face, G nearest
    /// back face, A farthest; 3e38 / -3e38 where nothing was drawn), for
    /// tests and diagnostics.
    pub fn read_intervals(&self, ctx: &Context) -> Result<Vec<[f32; 4]>, GpuError> {
        let (w, h) = (self.width, self.height);
        let buf = Buffer::new(
            ctx,
            "raycast.layers.readback",
            w as u64 * h as u64 * 16,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let layers = &self.layers;
        let result = ctx.submit_and_wait("read_intervals", |cmd| {
            image_barrier(
                ctx,
                cmd,
                layers.raw,
                1,
                (
                    vk::PipelineStageFlags2::FRAGMENT_SHADER,
                    vk::AccessFlags2::SHADER_SAMPLED_READ,
                    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                ),
                (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_READ, vk::ImageLayout::TRANSFER_SRC_OPTIMAL),
            );
            let region = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
                )
                .image_extent(vk::Extent3D { width: w, height: h, depth: 1 });
            unsafe {
                ctx.device.cmd_copy_image_to_buffer(
                    cmd,
                    layers.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    buf.raw,
                    &[region],
                )
            };
            let bb = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::COPY)
                .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                .dst_access_mask(vk::AccessFlags2::HOST_READ)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .buffer(buf.raw)
                .size(vk::WHOLE_SIZE)];
            unsafe {
                ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().buffer_memory_barriers(&bb))
            };
        });
        let pixels = result.and_then(|_| {
            buf.mapped().map(decode_rgba32f).ok_or_else(|| GpuError::Unsupported("readback is not mapped".into()))
        });
        buf.destroy(ctx);
        pixels
    }

    pub fn destroy(self, ctx: &Context) {
        unsafe {
            let _ = ctx.device.device_wait_idle();
            if self.layer_view != vk::ImageView::null() {
                ctx.device.destroy_image_view(self.layer_view, None);
            }
        }
        self.prepass.destroy(ctx);
        self.raycast.destroy(ctx);
        self.timestamps.destroy(ctx);
        self.volume.image.destroy(ctx);
        self.lut.destroy(ctx);
        self.proxy.destroy(ctx);
        self.layers.destroy(ctx);
        self.output.destroy(ctx);
        self.readback.destroy(ctx);
        self.uniforms.destroy(ctx);
    }
}
