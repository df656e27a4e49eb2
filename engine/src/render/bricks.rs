//! Empty-space skipping on the GPU side (glsl/raycast_skip.glsl): each
//! dataset's brick ranges (`volume::bricks`, built once at upload, in the
//! texel values the shader reads) and, per region, which lookup-table
//! entries are visible as a prefix count, so that the raycast tests a
//! brick against its region's transfer function in two reads. A transfer
//! function change rewrites its region's counts in the command stream,
//! as its lookup table is rewritten.
//!
//! Reads: the volumes (host copies) and the transfer functions. Writes:
//! two storage buffers the raycast binds.

use std::time::Instant;

use ash::vk;

use crate::gpu::pipeline::buffer_barrier;
use crate::gpu::{Buffer, Context, GpuError};
use crate::scene::{TransferFunction, LUT_SIZE, MAX_REGIONS};
use crate::volume::bricks::brick_ranges;
use crate::volume::{Volume, Voxels};

/// The two buffers and what building them cost.
pub(super) struct SkipBuffers {
    /// `uvec4` of each dataset's first brick, then `[min, max]` per brick.
    pub(super) bricks: Buffer,
    /// `MAX_REGIONS` × (`LUT_SIZE` + 1) prefix counts.
    pub(super) visible: Buffer,
    /// Host time of the brick ranges at upload (ms).
    pub(super) build_ms: f64,
}

/// Raw value -> the texel value the shader reads (textures.rs's formats).
fn texel_of(voxels: &Voxels) -> fn(f32) -> f32 {
    match voxels {
        Voxels::U8(_) => |x| x / 255.0,
        Voxels::U16(_) => |x| x / 65535.0,
        Voxels::I16(_) => |x| (x + 32768.0) / 65535.0,
        Voxels::F32(_) => |x| x,
    }
}

/// Per lookup-table entry i, how many entries below i are not
/// transparent (as the table holds them, in f32).
pub fn visible_before(tf: &TransferFunction) -> Vec<u32> {
    let mut out = Vec::with_capacity(LUT_SIZE + 1);
    let mut n = 0u32;
    out.push(0);
    for e in tf.bake() {
        n += (e[3] > 0.0) as u32;
        out.push(n);
    }
    out
}

fn words(v: &[u32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl SkipBuffers {
    pub(super) fn new(ctx: &Context, datasets: &[&Volume], tfs: &[&TransferFunction]) -> Result<Self, GpuError> {
        let start = Instant::now();
        let mut base = [0u32; 4];
        let mut ranges: Vec<u8> = Vec::new();
        let mut count = 0u32;
        for (d, v) in datasets.iter().enumerate().take(4) {
            base[d] = count;
            let grid = brick_ranges(v);
            let texel = texel_of(&v.voxels);
            count += grid.ranges.len() as u32;
            ranges.extend(grid.ranges.iter().flat_map(|r| [texel(r[0]), texel(r[1])]).flat_map(|x| x.to_le_bytes()));
        }
        let build_ms = start.elapsed().as_secs_f64() * 1e3;
        let mut bytes = words(&base);
        bytes.extend(ranges);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let bricks = Buffer::with_data(ctx, "raycast.bricks", &bytes, storage)?;
        let mut visible = vec![0u32; MAX_REGIONS * (LUT_SIZE + 1)];
        for (r, tf) in tfs.iter().enumerate().take(MAX_REGIONS) {
            visible[r * (LUT_SIZE + 1)..(r + 1) * (LUT_SIZE + 1)].copy_from_slice(&visible_before(tf));
        }
        let usage = storage | vk::BufferUsageFlags::TRANSFER_DST;
        let visible = match Buffer::with_data(ctx, "raycast.visible", &words(&visible), usage) {
            Ok(b) => b,
            Err(e) => {
                bricks.destroy(ctx);
                return Err(e);
            }
        };
        Ok(SkipBuffers { bricks, visible, build_ms })
    }

    /// Region `region`'s visible entries for `tf`, written in the command
    /// stream (frames already submitted keep the old ones) and waited for.
    /// Returns the host time it took (ms): the mask rebuild of a transfer
    /// function change.
    pub(super) fn set_region(&self, ctx: &Context, region: usize, tf: &TransferFunction) -> Result<f64, GpuError> {
        if region >= MAX_REGIONS {
            return Err(GpuError::Limit(format!("no region {region}")));
        }
        let start = Instant::now();
        let bytes = words(&visible_before(tf));
        let offset = (region * (LUT_SIZE + 1) * 4) as u64;
        let raw = self.visible.raw;
        ctx.submit_and_wait("raycast.visible", |cmd| {
            let s2 = vk::PipelineStageFlags2::FRAGMENT_SHADER;
            let t2 = vk::PipelineStageFlags2::ALL_TRANSFER;
            let (read, write) = (vk::AccessFlags2::SHADER_STORAGE_READ, vk::AccessFlags2::TRANSFER_WRITE);
            buffer_barrier(ctx, cmd, raw, (s2, read), (t2, write));
            // vkCmdUpdateBuffer takes at most 65536 bytes; one region's
            // counts are 16 KiB.
            unsafe { ctx.device.cmd_update_buffer(cmd, raw, offset, &bytes) };
            buffer_barrier(ctx, cmd, raw, (t2, write), (s2, read));
        })?;
        Ok(start.elapsed().as_secs_f64() * 1e3)
    }

    pub(super) fn destroy(self, ctx: &Context) {
        self.bricks.destroy(ctx);
        self.visible.destroy(ctx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::OpacityPoint;

    #[test]
    fn visible_counts_follow_the_opacity() {
        let mut tf = TransferFunction::ramp(0.0, 1.0);
        tf.opacity =
            vec![OpacityPoint { x: 0.0, a: 0.0 }, OpacityPoint { x: 0.5, a: 0.0 }, OpacityPoint { x: 1.0, a: 1.0 }];
        let v = visible_before(&tf);
        assert_eq!(v.len(), LUT_SIZE + 1);
        // Entries up to value 0.5 (index 2047.5) are transparent.
        assert_eq!(v[2048], 0);
        assert_eq!(v[LUT_SIZE], (LUT_SIZE - 2048) as u32);
    }
}
