//! The conservative proxy hull: a closed mesh, in the volume's index space
//! (voxel centre `(i, j, k)` at `(i, j, k)`), that encloses every point whose
//! trilinearly interpolated physical value is at least the iso value, so the
//! raycaster may skip everything outside it. Also the bounding-box proxy.
//!
//! Why it is conservative: a trilinear sample is a convex combination of the
//! voxels less than one voxel away from it along every axis (clamp-to-edge
//! included), so a sample `>= iso` has such a voxel `>= iso`. The hull is
//! marching cubes over a coarse node grid (spacing `cell` voxels) whose node
//! value is the maximum over the voxels within `cell + 1` of it: every corner
//! of the coarse cell holding the sample is within `cell` of the sample,
//! hence within `cell + 1` of that voxel, hence inside. A coarse cell whose
//! corners are all inside lies inside the marching-cubes surface, whose
//! vertices sit on edges that leave the inside nodes.
//!
//! A coarser cell alone does not give a hull enclosing a finer one (the fine
//! hull reaches up to `2 fine + 1` voxels from an inside voxel, the coarse
//! one only `coarse + 1` for sure), so [`enclosing_hull`] builds its nodes
//! from the fine hull's: the kiosk's coarse proxy.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread;
use std::time::Duration;

use super::marching_cubes::{face_cycles, marching_cubes_with_progress, ScalarGrid};
use super::Mesh;
use crate::volume::{Volume, Voxels};

/// The proxy hull of `volume` at `iso` (physical units) with coarse cells of
/// `cell_voxels` voxels (0 is taken as 1). Empty when no voxel is `>= iso`
/// (or the voxel count does not match the dims). The hull stays within 1.5
/// cells of the domain `[-0.5, dims - 0.5]`, and where it reaches the domain's
/// faces it passes at least half a voxel outside them, so no point of the
/// domain lies on it. `progress(done, total)` is called from the calling
/// thread as the work advances and ends at `(total, total)`.
pub fn proxy_hull(volume: &Volume, iso: f64, cell_voxels: u32, progress: &dyn Fn(u64, u64)) -> Mesh {
    hull_of(volume, iso, cell_voxels, 1, progress)
}

/// A hull with cells of `factor` times `fine_cell` voxels that encloses
/// every point of the domain that `proxy_hull(volume, iso, fine_cell, …)`
/// encloses (and so every sample `>= iso`). Its nodes are every `factor`-th
/// node of the fine hull's grid, each the maximum of the fine nodes within
/// `factor` of it. Why that is enough: a point the fine hull encloses lies
/// in a fine cell with an inside corner (marching cubes puts no surface in
/// a cell whose corners are all outside); that fine cell lies in one coarse
/// cell, every corner of which is within `factor` fine nodes of that inside
/// corner, hence inside; and a coarse cell whose corners are all inside lies
/// inside the hull. The coarse nodes span the fine real nodes, which span
/// the domain. Each coarse node sees the voxels within `cell + fine + 1`,
/// one fine cell more than a plain hull of its cell size.
pub fn enclosing_hull(volume: &Volume, iso: f64, fine_cell: u32, factor: u32, progress: &dyn Fn(u64, u64)) -> Mesh {
    hull_of(volume, iso, fine_cell, factor.max(1) as usize, progress)
}

/// The proxy hull of cells of `cell_voxels`, its node grid coarsened by
/// `factor` (1: as it is).
fn hull_of(volume: &Volume, iso: f64, cell_voxels: u32, factor: usize, progress: &dyn Fn(u64, u64)) -> Mesh {
    let dims = volume.dims.map(|d| d as usize);
    if dims.contains(&0) || volume.voxels.len() != volume.voxel_count() || iso.is_nan() {
        return Mesh::default();
    }
    let cell = cell_voxels.max(1) as usize;
    let axes = dims.map(|n| Axis::new(n, cell));
    let windows = axes.map(|a| a.windows());
    let [mx, my, mz] = axes.map(|a| a.nodes);
    let grid_dims = [mx + 2, my + 2, mz + 2];
    let total = (dims[2] + mz + grid_dims[2] - 1) as u64;
    let done = AtomicU64::new(0);

    // Pass 1, per voxel slice: maxima along x, then along y.
    let any_inside = AtomicBool::new(false);
    let mut slab = vec![f32::NEG_INFINITY; mx * my * dims[2]];
    let slices: Vec<&mut [f32]> = slab.chunks_mut(mx * my).collect();
    parallel_for(slices, &done, &|d| progress(d, total), &|k, out| {
        if slice_max(volume, iso, k, &windows, out) {
            any_inside.store(true, Ordering::Relaxed);
        }
    });
    if !any_inside.load(Ordering::Relaxed) {
        progress(total, total);
        return Mesh::default();
    }

    // Pass 2, per node slice: maxima along z, into the interior of a grid
    // padded by one outside node on every side.
    let (gx, gxy) = (grid_dims[0], grid_dims[0] * grid_dims[1]);
    let mut values = vec![f32::MIN; gxy * grid_dims[2]];
    let node_slices: Vec<&mut [f32]> = values.chunks_mut(gxy).skip(1).take(mz).collect();
    parallel_for(node_slices, &done, &|d| progress(d, total), &|n, out| {
        let (lo, hi) = windows[2][n];
        for y in 0..my {
            let dst = &mut out[(y + 1) * gx + 1..(y + 1) * gx + 1 + mx];
            dst.fill(f32::NEG_INFINITY);
            for k in lo..=hi {
                let src = &slab[(k * my + y) * mx..(k * my + y + 1) * mx];
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = d.max(*s);
                }
            }
            // A window of NaN voxels only: outside, at a finite value so
            // that interpolation stays finite.
            for d in dst.iter_mut() {
                *d = d.max(f32::MIN);
            }
        }
    });
    drop(slab);

    let origin = axes.map(|a| a.first - cell as f64);
    let grid = ScalarGrid { dims: grid_dims, values, origin, cell: [cell as f64; 3] };
    let grid = if factor > 1 { coarsened(&grid, factor) } else { grid };
    let base = (dims[2] + mz) as u64;
    let mesh = marching_cubes_with_progress(&grid, iso, &mut |d, _| progress(base + d as u64, total));
    progress(total, total);
    mesh
}

/// Every `factor`-th real node of a node grid padded by one outside node
/// on every side, each the maximum of the real nodes within `factor` of it
/// along every axis, padded again. The coarse nodes reach the last real one.
fn coarsened(fine: &ScalarGrid, factor: usize) -> ScalarGrid {
    let real = fine.dims.map(|n| n - 2);
    let dims = real.map(|m| (m - 1).div_ceil(factor) + 3);
    // Separable: maxima along x, then y, then z, each axis coarsened in turn.
    let mut pass = fine.clone();
    for a in 0..3 {
        let mut d = pass.dims;
        d[a] = dims[a];
        let mut values = vec![f32::MIN; d[0] * d[1] * d[2]];
        let stride = [1, pass.dims[0], pass.dims[0] * pass.dims[1]];
        for z in 1..d[2] - 1 {
            for y in 1..d[1] - 1 {
                for x in 1..d[0] - 1 {
                    let p = [x, y, z];
                    let c = p[a] - 1;
                    let window = (c * factor).saturating_sub(factor)..=(c * factor + factor).min(real[a] - 1);
                    let mut at = [x, y, z];
                    let mut best = f32::MIN;
                    for i in window {
                        at[a] = i + 1;
                        best = best.max(pass.values[at[0] * stride[0] + at[1] * stride[1] + at[2] * stride[2]]);
                    }
                    values[x + d[0] * (y + d[1] * z)] = best;
                }
            }
        }
        pass = ScalarGrid { dims: d, values, ..pass };
    }
    let cell = fine.cell.map(|c| c * factor as f64);
    let origin = std::array::from_fn(|a| fine.origin[a] + fine.cell[a] - cell[a]);
    ScalarGrid { dims, values: pass.values, origin, cell }
}

/// How the coarse nodes sit along one axis of `voxels` voxels: `nodes`
/// nodes spaced `cell` apart from `first`, spanning the domain
/// `[-0.5, voxels - 0.5]` and at least half a voxel more on both sides, the
/// excess split evenly. The margin keeps the hull strictly outside the
/// domain where it meets it: with outside padding at `f32::MIN`, the
/// crossings sit (almost exactly) on the outermost nodes, and a point on a
/// domain face must not lie on the hull.
#[derive(Clone, Copy, Debug)]
struct Axis {
    voxels: usize,
    cell: usize,
    nodes: usize,
    first: f64,
}

impl Axis {
    fn new(voxels: usize, cell: usize) -> Axis {
        let intervals = (voxels + 1).div_ceil(cell);
        let excess = (intervals * cell - voxels) as f64;
        Axis { voxels, cell, nodes: intervals + 1, first: -0.5 - excess / 2.0 }
    }

    /// For each node, the voxel range (inclusive) within `cell + 1` of it.
    /// Never empty: the nodes lie within `cell / 2` of the domain.
    fn windows(&self) -> Vec<(usize, usize)> {
        let reach = (self.cell + 1) as f64;
        let last = (self.voxels - 1) as f64;
        (0..self.nodes)
            .map(|n| {
                let p = self.first + (n * self.cell) as f64;
                let lo = (p - reach).ceil().clamp(0.0, last) as usize;
                let hi = (p + reach).floor().clamp(0.0, last) as usize;
                (lo, hi.max(lo))
            })
            .collect()
    }
}

/// The maxima of voxel slice `k` over each node's x and y windows, into
/// `out` (node x fastest). Returns whether any voxel of the slice is `>= iso`,
/// exactly, in f64.
fn slice_max(volume: &Volume, iso: f64, k: usize, windows: &[Vec<(usize, usize)>; 3], out: &mut [f32]) -> bool {
    let [nx, ny, _] = volume.dims.map(|d| d as usize);
    let (xw, yw) = (&windows[0], &windows[1]);
    let mx = xw.len();
    let mut rows = vec![f32::NEG_INFINITY; mx * ny];
    let mut any = false;
    for (j, dst) in rows.chunks_exact_mut(mx).enumerate() {
        any |= row_max(volume, nx * (j + ny * k), nx, xw, iso, dst);
    }
    for (n, &(lo, hi)) in yw.iter().enumerate() {
        let dst = &mut out[n * mx..(n + 1) * mx];
        dst.fill(f32::NEG_INFINITY);
        for j in lo..=hi {
            for (d, s) in dst.iter_mut().zip(&rows[j * mx..(j + 1) * mx]) {
                *d = d.max(*s);
            }
        }
    }
    any
}

/// For each x window of the voxel row of `len` voxels at linear index
/// `start`, the largest physical value, rounded up to f32 so that no value
/// `>= iso` in f64 falls below it (`-inf` for a window of NaN only). The
/// rescale is monotonic, so the extreme is found on the raw values (the
/// smallest raw value when the slope is negative) and rescaled once per
/// window, exactly as `Volume::value` does. Returns whether any voxel of the
/// row is `>= iso` (the windows cover the row).
fn row_max(volume: &Volume, start: usize, len: usize, windows: &[(usize, usize)], iso: f64, out: &mut [f32]) -> bool {
    fn run<T: Copy + PartialOrd + Into<f64>>(
        row: &[T],
        windows: &[(usize, usize)],
        (slope, intercept, iso): (f64, f64, f64),
        out: &mut [f32],
    ) -> bool {
        let rising = slope >= 0.0;
        let mut any = false;
        for (o, &(lo, hi)) in out.iter_mut().zip(windows) {
            let mut best: Option<T> = None;
            for &v in &row[lo..=hi] {
                best = match best {
                    // NaN compares false, so it is never kept.
                    Some(b) if (rising && v > b) || (!rising && v < b) => Some(v),
                    Some(b) => Some(b),
                    None if v.partial_cmp(&v).is_some() => Some(v),
                    None => None,
                };
            }
            *o = match best {
                Some(b) => {
                    let p = b.into() * slope + intercept;
                    any |= p >= iso;
                    let f = p as f32;
                    if (f as f64) < p {
                        f.next_up()
                    } else {
                        f
                    }
                }
                None => f32::NEG_INFINITY,
            };
        }
        any
    }
    let range = start..start + len;
    let rescale = (volume.slope, volume.intercept, iso);
    match &volume.voxels {
        Voxels::U8(v) => run(&v[range], windows, rescale, out),
        Voxels::I16(v) => run(&v[range], windows, rescale, out),
        Voxels::U16(v) => run(&v[range], windows, rescale, out),
        Voxels::F32(v) => run(&v[range], windows, rescale, out),
    }
}

/// Runs `work(index, item)` for every item on a few scoped threads, while
/// the calling thread reports the shared `done` count.
fn parallel_for<T: Send>(items: Vec<T>, done: &AtomicU64, report: &dyn Fn(u64), work: &(dyn Fn(usize, T) + Sync)) {
    let threads = thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, items.len().max(1));
    let per_thread = items.len().div_ceil(threads).max(1);
    let mut groups: Vec<Vec<(usize, T)>> = Vec::new();
    for (i, item) in items.into_iter().enumerate() {
        if i % per_thread == 0 {
            groups.push(Vec::with_capacity(per_thread));
        }
        if let Some(g) = groups.last_mut() {
            g.push((i, item));
        }
    }
    let caller = thread::current();
    thread::scope(|s| {
        let handles: Vec<_> = groups
            .into_iter()
            .map(|group| {
                let caller = caller.clone();
                s.spawn(move || {
                    for (i, item) in group {
                        work(i, item);
                        done.fetch_add(1, Ordering::Relaxed);
                        caller.unpark();
                    }
                })
            })
            .collect();
        while handles.iter().any(|h| !h.is_finished()) {
            report(done.load(Ordering::Relaxed));
            thread::park_timeout(Duration::from_millis(20));
        }
        for h in handles {
            if let Err(panic) = h.join() {
                std::panic::resume_unwind(panic);
            }
        }
    });
    report(done.load(Ordering::Relaxed));
}

/// The proxy hull whose vertex count is nearest `target_vertices`, with the
/// cell size (voxels) that gave it. Cell sizes are whole voxels, so only a
/// discrete set of counts is reachable (roughly proportional to 1 / cell²;
/// between cells 1 and 2 it drops about fourfold): the result is the
/// nearest among the cells tried, at most five trials, the first coarse and
/// cheap, then guided by a power law fitted to the trials, until two
/// neighbouring cell sizes bracket the target. Empty when no voxel is `>= iso`.
pub fn hull_for_vertex_target(
    volume: &Volume,
    iso: f64,
    target_vertices: usize,
    progress: &dyn Fn(u64, u64),
) -> (Mesh, u32) {
    let max_cell = volume.dims.iter().copied().max().unwrap_or(1).max(1);
    nearest_count(max_cell, target_vertices, progress, &|cell, report| proxy_hull(volume, iso, cell, report))
}

/// As [`hull_for_vertex_target`], for [`enclosing_hull`]s of the proxy hull
/// of cells `fine_cell`: the coarse proxy of a few thousand vertices, with
/// its factor.
pub fn enclosing_hull_for_vertex_target(
    volume: &Volume,
    iso: f64,
    fine_cell: u32,
    target_vertices: usize,
    progress: &dyn Fn(u64, u64),
) -> (Mesh, u32) {
    let fine_cell = fine_cell.max(1);
    let build = |factor, report: Progress| enclosing_hull(volume, iso, fine_cell, factor, report);
    let max_factor = (volume.dims.iter().copied().max().unwrap_or(1) / fine_cell).max(1);
    nearest_count(max_factor, target_vertices, progress, &build)
}

type Progress<'a> = &'a dyn Fn(u64, u64);

/// The search of [`hull_for_vertex_target`], over the hulls `build(cell,
/// progress)` gives for cells 1 to `max_cell`.
fn nearest_count(
    max_cell: u32,
    target_vertices: usize,
    progress: Progress,
    build: &dyn Fn(u32, Progress) -> Mesh,
) -> (Mesh, u32) {
    const TRIALS: u64 = 5;
    const UNIT: u64 = 1000;
    let target = target_vertices.max(1) as f64;
    let mut counts: BTreeMap<u32, usize> = BTreeMap::new();
    let mut best: Option<(u32, Mesh)> = None;
    let mut cell = (max_cell / 24).clamp(1, max_cell);
    for trial in 0..TRIALS {
        let report = |d: u64, t: u64| progress(trial * UNIT + d * UNIT / t.max(1), TRIALS * UNIT);
        let mesh = build(cell, &report);
        let v = mesh.vertex_count();
        if v == 0 {
            // Nothing reaches iso: every cell size gives the empty mesh.
            progress(TRIALS * UNIT, TRIALS * UNIT);
            return (mesh, cell);
        }
        counts.insert(cell, v);
        let miss = |v: usize| (v as f64 - target).abs();
        if best.as_ref().is_none_or(|(_, m)| miss(v) < miss(m.vertex_count())) {
            best = Some((cell, mesh));
        }
        match next_cell(&counts, target, max_cell) {
            Some(c) => cell = c,
            None => break,
        }
    }
    progress(TRIALS * UNIT, TRIALS * UNIT);
    best.map_or((Mesh::default(), cell), |(c, m)| (m, c))
}

/// The next cell size to try, or `None` once the target is bracketed by two
/// neighbouring cell sizes (or lies beyond the finest).
fn next_cell(counts: &BTreeMap<u32, usize>, target: f64, max_cell: u32) -> Option<u32> {
    let fine = counts.iter().filter(|(_, &v)| v as f64 >= target).map(|(&c, _)| c).max();
    let coarse = counts.iter().filter(|(_, &v)| (v as f64) < target).map(|(&c, _)| c).min();
    let lo = fine.map_or(1, |f| f + 1);
    let hi = coarse.map_or(max_cell, |c| c - 1);
    if lo > hi {
        return None;
    }
    // Fit log(count) = a + b log(cell) through the two trials nearest the
    // target; with one trial, assume counts scale as 1 / cell².
    let mut pts: Vec<(f64, f64)> = counts.iter().map(|(&c, &v)| ((c as f64).ln(), (v as f64).ln())).collect();
    pts.sort_by(|a, b| (a.1 - target.ln()).abs().total_cmp(&(b.1 - target.ln()).abs()));
    let slope = match pts.as_slice() {
        [p, q, ..] if (p.0 - q.0).abs() > 0.0 => ((p.1 - q.1) / (p.0 - q.0)).clamp(-4.0, -0.5),
        _ => -2.0,
    };
    let estimate = (pts[0].0 + (target.ln() - pts[0].1) / slope).exp();
    Some((estimate.round().clamp(1.0, max_cell as f64) as u32).clamp(lo, hi))
}

/// The volume's domain `[-0.5, dims - 0.5]` in index space as a closed box:
/// 8 shared vertices, 12 outward triangles. The bounding-box proxy.
pub fn box_mesh(volume: &Volume) -> Mesh {
    let positions = (0..8usize)
        .map(|c| std::array::from_fn(|a| if c >> a & 1 == 0 { -0.5 } else { volume.dims[a] as f32 - 0.5 }))
        .collect();
    let indices = face_cycles().iter().flat_map(|f| [f[0], f[1], f[2], f[0], f[2], f[3]]).map(|c| c as u32).collect();
    Mesh { positions, indices }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use std::cell::Cell;

    use crate::mesh::test_rng::Lcg;

    fn ball_volume(dims: [u32; 3], balls: &[(DVec3, f64, u16)], f: impl Fn(u32, u32, u32) -> u16) -> Volume {
        let mut v = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let p = DVec3::new(i as f64, j as f64, k as f64);
                    let ball = balls.iter().filter(|b| (p - b.0).length() <= b.1).map(|b| b.2).max();
                    v.push(ball.unwrap_or_else(|| f(i, j, k)));
                }
            }
        }
        Volume::axis_aligned(dims, [0.8, 0.8, 1.5], [-100.0, 20.0, 300.0], Voxels::U16(v))
    }

    /// Two balls of different values, a lone voxel exactly at the iso value
    /// in a corner, another on a face; physical = raw * 2 - 1024.
    fn two_balls() -> (Volume, f64) {
        let balls = [(DVec3::new(12.0, 14.0, 12.0), 7.0, 1000), (DVec3::new(28.5, 20.0, 20.0), 4.0, 600)];
        let mut vol = ball_volume([40, 36, 32], &balls, |i, j, k| match (i, j, k) {
            (0, 0, 0) | (39, 17, 9) => 562,
            _ => ((i * 7 + j * 13 + k * 5) % 50) as u16,
        });
        vol.slope = 2.0;
        vol.intercept = -1024.0;
        (vol, 100.0)
    }

    /// Clamp-to-edge trilinear interpolation of the physical values, in index space.
    fn trilinear(vol: &Volume, p: DVec3) -> f64 {
        let d = vol.dims.map(|n| n as f64 - 1.0);
        let q = [p.x.clamp(0.0, d[0]), p.y.clamp(0.0, d[1]), p.z.clamp(0.0, d[2])];
        let i0 = q.map(|x| x.floor());
        let f = [q[0] - i0[0], q[1] - i0[1], q[2] - i0[2]];
        let mut sum = 0.0;
        for c in 0..8 {
            let mut w = 1.0;
            let mut ijk = [0u32; 3];
            for a in 0..3 {
                let up = c >> a & 1 == 1;
                w *= if up { f[a] } else { 1.0 - f[a] };
                ijk[a] = ((i0[a] + up as u32 as f64).min(d[a])) as u32;
            }
            if w > 0.0 {
                sum += w * vol.value(ijk[0], ijk[1], ijk[2]);
            }
        }
        sum
    }

    fn inside_voxels(vol: &Volume, iso: f64) -> Vec<DVec3> {
        let mut out = Vec::new();
        for k in 0..vol.dims[2] {
            for j in 0..vol.dims[1] {
                for i in 0..vol.dims[0] {
                    if vol.value(i, j, k) >= iso {
                        out.push(DVec3::new(i as f64, j as f64, k as f64));
                    }
                }
            }
        }
        out
    }

    fn assert_conservative(vol: &Volume, iso: f64, cell: u32) -> Mesh {
        let calls = Cell::new(0u32);
        let last = Cell::new((0, 1));
        let mesh = proxy_hull(vol, iso, cell, &|d, t| {
            assert!(d <= t);
            calls.set(calls.get() + 1);
            last.set((d, t));
        });
        assert!(calls.get() > 0 && last.get().0 == last.get().1, "progress ends at its total");
        if let Err(e) = mesh.check_closed() {
            panic!("cell {cell}: {e}");
        }
        assert!(mesh.is_outward(), "cell {cell}");
        // Every inside voxel at the rim of the inside set or of the domain
        // (where the hull comes closest), and a sample of the others.
        let voxels = inside_voxels(vol, iso);
        let rim = |v: DVec3| {
            let [i, j, k] = v.to_array().map(|x| x as i64);
            let d = vol.dims.map(|n| n as i64);
            [(1, 0, 0), (0, 1, 0), (0, 0, 1)].iter().any(|&(a, b, c)| {
                [-1, 1].iter().any(|s| {
                    let (x, y, z) = (i + s * a, j + s * b, k + s * c);
                    x < 0 || y < 0 || z < 0 || x >= d[0] || y >= d[1] || z >= d[2] || {
                        vol.value(x as u32, y as u32, z as u32) < iso
                    }
                })
            })
        };
        for (n, &v) in voxels.iter().enumerate() {
            if n % 16 == 0 || rim(v) {
                assert!(mesh.contains(v), "cell {cell}: voxel {v} (value {}) outside the hull", trilinear(vol, v));
            }
        }
        // Trilinear samples >= iso, drawn around the inside voxels, across
        // the whole domain including its outer half voxel.
        let mut rng = Lcg(cell as u64 * 7919 + 1);
        let hi = vol.dims.map(|n| n as f64 - 0.5);
        let mut checked = 0;
        for n in 0..2000 {
            let v = voxels[n % voxels.len()];
            let d = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 2.0 - 1.0;
            let p = (v + d).clamp(DVec3::splat(-0.5), DVec3::from_array(hi));
            if trilinear(vol, p) >= iso {
                assert!(mesh.contains(p), "cell {cell}: sample {p} (value {}) outside", trilinear(vol, p));
                checked += 1;
            }
        }
        assert!(checked > 300);
        // Not too loose: vertices lie on edges that leave an inside node,
        // which is within cell + 1 of an inside voxel.
        let reach = 2.0 * cell as f64 + 1.0 + 1e-4;
        for p in &mesh.positions {
            let p = DVec3::from_array(p.map(f64::from));
            let range = |a: usize| {
                let top = vol.dims[a] as f64 - 1.0;
                let lo = (p[a] - reach).ceil().clamp(0.0, top) as u32;
                let hi = (p[a] + reach).floor().clamp(0.0, top) as u32;
                lo..=hi
            };
            let near = range(2).any(|k| range(1).any(|j| range(0).any(|i| vol.value(i, j, k) >= iso)));
            assert!(near, "cell {cell}: vertex {p} is over {reach} voxels from any inside voxel");
        }
        let (lo, hi) = mesh.bounds().unwrap();
        let slack = 1.5 * cell as f64 + 1e-4;
        assert!(lo.min_element() >= -0.5 - slack);
        for a in 0..3 {
            assert!(hi[a] <= vol.dims[a] as f64 - 0.5 + slack);
        }
        mesh
    }

    #[test]
    fn hull_encloses_every_sample_at_or_above_iso() {
        let (vol, iso) = two_balls();
        let mut counts = Vec::new();
        for cell in [1, 2, 3, 7] {
            counts.push(assert_conservative(&vol, iso, cell).vertex_count());
        }
        assert!(counts.windows(2).all(|w| w[0] > w[1]), "coarser cells, fewer vertices: {counts:?}");
        // Only the brighter ball (and nothing at the lone voxels) above 300.
        let bright = assert_conservative(&vol, 300.0, 2);
        let (lo, hi) = bright.bounds().unwrap();
        assert!(lo.min_element() > -0.25 && hi.x < 25.0, "{lo} {hi}");
    }

    #[test]
    fn hull_follows_a_negative_slope_and_other_voxel_types() {
        let (vol, iso) = two_balls();
        let raw: Vec<f64> = (0..vol.voxel_count()).map(|i| vol.voxels.raw(i)).collect();
        // The same physical values from inverted raw values: 976 - 2 * (1000 - raw).
        let mut flipped = vol.clone();
        flipped.voxels = Voxels::U16(raw.iter().map(|&r| (1000.0 - r) as u16).collect());
        flipped.slope = -2.0;
        flipped.intercept = 976.0;
        assert_conservative(&flipped, iso, 3);
        let mut f = vol.clone();
        // f32 voxels, physical = raw / 2, with NaN sprinkled over them.
        let nan = |n: usize| n % 97 == 5;
        f.voxels =
            Voxels::F32(raw.iter().enumerate().map(|(n, &r)| if nan(n) { f32::NAN } else { r as f32 }).collect());
        f.slope = 0.5;
        f.intercept = 0.0;
        let mesh = assert_conservative(&f, 250.0, 2);
        assert!(mesh.positions.iter().flatten().all(|c| c.is_finite()));
        // i16 with an offset, u8 with a scale.
        let mut i = vol.clone();
        i.voxels = Voxels::I16(raw.iter().map(|&r| (r - 1024.0) as i16).collect());
        i.slope = 1.0;
        i.intercept = 1024.0;
        assert_conservative(&i, 550.0, 1);
        let mut b = vol.clone();
        b.voxels = Voxels::U8(raw.iter().map(|&r| (r / 4.0) as u8).collect());
        b.slope = 4.0;
        b.intercept = 0.0;
        assert_conservative(&b, 560.0, 5);
    }

    #[test]
    fn empty_when_nothing_reaches_iso() {
        let (vol, _) = two_balls();
        let max = vol.value_range().1;
        for cell in [1, 4] {
            assert!(proxy_hull(&vol, max + 0.5, cell, &|_, _| {}).positions.is_empty());
        }
        assert!(proxy_hull(&vol, f64::NAN, 2, &|_, _| {}).positions.is_empty());
        let (mesh, _) = hull_for_vertex_target(&vol, max + 1.0, 1000, &|_, _| {});
        assert!(mesh.positions.is_empty());
        let mut broken = vol.clone();
        broken.dims = [41, 36, 32];
        assert!(proxy_hull(&broken, 0.0, 2, &|_, _| {}).positions.is_empty());
        // At the maximum exactly: the hull is there.
        assert!(!proxy_hull(&vol, max, 2, &|_, _| {}).positions.is_empty());
    }

    #[test]
    fn tiny_volumes_and_huge_cells() {
        let one = Volume::axis_aligned([1, 1, 1], [1.0; 3], [0.0; 3], Voxels::U8(vec![9]));
        for cell in [0, 1, 5] {
            let mesh = proxy_hull(&one, 9.0, cell, &|_, _| {});
            mesh.check_closed().unwrap();
            assert!(mesh.contains(DVec3::ZERO) && mesh.contains(DVec3::splat(0.49)));
        }
        let (vol, iso) = two_balls();
        assert_conservative(&vol, iso, 64);
        // A physical value that f32 cannot hold: exactly at iso counts,
        // just below it does not, although both round to the same f32.
        let voxels = Voxels::U16((0..27).map(|n| if n == 13 { 100 } else { 0 }).collect());
        let mut odd = Volume::axis_aligned([3, 3, 3], [1.0; 3], [0.0; 3], voxels);
        odd.intercept = 0.1;
        let at = odd.value(1, 1, 1);
        assert!((at as f32 as f64) < at);
        let mesh = proxy_hull(&odd, at, 1, &|_, _| {});
        mesh.check_closed().unwrap();
        assert!(mesh.contains(DVec3::ONE) && mesh.contains(DVec3::new(1.9, 0.1, 1.0)));
        assert!(proxy_hull(&odd, at.next_up(), 1, &|_, _| {}).positions.is_empty());
    }

    /// A head-like phantom: skin, skull shell, brain, ventricles; i16 HU-ish.
    fn head(dims: [u32; 3]) -> Volume {
        let c = dims.map(|n| (n as f64 - 1.0) / 2.0);
        let mut v = Vec::with_capacity(dims.iter().map(|&n| n as usize).product());
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let p = DVec3::new(
                        (i as f64 - c[0]) / c[0],
                        (j as f64 - c[1]) / c[1] / 1.15,
                        (k as f64 - c[2]) / c[2] / 0.9,
                    );
                    let r = p.length();
                    let vent = (DVec3::new(p.x.abs() - 0.12, p.y, p.z) * DVec3::new(3.0, 1.2, 2.0)).length();
                    let hu = if r > 0.92 {
                        -1000
                    } else if r > 0.86 {
                        40
                    } else if r > 0.78 {
                        1200
                    } else if vent < 0.3 {
                        10
                    } else {
                        35
                    };
                    v.push(hu);
                }
            }
        }
        Volume::axis_aligned(dims, [1.0; 3], [0.0; 3], Voxels::I16(v))
    }

    #[test]
    fn vertex_target_picks_the_nearest_neighbouring_cell() {
        let vol = head([96; 3]);
        for (iso, target) in [(-500.0, 3000), (-500.0, 12000), (300.0, 6000)] {
            let (mesh, cell) = hull_for_vertex_target(&vol, iso, target, &|_, _| {});
            mesh.check_closed().unwrap();
            let miss = |m: &Mesh| (m.vertex_count() as f64 - target as f64).abs();
            for other in [cell - 1, cell + 1].into_iter().filter(|&c| c >= 1) {
                let alt = proxy_hull(&vol, iso, other, &|_, _| {});
                assert!(
                    miss(&mesh) <= miss(&alt),
                    "target {target}: cell {cell} gives {}, cell {other} gives {}",
                    mesh.vertex_count(),
                    alt.vertex_count()
                );
            }
            assert!(miss(&mesh) < 0.5 * target as f64, "target {target}: {}", mesh.vertex_count());
        }
        // More than the finest cell can give: cell 1.
        let (mesh, cell) = hull_for_vertex_target(&vol, 300.0, 10_000_000, &|_, _| {});
        assert_eq!(cell, 1);
        assert_eq!(mesh.vertex_count(), proxy_hull(&vol, 300.0, 1, &|_, _| {}).vertex_count());
    }

    /// The voxel centres below `iso` that the proxy hull of cells `cell`
    /// encloses: only those within `2 cell + 1` of a voxel `>= iso` can be.
    fn enclosed_outside_voxels(vol: &Volume, iso: f64, cell: u32, mesh: &Mesh) -> Vec<DVec3> {
        let r = 2 * cell as i64 + 1;
        let d = vol.dims.map(|n| n as i64);
        let near = |i: i64, j: i64, k: i64| {
            let range = |c: i64, a: usize| (c - r).max(0)..=(c + r).min(d[a] - 1);
            range(k, 2)
                .any(|z| range(j, 1).any(|y| range(i, 0).any(|x| vol.value(x as u32, y as u32, z as u32) >= iso)))
        };
        let mut out = Vec::new();
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let v = DVec3::new(i as f64, j as f64, k as f64);
                    if vol.value(i as u32, j as u32, k as u32) < iso && near(i, j, k) && mesh.contains(v) {
                        out.push(v);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn enclosing_hull_encloses_every_voxel_of_the_fine_hull() {
        let (balls, balls_iso) = two_balls();
        // (fine cell, factor): coarse cells of 4, 6 and 5 voxels.
        let cases = [(balls, balls_iso, 1, 4), (head([26, 30, 24]), -500.0, 2, 3), (head([26, 30, 24]), 300.0, 1, 5)];
        let mut plain_misses = 0;
        for (vol, iso, fine, coarse) in cases {
            let fine_mesh = proxy_hull(&vol, iso, fine, &|_, _| {});
            let outer = enclosing_hull(&vol, iso, fine, coarse, &|_, _| {});
            outer.check_closed().unwrap();
            assert!(outer.is_outward());
            let counts = (fine_mesh.vertex_count(), outer.vertex_count());
            assert!(counts.1 > 0 && counts.1 < counts.0 / 2, "fine {fine}, coarse {coarse}: {counts:?}");
            for v in inside_voxels(&vol, iso) {
                assert!(outer.contains(v), "fine {fine}, coarse {coarse}: voxel {v} >= iso outside");
            }
            let enclosed = enclosed_outside_voxels(&vol, iso, fine, &fine_mesh);
            assert!(!enclosed.is_empty());
            for &v in &enclosed {
                assert!(outer.contains(v), "fine {fine}, coarse {coarse}: voxel {v} in the fine hull only");
            }
            // The plain hull of the coarse cells, for comparison.
            let plain = proxy_hull(&vol, iso, fine * coarse, &|_, _| {});
            plain_misses += enclosed.iter().filter(|&&v| !plain.contains(v)).count();
        }
        // Without the wider windows some voxels the fine hull holds are lost
        // (the test can tell).
        assert!(plain_misses > 0);
    }

    #[test]
    fn enclosing_hull_vertex_target_lands_near_it() {
        let vol = head([96; 3]);
        let (fine, cell) = hull_for_vertex_target(&vol, -500.0, 12000, &|_, _| {});
        let (outer, factor) = enclosing_hull_for_vertex_target(&vol, -500.0, cell, 1500, &|_, _| {});
        outer.check_closed().unwrap();
        assert!(factor > 1, "{factor}");
        assert!((outer.vertex_count() as f64 - 1500.0).abs() < 750.0, "{} vertices", outer.vertex_count());
        assert!(outer.vertex_count() * 4 < fine.vertex_count());
        assert_eq!(outer, enclosing_hull(&vol, -500.0, cell, factor, &|_, _| {}));
    }

    #[test]
    fn bounding_box_proxy() {
        let (vol, _) = two_balls();
        let b = box_mesh(&vol);
        assert_eq!((b.vertex_count(), b.triangle_count()), (8, 12));
        b.check_closed().unwrap();
        assert!(b.is_outward());
        assert!((b.signed_volume() - 40.0 * 36.0 * 32.0).abs() < 1e-6);
        let (lo, hi) = b.bounds().unwrap();
        assert_eq!(lo, DVec3::splat(-0.5));
        assert_eq!(hi, DVec3::new(39.5, 35.5, 31.5));
    }

    /// Timings for the report (a debug build on whatever machine runs it):
    /// `cargo test -p loupe-engine --lib mesh::hull -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn report_vertex_targets_on_a_256_head() {
        let vol = head([256; 3]);
        for target in [8_000, 30_000, 60_000, 95_000] {
            let t = std::time::Instant::now();
            let (mesh, cell) = hull_for_vertex_target(&vol, -500.0, target, &|_, _| {});
            let secs = t.elapsed().as_secs_f64();
            mesh.check_closed().unwrap();
            println!(
                "target {target}: cell {cell}, {} vertices, {} triangles, {secs:.2} s",
                mesh.vertex_count(),
                mesh.triangle_count()
            );
        }
        for cell in 1..=6 {
            let t = std::time::Instant::now();
            let mesh = proxy_hull(&vol, -500.0, cell, &|_, _| {});
            println!("256^3, cell {cell}: {} vertices, {:.2} s", mesh.vertex_count(), t.elapsed().as_secs_f64());
        }
        let big = head([512, 512, 345]);
        for cell in [1, 2, 4, 8] {
            let t = std::time::Instant::now();
            let mesh = proxy_hull(&big, -500.0, cell, &|_, _| {});
            let secs = t.elapsed().as_secs_f64();
            println!("512x512x345, cell {cell}: {} vertices, {secs:.2} s", mesh.vertex_count());
        }
    }
}
