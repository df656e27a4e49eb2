//! The meshes of the lens shapes, in their local frame: the primitives
//! tessellated (a staggered UV sphere for sphere and ellipsoid, a capped
//! cylinder, a box of 12 triangles) and the polytope of a `Shape::Convex`'s
//! planes, clipped out of a box. Plain f64 maths; no GPU code.
//!
//! The sphere is a UV sphere whose rings are staggered by half a segment:
//! no two of its triangles are coplanar, so the f32 rounding of its vertices
//! cannot make it non-convex (a plain UV sphere's planar quads would lose
//! their planarity in f32).

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use glam::DVec3;

use crate::mesh::{Mesh, MeshError};

/// Staggered UV sphere scaled by `axes` (an ellipsoid is the affine image
/// of a sphere, so it stays convex and its vertices stay on the surface).
pub(super) fn uv_sphere(axes: DVec3, n: usize) -> Mesh {
    let rings = n / 2;
    let mut positions = Vec::with_capacity(2 + (rings - 1) * n);
    positions.push([0.0, 0.0, axes.z as f32]);
    for i in 1..rings {
        let (s, c) = (PI * i as f64 / rings as f64).sin_cos();
        let offset = 0.5 * (i % 2) as f64;
        for k in 0..n {
            let (sp, cp) = (TAU * (k as f64 + offset) / n as f64).sin_cos();
            positions.push((DVec3::new(s * cp, s * sp, c) * axes).as_vec3().to_array());
        }
    }
    let south = positions.len() as u32;
    positions.push([0.0, 0.0, -axes.z as f32]);
    let ring = |i: usize, k: usize| (1 + (i - 1) * n + k % n) as u32;
    let mut indices = Vec::with_capacity(6 * n * (rings - 1));
    for k in 0..n {
        indices.extend([0, ring(1, k), ring(1, k + 1)]);
    }
    for i in 1..rings - 1 {
        for k in 0..n {
            let (u0, u1, l0, l1) = (ring(i, k), ring(i, k + 1), ring(i + 1, k), ring(i + 1, k + 1));
            if i % 2 == 0 {
                // Lower vertex k sits between upper vertices k and k + 1.
                indices.extend([u0, l0, u1, l0, l1, u1]);
            } else {
                // Upper vertex k sits between lower vertices k and k + 1.
                indices.extend([l0, l1, u0, u0, l1, u1]);
            }
        }
    }
    for k in 0..n {
        indices.extend([south, ring(rings - 1, k + 1), ring(rings - 1, k)]);
    }
    Mesh { positions, indices }
}

/// Capped cylinder around local z; the caps are fans around their centres.
pub(super) fn cylinder(radius: f64, half_height: f64, n: usize) -> Mesh {
    let mut positions = vec![[0.0, 0.0, -half_height as f32], [0.0, 0.0, half_height as f32]];
    for z in [-half_height, half_height] {
        for k in 0..n {
            let (s, c) = (TAU * k as f64 / n as f64).sin_cos();
            positions.push(DVec3::new(radius * c, radius * s, z).as_vec3().to_array());
        }
    }
    let bottom = |k: usize| (2 + k % n) as u32;
    let top = |k: usize| (2 + n + k % n) as u32;
    let mut indices = Vec::with_capacity(12 * n);
    for k in 0..n {
        indices.extend([0, bottom(k + 1), bottom(k)]);
        indices.extend([1, top(k), top(k + 1)]);
        indices.extend([bottom(k), bottom(k + 1), top(k + 1), bottom(k), top(k + 1), top(k)]);
    }
    Mesh { positions, indices }
}

/// Box corners by bit: corner `c` has x at bit 0, y at bit 1, z at bit 2
/// (set: the + side). Each face is counter-clockwise seen from outside.
const BOX_FACES: [[usize; 4]; 6] = [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];

fn box_corner(c: usize, half: DVec3) -> DVec3 {
    let sign = |bit: usize| if c >> bit & 1 == 1 { 1.0 } else { -1.0 };
    DVec3::new(sign(0) * half.x, sign(1) * half.y, sign(2) * half.z)
}

pub(super) fn box_lens(half: DVec3) -> Mesh {
    let positions = (0..8).map(|c| box_corner(c, half).as_vec3().to_array()).collect();
    let indices = BOX_FACES.iter().flat_map(|f| [f[0], f[1], f[2], f[0], f[2], f[3]]).map(|c| c as u32).collect();
    Mesh { positions, indices }
}

/// The convex polytope of `planes` (inside where n·p <= d), by clipping a
/// cube far larger than the shape with one plane after another. Each face
/// is kept as a vertex loop and each cut edge's new vertex is made once, so
/// neighbouring faces share their vertices exactly.
pub(super) fn polytope_mesh(planes: &[(DVec3, f64)], source: &str) -> Result<Mesh, MeshError> {
    let fail = |reason: String| MeshError::LensPlanes { file: source.to_string(), reason };
    if planes.len() < 4 {
        return Err(fail(format!("it has {} plane(s), and a solid needs at least 4", planes.len())));
    }
    let mut unit = Vec::with_capacity(planes.len());
    for (i, &(n, d)) in planes.iter().enumerate() {
        let len = n.length();
        if !(len.is_finite() && len > 0.0 && d.is_finite()) {
            return Err(fail(format!(
                "plane {i} has normal {n} and offset {d}; expected a finite, non-zero normal and a finite offset"
            )));
        }
        unit.push((n / len, d / len));
    }
    let scale = unit.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    if scale == 0.0 {
        return Err(fail("every plane passes through the local origin, so they meet in a cone, not a solid".into()));
    }
    // A first pass from a cube far larger than the shape finds its bounds;
    // the second starts from a box just around them, so the corners are as
    // precise as the shape's own size and position allow.
    let big = DVec3::splat(1e6 * scale);
    let (vertices, faces) = clip_box(&unit, -big, big, 1e-9 * scale, &fail)?;
    if faces.iter().any(|f| f.0.is_none()) {
        return Err(fail(format!("they leave the shape open (unbounded, or reaching past {} mm)", big.x)));
    }
    let used = || faces.iter().flat_map(|f| f.1.iter().map(|&v| vertices[v]));
    let (lo, hi) = used().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let margin = DVec3::splat(0.01 * (hi - lo).length() + 1e-9 * scale);
    let (lo, hi) = (lo - margin, hi + margin);
    let eps = 1e-10 * lo.abs().max(hi.abs()).max_element();
    let (vertices, faces) = clip_box(&unit, lo, hi, eps, &fail)?;
    if faces.iter().any(|f| f.0.is_none()) {
        return Err(fail("their polytope is numerically degenerate (its bounds moved between passes)".into()));
    }

    let mut remap = vec![u32::MAX; vertices.len()];
    let mut mesh = Mesh::default();
    for (_, ring) in &faces {
        let mut index = |v: usize| {
            if remap[v] == u32::MAX {
                remap[v] = mesh.positions.len() as u32;
                mesh.positions.push(vertices[v].as_vec3().to_array());
            }
            remap[v]
        };
        let loop_indices: Vec<u32> = ring.iter().map(|&v| index(v)).collect();
        for k in 1..loop_indices.len() - 1 {
            mesh.indices.extend([loop_indices[0], loop_indices[k], loop_indices[k + 1]]);
        }
    }
    if mesh.positions.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(fail("their corners lie beyond the range of f32 coordinates".into()));
    }
    mesh.check_closed().map_err(|e| fail(format!("their polytope is numerically degenerate ({e})")))?;
    if mesh.signed_volume() <= 0.0 {
        return Err(fail(format!("their polytope has no volume ({} mm³)", mesh.signed_volume())));
    }
    Ok(mesh)
}

/// A polytope face: the index of its plane (`None`: a face of the starting
/// box) and its vertex loop.
type FaceLoop = (Option<usize>, Vec<usize>);

/// Clips the box [lo, hi] by each plane in turn: the faces as vertex loops,
/// counter-clockwise seen from outside, each with its plane (`None`: a box
/// face that no plane cut away).
fn clip_box(
    planes: &[(DVec3, f64)],
    lo: DVec3,
    hi: DVec3,
    eps: f64,
    fail: &impl Fn(String) -> MeshError,
) -> Result<(Vec<DVec3>, Vec<FaceLoop>), MeshError> {
    let mut vertices: Vec<DVec3> =
        (0..8).map(|c| DVec3::select(box_corner(c, DVec3::ONE).cmpgt(DVec3::ZERO), hi, lo)).collect();
    let mut faces: Vec<FaceLoop> = BOX_FACES.iter().map(|f| (None, f.to_vec())).collect();
    for (i, &(n, d)) in planes.iter().enumerate() {
        let s: Vec<f64> = vertices.iter().map(|v| n.dot(*v) - d).collect();
        let live = || faces.iter().flat_map(|f| f.1.iter().copied());
        if live().all(|v| s[v] <= eps) {
            continue;
        }
        if live().all(|v| s[v] >= -eps) {
            return Err(fail(format!(
                "plane {i} leaves nothing of what the planes before it enclose (an empty or flat intersection)"
            )));
        }
        let mut cut: HashMap<(usize, usize), usize> = HashMap::new();
        let mut cap = Vec::new();
        let mut next = Vec::with_capacity(faces.len() + 1);
        for (plane, ring) in &faces {
            let mut kept = Vec::with_capacity(ring.len() + 1);
            for (j, &a) in ring.iter().enumerate() {
                let b = ring[(j + 1) % ring.len()];
                if s[a] <= eps {
                    kept.push(a);
                    if s[a] >= -eps {
                        cap.push(a);
                    }
                }
                if (s[a] < -eps && s[b] > eps) || (s[a] > eps && s[b] < -eps) {
                    let v = *cut.entry((a.min(b), a.max(b))).or_insert_with(|| {
                        let t = s[a] / (s[a] - s[b]);
                        vertices.push(vertices[a] + (vertices[b] - vertices[a]) * t);
                        vertices.len() - 1
                    });
                    kept.push(v);
                    cap.push(v);
                }
            }
            if kept.len() >= 3 {
                next.push((*plane, kept));
            }
        }
        cap.sort_unstable();
        cap.dedup();
        if cap.len() >= 3 {
            // Counter-clockwise about the outward normal n: (u, v, n) is
            // right-handed.
            let centre = cap.iter().map(|&v| vertices[v]).sum::<DVec3>() / cap.len() as f64;
            let u = n.any_orthonormal_vector();
            let w = n.cross(u);
            let angle = |v: usize| {
                let q = vertices[v] - centre;
                q.dot(w).atan2(q.dot(u))
            };
            cap.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)));
            next.push((Some(i), cap));
        }
        faces = next;
    }
    Ok((vertices, faces))
}
