//! Proxy meshes: marching cubes over a volume, the conservative proxy hull,
//! and OBJ output and input. Plain data; no GPU code here.
//!
//! A `Mesh` is an indexed triangle list, counter-clockwise seen from outside
//! (outward normals by the right-hand rule). Its checks (`check_closed`,
//! `signed_volume`, `winding_number`) are f64, so they can serve as the
//! oracle for what the GPU passes do with the same mesh.

mod error;
pub mod hull;
pub mod lens;
pub mod marching_cubes;
pub mod obj;
pub mod voxelize;

use std::collections::HashMap;

use glam::{DMat4, DVec3};

pub use error::MeshError;

/// The seeded generator the mesh tests share.
#[cfg(test)]
pub(crate) mod test_rng {
    /// Seeded 64-bit LCG (Knuth's MMIX constants), top bits as a float in [0, 1).
    pub struct Lcg(pub u64);

    impl Lcg {
        pub fn next_f64(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}
pub use hull::{box_mesh, enclosing_hull, enclosing_hull_for_vertex_target, hull_for_vertex_target, proxy_hull};
pub use lens::{
    convex_lens, lens_mesh, lens_tessellation_error, lens_tessellation_for, load_convex_obj, try_lens_mesh,
};
pub use marching_cubes::{marching_cubes, ScalarGrid};
pub use obj::{load_obj, write_obj};
pub use voxelize::{load_off, voxelize, VoxelGrid};

/// An indexed triangle mesh. Triangle `t` is `indices[3t..3t + 3]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub indices: Vec<u32>,
}

impl Mesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    pub fn is_empty(&self) -> bool {
        self.indices.len() < 3
    }

    /// The triangles' corner positions in f64. Out-of-range indices are
    /// skipped (`check_closed` reports them).
    pub(crate) fn triangles(&self) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        self.indices.chunks_exact(3).filter_map(|t| {
            let p = |i: u32| self.positions.get(i as usize).map(|p| DVec3::from_array(p.map(f64::from)));
            Some([p(t[0])?, p(t[1])?, p(t[2])?])
        })
    }

    /// Enclosed volume by the divergence theorem, positive for a closed mesh
    /// with outward normals. Taken about the bounds' centre, so it stays
    /// accurate far from the origin.
    pub fn signed_volume(&self) -> f64 {
        let Some((lo, hi)) = self.bounds() else { return 0.0 };
        let c = (lo + hi) * 0.5;
        self.triangles().map(|[a, b, d]| (a - c).dot((b - c).cross(d - c))).sum::<f64>() / 6.0
    }

    /// Axis-aligned bounds of the vertices, `None` for a mesh without any.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let mut it = self.positions.iter().map(|p| DVec3::from_array(p.map(f64::from)));
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// The mesh with every vertex mapped by the affine `m` (f64 maths). A
    /// mirroring `m` (negative determinant) would turn the normals inward,
    /// so the triangles' winding is reversed to keep them outward.
    pub fn transformed(&self, m: DMat4) -> Mesh {
        let positions = self
            .positions
            .iter()
            .map(|p| m.transform_point3(DVec3::from_array(p.map(f64::from))).as_vec3().to_array())
            .collect();
        let mut indices = self.indices.clone();
        if m.determinant() < 0.0 {
            for t in indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
        Mesh { positions, indices }
    }

    /// Checks that every undirected edge is used by exactly two triangles, in
    /// opposite directions: the mesh is closed and consistently oriented.
    /// Reports the first offending edge in triangle order.
    pub fn check_closed(&self) -> Result<(), MeshError> {
        if !self.indices.len().is_multiple_of(3) {
            return Err(MeshError::IndicesNotTriangles { len: self.indices.len() });
        }
        let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(self.indices.len());
        for (triangle, t) in self.indices.chunks_exact(3).enumerate() {
            for &index in t {
                if index as usize >= self.positions.len() {
                    return Err(MeshError::IndexOutOfRange { triangle, index, vertex_count: self.positions.len() });
                }
            }
            if t[0] == t[1] || t[0] == t[2] {
                return Err(MeshError::RepeatedIndex { triangle, index: t[0] });
            }
            if t[1] == t[2] {
                return Err(MeshError::RepeatedIndex { triangle, index: t[1] });
            }
            for (a, b) in triangle_edges(t) {
                *directed.entry((a, b)).or_default() += 1;
            }
        }
        for (triangle, t) in self.indices.chunks_exact(3).enumerate() {
            for (a, b) in triangle_edges(t) {
                let forward = directed[&(a, b)];
                let backward = directed.get(&(b, a)).copied().unwrap_or(0);
                if forward != 1 || backward != 1 {
                    return Err(MeshError::OpenEdge { triangle, a, b, forward, backward });
                }
            }
        }
        Ok(())
    }

    /// Whether the normals point outward (positive signed volume).
    pub fn is_outward(&self) -> bool {
        self.signed_volume() > 0.0
    }

    /// Triangles with (numerically) zero area or a repeated vertex index, as
    /// marching cubes makes where interpolated vertices coincide.
    pub fn degenerate_triangle_count(&self) -> usize {
        let mut count = self.indices.chunks_exact(3).filter(|t| t[0] == t[1] || t[1] == t[2] || t[0] == t[2]).count();
        count += self
            .indices
            .chunks_exact(3)
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .filter_map(|t| {
                let p = |i: u32| self.positions.get(i as usize).map(|p| DVec3::from_array(p.map(f64::from)));
                Some([p(t[0])?, p(t[1])?, p(t[2])?])
            })
            .filter(|[a, b, c]| {
                let longest = (b - a).length_squared().max((c - b).length_squared()).max((a - c).length_squared());
                (b - a).cross(c - a).length() <= 1e-12 * longest
            })
            .count();
        count
    }

    /// Number of distinct undirected edges.
    pub fn edge_count(&self) -> usize {
        let mut edges: Vec<(u32, u32)> =
            self.indices.chunks_exact(3).flat_map(triangle_edges).map(|(a, b)| (a.min(b), a.max(b))).collect();
        edges.sort_unstable();
        edges.dedup();
        edges.len()
    }

    /// V - E + F: 2 for a closed mesh of genus 0, 0 for a torus, summed over
    /// components.
    pub fn euler_characteristic(&self) -> i64 {
        self.vertex_count() as i64 - self.edge_count() as i64 + self.triangle_count() as i64
    }

    /// Generalized winding number of the mesh about `p` (sum of the solid
    /// angles of its triangles over 4π): 1 inside a closed outward mesh, 0
    /// outside, robust to rays grazing edges.
    pub fn winding_number(&self, p: DVec3) -> f64 {
        let total: f64 = self
            .triangles()
            .map(|[a, b, c]| {
                let (a, b, c) = (a - p, b - p, c - p);
                let (la, lb, lc) = (a.length(), b.length(), c.length());
                let det = a.dot(b.cross(c));
                let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
                2.0 * det.atan2(den)
            })
            .sum();
        total / (4.0 * std::f64::consts::PI)
    }

    /// Whether `p` is inside the (closed) mesh: winding number above one half.
    pub fn contains(&self, p: DVec3) -> bool {
        self.winding_number(p) > 0.5
    }
}

fn triangle_edges(t: &[u32]) -> [(u32, u32); 3] {
    [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> Mesh {
        Mesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            indices: vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
        }
    }

    #[test]
    fn tetrahedron_measures() {
        let m = tetra();
        assert_eq!((m.vertex_count(), m.triangle_count(), m.edge_count()), (4, 4, 6));
        m.check_closed().unwrap();
        assert!(m.is_outward());
        assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-12);
        assert_eq!(m.euler_characteristic(), 2);
        assert_eq!(m.degenerate_triangle_count(), 0);
        let (lo, hi) = m.bounds().unwrap();
        assert_eq!((lo, hi), (DVec3::ZERO, DVec3::ONE));
        assert!((m.winding_number(DVec3::splat(0.1)) - 1.0).abs() < 1e-9);
        assert!(m.winding_number(DVec3::splat(2.0)).abs() < 1e-9);
        assert!(Mesh::default().bounds().is_none());
        assert_eq!(Mesh::default().signed_volume(), 0.0);
    }

    #[test]
    fn check_closed_names_the_first_bad_edge() {
        let mut open = tetra();
        open.indices.truncate(9);
        match open.check_closed() {
            Err(MeshError::OpenEdge { triangle: 0, a: 2, b: 1, forward: 1, backward: 0 }) => {}
            other => panic!("{other:?}"),
        }
        let mut flipped = tetra();
        flipped.indices.swap(10, 11);
        match flipped.check_closed() {
            Err(MeshError::OpenEdge { triangle: 0, a: 2, b: 1, forward: 2, backward: 0 }) => {}
            other => panic!("{other:?}"),
        }
        let mut bad = tetra();
        bad.indices[4] = 9;
        assert!(matches!(bad.check_closed(), Err(MeshError::IndexOutOfRange { triangle: 1, index: 9, .. })));
        bad.indices[4] = 0;
        assert!(matches!(bad.check_closed(), Err(MeshError::RepeatedIndex { triangle: 1, index: 0 })));
        bad.indices.push(0);
        assert!(matches!(bad.check_closed(), Err(MeshError::IndicesNotTriangles { len: 13 })));
        assert_eq!(bad.degenerate_triangle_count(), 1);
    }

    #[test]
    fn inward_mesh_has_negative_volume() {
        let mut m = tetra();
        for t in m.indices.chunks_exact_mut(3) {
            t.swap(0, 1);
        }
        m.check_closed().unwrap();
        assert!(!m.is_outward());
        assert!((m.winding_number(DVec3::splat(0.1)) + 1.0).abs() < 1e-9);
    }

    #[test]
    fn transform_keeps_orientation_and_scales_volume() {
        let m = tetra();
        let far =
            DMat4::from_translation(DVec3::new(1.0e5, -2.0e5, 3.0e4)) * DMat4::from_scale(DVec3::new(2.0, 3.0, 4.0));
        let t = m.transformed(far);
        assert!((t.signed_volume() - 24.0 / 6.0).abs() < 1e-3, "{}", t.signed_volume());
        let mirror = m.transformed(DMat4::from_scale(DVec3::new(-1.0, 1.0, 1.0)));
        mirror.check_closed().unwrap();
        assert!(mirror.is_outward());
        assert!((mirror.signed_volume() - 1.0 / 6.0).abs() < 1e-12);
    }
}
