//! Mesh to volume: the voxelizer that turns a surface mesh (the Stanford
//! bunny of the user studies, any OBJ or OFF) into a `Volume`, and the
//! OFF reader it is fed from. Plain data; no GPU code here.
//!
//! Inside is decided by ray parity along each of the three axes on a grid
//! `SUPERSAMPLE` times finer than the voxels, and a sample counts as inside
//! when at least two of the three rays agree. A scanned mesh such as the
//! bunny has holes in its base; a hole spoils the parity of the rays that
//! pass through it along one axis only, so the vote mends it. Each voxel's
//! value is the inside fraction of its samples (0 to 255): edges come out
//! antialiased, which the raycaster's gradients need.

use std::path::Path;

use glam::DVec3;

use super::{Mesh, MeshError};
use crate::volume::{Volume, Voxels};

/// Samples per voxel along each axis.
pub const SUPERSAMPLE: usize = 2;

/// The voxel grid to fill: at most `max_side` voxels along the mesh's
/// longest extent, with `margin` empty voxels on every side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoxelGrid {
    pub max_side: u32,
    pub margin: u32,
}

/// Voxelizes `mesh` into a u8 volume whose index-to-patient affine keeps the
/// mesh's own units and placement (isotropic voxels).
pub fn voxelize(mesh: &Mesh, grid: VoxelGrid) -> Result<Volume, MeshError> {
    let bad = |value: String, expected: &'static str| MeshError::Voxelize { value, expected };
    if !(8..=1024).contains(&grid.max_side) || grid.margin > 64 {
        return Err(bad(format!("{grid:?}"), "max_side 8 to 1024 and margin up to 64"));
    }
    let Some((lo, hi)) = mesh.bounds().filter(|_| !mesh.is_empty()) else {
        return Err(bad("an empty mesh".into(), "a mesh with at least one triangle"));
    };
    let extent = hi - lo;
    let longest = extent.max_element();
    if !(longest.is_finite() && longest > 0.0) {
        return Err(bad(format!("bounds {lo} to {hi}"), "a mesh with a finite, non-zero extent"));
    }
    let inner = grid.max_side - 2 * grid.margin.min(grid.max_side / 4);
    let margin = (grid.max_side - inner) / 2;
    let voxel = longest / inner as f64;
    let dims: [u32; 3] = std::array::from_fn(|a| ((extent[a] / voxel).ceil() as u32).max(1) + 2 * margin);
    // The grid is centred on the mesh, so the margin is the same on both sides.
    let span = DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) * voxel;
    let corner = (lo + hi) * 0.5 - span * 0.5;
    let n: [usize; 3] = dims.map(|d| d as usize * SUPERSAMPLE);
    let step = voxel / SUPERSAMPLE as f64;
    let triangles: Vec<[DVec3; 3]> = mesh.triangles().collect();
    let mut votes = vec![0u8; n[0] * n[1] * n[2]];
    for axis in 0..3 {
        parity_along(axis, &triangles, corner, step, n, &mut votes);
    }
    let mut values = vec![0u8; dims.iter().map(|&d| d as usize).product()];
    let per_voxel = SUPERSAMPLE.pow(3);
    for (k, plane) in values.chunks_mut(dims[0] as usize * dims[1] as usize).enumerate() {
        for (j, row) in plane.chunks_mut(dims[0] as usize).enumerate() {
            for (i, v) in row.iter_mut().enumerate() {
                let mut inside = 0;
                for dz in 0..SUPERSAMPLE {
                    for dy in 0..SUPERSAMPLE {
                        for dx in 0..SUPERSAMPLE {
                            let (x, y, z) = (i * SUPERSAMPLE + dx, j * SUPERSAMPLE + dy, k * SUPERSAMPLE + dz);
                            inside += usize::from(votes[x + n[0] * (y + n[1] * z)] >= 2);
                        }
                    }
                }
                *v = (inside * 255 / per_voxel) as u8;
            }
        }
    }
    let origin = corner + DVec3::splat(voxel * 0.5);
    Ok(Volume::axis_aligned(dims, [voxel; 3], origin.to_array(), Voxels::U8(values)))
}

/// Casts one ray per sample column along `axis` and adds one vote to each
/// sample between an odd and the next even crossing.
fn parity_along(axis: usize, triangles: &[[DVec3; 3]], corner: DVec3, step: f64, n: [usize; 3], votes: &mut [u8]) {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let (nu, nv) = (n[u], n[v]);
    // Triangles binned by the columns their projection covers.
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nu * nv];
    let cell = |x: f64, c: f64, m: usize| (((x - c) / step - 0.5).max(0.0) as usize).min(m - 1);
    for (t, tri) in triangles.iter().enumerate() {
        let (mut lo, mut hi) = (tri[0], tri[0]);
        for p in &tri[1..] {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let (u0, u1) = (cell(lo[u], corner[u], nu), cell(hi[u], corner[u], nu) + 1);
        let (v0, v1) = (cell(lo[v], corner[v], nv), cell(hi[v], corner[v], nv) + 1);
        for b in v0..=v1.min(nv - 1) {
            for a in u0..=u1.min(nu - 1) {
                bins[a + nu * b].push(t as u32);
            }
        }
    }
    let mut hits = Vec::new();
    for b in 0..nv {
        for a in 0..nu {
            // Sample centres, nudged off the lattice so rays miss edges and vertices.
            let pu = corner[u] + (a as f64 + 0.5) * step + step * 1.234e-4;
            let pv = corner[v] + (b as f64 + 0.5) * step + step * 2.718e-4;
            hits.clear();
            for &t in &bins[a + nu * b] {
                if let Some(h) = crossing(&triangles[t as usize], axis, u, v, pu, pv) {
                    hits.push(h);
                }
            }
            hits.sort_by(f64::total_cmp);
            for pair in hits.chunks_exact(2) {
                let first = ((pair[0] - corner[axis]) / step - 0.5).ceil().max(0.0) as usize;
                let last = ((pair[1] - corner[axis]) / step - 0.5).floor();
                if last < 0.0 {
                    continue;
                }
                for s in first..=(last as usize).min(n[axis] - 1) {
                    let mut idx = [0usize; 3];
                    idx[axis] = s;
                    idx[u] = a;
                    idx[v] = b;
                    let i = idx[0] + n[0] * (idx[1] + n[1] * idx[2]);
                    votes[i] += 1;
                }
            }
        }
    }
}

/// Where the line `(u, v) = (pu, pv)` along `axis` crosses the triangle, if it does.
fn crossing(tri: &[DVec3; 3], axis: usize, u: usize, v: usize, pu: f64, pv: f64) -> Option<f64> {
    let p = |k: usize| (tri[k][u] - pu, tri[k][v] - pv);
    let (a, b, c) = (p(0), p(1), p(2));
    let edge = |(x0, y0): (f64, f64), (x1, y1): (f64, f64)| x0 * y1 - x1 * y0;
    let (w0, w1, w2) = (edge(b, c), edge(c, a), edge(a, b));
    let same = (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0) || (w0 <= 0.0 && w1 <= 0.0 && w2 <= 0.0);
    let sum = w0 + w1 + w2;
    if !same || sum.abs() < 1e-300 {
        return None;
    }
    Some((w0 * tri[0][axis] + w1 * tri[1][axis] + w2 * tri[2][axis]) / sum)
}

/// Reads an Object File Format mesh (`OFF`, then vertex, face and edge
/// counts, the vertices, then faces as `n i0 .. in-1`; polygons are fanned
/// into triangles; `#` starts a comment).
pub fn load_off(path: &Path) -> Result<Mesh, MeshError> {
    let text = std::fs::read_to_string(path).map_err(|source| MeshError::Io { path: path.to_path_buf(), source })?;
    parse_off(&text).map_err(|reason| MeshError::OffParse { path: path.to_path_buf(), reason })
}

/// The OFF text's mesh, or what is wrong with it (and where).
pub fn parse_off(text: &str) -> Result<Mesh, String> {
    let mut words = text
        .lines()
        .enumerate()
        .flat_map(|(l, line)| line.split('#').next().unwrap_or("").split_whitespace().map(move |w| (l + 1, w)));
    match words.next() {
        Some((_, "OFF")) => {}
        other => return Err(format!("line {}: expected the header OFF", other.map_or(1, |w| w.0))),
    }
    let mut number = |what: &str| -> Result<(usize, f64), String> {
        let (line, w) = words.next().ok_or_else(|| format!("the file ends before {what}"))?;
        w.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .map(|x| (line, x))
            .ok_or_else(|| format!("line {line}: {what}: expected a number, found {w:?}"))
    };
    let count = |(line, x): (usize, f64), what: &str| {
        if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
            Ok(x as usize)
        } else {
            Err(format!("line {line}: {what}: expected a whole number, found {x}"))
        }
    };
    let nv = count(number("the vertex count")?, "vertex count")?;
    let nf = count(number("the face count")?, "face count")?;
    number("the edge count")?;
    let mut positions = Vec::with_capacity(nv.min(1 << 24));
    for _ in 0..nv {
        let p = [number("a vertex")?.1, number("a vertex")?.1, number("a vertex")?.1];
        positions.push(p.map(|c| c as f32));
    }
    let mut indices = Vec::with_capacity(nf.min(1 << 24) * 3);
    for f in 0..nf {
        let k = count(number("a face's corner count")?, "face corner count")?;
        let mut corners = Vec::with_capacity(k.min(64));
        for _ in 0..k {
            let (line, x) = number("a face index")?;
            let i = count((line, x), "face index")?;
            if i >= nv {
                return Err(format!("line {line}: face {f}: index {i} refers past the {nv} vertices"));
            }
            corners.push(i as u32);
        }
        for w in 1..k.saturating_sub(1) {
            indices.extend([corners[0], corners[w], corners[w + 1]]);
        }
    }
    Ok(Mesh { positions, indices })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::box_mesh;

    /// A closed box `dims` mm on a side, corner at (-0.5, -0.5, -0.5).
    fn cuboid(dims: [u32; 3]) -> Mesh {
        let n = dims.iter().map(|&d| d as usize).product();
        box_mesh(&Volume::axis_aligned(dims, [1.0; 3], [0.0; 3], Voxels::U8(vec![0; n])))
    }

    #[test]
    fn a_box_fills_its_voxels_and_leaves_the_margin_empty() {
        let v = voxelize(&cuboid([40, 20, 10]), VoxelGrid { max_side: 24, margin: 2 }).unwrap();
        assert_eq!(v.dims, [24, 14, 9], "20 voxels of 2 mm along x, 10 along y, 5 along z, plus the margins");
        let Voxels::U8(d) = &v.voxels else { panic!() };
        let at = |i: u32, j: u32, k: u32| d[(i + 24 * (j + 14 * k)) as usize];
        assert_eq!(at(12, 7, 4), 255, "the middle is inside");
        assert_eq!(at(0, 0, 0), 0, "the margin is empty");
        assert_eq!(at(1, 7, 4), 0);
        let inside: f64 = d.iter().map(|&x| x as f64 / 255.0).sum::<f64>() * 8.0;
        assert!((inside - 8000.0).abs() < 8000.0 * 0.08, "the box's volume, 8000 mm³: {inside}");
    }

    #[test]
    fn a_hole_in_one_face_is_mended_by_the_vote() {
        let mut mesh = cuboid([20, 20, 20]);
        // Drop the first two triangles: one face of the box is open.
        mesh.indices.drain(0..6);
        let v = voxelize(&mesh, VoxelGrid { max_side: 16, margin: 2 }).unwrap();
        let Voxels::U8(d) = &v.voxels else { panic!() };
        let full = d.iter().filter(|&&x| x == 255).count();
        assert!(full >= 10 * 10 * 10, "the inside stays filled: {full} voxels");
        assert_eq!(d[0], 0);
    }

    #[test]
    fn off_files_are_read_and_bad_ones_named() {
        let m = parse_off("OFF\n# a square\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n").unwrap();
        assert_eq!(m.indices, vec![0, 1, 2, 0, 2, 3]);
        assert_eq!(m.positions[2], [1.0, 1.0, 0.0]);
        let e = parse_off("OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 7\n").unwrap_err();
        assert!(e.contains("line 6") && e.contains("index 7"), "{e}");
        assert!(parse_off("PLY\n").unwrap_err().contains("header OFF"));
        assert!(parse_off("OFF\n3 1\n").unwrap_err().contains("ends before"));
    }
}
