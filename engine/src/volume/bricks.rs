//! The empty-space skipping grid: the volume cut into bricks of
//! `BRICK_SIZE`³ voxels, each holding the range of raw voxel values that a
//! trilinear sample anywhere inside it can mix. A sample at index-space
//! position q reads the voxels floor(q) and floor(q) + 1 on each axis, and
//! a brick's samples lie within half a voxel of its own voxels, so each
//! range spans the brick's voxels and one more on every side (an apron),
//! clamped at the volume's edges as the texture's CLAMP_TO_EDGE is.
//! Plain data: no GPU code. The raycast turns a range into visible or not
//! with each region's transfer function (render/bricks.rs).

use super::model::{Volume, Voxels};
pub use crate::codes::BRICK_SIZE;

/// One volume's bricks, x fastest: each `[min, max]` of raw values.
#[derive(Clone, Debug, PartialEq)]
pub struct BrickGrid {
    pub dims: [u32; 3],
    pub ranges: Vec<[f32; 2]>,
}

/// Bricks of `BRICK_SIZE` voxels along each axis of `dims`.
pub fn brick_dims(dims: [u32; 3]) -> [u32; 3] {
    dims.map(|d| d.div_ceil(BRICK_SIZE).max(1))
}

/// The grid of a volume, in raw voxel values (before slope and intercept).
/// Separable: one min/max pass per axis, each over a brick and its apron,
/// so it costs a few reads per voxel.
pub fn brick_ranges(volume: &Volume) -> BrickGrid {
    let dims = volume.dims;
    let n = dims.map(|d| d as usize);
    let b = brick_dims(dims).map(|d| d as usize);
    let total = n[0] * n[1] * n[2];
    if total == 0 || volume.voxels.len() != total {
        return BrickGrid { dims: b.map(|d| d as u32), ranges: vec![[0.0, 0.0]; b[0] * b[1] * b[2]] };
    }
    let per_voxel: Vec<[f32; 2]> = match &volume.voxels {
        Voxels::U8(v) => reduce_x(v, n, b[0], |x| x as f32),
        Voxels::U16(v) => reduce_x(v, n, b[0], |x| x as f32),
        Voxels::I16(v) => reduce_x(v, n, b[0], |x| x as f32),
        Voxels::F32(v) => reduce_x(v, n, b[0], |x| x),
    };
    // After x: [b0, n1, n2]; after y: [b0, b1, n2]; after z: [b0, b1, b2].
    let y = reduce(&per_voxel, [b[0], n[1], n[2]], 1, b[1]);
    let z = reduce(&y, [b[0], b[1], n[2]], 2, b[2]);
    BrickGrid { dims: b.map(|d| d as u32), ranges: z }
}

/// The voxel span a brick's range covers along an axis of `n` voxels.
fn apron(brick: usize, n: usize) -> std::ops::Range<usize> {
    let s = BRICK_SIZE as usize;
    (brick * s).saturating_sub(1)..((brick + 1) * s + 1).min(n)
}

fn merge(a: [f32; 2], b: [f32; 2]) -> [f32; 2] {
    // NaN voxels make a range NaN, which the raycast treats as visible.
    if a[0].is_nan() || b[0].is_nan() {
        return [f32::NAN; 2];
    }
    [a[0].min(b[0]), a[1].max(b[1])]
}

/// Along x, from the voxels: `[bx, ny, nz]` ranges.
fn reduce_x<T: Copy>(v: &[T], n: [usize; 3], bx: usize, value: impl Fn(T) -> f32) -> Vec<[f32; 2]> {
    let mut out = Vec::with_capacity(bx * n[1] * n[2]);
    for row in v.chunks_exact(n[0]) {
        for i in 0..bx {
            let r = row[apron(i, n[0])].iter().fold([f32::INFINITY, f32::NEG_INFINITY], |acc, &x| {
                let x = value(x);
                merge(acc, [x, x])
            });
            out.push(r);
        }
    }
    out
}

/// Along `axis` (1 or 2) of a `dims` grid of ranges, to `bricks` along it.
fn reduce(v: &[[f32; 2]], dims: [usize; 3], axis: usize, bricks: usize) -> Vec<[f32; 2]> {
    let mut out_dims = dims;
    out_dims[axis] = bricks;
    let stride = if axis == 1 { dims[0] } else { dims[0] * dims[1] };
    let mut out = vec![[0.0f32; 2]; out_dims[0] * out_dims[1] * out_dims[2]];
    for k in 0..out_dims[2] {
        for j in 0..out_dims[1] {
            for i in 0..out_dims[0] {
                let (brick, base) = if axis == 1 { (j, i + dims[0] * dims[1] * k) } else { (k, i + dims[0] * j) };
                let r = apron(brick, dims[axis])
                    .map(|c| v[base + c * stride])
                    .fold([f32::INFINITY, f32::NEG_INFINITY], merge);
                out[i + out_dims[0] * (j + out_dims[1] * k)] = r;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every brick's range against the brute-force min/max over its apron.
    #[test]
    fn ranges_cover_each_brick_and_its_apron_exactly() {
        let dims = [19u32, 9, 17];
        let n = dims.map(|d| d as usize);
        let voxels: Vec<i16> = (0..n[0] * n[1] * n[2]).map(|i| ((i * 7919) % 2003) as i16 - 1000).collect();
        let v = Volume::axis_aligned(dims, [1.0; 3], [0.0; 3], Voxels::I16(voxels.clone()));
        let g = brick_ranges(&v);
        assert_eq!(g.dims, [3, 2, 3]);
        for bz in 0..3 {
            for by in 0..2 {
                for bx in 0..3 {
                    let mut want = [f32::INFINITY, f32::NEG_INFINITY];
                    for z in apron(bz, n[2]) {
                        for y in apron(by, n[1]) {
                            for x in apron(bx, n[0]) {
                                let x = voxels[x + n[0] * (y + n[1] * z)] as f32;
                                want = [want[0].min(x), want[1].max(x)];
                            }
                        }
                    }
                    assert_eq!(g.ranges[bx + 3 * (by + 2 * bz)], want, "brick {bx} {by} {bz}");
                }
            }
        }
    }

    #[test]
    fn a_nan_voxel_makes_its_bricks_nan() {
        let mut data = vec![1.0f32; 16 * 8 * 8];
        data[8] = f32::NAN; // x = 8: brick 1, and brick 0's apron
        let v = Volume::axis_aligned([16, 8, 8], [1.0; 3], [0.0; 3], Voxels::F32(data));
        let g = brick_ranges(&v);
        assert!(g.ranges[0][0].is_nan() && g.ranges[1][0].is_nan());
    }
}
