//! The 3D Shepp–Logan head phantom, Loupe's built-in volume: ten ellipsoids
//! in the normalized cube [-1, 1]^3, mapped onto the volume's physical extent
//! (so the head scales with dims × spacing) with the volume centred on the
//! patient origin. Phantom axes x, y, z are patient (LPS) x, y, z.
//!
//! Geometry (Kak & Slaney, *Principles of Computerized Tomographic Imaging*,
//! 1988, p. 102; each ellipsoid rotated by θ about the z axis):
//!
//! | | centre (x, y, z) | semi-axes (a, b, c) | θ | Kak–Slaney | modified |
//! |---|---|---|---|---|---|
//! | skull | 0, 0, 0 | 0.69, 0.92, 0.9 | 0 | 2.0 | 1.0 |
//! | brain | 0, 0, 0 | 0.6624, 0.874, 0.88 | 0 | −0.98 | −0.8 |
//! | right ventricle | −0.22, 0, −0.25 | 0.41, 0.16, 0.21 | 108° | −0.02 | −0.2 |
//! | left ventricle | 0.22, 0, −0.25 | 0.31, 0.11, 0.22 | 72° | −0.02 | −0.2 |
//! | | 0, 0.35, −0.25 | 0.21, 0.25, 0.5 | 0 | 0.02 | 0.2 |
//! | | 0, 0.1, −0.25 | 0.046, 0.046, 0.046 | 0 | 0.02 | 0.2 |
//! | | −0.08, −0.65, −0.25 | 0.046, 0.023, 0.02 | 0 | 0.01 | 0.1 |
//! | | 0.06, −0.65, −0.25 | 0.046, 0.023, 0.02 | 90° | 0.01 | 0.1 |
//! | | 0.06, −0.105, 0.625 | 0.056, 0.04, 0.1 | 90° | 0.02 | 0.2 |
//! | | 0, 0.1, 0.625 | 0.056, 0.056, 0.1 | 0 | −0.02 | −0.2 |
//!
//! The Kak–Slaney densities put every soft structure within 2 % of the brain,
//! invisible in a raycast; the default is the "modified" set (Toft's 2D
//! contrast carried to 3D, as in Yu, Ye & Wang 2004), where they differ by
//! 10–20 %. Where ellipsoids overlap, densities add; a sum below 0 is stored
//! as 0.
//!
//! Storage: `U16` with slope 1/1000 (`PHANTOM_SLOPE`), so the physical value
//! is the density, to 0.001.
//!
//! Two rasterizers: point sampling at the voxel centres ([`shepp_logan`],
//! whose surfaces are voxel staircases), and partial-volume anti-aliasing
//! ([`shepp_logan_smooth`]): each voxel holds the densities weighted by the
//! fraction of it each ellipsoid covers, exact along x and supersampled
//! `s` × `s` in y and z, so a surface's value falls smoothly across it.

use glam::DVec3;

use super::model::{Volume, Voxels};

/// Physical value of one raw unit.
pub const PHANTOM_SLOPE: f64 = 0.001;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Contrast {
    /// The densities of Kak & Slaney's table.
    KakSlaney,
    /// Higher-contrast densities, so soft structures show.
    #[default]
    Modified,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Centre, in the normalized cube.
    pub center: [f64; 3],
    pub semi_axes: [f64; 3],
    /// Rotation about z, degrees, of the `a` semi-axis from the x axis.
    pub angle_deg: f64,
    pub density: f64,
}

/// Centre, semi-axes and rotation of the ten ellipsoids.
const GEOMETRY: [([f64; 3], [f64; 3], f64); 10] = [
    ([0.0, 0.0, 0.0], [0.69, 0.92, 0.9], 0.0),
    ([0.0, 0.0, 0.0], [0.6624, 0.874, 0.88], 0.0),
    ([-0.22, 0.0, -0.25], [0.41, 0.16, 0.21], 108.0),
    ([0.22, 0.0, -0.25], [0.31, 0.11, 0.22], 72.0),
    ([0.0, 0.35, -0.25], [0.21, 0.25, 0.5], 0.0),
    ([0.0, 0.1, -0.25], [0.046, 0.046, 0.046], 0.0),
    ([-0.08, -0.65, -0.25], [0.046, 0.023, 0.02], 0.0),
    ([0.06, -0.65, -0.25], [0.046, 0.023, 0.02], 90.0),
    ([0.06, -0.105, 0.625], [0.056, 0.04, 0.1], 90.0),
    ([0.0, 0.1, 0.625], [0.056, 0.056, 0.1], 0.0),
];

pub const KAK_SLANEY_DENSITY: [f64; 10] = [2.0, -0.98, -0.02, -0.02, 0.02, 0.02, 0.01, 0.01, 0.02, -0.02];
pub const MODIFIED_DENSITY: [f64; 10] = [1.0, -0.8, -0.2, -0.2, 0.2, 0.2, 0.1, 0.1, 0.2, -0.2];

pub fn ellipsoids(contrast: Contrast) -> [Ellipsoid; 10] {
    let dens = match contrast {
        Contrast::KakSlaney => KAK_SLANEY_DENSITY,
        Contrast::Modified => MODIFIED_DENSITY,
    };
    std::array::from_fn(|n| Ellipsoid {
        center: GEOMETRY[n].0,
        semi_axes: GEOMETRY[n].1,
        angle_deg: GEOMETRY[n].2,
        density: dens[n],
    })
}

/// The phantom's density at a point of the normalized cube, straight from
/// the definition (no clamping); the oracle for the rasterizer.
pub fn density_at(contrast: Contrast, p: DVec3) -> f64 {
    ellipsoids(contrast)
        .iter()
        .filter(|e| {
            let (s, c) = e.angle_deg.to_radians().sin_cos();
            let d = p - DVec3::from_array(e.center);
            let x = d.x * c + d.y * s;
            let y = -d.x * s + d.y * c;
            let [a, b, cz] = e.semi_axes;
            (x / a).powi(2) + (y / b).powi(2) + (d.z / cz).powi(2) <= 1.0
        })
        .map(|e| e.density)
        .sum()
}

/// The modified-contrast phantom.
pub fn shepp_logan(dims: [u32; 3], spacing: [f64; 3]) -> Volume {
    shepp_logan_with(dims, spacing, Contrast::Modified)
}

/// The phantom with the chosen densities. Voxel `(i, j, k)` samples the
/// normalized point `((2i - (nx-1)) / nx, ...)`, the centre of its cell.
pub fn shepp_logan_with(dims: [u32; 3], spacing: [f64; 3], contrast: Contrast) -> Volume {
    rasterize(dims, spacing, contrast, rasterize_slice)
}

/// Supersampling of the built-in demo's and scene files' phantom.
pub const DEFAULT_SUPERSAMPLING: u32 = 4;
/// Most sub-rows per voxel side [`shepp_logan_smooth`] takes.
pub const MAX_SUPERSAMPLING: u32 = 32;

/// The anti-aliased phantom: each voxel the covered fraction of each
/// ellipsoid times its density, summed; exact along x, `supersampling`²
/// rows per voxel in y and z (clamped to 1..=[`MAX_SUPERSAMPLING`]).
pub fn shepp_logan_smooth(dims: [u32; 3], spacing: [f64; 3], contrast: Contrast, supersampling: u32) -> Volume {
    let s = supersampling.clamp(1, MAX_SUPERSAMPLING) as usize;
    rasterize(dims, spacing, contrast, move |es, dims, k, acc| covered_slice(es, dims, k, s, acc))
}

/// Fills the volume slice by slice on every core with `slice`.
fn rasterize(
    dims: [u32; 3],
    spacing: [f64; 3],
    contrast: Contrast,
    slice: impl Fn(&[Ellipsoid; 10], [u32; 3], usize, &mut [f64]) + Sync,
) -> Volume {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut raw = vec![0u16; nx * ny * nz];
    let slice_len = nx * ny;
    if !raw.is_empty() {
        let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(nz);
        let per_thread = nz.div_ceil(threads);
        let es = ellipsoids(contrast);
        std::thread::scope(|scope| {
            for (chunk_index, chunk) in raw.chunks_mut(slice_len * per_thread).enumerate() {
                let (es, slice) = (&es, &slice);
                scope.spawn(move || {
                    let mut acc = vec![0.0f64; slice_len];
                    for (local, out) in chunk.chunks_mut(slice_len).enumerate() {
                        let k = chunk_index * per_thread + local;
                        slice(es, dims, k, &mut acc);
                        for (o, &a) in out.iter_mut().zip(&acc) {
                            *o = (a / PHANTOM_SLOPE).round().clamp(0.0, u16::MAX as f64) as u16;
                        }
                    }
                });
            }
        });
    }
    let origin = std::array::from_fn(|a| -(dims[a] as f64 - 1.0) * 0.5 * spacing[a]);
    let mut v = Volume::axis_aligned(dims, spacing, origin, Voxels::U16(raw));
    v.slope = PHANTOM_SLOPE;
    v.intercept = 0.0;
    v.source = match contrast {
        Contrast::KakSlaney => "phantom:shepp-logan-kak-slaney".into(),
        Contrast::Modified => "phantom:shepp-logan".into(),
    };
    v
}

/// Normalized coordinate of voxel `i` of `n`.
fn norm(i: usize, n: usize) -> f64 {
    (2.0 * i as f64 - (n as f64 - 1.0)) / n as f64
}

/// Sums the densities of slice `k` into `acc`. Each row crosses an ellipsoid
/// in one x interval, solved from the quadratic, so the cost is per row and
/// ellipsoid, plus one add per covered voxel.
fn rasterize_slice(es: &[Ellipsoid; 10], dims: [u32; 3], k: usize, acc: &mut [f64]) {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    acc.fill(0.0);
    let z = norm(k, nz);
    let half = (nx as f64 - 1.0) * 0.5;
    for e in es {
        let dz = z - e.center[2];
        let [a, b, c] = e.semi_axes;
        if dz.abs() > c {
            continue;
        }
        let (s, co) = e.angle_deg.to_radians().sin_cos();
        let qa = co * co / (a * a) + s * s / (b * b);
        let qb_per_dy = 2.0 * co * s * (1.0 / (a * a) - 1.0 / (b * b));
        let qc_per_dy2 = s * s / (a * a) + co * co / (b * b);
        let qc0 = dz * dz / (c * c) - 1.0;
        for j in 0..ny {
            let dy = norm(j, ny) - e.center[1];
            let qb = qb_per_dy * dy;
            let qc = qc_per_dy2 * dy * dy + qc0;
            let disc = qb * qb - 4.0 * qa * qc;
            if disc < 0.0 {
                continue;
            }
            let root = disc.sqrt();
            let x_lo = e.center[0] + (-qb - root) / (2.0 * qa);
            let x_hi = e.center[0] + (-qb + root) / (2.0 * qa);
            // Invert norm(): i = half + x * n / 2.
            let i_lo = (half + x_lo * nx as f64 * 0.5).ceil().max(0.0);
            let i_hi = (half + x_hi * nx as f64 * 0.5).floor().min(nx as f64 - 1.0);
            if i_hi < i_lo {
                continue;
            }
            let row = &mut acc[j * nx..(j + 1) * nx];
            for v in &mut row[i_lo as usize..=i_hi as usize] {
                *v += e.density;
            }
        }
    }
}

/// The quadratic of ellipsoid `e` along x on the row at normalized (y, z):
/// where the row enters and leaves it, if it crosses it.
fn row_crossing(e: &Ellipsoid, y: f64, z: f64) -> Option<(f64, f64)> {
    let dz = z - e.center[2];
    let [a, b, c] = e.semi_axes;
    let (s, co) = e.angle_deg.to_radians().sin_cos();
    let qa = co * co / (a * a) + s * s / (b * b);
    let dy = y - e.center[1];
    let qb = 2.0 * co * s * (1.0 / (a * a) - 1.0 / (b * b)) * dy;
    let qc = (s * s / (a * a) + co * co / (b * b)) * dy * dy + dz * dz / (c * c) - 1.0;
    let disc = qb * qb - 4.0 * qa * qc;
    if disc <= 0.0 {
        return None;
    }
    let root = disc.sqrt();
    Some((e.center[0] + (-qb - root) / (2.0 * qa), e.center[0] + (-qb + root) / (2.0 * qa)))
}

/// Slice `k` with partial-volume coverage: `s` × `s` rows per voxel, each
/// row's cover of a voxel exact along x. Whole voxels go to a difference
/// row (one add per crossing), the two cut ones directly.
fn covered_slice(es: &[Ellipsoid; 10], dims: [u32; 3], k: usize, s: usize, acc: &mut [f64]) {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    acc.fill(0.0);
    let mut diff = vec![0.0f64; nx + 1];
    let w = 1.0 / (s * s) as f64;
    // Sub-row m of voxel i along an axis of n: its centre, normalized.
    let sub = |i: usize, n: usize, m: usize| norm(i, n) + ((2 * m + 1) as f64 / s as f64 - 1.0) / n as f64;
    for j in 0..ny {
        let row = &mut acc[j * nx..(j + 1) * nx];
        diff.fill(0.0);
        for sz in 0..s {
            let z = sub(k, nz, sz);
            for sy in 0..s {
                let y = sub(j, ny, sy);
                for e in es.iter().filter(|e| (z - e.center[2]).abs() < e.semi_axes[2]) {
                    let Some((x0, x1)) = row_crossing(e, y, z) else { continue };
                    // Voxel i spans [i, i + 1] in u = (x + 1) n / 2.
                    let u0 = ((x0 + 1.0) * nx as f64 * 0.5).clamp(0.0, nx as f64);
                    let u1 = ((x1 + 1.0) * nx as f64 * 0.5).clamp(0.0, nx as f64);
                    if u1 <= u0 {
                        continue;
                    }
                    let d = e.density * w;
                    let (i0, i1) = (u0.floor() as usize, (u1.floor() as usize).min(nx - 1));
                    if i0 >= i1 {
                        row[i0.min(nx - 1)] += d * (u1 - u0);
                        continue;
                    }
                    row[i0] += d * (i0 as f64 + 1.0 - u0);
                    row[i1] += d * (u1 - i1 as f64);
                    diff[i0 + 1] += d;
                    diff[i1] -= d;
                }
            }
        }
        let mut run = 0.0;
        for (v, dv) in row.iter_mut().zip(&diff) {
            run += dv;
            *v += run;
        }
    }
}

#[cfg(test)]
mod smooth_tests {
    use super::*;

    fn values(v: &Volume) -> Vec<f64> {
        match &v.voxels {
            Voxels::U16(x) => x.iter().map(|&r| r as f64 * PHANTOM_SLOPE).collect(),
            _ => unreachable!("the phantom is U16"),
        }
    }

    /// Each ellipsoid's density times its volume, in the normalized cube.
    fn analytic_mass() -> f64 {
        ellipsoids(Contrast::Modified)
            .iter()
            .map(|e| e.density * 4.0 / 3.0 * std::f64::consts::PI * e.semi_axes.iter().product::<f64>())
            .sum()
    }

    #[test]
    fn surfaces_converge_as_supersampling_grows() {
        let dims = [40u32, 36, 32];
        let cell = 8.0 / (dims.iter().map(|&d| d as f64).product::<f64>());
        let fine = values(&shepp_logan_smooth(dims, [1.0; 3], Contrast::Modified, 32));
        let mut last = (f64::INFINITY, f64::INFINITY);
        for s in [1, 2, 4, 8] {
            let v = values(&shepp_logan_smooth(dims, [1.0; 3], Contrast::Modified, s));
            let d: Vec<f64> = v.iter().zip(&fine).map(|(a, b)| (a - b).abs()).collect();
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            let mass = (v.iter().sum::<f64>() * cell - analytic_mass()).abs();
            println!(
                "supersampling {s}: mean |v - v32| {mean:.2e}, max {:.3}, mass error {mass:.2e}",
                d.iter().fold(0.0f64, |m, &x| m.max(x))
            );
            assert!(mean < last.0 * 0.75, "supersampling {s}: {mean} after {}", last.0);
            last = (mean, mass);
        }
        // The covered fractions add up to the ellipsoids' volumes (to the
        // 0.001 storage step and the 32² rows).
        let mass = (fine.iter().sum::<f64>() * cell - analytic_mass()).abs();
        assert!(mass < 2e-3 * analytic_mass(), "mass off by {mass}");
    }

    #[test]
    fn covered_voxels_are_between_the_point_sampled_levels() {
        let dims = [24u32; 3];
        let point = values(&shepp_logan(dims, [1.0; 3]));
        let smooth = values(&shepp_logan_smooth(dims, [1.0; 3], Contrast::Modified, 4));
        // Deep inside the brain both read 0.2; at the skull's outer surface
        // the smooth one takes fractions the staircase never does.
        let centre = (12 + 24 * (12 + 24 * 16)) as usize;
        assert!((point[centre] - 0.2).abs() < 1e-9 && (smooth[centre] - 0.2).abs() < 1e-3);
        let partial = smooth.iter().filter(|&&v| v > 0.005 && v < 0.195).count();
        let staircase = point.iter().filter(|&&v| v > 0.005 && v < 0.195).count();
        assert!(partial > 200 && staircase == 0, "{partial} partial voxels, {staircase} in the staircase");
    }
}
