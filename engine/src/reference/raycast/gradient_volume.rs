//! The gradient volume (`Gradient::Volume`) as the GPU stores and reads it
//! (render/gradient.rs, glsl/gradient.comp), modelled in f64: at each voxel
//! centre the central differences `D = v(i+1) - v(i-1)` per index axis
//! (indices clamped to the grid, as `CLAMP_TO_EDGE` clamps the on-the-fly
//! fetches), each divided by the dataset's largest |D| and stored as
//! `round(s · 511) + 512` in a 10-bit unorm channel (so 0 is exact), read
//! back trilinearly (the hardware filters the stored channels, a linear
//! function of the decoded value) and decoded. Trilinear interpolation
//! commutes with the ±1 voxel shift, so away from the half-voxel border
//! this is the on-the-fly central difference up to the quantization.
//! Plain f64 maths on the volume types; no GPU code.

use glam::DVec3;

/// Bits per stored component on the GPU (A2B10G10R10).
pub const GRADIENT_BITS: u32 = 10;

/// The code of a difference `d` for a volume whose largest |D| is `scale`,
/// with `bits` per component: `round(d / scale · h) + h + 1`, h = 2^(bits-1) - 1.
pub fn encode(d: f64, scale: f64, bits: u32) -> u32 {
    let h = ((1u32 << (bits - 1)) - 1) as f64;
    let s = if scale > 0.0 && d.is_finite() { (d / scale).clamp(-1.0, 1.0) } else { 0.0 };
    ((s * h + 0.5).floor() + h + 1.0) as u32
}

/// The difference a code stands for (the inverse of [`encode`] up to its
/// rounding); linear in the code, so interpolated codes decode to the
/// interpolated differences.
pub fn decode(code: f64, scale: f64, bits: u32) -> f64 {
    let h = ((1u32 << (bits - 1)) - 1) as f64;
    (code - h - 1.0) / h * scale
}

/// A voxel grid's central differences at its voxel centres, as the GPU's
/// compute pass forms them.
pub(super) trait CentralDifferences {
    fn dims(&self) -> [usize; 3];
    /// Physical value at voxel (i, j, k).
    fn voxel(&self, i: usize, j: usize, k: usize) -> f64;

    /// `v(i+1) - v(i-1)` per axis, indices clamped to the grid.
    fn central_at(&self, i: usize, j: usize, k: usize) -> DVec3 {
        let n = self.dims();
        let lo = |c: usize| c.saturating_sub(1);
        let up = |c: usize, m: usize| (c + 1).min(m - 1);
        DVec3::new(
            self.voxel(up(i, n[0]), j, k) - self.voxel(lo(i), j, k),
            self.voxel(i, up(j, n[1]), k) - self.voxel(i, lo(j), k),
            self.voxel(i, j, up(k, n[2])) - self.voxel(i, j, lo(k)),
        )
    }

    /// The largest |component| of [`Self::central_at`] over the grid: the
    /// stored volume's scale (0 for a constant volume). NaN voxels are
    /// left out, as the GPU's max leaves them out.
    fn central_scale(&self) -> f64 {
        let n = self.dims();
        let mut m = 0.0f64;
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let d = self.central_at(i, j, k).abs();
                    for c in [d.x, d.y, d.z] {
                        if c.is_finite() {
                            m = m.max(c);
                        }
                    }
                }
            }
        }
        m
    }

    /// The stored central differences at index-space `q`: the eight
    /// voxels' codes interpolated trilinearly (after clamping `q` to the
    /// voxel centres) and decoded.
    fn stored_central(&self, q: DVec3, scale: f64, bits: u32) -> DVec3 {
        let n = self.dims();
        let (x0, x1, fx) = super::sampler::axis(q.x, n[0]);
        let (y0, y1, fy) = super::sampler::axis(q.y, n[1]);
        let (z0, z1, fz) = super::sampler::axis(q.z, n[2]);
        let code = |i: usize, j: usize, k: usize| {
            let d = self.central_at(i, j, k);
            DVec3::new(
                encode(d.x, scale, bits) as f64,
                encode(d.y, scale, bits) as f64,
                encode(d.z, scale, bits) as f64,
            )
        };
        let lerp = |a: DVec3, b: DVec3, f: f64| a + (b - a) * f;
        let c00 = lerp(code(x0, y0, z0), code(x1, y0, z0), fx);
        let c10 = lerp(code(x0, y1, z0), code(x1, y1, z0), fx);
        let c01 = lerp(code(x0, y0, z1), code(x1, y0, z1), fx);
        let c11 = lerp(code(x0, y1, z1), code(x1, y1, z1), fx);
        let c = lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
        DVec3::new(decode(c.x, scale, bits), decode(c.y, scale, bits), decode(c.z, scale, bits))
    }
}

#[cfg(test)]
mod tests {
    use super::super::sampler::Sampler;
    use super::*;
    use crate::volume::{shepp_logan_smooth, Contrast};

    /// The stored gradient's direction error against the exact central
    /// difference (degrees: mean, 99th percentile, max) at `n` points
    /// spread through the volume where |g| is at least 2 % of the scale,
    /// and the error of the headlight term |n · d| for a fixed d (mean, max).
    fn direction_error(s: &Sampler, dims: [u32; 3], bits: u32, n: usize) -> ([f64; 3], [f64; 2]) {
        let scale = s.scale();
        let d = DVec3::new(0.3, -0.5, 0.81).normalize();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut angles, mut ndl) = (Vec::new(), Vec::new());
        while angles.len() < n {
            let q =
                DVec3::new(next(), next(), next()) * DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) - 0.5;
            let (stored, exact) = s.stored_and_exact(q, scale, bits);
            if exact.length() < 0.02 * scale {
                continue;
            }
            let (a, b) = (stored.normalize_or_zero(), exact.normalize());
            angles.push(a.dot(b).clamp(-1.0, 1.0).acos().to_degrees());
            ndl.push((a.dot(d).abs() - b.dot(d).abs()).abs());
        }
        angles.sort_by(f64::total_cmp);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        ([mean(&angles), angles[angles.len() * 99 / 100], max(&angles)], [mean(&ndl), max(&ndl)])
    }

    /// The storage format, chosen by measurement: 8 bits a component (an
    /// RGBA8 texel with the gradient in RGB) against 10 (A2B10G10R10),
    /// both 4 bytes a voxel, on the anti-aliased phantom.
    #[test]
    fn ten_bits_a_component_halve_the_direction_error_of_eight() {
        let dims = [64, 64, 64];
        let vol = shepp_logan_smooth(dims, [3.0, 3.0, 3.0], Contrast::Modified, 4);
        let s = Sampler::new(&vol).expect("a usable volume");
        let (a8, n8) = direction_error(&s, dims, 8, 4000);
        let (a10, n10) = direction_error(&s, dims, 10, 4000);
        eprintln!("8 bits: angle mean/p99/max {a8:?} deg, |n.d| mean/max {n8:?}");
        eprintln!("10 bits: angle mean/p99/max {a10:?} deg, |n.d| mean/max {n10:?}");
        // Measured: 8 bits 0.29° mean, 1.9° p99, |n·d| 2.7e-3 mean; 10 bits
        // 0.074°, 0.58°, 6.7e-4. The bounds on 10 bits are twice those.
        assert!(a10[0] < 0.5 * a8[0] && n10[0] < 0.5 * n8[0], "8: {a8:?} {n8:?}, 10: {a10:?} {n10:?}");
        assert!(a10[0] < 0.15 && a10[1] < 1.2 && n10[0] < 1.4e-3, "10 bits: {a10:?} {n10:?}");
    }

    #[test]
    fn codes_keep_zero_and_the_ends_exact() {
        for bits in [8, 10] {
            let h = (1u32 << (bits - 1)) - 1;
            assert_eq!(encode(0.0, 7.0, bits), h + 1);
            assert_eq!(decode(encode(0.0, 7.0, bits) as f64, 7.0, bits), 0.0);
            assert_eq!(decode(encode(7.0, 7.0, bits) as f64, 7.0, bits), 7.0);
            assert_eq!(decode(encode(-7.0, 7.0, bits) as f64, 7.0, bits), -7.0);
            assert!(encode(7.0, 7.0, bits) < 1 << bits && encode(-7.0, 7.0, bits) >= 1);
            // Half a step at most, anywhere in the range.
            for i in 0..=100 {
                let d = -7.0 + 0.14 * i as f64;
                let e = (decode(encode(d, 7.0, bits) as f64, 7.0, bits) - d).abs();
                assert!(e <= 0.5 * 7.0 / h as f64 + 1e-12, "{bits} bits, {d}: {e}");
            }
        }
        assert_eq!(encode(1.0, 0.0, 10), 512);
        assert_eq!(encode(f64::NAN, 3.0, 10), 512);
    }
}
