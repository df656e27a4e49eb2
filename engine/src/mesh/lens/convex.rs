//! Convex lenses from meshes: an OBJ (or any mesh) welded, checked to be a
//! closed, outward, non-degenerate convex solid within a tolerance, and
//! reduced to its face planes as a `Shape::Convex`. Every refusal names the
//! file and says what is wrong. Plain f64 maths; no GPU code.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use super::to_f64;
use crate::mesh::{load_obj, Mesh, MeshError};
use crate::scene::Shape;

/// Validates a mesh meant as a convex lens and computes its face planes.
/// Coincident vertices are welded first (OBJ exporters split vertices per
/// face normal) and unreferenced ones dropped; the welded mesh is returned
/// with the shape. Refused, naming `source`: an invalid or open mesh, an
/// inside-out one, a degenerate one (fewer than 4 vertices, a zero-area
/// triangle, zero volume, thinner than `tolerance` mm) and a non-convex one
/// (a vertex more than `tolerance` mm outside a face plane). Faces whose
/// corners all lie within `tolerance` of one plane become one plane (a box
/// gives 6); each plane is then moved out to the farthest vertex, so every
/// vertex of the mesh is inside the shape.
pub fn convex_lens(mesh: Mesh, source: &str, tolerance: f64) -> Result<(Mesh, Shape), MeshError> {
    let file = || source.to_string();
    let degenerate = |reason: String| MeshError::LensDegenerate { file: file(), reason };
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(MeshError::LensTolerance { file: file(), value: tolerance });
    }
    if let Some(vertex) = mesh.positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(MeshError::ObjNonFinite { path: source.into(), vertex });
    }
    let invalid = |cause| MeshError::LensInvalid { file: file(), cause: Box::new(cause) };
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(invalid(MeshError::IndicesNotTriangles { len: mesh.indices.len() }));
    }
    if let Some((n, &index)) = mesh.indices.iter().enumerate().find(|(_, &i)| i as usize >= mesh.positions.len()) {
        return Err(invalid(MeshError::IndexOutOfRange { triangle: n / 3, index, vertex_count: mesh.positions.len() }));
    }
    let mesh = weld(&mesh);
    if mesh.vertex_count() < 4 {
        return Err(degenerate(format!(
            "it has {} distinct vertices in use, and a solid needs at least 4",
            mesh.vertex_count()
        )));
    }
    match mesh.check_closed() {
        Ok(()) => {}
        Err(MeshError::RepeatedIndex { triangle, index }) => {
            return Err(degenerate(format!("two corners of triangle {triangle} are the same point (vertex {index})")))
        }
        Err(cause @ MeshError::OpenEdge { .. }) => {
            return Err(MeshError::LensOpen { file: file(), cause: Box::new(cause) })
        }
        Err(cause) => return Err(invalid(cause)),
    }

    let vertices: Vec<DVec3> = mesh.positions.iter().map(|p| to_f64(*p)).collect();
    // What f32 storage alone can move a coordinate by: checks against zero
    // use it as their floor, so an exact shape stored in f32 passes with a
    // tolerance of 0.
    let magnitude = vertices.iter().map(|v| v.abs().max_element()).fold(0.0, f64::max);
    let noise = 4.0 * f32::EPSILON as f64 * magnitude;
    let triangles: Vec<[DVec3; 3]> = mesh.triangles().collect();
    let mut area = 0.0;
    for (t, [a, b, c]) in triangles.iter().enumerate() {
        let cross = (*b - *a).cross(*c - *a).length();
        let longest = (*b - *a).length().max((*c - *b).length()).max((*a - *c).length());
        if cross <= longest * (1e-6 * longest).max(noise) {
            return Err(degenerate(format!(
                "triangle {t} has zero area (its corners {a}, {b}, {c} lie on one line, within {} mm)",
                (1e-6 * longest).max(noise) as f32
            )));
        }
        area += 0.5 * cross;
    }
    let volume = mesh.signed_volume();
    if volume.abs() <= noise * area {
        return Err(degenerate(format!(
            "zero volume (signed volume {} mm³ over {} mm² of surface)",
            volume as f32, area as f32
        )));
    }
    if volume < 0.0 {
        return Err(MeshError::LensInsideOut { file: file(), volume });
    }

    let faces = group_faces(&triangles, tolerance.max(noise));
    let extent = |n: DVec3| {
        vertices
            .iter()
            .map(|v| n.dot(*v))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
    };
    let mut planes = Vec::with_capacity(faces.len());
    for face in &faces {
        let (lo, hi) = extent(face.normal);
        if hi - lo <= tolerance {
            return Err(degenerate(format!(
                "it is only {} mm thick across the face through triangle {}, within the tolerance {tolerance} mm",
                (hi - lo) as f32,
                face.seed
            )));
        }
        planes.push((face.normal, hi));
    }
    let mut worst: Option<(f64, usize, usize)> = None;
    for (f, face) in faces.iter().enumerate() {
        for (v, p) in vertices.iter().enumerate() {
            let distance = face.normal.dot(*p) - face.offset;
            if distance > tolerance + noise && worst.is_none_or(|w| distance > w.0) {
                worst = Some((distance, v, f));
            }
        }
    }
    if let Some((distance, vertex, f)) = worst {
        return Err(MeshError::LensNotConvex {
            file: file(),
            vertex,
            position: mesh.positions[vertex],
            triangle: faces[f].seed,
            normal: faces[f].normal.as_vec3().to_array(),
            distance,
            tolerance,
        });
    }
    Ok((mesh, Shape::Convex { planes, source: file() }))
}

/// Loads an OBJ file (`load_obj`) and validates it as a convex lens
/// (`convex_lens`), with the file's path as the shape's source.
pub fn load_convex_obj(path: &Path, tolerance_mm: f64) -> Result<(Mesh, Shape), MeshError> {
    let mesh = load_obj(path)?;
    convex_lens(mesh, &path.display().to_string(), tolerance_mm)
}

/// Merges exactly coincident vertices (-0 and +0 alike) and drops the
/// unreferenced ones.
fn weld(mesh: &Mesh) -> Mesh {
    let mut first: HashMap<[u32; 3], u32> = HashMap::new();
    let mut remap = vec![u32::MAX; mesh.positions.len()];
    let mut positions = Vec::new();
    let indices = mesh
        .indices
        .iter()
        .map(|&i| {
            let i = i as usize;
            if remap[i] == u32::MAX {
                let p = mesh.positions[i];
                remap[i] = *first.entry(p.map(|c| (c + 0.0).to_bits())).or_insert_with(|| {
                    positions.push(p);
                    positions.len() as u32 - 1
                });
            }
            remap[i]
        })
        .collect();
    Mesh { positions, indices }
}

/// A face of a convex lens mesh: the triangles whose corners all lie within
/// the tolerance of the plane of its first (largest) triangle.
struct Face {
    /// The first triangle, named in errors.
    seed: usize,
    seed_normal: DVec3,
    seed_offset: f64,
    /// Area-weighted mean normal of the face's triangles, unit length once
    /// grouping is done.
    normal: DVec3,
    /// The face's plane offset along `normal`: its outermost corner.
    offset: f64,
    corners: Vec<DVec3>,
}

fn group_faces(triangles: &[[DVec3; 3]], tolerance: f64) -> Vec<Face> {
    let crosses: Vec<DVec3> = triangles.iter().map(|[a, b, c]| (*b - *a).cross(*c - *a)).collect();
    let mut order: Vec<usize> = (0..triangles.len()).collect();
    order.sort_by(|&a, &b| crosses[b].length_squared().total_cmp(&crosses[a].length_squared()).then(a.cmp(&b)));
    let mut faces: Vec<Face> = Vec::new();
    for t in order {
        let cross = crosses[t];
        let normal = cross.normalize();
        let tri = triangles[t];
        let fits = |f: &Face| {
            f.seed_normal.dot(normal) > 0.0
                && tri.iter().all(|c| (f.seed_normal.dot(*c) - f.seed_offset).abs() <= tolerance)
        };
        match faces.iter_mut().find(|f| fits(f)) {
            Some(face) => {
                face.normal += cross;
                face.corners.extend(tri);
            }
            None => faces.push(Face {
                seed: t,
                seed_normal: normal,
                seed_offset: normal.dot(tri[0]),
                normal: cross,
                offset: 0.0,
                corners: tri.to_vec(),
            }),
        }
    }
    for face in &mut faces {
        face.normal = face.normal.normalize();
        face.offset = face.corners.iter().map(|c| face.normal.dot(*c)).fold(f64::NEG_INFINITY, f64::max);
    }
    faces.sort_by_key(|f| f.seed);
    faces
}
