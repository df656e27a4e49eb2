//! Pass 4, the readback: the raycast's output copied into a host-visible
//! buffer and decoded into a [`Frame`], with the frame's pass times; and
//! the PNG writer for frames and other RGB images.
//!
//! Reads: the output (or any RGBA32F image, all its layers), asked for as
//! a copy source from whatever state its last user left. Writes: the
//! readback buffer, made visible to the host.

use std::path::Path;

use ash::vk;

use crate::gpu::pipeline::buffer_barrier;
use crate::gpu::{Buffer, Context, Image, ImageState, PassImages, PassTime};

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

/// Writes an RGB PNG atomically (see [`crate::files`]), so a failure never
/// leaves a half-written image.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    crate::files::write_atomic_with(path, |out| {
        let mut enc = png::Encoder::new(out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(rgb).map_err(std::io::Error::other)?;
        w.finish().map_err(std::io::Error::other)
    })
}

/// Copies every layer of `image` (from whatever state its last user left)
/// into `buffer` and makes the copy visible to the host.
pub(super) fn record_copy_to_host(ctx: &Context, cmd: vk::CommandBuffer, image: &Image, buffer: &Buffer) {
    let layers = image.desc.layers;
    PassImages::new("readback").read(image, ImageState::COPY_SOURCE).require(ctx, cmd);
    let region = vk::BufferImageCopy::default()
        .image_subresource(
            vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(layers),
        )
        .image_extent(image.desc.extent);
    unsafe {
        ctx.device.cmd_copy_image_to_buffer(
            cmd,
            image.raw,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            buffer.raw,
            &[region],
        )
    };
    buffer_barrier(
        ctx,
        cmd,
        buffer.raw,
        (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_WRITE),
        (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
    );
}

pub(super) fn decode_rgba32f(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(16)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8), f(12)]
        })
        .collect()
}
