//! Marching cubes over a regular scalar grid, with a case table that is
//! generated, not typed in, so that the surface is watertight by construction.
//!
//! The table is derived from one rule per cube face: on a face, the surface
//! crosses the edges whose two corners differ, and the crossings are joined
//! into directed segments that keep the inside corners on one side (on a face
//! with two diagonally opposite inside corners, each inside corner is cut
//! off on its own). Two cubes that share a face apply the same rule to the
//! same four corners and walk the face in opposite directions, so they
//! produce the same segments, reversed. Chaining a cube's segments gives
//! closed loops; each loop is triangulated as a fan from an apex chosen so
//! that no fan diagonal joins two vertices lying on one cube face (such a
//! diagonal could also be made by the neighbouring cube, and the edge would
//! then be used four times). Every mesh edge is therefore either a face
//! segment, used once by each of the two cubes that share the face, or a fan
//! diagonal, used twice inside one cube: the mesh is closed and consistently
//! oriented wherever the grid's border nodes are outside.

use std::sync::OnceLock;

use glam::DVec3;

use super::{Mesh, MeshError};

/// Samples on a regular grid. Node `(i, j, k)` holds `values[i + dims[0] * (j + dims[1] * k)]`
/// and sits at `origin + (i, j, k) * cell`.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarGrid {
    pub dims: [usize; 3],
    pub values: Vec<f32>,
    pub origin: [f64; 3],
    pub cell: [f64; 3],
}

impl ScalarGrid {
    /// A grid whose value count matches its dims and whose geometry is finite,
    /// with positive cell sizes.
    pub fn new(dims: [usize; 3], values: Vec<f32>, origin: [f64; 3], cell: [f64; 3]) -> Result<Self, MeshError> {
        let expected = node_count(dims);
        if expected != Some(values.len()) {
            return Err(MeshError::GridSize { dims, expected: expected.unwrap_or(usize::MAX), got: values.len() });
        }
        if origin.iter().any(|o| !o.is_finite()) {
            return Err(MeshError::GridGeometry { field: "origin", value: origin });
        }
        if cell.iter().any(|c| !c.is_finite() || *c <= 0.0) {
            return Err(MeshError::GridGeometry { field: "cell", value: cell });
        }
        Ok(ScalarGrid { dims, values, origin, cell })
    }

    /// Samples `f` at every node position.
    pub fn from_fn(dims: [usize; 3], origin: [f64; 3], cell: [f64; 3], mut f: impl FnMut(DVec3) -> f32) -> Self {
        let mut values = Vec::with_capacity(node_count(dims).unwrap_or(0));
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    values.push(f(node_position(origin, cell, [i, j, k])));
                }
            }
        }
        ScalarGrid { dims, values, origin, cell }
    }

    /// The grid with one extra node of value `pad` on every side (origin moved
    /// one cell down). With `pad` below the iso value, marching cubes of the
    /// result is a closed surface.
    pub fn padded(&self, pad: f32) -> ScalarGrid {
        let [nx, ny, nz] = self.dims;
        let dims = [nx + 2, ny + 2, nz + 2];
        let mut values = vec![pad; node_count(dims).unwrap_or(0)];
        if self.is_consistent() {
            for k in 0..nz {
                for j in 0..ny {
                    let src = nx * (j + ny * k);
                    let dst = 1 + dims[0] * (j + 1 + dims[1] * (k + 1));
                    values[dst..dst + nx].copy_from_slice(&self.values[src..src + nx]);
                }
            }
        }
        let origin = [0, 1, 2].map(|a| self.origin[a] - self.cell[a]);
        ScalarGrid { dims, values, origin, cell: self.cell }
    }

    /// Position of node `(i, j, k)`.
    pub fn node_position(&self, ijk: [usize; 3]) -> DVec3 {
        node_position(self.origin, self.cell, ijk)
    }

    fn is_consistent(&self) -> bool {
        node_count(self.dims) == Some(self.values.len())
    }
}

fn node_count(dims: [usize; 3]) -> Option<usize> {
    dims[0].checked_mul(dims[1])?.checked_mul(dims[2])
}

fn node_position(origin: [f64; 3], cell: [f64; 3], ijk: [usize; 3]) -> DVec3 {
    DVec3::new(
        origin[0] + ijk[0] as f64 * cell[0],
        origin[1] + ijk[1] as f64 * cell[1],
        origin[2] + ijk[2] as f64 * cell[2],
    )
}

/// The iso-surface `value = iso` of `field`, nodes with `value >= iso` inside
/// (NaN is outside), triangles counter-clockwise seen from outside. One
/// vertex per crossed grid edge, placed by linear interpolation. A grid whose
/// value count does not match its dims gives an empty mesh (`ScalarGrid::new`
/// rejects such grids).
pub fn marching_cubes(field: &ScalarGrid, iso: f64) -> Mesh {
    marching_cubes_with_progress(field, iso, &mut |_, _| {})
}

/// `marching_cubes`, calling `progress(done, total)` once per slab of cubes.
pub(crate) fn marching_cubes_with_progress(
    field: &ScalarGrid,
    iso: f64,
    progress: &mut dyn FnMut(usize, usize),
) -> Mesh {
    let [nx, ny, nz] = field.dims;
    if nx < 2 || ny < 2 || nz < 2 || !field.is_consistent() {
        return Mesh::default();
    }
    let table = case_table();
    let layer = nx * ny;
    // Inside flags of the slab's two node layers, each node tested once.
    let flags = |z: usize, out: &mut Vec<bool>| {
        out.clear();
        out.extend(field.values[z * layer..(z + 1) * layer].iter().map(|&v| v as f64 >= iso));
    };
    let (mut below, mut above) = (Vec::with_capacity(layer), Vec::with_capacity(layer));
    flags(0, &mut above);
    // The four corners of a cube at one x, as corner bits of the cube whose
    // low x they are (bit 2y + 4z); the next cube sees them shifted by one.
    let mut column = vec![0u8; nx];

    let mut builder = Builder {
        field,
        iso,
        lo: vec![u32::MAX; 2 * layer],
        hi: vec![u32::MAX; 2 * layer],
        zed: vec![u32::MAX; layer],
        mesh: Mesh::default(),
    };
    for z in 0..nz - 1 {
        std::mem::swap(&mut below, &mut above);
        flags(z + 1, &mut above);
        for y in 0..ny - 1 {
            let (r0, r1) = (y * nx, (y + 1) * nx);
            for (x, c) in column.iter_mut().enumerate() {
                *c = below[r0 + x] as u8
                    | (below[r1 + x] as u8) << 2
                    | (above[r0 + x] as u8) << 4
                    | (above[r1 + x] as u8) << 6;
            }
            for x in 0..nx - 1 {
                let case = (column[x] | column[x + 1] << 1) as usize;
                if case == 0 || case == 255 {
                    continue;
                }
                for tri in table.triangles(case) {
                    let v = tri.map(|e| builder.vertex([x, y, z], e as usize, &table.edges));
                    builder.mesh.indices.extend_from_slice(&v);
                }
            }
        }
        std::mem::swap(&mut builder.lo, &mut builder.hi);
        builder.hi.fill(u32::MAX);
        builder.zed.fill(u32::MAX);
        progress(z + 1, nz - 1);
    }
    builder.mesh
}

/// Per-slab vertex caches: x and y edges of the slab's lower and upper node
/// layers (two slots per node), and the z edges between them.
struct Builder<'a> {
    field: &'a ScalarGrid,
    iso: f64,
    lo: Vec<u32>,
    hi: Vec<u32>,
    zed: Vec<u32>,
    mesh: Mesh,
}

impl Builder<'_> {
    fn vertex(&mut self, cube: [usize; 3], edge: usize, edges: &[Edge; 12]) -> u32 {
        let [nx, ny, _] = self.field.dims;
        let e = edges[edge];
        let [dx, dy, dz] = corner_xyz(e.a);
        let node = [cube[0] + dx, cube[1] + dy, cube[2] + dz];
        let column = node[0] + nx * node[1];
        let slot = match (e.axis, dz) {
            (2, _) => &mut self.zed[column],
            (axis, 0) => &mut self.lo[2 * column + axis],
            (axis, _) => &mut self.hi[2 * column + axis],
        };
        if *slot != u32::MAX {
            return *slot;
        }
        let ia = node[0] + nx * (node[1] + ny * node[2]);
        let step = [1, nx, nx * ny][e.axis];
        let va = self.field.values[ia] as f64;
        let vb = self.field.values[ia + step] as f64;
        // One end is >= iso and the other is not, so vb != va unless a value
        // is infinite or NaN: those cross at the midpoint.
        let t = (self.iso - va) / (vb - va);
        let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.5 };
        let mut p = self.field.node_position(node);
        p[e.axis] += t * self.field.cell[e.axis];
        let id = self.mesh.positions.len() as u32;
        self.mesh.positions.push(p.as_vec3().to_array());
        *slot = id;
        id
    }
}

/// Corner `c` of a cube is at offset `(c & 1, (c >> 1) & 1, (c >> 2) & 1)`.
fn corner_xyz(c: usize) -> [usize; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

/// A cube edge from corner `a` to corner `b()`, one step along `axis`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Edge {
    pub a: usize,
    pub axis: usize,
}

impl Edge {
    #[cfg(test)]
    fn b(&self) -> usize {
        self.a | (1 << self.axis)
    }
}

/// The six faces of the unit cube as corner cycles, counter-clockwise seen
/// from outside the cube. Face `2 * axis + side` is the face at
/// `coordinate[axis] == side`.
pub(crate) fn face_cycles() -> [[usize; 4]; 6] {
    let mut faces = [[0; 4]; 6];
    for a in 0..3 {
        // (a, p, q) is a right-handed cyclic order, so (0,0),(1,0),(1,1),(0,1)
        // in the (p, q) plane turns counter-clockwise about +a.
        let (p, q) = ((a + 1) % 3, (a + 2) % 3);
        for side in 0..2 {
            let mut cycle = [(0, 0), (1, 0), (1, 1), (0, 1)].map(|(u, v)| (side << a) | (u << p) | (v << q));
            if side == 0 {
                cycle.reverse();
            }
            faces[2 * a + side] = cycle;
        }
    }
    faces
}

pub(crate) struct CaseTable {
    pub edges: [Edge; 12],
    /// Triangles of case `c` (bit `i` set = corner `i` inside) are
    /// `tris[start[c]..start[c + 1]]`, as cube edge indices.
    start: [usize; 257],
    tris: Vec<[u8; 3]>,
}

impl CaseTable {
    pub fn triangles(&self, case: usize) -> &[[u8; 3]] {
        &self.tris[self.start[case]..self.start[case + 1]]
    }
}

pub(crate) fn case_table() -> &'static CaseTable {
    static TABLE: OnceLock<CaseTable> = OnceLock::new();
    TABLE.get_or_init(build_case_table)
}

fn build_case_table() -> CaseTable {
    let mut edges = [Edge { a: 0, axis: 0 }; 12];
    let mut edge_of = [[usize::MAX; 8]; 8];
    let mut n = 0;
    for axis in 0..3 {
        for a in (0..8).filter(|c| c & (1 << axis) == 0) {
            let b = a | (1 << axis);
            edges[n] = Edge { a, axis };
            edge_of[a][b] = n;
            edge_of[b][a] = n;
            n += 1;
        }
    }
    let faces = face_cycles();
    let mut edge_faces = [0u8; 12];
    for (f, cycle) in faces.iter().enumerate() {
        for i in 0..4 {
            edge_faces[edge_of[cycle[i]][cycle[(i + 1) % 4]]] |= 1 << f;
        }
    }
    let share_face = |e1: usize, e2: usize| edge_faces[e1] & edge_faces[e2] != 0;

    let mut start = [0; 257];
    let mut tris = Vec::new();
    for case in 0..256usize {
        let inside = |c: usize| case & (1 << c) != 0;
        // next[e] = the cube edge where the segment that starts on edge e ends.
        let mut next = [usize::MAX; 12];
        for cycle in &faces {
            let side = |i: usize| (cycle[i % 4], cycle[(i + 1) % 4]);
            for i in 0..4 {
                let (a, b) = side(i);
                if inside(a) || !inside(b) {
                    continue;
                }
                // Entering the inside at side i: leave it at the first
                // inside-to-outside side after it. On an ambiguous face this
                // cuts off each inside corner separately. One exists, as the
                // cycle returns to the outside corner `a`.
                if let Some(j) = (i + 1..i + 4).find(|&j| inside(side(j).0) && !inside(side(j).1)) {
                    let (c, d) = side(j);
                    next[edge_of[a][b]] = edge_of[c][d];
                }
            }
        }
        let mut seen = [false; 12];
        for first in 0..12 {
            if next[first] == usize::MAX || seen[first] {
                continue;
            }
            let mut lp = Vec::new();
            let mut e = first;
            while !seen[e] && e != usize::MAX {
                seen[e] = true;
                lp.push(e);
                e = next[e];
            }
            let len = lp.len();
            let apex = (0..len)
                .find(|&k| (2..len.saturating_sub(1)).all(|i| !share_face(lp[k], lp[(k + i) % len])))
                .unwrap_or(0);
            for i in 1..len.saturating_sub(1) {
                let tri = [lp[apex], lp[(apex + i) % len], lp[(apex + i + 1) % len]];
                tris.push(tri.map(|e| e as u8));
            }
        }
        start[case + 1] = tris.len();
    }
    CaseTable { edges, start, tris }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use std::f64::consts::PI;

    use crate::mesh::test_rng::Lcg;

    impl Lcg {
        fn below(&mut self, n: usize) -> usize {
            (self.next_f64() * n as f64) as usize
        }
    }

    fn assert_closed_outward(mesh: &Mesh) {
        if let Err(e) = mesh.check_closed() {
            panic!("{e}");
        }
        assert!(mesh.triangle_count() > 0);
        assert!(mesh.is_outward(), "signed volume {}", mesh.signed_volume());
        assert!(mesh.positions.iter().flatten().all(|c| c.is_finite()));
    }

    #[test]
    fn table_loops_use_crossed_edges_and_no_same_face_diagonals() {
        let table = case_table();
        assert_eq!(table.triangles(0).len(), 0);
        assert_eq!(table.triangles(255).len(), 0);
        for case in 1..255 {
            let tris = table.triangles(case);
            assert!(!tris.is_empty(), "case {case}");
            for tri in tris {
                for &e in tri {
                    let e = table.edges[e as usize];
                    let (a, b) = (case >> e.a & 1, case >> e.b() & 1);
                    assert_ne!(a, b, "case {case}: edge {e:?} is not crossed");
                }
            }
        }
        // Within a cube, a triangle edge joining two cube edges of one face
        // must be that face's segment (used once; the neighbour uses it
        // reversed), and any other triangle edge an interior diagonal (used
        // twice, both inside this cube).
        let on_face = |e: u8, f: &[usize; 4]| {
            let e = table.edges[e as usize];
            f.contains(&e.a) && f.contains(&e.b())
        };
        for case in 1..255 {
            let mut uses: HashMap<(u8, u8), u32> = HashMap::new();
            for t in table.triangles(case) {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    *uses.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
            for ((a, b), n) in uses {
                let shared = face_cycles().iter().any(|f| on_face(a, f) && on_face(b, f));
                assert_eq!(n, if shared { 1 } else { 2 }, "case {case}: edge ({a}, {b})");
            }
        }
        // A single inside corner is cut off by one triangle; its normal points
        // away from the corner.
        let t = table.triangles(1);
        assert_eq!(t.len(), 1);
        let mid = |e: u8| {
            let e = table.edges[e as usize];
            let (a, b) = (corner_xyz(e.a), corner_xyz(e.b()));
            DVec3::new(a[0] as f64 + b[0] as f64, a[1] as f64 + b[1] as f64, a[2] as f64 + b[2] as f64) * 0.5
        };
        let [p, q, r] = t[0].map(mid);
        assert!((q - p).cross(r - p).dot(DVec3::ONE) > 0.0);
    }

    #[test]
    fn face_cycles_are_counter_clockwise_from_outside() {
        for (f, cycle) in face_cycles().iter().enumerate() {
            let pos = |c: usize| {
                let [x, y, z] = corner_xyz(c);
                DVec3::new(x as f64, y as f64, z as f64)
            };
            let n = (pos(cycle[1]) - pos(cycle[0])).cross(pos(cycle[2]) - pos(cycle[1]));
            let centre = cycle.iter().map(|&c| pos(c)).sum::<DVec3>() * 0.25;
            assert!(n.dot(centre - DVec3::splat(0.5)) > 0.0, "face {f}");
        }
    }

    #[test]
    fn sphere_is_closed_outward_with_the_right_volume() {
        let r = 20.0;
        let c = DVec3::splat(31.5);
        let grid = ScalarGrid::from_fn([64; 3], [0.0; 3], [1.0; 3], |p| (r - (p - c).length()) as f32);
        let mesh = marching_cubes(&grid, 0.0);
        assert_closed_outward(&mesh);
        assert_eq!(mesh.euler_characteristic(), 2);
        let exact = 4.0 / 3.0 * PI * r * r * r;
        let rel = (mesh.signed_volume() - exact).abs() / exact;
        assert!(rel < 0.01, "volume {} vs {exact}", mesh.signed_volume());
        let (lo, hi) = mesh.bounds().unwrap();
        assert!((lo - (c - r)).abs().max_element() < 0.05 && (hi - (c + r)).abs().max_element() < 0.05);
    }

    #[test]
    fn anisotropic_cells_scale_the_volume() {
        // The same sphere sampled with cells 0.5 x 1 x 2: an ellipsoid in space.
        let grid = ScalarGrid::from_fn([64; 3], [0.0; 3], [0.5, 1.0, 2.0], |p| {
            let q = DVec3::new(p.x / 0.5, p.y, p.z / 2.0) - DVec3::splat(31.5);
            (20.0 - q.length()) as f32
        });
        let mesh = marching_cubes(&grid, 0.0);
        assert_closed_outward(&mesh);
        let exact = 4.0 / 3.0 * PI * 8000.0;
        assert!((mesh.signed_volume() - exact).abs() / exact < 0.01);
    }

    #[test]
    fn torus_has_genus_one() {
        let (big, small) = (18.0, 7.0);
        let c = DVec3::splat(31.5);
        let grid = ScalarGrid::from_fn([64; 3], [0.0; 3], [1.0; 3], |p| {
            let q = p - c;
            let ring = (q.x * q.x + q.y * q.y).sqrt() - big;
            (small - (ring * ring + q.z * q.z).sqrt()) as f32
        });
        let mesh = marching_cubes(&grid, 0.0);
        assert_closed_outward(&mesh);
        assert_eq!(mesh.euler_characteristic(), 0);
        let exact = 2.0 * PI * PI * big * small * small;
        assert!((mesh.signed_volume() - exact).abs() / exact < 0.01);
    }

    #[test]
    fn padded_noise_is_always_closed() {
        let mut rng = Lcg(0x1234_5678_9abc_def0);
        for trial in 0..400 {
            let dims = [2 + rng.below(7), 2 + rng.below(7), 2 + rng.below(7)];
            let n = dims[0] * dims[1] * dims[2];
            // Some trials quantize to a few levels, so that values equal the
            // iso value exactly and interpolated vertices coincide.
            let levels = [0, 2, 3][trial % 3];
            let values: Vec<f32> = (0..n)
                .map(|_| {
                    let v = rng.next_f64();
                    if levels == 0 {
                        v as f32
                    } else {
                        ((v * levels as f64).floor() / (levels - 1) as f64) as f32
                    }
                })
                .collect();
            let cell = [0.5 + rng.next_f64(), 0.5 + rng.next_f64(), 0.5 + rng.next_f64()];
            let grid = ScalarGrid::new(dims, values, [rng.next_f64() * 10.0, 0.0, -3.0], cell).unwrap();
            let iso = if levels == 0 { rng.next_f64() } else { 0.5 };
            let mesh = marching_cubes(&grid.padded(f32::MIN), iso);
            if let Err(e) = mesh.check_closed() {
                panic!("trial {trial}, dims {dims:?}: {e}");
            }
            let any_inside = grid.values.iter().any(|&v| v as f64 >= iso);
            assert_eq!(mesh.triangle_count() > 0, any_inside, "trial {trial}");
            if any_inside {
                assert!(mesh.signed_volume() > 0.0, "trial {trial}: {}", mesh.signed_volume());
            }
            assert!(mesh.positions.iter().flatten().all(|c| c.is_finite()));
        }
    }

    /// A 2x2x2 block of nodes with the given inside corners, padded.
    fn block(inside: &[usize]) -> Mesh {
        let mut values = vec![0.0f32; 8];
        for &c in inside {
            values[c] = 1.0;
        }
        let grid = ScalarGrid::new([2, 2, 2], values, [0.0; 3], [1.0; 3]).unwrap();
        marching_cubes(&grid.padded(0.0), 0.5)
    }

    #[test]
    fn ambiguous_faces_separate_inside_corners() {
        // Diagonally opposite inside corners on the face z = 0: two blobs.
        let two = block(&[0, 3]);
        assert_closed_outward(&two);
        assert_eq!(two.euler_characteristic(), 4);
        // Two columns through both z faces, diagonal on each: still two.
        let columns = block(&[0, 3, 4, 7]);
        assert_closed_outward(&columns);
        assert_eq!(columns.euler_characteristic(), 4);
        // Opposite corners of the cube's body diagonal: two blobs.
        let body = block(&[0, 7]);
        assert_closed_outward(&body);
        assert_eq!(body.euler_characteristic(), 4);
    }

    #[test]
    fn outside_corners_of_an_ambiguous_face_join_into_one_cavity() {
        // A 4x4x4 inside block with two outside nodes diagonal on a face of a
        // cube: one cavity (Euler characteristic 2 + 2); cutting off the
        // inside corners separately is what joins the outside ones.
        let mut values = vec![1.0f32; 64];
        values[1 + 4 * (1 + 4)] = 0.0;
        values[2 + 4 * (2 + 4)] = 0.0;
        let grid = ScalarGrid::new([4, 4, 4], values, [0.0; 3], [1.0; 3]).unwrap();
        let mesh = marching_cubes(&grid.padded(0.0), 0.5);
        assert_closed_outward(&mesh);
        assert_eq!(mesh.euler_characteristic(), 4);
    }

    #[test]
    fn two_touching_spheres() {
        let r = 10.0;
        let (a, b) = (DVec3::new(16.0, 20.0, 20.0), DVec3::new(36.0, 20.0, 20.0));
        let grid = ScalarGrid::from_fn([53, 41, 41], [0.0; 3], [1.0; 3], |p| {
            (r - (p - a).length()).max(r - (p - b).length()) as f32
        });
        let mesh = marching_cubes(&grid, 0.0);
        assert_closed_outward(&mesh);
        let exact = 2.0 * 4.0 / 3.0 * PI * r * r * r;
        assert!((mesh.signed_volume() - exact).abs() / exact < 0.02);
        // The touching point lies on a grid node (26, 20, 20) with value 0 =
        // iso: inside, and it joins the two balls.
        assert_eq!(mesh.euler_characteristic(), 2);
    }

    #[test]
    fn constant_box() {
        let grid = ScalarGrid::new([10, 10, 10], vec![1.0; 1000], [0.0; 3], [1.0; 3]).unwrap();
        assert!(marching_cubes(&grid, 0.5).positions.is_empty(), "no border, no crossing");
        let mesh = marching_cubes(&grid.padded(0.0), 0.5);
        assert_closed_outward(&mesh);
        // The box [-0.5, 9.5]^3 less what marching cubes cuts at its rims:
        // a prism of cross-section 1/8 along each of the 12 edges (length 9
        // between corner nodes) and at each of the 8 corners a cell eighth
        // (1/8) that keeps only its tetrahedron (1/48).
        let exact = 1000.0 - 12.0 * 9.0 / 8.0 - 8.0 * (1.0 / 8.0 - 1.0 / 48.0);
        assert!((mesh.signed_volume() - exact).abs() < 1e-6, "{}", mesh.signed_volume());
        assert_eq!(mesh.degenerate_triangle_count(), 0);
        // iso equal to the value: the surface runs through the border nodes,
        // and each box corner leaves a triangle of three coincident vertices.
        let tight = marching_cubes(&grid.padded(0.0), 1.0);
        assert_closed_outward(&tight);
        assert!((tight.signed_volume() - 729.0).abs() < 1e-6);
        assert!(tight.degenerate_triangle_count() >= 8);
    }

    #[test]
    fn nan_is_outside_and_infinity_is_finite_geometry() {
        let mut values = vec![1.0f32; 27];
        values[13] = f32::NAN;
        values[0] = f32::INFINITY;
        values[26] = f32::NEG_INFINITY;
        let grid = ScalarGrid::new([3, 3, 3], values, [0.0; 3], [1.0; 3]).unwrap();
        let mesh = marching_cubes(&grid.padded(f32::MIN), 0.5);
        assert_closed_outward(&mesh);
        // The NaN centre is a cavity.
        assert_eq!(mesh.euler_characteristic(), 4);
        assert!(marching_cubes(&grid.padded(f32::MIN), f64::NAN).positions.is_empty());
    }

    #[test]
    fn bad_grids_are_rejected_or_empty() {
        assert!(matches!(
            ScalarGrid::new([2, 2, 2], vec![0.0; 7], [0.0; 3], [1.0; 3]),
            Err(MeshError::GridSize { expected: 8, got: 7, .. })
        ));
        assert!(ScalarGrid::new([2, 2, 2], vec![0.0; 8], [0.0; 3], [1.0, 0.0, 1.0]).is_err());
        assert!(ScalarGrid::new([2, 2, 2], vec![0.0; 8], [f64::NAN, 0.0, 0.0], [1.0; 3]).is_err());
        let bad = ScalarGrid { dims: [3, 3, 3], values: vec![1.0; 5], origin: [0.0; 3], cell: [1.0; 3] };
        assert!(marching_cubes(&bad, 0.5).positions.is_empty());
        let flat = ScalarGrid::new([1, 4, 4], vec![1.0; 16], [0.0; 3], [1.0; 3]).unwrap();
        assert!(marching_cubes(&flat, 0.5).positions.is_empty());
        assert_closed_outward(&marching_cubes(&flat.padded(0.0), 0.5));
    }
}
