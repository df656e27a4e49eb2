//! Lens shapes as meshes, for the pre-pass to rasterize: sphere, ellipsoid,
//! cylinder and box tessellated in their local frame, any closed convex OBJ
//! validated and reduced to its face planes, and a `Shape::Convex` rebuilt
//! from its planes, so every shape has a mesh.
//!
//! Every mesh is closed, outward (counter-clockwise seen from outside),
//! convex, with shared vertices lying on the analytic surface: it is
//! inscribed, so it can only fall short of the shape, by at most
//! `lens_tessellation_error`. Plain f64 maths; no GPU code.
//!
//! The sphere is a UV sphere whose rings are staggered by half a segment:
//! no two of its triangles are coplanar, so the f32 rounding of its vertices
//! cannot make it non-convex (a plain UV sphere's planar quads would lose
//! their planarity in f32).

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};
use std::path::Path;

use glam::DVec3;

use super::{load_obj, Mesh, MeshError};
use crate::scene::Shape;

/// Fewest segments around a curved shape; smaller requests are raised to it.
pub const MIN_TESSELLATION: u32 = 8;
/// Most segments around a curved shape (a sphere then has about 2 million
/// vertices): more is refused rather than allocated.
pub const MAX_TESSELLATION: u32 = 2048;

/// The mesh of `shape` in its local frame (see `try_lens_mesh`), for shapes
/// already validated (scene files check their sizes, `convex_lens` its
/// planes). `tessellation` is clamped to the range this engine builds, and a
/// shape that `try_lens_mesh` refuses gives an empty mesh, which encloses
/// nothing, rather than a panic.
pub fn lens_mesh(shape: &Shape, tessellation: u32) -> Mesh {
    try_lens_mesh(shape, tessellation.min(MAX_TESSELLATION)).unwrap_or_default()
}

/// The mesh of `shape` in its local frame. Sphere and ellipsoid: `tessellation`
/// segments around the local z axis and half as many rings; cylinder (axis
/// local z, capped): `tessellation` segments around; box: 8 corners and 12
/// triangles; convex: the polytope of its planes. Box and convex ignore
/// `tessellation`; below `MIN_TESSELLATION` it is raised to it. Refused:
/// sizes that are not finite and positive, a tessellation above
/// `MAX_TESSELLATION`, planes that bound no solid.
pub fn try_lens_mesh(shape: &Shape, tessellation: u32) -> Result<Mesh, MeshError> {
    validate_shape(shape)?;
    let curved = |n: u32| {
        if n > MAX_TESSELLATION {
            Err(MeshError::LensTessellation { value: n, max: MAX_TESSELLATION })
        } else {
            Ok(n.max(MIN_TESSELLATION) as usize)
        }
    };
    match shape {
        Shape::Sphere { radius } => Ok(uv_sphere(DVec3::splat(*radius), curved(tessellation)?)),
        Shape::Ellipsoid { semi_axes } => Ok(uv_sphere(*semi_axes, curved(tessellation)?)),
        Shape::Cylinder { radius, half_height } => Ok(cylinder(*radius, *half_height, curved(tessellation)?)),
        Shape::Box { half_size } => Ok(box_lens(*half_size)),
        Shape::Convex { planes, source } => polytope_mesh(planes, source),
    }
}

/// The largest distance (mm) from a point of `lens_mesh(shape, tessellation)`
/// to the analytic surface: how far the rasterized lens boundary can fall
/// inside the true one. Every triangle is sampled on a coarse grid, and the
/// 32 worst are then maximized exactly: the distance to the boundary is
/// concave inside a convex shape, so a nested golden-section search finds
/// each one's maximum. Box and convex shapes give only their f32 rounding.
pub fn lens_tessellation_error(shape: &Shape, tessellation: u32) -> Result<f64, MeshError> {
    const COARSE: usize = 6;
    const REFINE: usize = 32;
    let mesh = try_lens_mesh(shape, tessellation)?;
    let triangles: Vec<[DVec3; 3]> = mesh.triangles().collect();
    let f = |p: DVec3| shape.surface_distance(p);
    let rank = |p: DVec3| approximate_distance(shape, p);
    let mut coarse: Vec<(f64, usize)> =
        triangles.iter().enumerate().map(|(t, tri)| (grid_max(tri, COARSE, &rank), t)).collect();
    let refine = REFINE.min(coarse.len());
    if refine == 0 {
        return Ok(0.0);
    }
    coarse.select_nth_unstable_by(refine - 1, |a, b| b.0.total_cmp(&a.0));
    let mut worst = 0.0f64;
    for &(_, t) in &coarse[..refine] {
        worst = worst.max(refine_max(&triangles[t], &f));
    }
    Ok(worst)
}

/// About the fewest segments around (at least `MIN_TESSELLATION`; within 3 %
/// of the fewest) whose `lens_tessellation_error` is at most `max_error_mm`,
/// e.g. the size of a pixel at the lens's distance. Estimated from the 1/n²
/// law, then checked.
pub fn lens_tessellation_for(shape: &Shape, max_error_mm: f64) -> Result<u32, MeshError> {
    if !(max_error_mm.is_finite() && max_error_mm > 0.0) {
        return Err(MeshError::LensShape {
            field: "max_error_mm",
            value: max_error_mm.to_string(),
            expected: "a finite distance > 0",
        });
    }
    validate_shape(shape)?;
    if matches!(shape, Shape::Box { .. } | Shape::Convex { .. }) {
        return Ok(MIN_TESSELLATION);
    }
    const PROBE: u32 = 32;
    let probe = lens_tessellation_error(shape, PROBE)?;
    let mut n = (PROBE as f64 * (probe / max_error_mm).sqrt()).ceil().max(MIN_TESSELLATION as f64);
    // The estimate is at most a few per cent off; step down while it still
    // holds, then up until it does.
    while n > MIN_TESSELLATION as f64 && n <= MAX_TESSELLATION as f64 {
        let lower = (n * 0.97).floor().max(MIN_TESSELLATION as f64);
        if lower >= n || lens_tessellation_error(shape, lower as u32)? > max_error_mm {
            break;
        }
        n = lower;
    }
    loop {
        if n > MAX_TESSELLATION as f64 {
            return Err(MeshError::LensTessellation { value: n as u32, max: MAX_TESSELLATION });
        }
        if lens_tessellation_error(shape, n as u32)? <= max_error_mm {
            return Ok(n as u32);
        }
        n = (n * 1.03).ceil().max(n + 1.0);
    }
}

impl Shape {
    /// Unsigned distance (mm) from `p` (local frame) to the shape's surface.
    /// Exact for the primitives; for `Convex` exact inside and a lower bound
    /// outside (the largest plane distance).
    pub fn surface_distance(&self, p: DVec3) -> f64 {
        match self {
            Shape::Sphere { radius } => (p.length() - radius).abs(),
            Shape::Box { half_size } => box_sdf(p.abs() - *half_size).abs(),
            Shape::Cylinder { radius, half_height } => {
                // The 2D box distance in (radial, axial).
                let (qr, qz) = (p.x.hypot(p.y) - radius, p.z.abs() - half_height);
                (qr.max(0.0).hypot(qz.max(0.0)) + qr.max(qz).min(0.0)).abs()
            }
            Shape::Ellipsoid { semi_axes } => ellipsoid_distance(*semi_axes, p),
            Shape::Convex { planes, .. } => {
                planes.iter().map(|(n, d)| n.dot(p) - d).fold(f64::NEG_INFINITY, f64::max).abs()
            }
        }
    }
}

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

fn to_f64(p: [f32; 3]) -> DVec3 {
    DVec3::from_array(p.map(f64::from))
}

/// Sizes a lens may have (mm): within them its f32 vertices neither
/// overflow nor collapse onto each other.
const SIZE_RANGE: (f64, f64) = (1e-6, 1e9);

fn validate_shape(shape: &Shape) -> Result<(), MeshError> {
    let ok = |x: f64| (SIZE_RANGE.0..=SIZE_RANGE.1).contains(&x);
    let positive = |field: &'static str, value: f64| {
        if ok(value) {
            Ok(())
        } else {
            Err(MeshError::LensShape { field, value: value.to_string(), expected: "a length from 1e-6 to 1e9 mm" })
        }
    };
    let positive3 = |field: &'static str, value: DVec3| {
        if value.to_array().into_iter().all(ok) {
            Ok(())
        } else {
            Err(MeshError::LensShape { field, value: value.to_string(), expected: "lengths from 1e-6 to 1e9 mm" })
        }
    };
    match shape {
        Shape::Sphere { radius } => positive("sphere radius", *radius),
        Shape::Box { half_size } => positive3("box half_size", *half_size),
        Shape::Cylinder { radius, half_height } => {
            positive("cylinder radius", *radius)?;
            positive("cylinder half_height", *half_height)
        }
        Shape::Ellipsoid { semi_axes } => positive3("ellipsoid semi_axes", *semi_axes),
        Shape::Convex { .. } => Ok(()),
    }
}

/// Staggered UV sphere scaled by `axes` (an ellipsoid is the affine image
/// of a sphere, so it stays convex and its vertices stay on the surface).
fn uv_sphere(axes: DVec3, n: usize) -> Mesh {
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
fn cylinder(radius: f64, half_height: f64, n: usize) -> Mesh {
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

fn box_lens(half: DVec3) -> Mesh {
    let positions = (0..8).map(|c| box_corner(c, half).as_vec3().to_array()).collect();
    let indices = BOX_FACES.iter().flat_map(|f| [f[0], f[1], f[2], f[0], f[2], f[3]]).map(|c| c as u32).collect();
    Mesh { positions, indices }
}

/// The convex polytope of `planes` (inside where n·p <= d), by clipping a
/// cube far larger than the shape with one plane after another. Each face
/// is kept as a vertex loop and each cut edge's new vertex is made once, so
/// neighbouring faces share their vertices exactly.
fn polytope_mesh(planes: &[(DVec3, f64)], source: &str) -> Result<Mesh, MeshError> {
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

/// `surface_distance`, or for the ellipsoid (whose exact distance needs a
/// root search) its first-order estimate |F| / |∇F| with F = |p / e| - 1,
/// good to second order near the surface: enough to rank triangles.
fn approximate_distance(shape: &Shape, p: DVec3) -> f64 {
    match shape {
        Shape::Ellipsoid { semi_axes } => {
            let q = p / *semi_axes;
            let l = q.length();
            let gradient = (q / *semi_axes).length() / l;
            if gradient.is_finite() && gradient > 0.0 {
                (l - 1.0).abs() / gradient
            } else {
                shape.surface_distance(p)
            }
        }
        _ => shape.surface_distance(p),
    }
}

/// Signed distance to an axis-aligned box, given q = |p| - half size.
fn box_sdf(q: DVec3) -> f64 {
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
}

fn grid_max(tri: &[DVec3; 3], k: usize, f: &impl Fn(DVec3) -> f64) -> f64 {
    let mut best = 0.0f64;
    for i in 0..=k {
        for j in 0..=k - i {
            let (u, v) = (i as f64 / k as f64, j as f64 / k as f64);
            best = best.max(f(tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v));
        }
    }
    best
}

/// Maximum of a concave `f` over the triangle: golden-section search over u
/// of the maximum over v (the maximum over v of a concave function is
/// concave in u).
fn refine_max(tri: &[DVec3; 3], f: &impl Fn(DVec3) -> f64) -> f64 {
    let at = |u: f64, v: f64| f(tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v);
    golden_max(0.0, 1.0, |u| golden_max(0.0, (1.0 - u).max(0.0), |v| at(u, v)))
}

/// Largest value of a concave `g` on [lo, hi].
fn golden_max(lo: f64, hi: f64, g: impl Fn(f64) -> f64) -> f64 {
    const STEPS: usize = 40;
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..STEPS {
        if gc < gd {
            (a, c, gc) = (c, d, gd);
            d = a + r * (b - a);
            gd = g(d);
        } else {
            (b, d, gd) = (d, c, gc);
            c = b - r * (b - a);
            gc = g(c);
        }
    }
    gc.max(gd).max(g(lo)).max(g(hi))
}

/// Distance from `p` to the ellipsoid surface with the given semi-axes, by
/// D. Eberly's bisection ("Distance from a Point to an Ellipse, an
/// Ellipsoid, or a Hyperellipsoid"): reduce to the first octant with the
/// axes in decreasing order, then find the root of a monotone function.
fn ellipsoid_distance(semi_axes: DVec3, p: DVec3) -> f64 {
    let mut axes = [(semi_axes.x, p.x.abs()), (semi_axes.y, p.y.abs()), (semi_axes.z, p.z.abs())];
    axes.sort_by(|a, b| b.0.total_cmp(&a.0));
    let [(e0, y0), (e1, y1), (e2, y2)] = axes;
    if y2 > 0.0 {
        if y1 > 0.0 {
            if y0 > 0.0 {
                let z = [y0 / e0, y1 / e1, y2 / e2];
                let g = z[0] * z[0] + z[1] * z[1] + z[2] * z[2] - 1.0;
                if g == 0.0 {
                    return 0.0;
                }
                let r = [(e0 / e2).powi(2), (e1 / e2).powi(2)];
                let s = ellipsoid_root(r, z, g);
                let x = DVec3::new(r[0] * y0 / (s + r[0]), r[1] * y1 / (s + r[1]), y2 / (s + 1.0));
                (x - DVec3::new(y0, y1, y2)).length()
            } else {
                ellipse_distance(e1, e2, y1, y2)
            }
        } else if y0 > 0.0 {
            ellipse_distance(e0, e2, y0, y2)
        } else {
            (y2 - e2).abs()
        }
    } else {
        let (d0, d1) = (e0 * e0 - e2 * e2, e1 * e1 - e2 * e2);
        let (n0, n1) = (e0 * y0, e1 * y1);
        if n0 < d0 && n1 < d1 {
            let (a, b) = (n0 / d0, n1 / d1);
            let disc = 1.0 - a * a - b * b;
            if disc > 0.0 {
                let x = DVec3::new(e0 * a, e1 * b, e2 * disc.sqrt());
                return (x - DVec3::new(y0, y1, 0.0)).length();
            }
        }
        ellipse_distance(e0, e1, y0, y1)
    }
}

/// Distance from (y0, y1), both >= 0, to the ellipse with semi-axes e0 >= e1.
fn ellipse_distance(e0: f64, e1: f64, y0: f64, y1: f64) -> f64 {
    if y1 > 0.0 {
        if y0 > 0.0 {
            let (z0, z1) = (y0 / e0, y1 / e1);
            let g = z0 * z0 + z1 * z1 - 1.0;
            if g == 0.0 {
                return 0.0;
            }
            let r0 = (e0 / e1).powi(2);
            let s = bisect(z1 - 1.0, if g < 0.0 { 0.0 } else { (r0 * z0).hypot(z1) - 1.0 }, |s| {
                (r0 * z0 / (s + r0)).powi(2) + (z1 / (s + 1.0)).powi(2) - 1.0
            });
            let (x0, x1) = (r0 * y0 / (s + r0), y1 / (s + 1.0));
            (x0 - y0).hypot(x1 - y1)
        } else {
            (y1 - e1).abs()
        }
    } else {
        let (n0, d0) = (e0 * y0, e0 * e0 - e1 * e1);
        if n0 < d0 {
            let a = n0 / d0;
            (e0 * a - y0).hypot(e1 * (1.0 - a * a).sqrt())
        } else {
            (y0 - e0).abs()
        }
    }
}

fn ellipsoid_root(r: [f64; 2], z: [f64; 3], g: f64) -> f64 {
    let n = [r[0] * z[0], r[1] * z[1]];
    let hi = if g < 0.0 { 0.0 } else { DVec3::new(n[0], n[1], z[2]).length() - 1.0 };
    bisect(z[2] - 1.0, hi, |s| {
        (n[0] / (s + r[0])).powi(2) + (n[1] / (s + r[1])).powi(2) + (z[2] / (s + 1.0)).powi(2) - 1.0
    })
}

/// Root of a decreasing `g` on [lo, hi]. The root only enters the closest
/// point as s + r with r >= 1, so it is needed to an absolute precision of
/// one ulp of 1 + |s|: stopping there (not at s == lo or hi) saves the
/// thousand halvings a root near zero would otherwise take.
fn bisect(mut lo: f64, mut hi: f64, g: impl Fn(f64) -> f64) -> f64 {
    let mut s = 0.5 * (lo + hi);
    for _ in 0..200 {
        s = 0.5 * (lo + hi);
        if hi - lo <= f64::EPSILON * (1.0 + s.abs()) {
            break;
        }
        let v = g(s);
        if v > 0.0 {
            lo = s;
        } else if v < 0.0 {
            hi = s;
        } else {
            break;
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::write_obj;
    use glam::DMat4;
    use std::path::PathBuf;

    use crate::mesh::test_rng::Lcg;

    impl Lcg {
        fn in_cube(&mut self, half: f64) -> DVec3 {
            DVec3::new(self.next_f64(), self.next_f64(), self.next_f64()) * (2.0 * half) - DVec3::splat(half)
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("loupe-mesh-lens-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn analytic_volume(shape: &Shape) -> Option<f64> {
        match shape {
            Shape::Sphere { radius } => Some(4.0 / 3.0 * PI * radius.powi(3)),
            Shape::Ellipsoid { semi_axes } => Some(4.0 / 3.0 * PI * semi_axes.x * semi_axes.y * semi_axes.z),
            Shape::Cylinder { radius, half_height } => Some(PI * radius * radius * 2.0 * half_height),
            Shape::Box { half_size } => Some(8.0 * half_size.x * half_size.y * half_size.z),
            Shape::Convex { .. } => None,
        }
    }

    /// The largest distance (relative to `size`) by which any vertex lies
    /// outside any triangle's plane; names the pair.
    fn worst_convexity(mesh: &Mesh) -> (f64, usize, usize) {
        let vertices: Vec<DVec3> = mesh.positions.iter().map(|p| to_f64(*p)).collect();
        let mut worst = (f64::NEG_INFINITY, 0, 0);
        for (t, [a, b, c]) in mesh.triangles().enumerate() {
            let n = (b - a).cross(c - a).normalize();
            for (v, p) in vertices.iter().enumerate() {
                let out = n.dot(*p - a);
                if out > worst.0 {
                    worst = (out, v, t);
                }
            }
        }
        worst
    }

    /// Closed, outward, convex, on the surface, inside/outside agreeing
    /// with the analytic test; returns the volume's relative error.
    fn check_primitive(shape: &Shape, n: u32) -> f64 {
        let mesh = try_lens_mesh(shape, n).unwrap();
        let size = shape.bounding_radius();
        mesh.check_closed().unwrap();
        assert!(mesh.is_outward(), "{shape:?} at {n}");
        assert_eq!(mesh.euler_characteristic(), 2, "{shape:?} at {n}");
        assert_eq!(mesh.degenerate_triangle_count(), 0, "{shape:?} at {n}");
        let (out, v, t) = worst_convexity(&mesh);
        assert!(out <= 1e-9 * size, "{shape:?} at {n}: vertex {v} is {out} outside triangle {t}");
        for (v, p) in mesh.positions.iter().enumerate() {
            let p = to_f64(*p);
            assert!(shape.contains_local(p * (1.0 - 1e-6)), "{shape:?} at {n}: vertex {v} {p} is outside");
            assert!(!shape.contains_local(p * (1.0 + 1e-6)), "{shape:?} at {n}: vertex {v} {p} is inside");
            assert!(shape.surface_distance(p) <= 1e-6 * size, "{shape:?} at {n}: vertex {v} {p} is off the surface");
        }
        let error = lens_tessellation_error(shape, n).unwrap();
        let mut rng = Lcg(n as u64 * 7919 + 1);
        let (lo, hi) = mesh.bounds().unwrap();
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..300 {
            let p = (lo + hi) * 0.5 + rng.in_cube(1.0) * (hi - lo) * 0.65;
            if shape.surface_distance(p) <= error + 1e-3 * (hi - lo).min_element() {
                continue;
            }
            let analytic = shape.contains_local(p);
            assert_eq!(mesh.contains(p), analytic, "{shape:?} at {n}: {p}");
            if analytic {
                inside += 1;
            } else {
                outside += 1;
            }
        }
        assert!(inside > 20 && outside > 20, "{inside} inside, {outside} outside");
        let exact = analytic_volume(shape).unwrap();
        (mesh.signed_volume() - exact).abs() / exact
    }

    fn check_converges(shape: Shape) -> Vec<f64> {
        let errors: Vec<f64> = [8, 16, 32, 64].iter().map(|&n| check_primitive(&shape, n)).collect();
        for w in errors.windows(2) {
            assert!(w[1] < 0.5 * w[0], "{shape:?}: volume errors {errors:?} do not shrink");
        }
        errors
    }

    #[test]
    fn sphere_is_closed_convex_on_its_surface_and_converges() {
        let errors = check_converges(Shape::Sphere { radius: 12.5 });
        assert!(errors[3] < 0.005, "{errors:?}");
        let mesh = try_lens_mesh(&Shape::Sphere { radius: 1.0 }, 64).unwrap();
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (2 + 31 * 64, 2 * 64 * 31));
        // Below the minimum, the minimum.
        assert_eq!(
            try_lens_mesh(&Shape::Sphere { radius: 1.0 }, 3).unwrap(),
            try_lens_mesh(&Shape::Sphere { radius: 1.0 }, 8).unwrap()
        );
    }

    #[test]
    fn ellipsoid_is_closed_convex_on_its_surface_and_converges() {
        let errors = check_converges(Shape::Ellipsoid { semi_axes: DVec3::new(4.0, 9.0, 2.5) });
        assert!(errors[3] < 0.005, "{errors:?}");
        check_primitive(&Shape::Ellipsoid { semi_axes: DVec3::new(30.0, 30.0, 0.5) }, 24);
    }

    #[test]
    fn cylinder_is_closed_convex_on_its_surface_and_converges() {
        let errors = check_converges(Shape::Cylinder { radius: 6.0, half_height: 15.0 });
        assert!(errors[3] < 0.005, "{errors:?}");
        let mesh = try_lens_mesh(&Shape::Cylinder { radius: 6.0, half_height: 15.0 }, 40).unwrap();
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (82, 160));
        check_primitive(&Shape::Cylinder { radius: 40.0, half_height: 0.25 }, 64);
    }

    #[test]
    fn box_is_exact() {
        let shape = Shape::Box { half_size: DVec3::new(1.5, 4.0, 0.25) };
        let error = check_primitive(&shape, 8);
        assert!(error < 1e-12, "{error}");
        let mesh = try_lens_mesh(&shape, 500).unwrap();
        assert_eq!(mesh, try_lens_mesh(&shape, 8).unwrap(), "tessellation is ignored");
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (8, 12));
        for p in &mesh.positions {
            assert_eq!(p.map(f32::abs), [1.5, 4.0, 0.25]);
        }
        assert!(lens_tessellation_error(&shape, 8).unwrap() < 1e-6);
        // A very flat box stays a box.
        check_primitive(&Shape::Box { half_size: DVec3::new(50.0, 50.0, 0.01) }, 8);
    }

    #[test]
    fn tessellation_error_matches_the_geometry() {
        // Cylinder: the worst point is a side chord's midpoint.
        for n in [8, 16, 50, 128] {
            let e = lens_tessellation_error(&Shape::Cylinder { radius: 10.0, half_height: 20.0 }, n).unwrap();
            let chord = 10.0 * (1.0 - (PI / n as f64).cos());
            // Up to the f32 rounding of the vertices.
            assert!((e - chord).abs() < 2e-6 * 10.0, "{n}: {e} vs {chord}");
        }
        // Sphere: an equal-axes ellipsoid (the other distance code) agrees;
        // the error falls as 1/n²; dense samples of the mesh never exceed it.
        let sphere = Shape::Sphere { radius: 10.0 };
        let mut last = f64::INFINITY;
        for n in [8, 16, 32, 64, 128] {
            let e = lens_tessellation_error(&sphere, n).unwrap();
            let same = lens_tessellation_error(&Shape::Ellipsoid { semi_axes: DVec3::splat(10.0) }, n).unwrap();
            assert!((e - same).abs() < 1e-6 * 10.0, "{n}: {e} vs {same}");
            // At least a chord's sagitta, at most a few of them.
            let sagitta = 10.0 * (1.0 - (PI / n as f64).cos());
            assert!(e > sagitta && e < 3.0 * sagitta, "{n}: {e} vs {sagitta}");
            if last.is_finite() {
                assert!((e / last - 0.25).abs() < 0.05, "{n}: {e} after {last}");
            }
            last = e;
        }
        for shape in [sphere, Shape::Ellipsoid { semi_axes: DVec3::new(3.0, 12.0, 6.0) }] {
            let n = 16;
            let e = lens_tessellation_error(&shape, n).unwrap();
            let mesh = try_lens_mesh(&shape, n).unwrap();
            let mut rng = Lcg(5);
            let mut dense = 0.0f64;
            for [a, b, c] in mesh.triangles() {
                for _ in 0..20 {
                    let (mut u, mut v) = (rng.next_f64(), rng.next_f64());
                    if u + v > 1.0 {
                        (u, v) = (1.0 - u, 1.0 - v);
                    }
                    dense = dense.max(shape.surface_distance(a + (b - a) * u + (c - a) * v));
                }
            }
            let slack = 1e-6 * shape.bounding_radius();
            assert!(dense <= e + slack && dense > 0.9 * e, "{shape:?}: dense {dense}, reported {e}");
        }
    }

    #[test]
    fn tessellation_for_an_error_is_enough_and_not_far_more() {
        for shape in [Shape::Sphere { radius: 40.0 }, Shape::Cylinder { radius: 25.0, half_height: 5.0 }] {
            let target = 0.05;
            let n = lens_tessellation_for(&shape, target).unwrap();
            assert!(lens_tessellation_error(&shape, n).unwrap() <= target, "{shape:?}: {n}");
            assert!(lens_tessellation_error(&shape, n * 9 / 10).unwrap() > target, "{shape:?}: {n} is too many");
        }
        assert_eq!(lens_tessellation_for(&Shape::Box { half_size: DVec3::ONE }, 1e-3).unwrap(), MIN_TESSELLATION);
        assert!(matches!(
            lens_tessellation_for(&Shape::Sphere { radius: 1000.0 }, 1e-9),
            Err(MeshError::LensTessellation { max: MAX_TESSELLATION, .. })
        ));
        assert!(matches!(lens_tessellation_for(&Shape::Sphere { radius: 1.0 }, 0.0), Err(MeshError::LensShape { .. })));
    }

    #[test]
    fn ellipsoid_distance_matches_brute_force() {
        let axes = DVec3::new(7.0, 3.0, 5.0);
        let surface: Vec<DVec3> = (0..400)
            .flat_map(|i| {
                let theta = PI * (i as f64 + 0.5) / 400.0;
                (0..800).map(move |j| {
                    let phi = TAU * j as f64 / 800.0;
                    DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()) * axes
                })
            })
            .collect();
        let mut rng = Lcg(11);
        let mut points: Vec<DVec3> = (0..40).map(|_| rng.in_cube(9.0)).collect();
        // On the axes and in the coordinate planes: the special cases.
        points.extend([
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 2.0),
            DVec3::new(9.0, 0.0, 0.0),
            DVec3::new(2.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 1.0),
            DVec3::new(3.0, 0.0, -4.0),
        ]);
        let shape = Shape::Ellipsoid { semi_axes: axes };
        for p in points {
            let brute = surface.iter().map(|s| (*s - p).length()).fold(f64::INFINITY, f64::min);
            let exact = shape.surface_distance(p);
            // The brute force is a little high by its grid spacing.
            assert!(exact <= brute + 1e-9 && exact > brute - 0.02, "{p}: {exact} vs brute {brute}");
        }
        assert_eq!(shape.surface_distance(DVec3::new(0.0, 3.0, 0.0)), 0.0);
    }

    fn octahedron() -> Mesh {
        let positions = vec![
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let mut indices = Vec::new();
        for (x, y) in [(0, 2), (2, 1), (1, 3), (3, 0)] {
            indices.extend([x, y, 4, y, x, 5]);
        }
        Mesh { positions, indices }
    }

    #[test]
    fn convex_obj_round_trip() {
        let cube = try_lens_mesh(&Shape::Box { half_size: DVec3::ONE }, 0).unwrap();
        let far = cube.transformed(DMat4::from_translation(DVec3::new(1e5, 0.0, 0.0)));
        let mut rng = Lcg(3);
        type Inside = Box<dyn Fn(DVec3) -> bool>;
        let cases: [(&str, Mesh, usize, Inside); 3] = [
            ("cube.obj", cube, 6, Box::new(|p: DVec3| p.abs().max_element() <= 1.0)),
            ("octahedron.obj", octahedron(), 8, Box::new(|p: DVec3| p.abs().element_sum() <= 1.0)),
            ("far-cube.obj", far, 6, Box::new(|p: DVec3| (p - DVec3::new(1e5, 0.0, 0.0)).abs().max_element() <= 1.0)),
        ];
        for (name, mesh, planes, inside) in cases {
            let path = scratch(name);
            write_obj(&path, &mesh, DMat4::IDENTITY).unwrap();
            let (loaded, shape) = load_convex_obj(&path, 1e-4).unwrap();
            std::fs::remove_file(&path).unwrap();
            let Shape::Convex { planes: got, source } = &shape else { panic!("{shape:?}") };
            assert_eq!(got.len(), planes, "{name}: {got:?}");
            assert!(source.ends_with(name), "{source}");
            assert_eq!(loaded.triangle_count(), mesh.triangle_count());
            let centre = loaded.bounds().map(|(lo, hi)| (lo + hi) * 0.5).unwrap();
            for _ in 0..400 {
                let p = centre + rng.in_cube(1.5);
                let q = p - centre;
                // Off the boundary by more than the planes' f32 rounding.
                if (q.abs().max_element() - 1.0).abs() < 1e-3 || (q.abs().element_sum() - 1.0).abs() < 1e-3 {
                    continue;
                }
                assert_eq!(shape.contains_local(p), inside(p), "{name}: {p}");
            }
            for p in &loaded.positions {
                assert!(shape.contains_local(to_f64(*p)), "{name}: vertex {p:?}");
            }
            let rebuilt = try_lens_mesh(&shape, 0).unwrap();
            assert!((rebuilt.signed_volume() - loaded.signed_volume()).abs() < 1e-6 * loaded.signed_volume());
        }
    }

    #[test]
    fn split_vertices_are_welded() {
        // Four vertices per face, as exporters write a flat-shaded cube.
        let cube = try_lens_mesh(&Shape::Box { half_size: DVec3::new(2.0, 1.0, 3.0) }, 0).unwrap();
        let mut split = Mesh::default();
        for t in cube.indices.chunks_exact(3) {
            let base = split.positions.len() as u32;
            split.positions.extend(t.iter().map(|&i| cube.positions[i as usize]));
            split.indices.extend([base, base + 1, base + 2]);
        }
        split.positions.push([50.0, 50.0, 50.0]);
        let (welded, shape) = convex_lens(split, "split.obj", 0.0).unwrap();
        assert_eq!((welded.vertex_count(), welded.triangle_count()), (8, 12));
        let Shape::Convex { planes, .. } = &shape else { panic!() };
        assert_eq!(planes.len(), 6);
    }

    #[test]
    fn rebuilt_from_planes_matches_the_original() {
        for (shape, planes) in [
            (Shape::Sphere { radius: 5.0 }, 2 * 16 * 7),
            (Shape::Cylinder { radius: 3.0, half_height: 8.0 }, 16 + 2),
            (Shape::Ellipsoid { semi_axes: DVec3::new(2.0, 6.0, 1.0) }, 2 * 16 * 7),
            (Shape::Box { half_size: DVec3::new(1.0, 2.0, 3.0) }, 6),
        ] {
            let mesh = try_lens_mesh(&shape, 16).unwrap();
            let volume = mesh.signed_volume();
            let (_, convex) = convex_lens(mesh.clone(), "generated", 0.0).unwrap();
            let Shape::Convex { planes: got, .. } = &convex else { panic!() };
            assert_eq!(got.len(), planes, "{shape:?}");
            let rebuilt = try_lens_mesh(&convex, 16).unwrap();
            rebuilt.check_closed().unwrap();
            assert!((rebuilt.signed_volume() - volume).abs() < 1e-5 * volume, "{shape:?}");
            let (out, ..) = worst_convexity(&rebuilt);
            assert!(out < 1e-6 * shape.bounding_radius(), "{shape:?}: {out}");
            // Same solid: both agree on points of the original's vertices, pulled in and pushed out.
            for p in &mesh.positions {
                let p = to_f64(*p);
                assert!(convex.contains_local(p * (1.0 - 1e-5)) && !convex.contains_local(p * (1.0 + 1e-3)));
            }
            assert!(lens_tessellation_error(&convex, 16).unwrap() < 1e-5);
        }
    }

    fn expect_err(mesh: Mesh, name: &str, tolerance: f64, words: &[&str]) -> MeshError {
        let path = scratch(name);
        let e = match convex_lens(mesh, &path.display().to_string(), tolerance) {
            Ok(_) => panic!("{name}: accepted"),
            Err(e) => e,
        };
        let text = e.to_string();
        assert!(text.contains(name), "{text}");
        for w in words {
            assert!(text.contains(w), "{name}: {text} lacks {w:?}");
        }
        e
    }

    /// An L-shaped prism: the square [0, 2]² less [1, 2]², z in [0, 3].
    fn l_prism() -> Mesh {
        let outline = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        let cap = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]];
        let mut mesh = Mesh::default();
        for z in [0.0, 3.0] {
            mesh.positions.extend(outline.iter().map(|[x, y]| [*x, *y, z]));
        }
        for [a, b, c] in cap {
            mesh.indices.extend([a, c, b, a + 6, b + 6, c + 6]);
        }
        for k in 0..6u32 {
            let j = (k + 1) % 6;
            mesh.indices.extend([k, j, j + 6, k, j + 6, k + 6]);
        }
        mesh
    }

    fn tetra() -> Mesh {
        Mesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            indices: vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
        }
    }

    #[test]
    fn refusals_say_which_and_name_the_file() {
        let cube = try_lens_mesh(&Shape::Box { half_size: DVec3::ONE }, 0).unwrap();

        let mut open = cube.clone();
        open.indices.truncate(33);
        assert!(matches!(expect_err(open, "open.obj", 1e-4, &["open", "edge"]), MeshError::LensOpen { .. }));

        let mut inverted = cube.clone();
        for t in inverted.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        let e = expect_err(inverted, "inverted.obj", 1e-4, &["inside-out", "-8", "reverse the winding"]);
        assert!(matches!(e, MeshError::LensInsideOut { .. }));

        let few = Mesh { positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], indices: vec![0, 1, 2, 0, 2, 1] };
        let e = expect_err(few, "few.obj", 1e-4, &["degenerate", "3 distinct vertices", "at least 4"]);
        assert!(matches!(e, MeshError::LensDegenerate { .. }));

        let mut flat = tetra();
        flat.positions[3] = [0.3, 0.3, 0.0];
        expect_err(flat, "flat.obj", 1e-4, &["degenerate", "zero volume"]);

        // A vertex on the midpoint of edge 1-2, closed by a zero-area triangle.
        let mut sliver = tetra();
        sliver.positions.push([0.5, 0.5, 0.0]);
        sliver.indices.splice(0..3, [0, 2, 4, 0, 4, 1]);
        sliver.indices.extend([2, 1, 4]);
        sliver.check_closed().unwrap();
        expect_err(sliver, "sliver.obj", 1e-4, &["degenerate", "triangle 5 has zero area"]);

        let mut thin = cube.clone();
        for p in &mut thin.positions {
            p[2] *= 1e-3;
        }
        expect_err(thin, "thin.obj", 0.01, &["degenerate", "thick"]);

        let mut repeated = cube.clone();
        repeated.positions[7] = repeated.positions[6];
        expect_err(repeated, "repeated.obj", 1e-4, &["degenerate", "same point"]);

        let e = expect_err(l_prism(), "l-prism.obj", 1e-3, &["not convex", "lies 1 mm outside"]);
        let MeshError::LensNotConvex { position, normal, distance, .. } = e else { panic!("{e:?}") };
        assert_eq!(distance, 1.0);
        // The worst offence: a far corner of the L outside an inner face's plane.
        let x_notch = position[0] == 2.0 && normal == [1.0, 0.0, 0.0];
        let y_notch = position[1] == 2.0 && normal == [0.0, 1.0, 0.0];
        assert!(x_notch || y_notch, "{position:?} {normal:?}");

        // Within a generous tolerance the L's notch is accepted as its box.
        let (_, shape) = convex_lens(l_prism(), "l-prism.obj", 1.0).unwrap();
        assert!(shape.contains_local(DVec3::new(1.5, 1.5, 0.5)));

        let mut bad = cube.clone();
        bad.indices[5] = 99;
        expect_err(bad, "bad-index.obj", 1e-4, &["not a valid lens mesh", "out of range"]);
        let mut nan = cube.clone();
        nan.positions[2][1] = f32::NAN;
        expect_err(nan, "nan.obj", 1e-4, &["non-finite"]);
        expect_err(cube, "tolerance.obj", -1.0, &["tolerance"]);

        let missing = scratch("missing.obj");
        let e = load_convex_obj(&missing, 1e-3).unwrap_err();
        assert!(matches!(e, MeshError::Io { .. }) && e.to_string().contains("missing.obj"), "{e}");
    }

    #[test]
    fn bad_shapes_and_planes_are_refused() {
        for (shape, field) in [
            (Shape::Sphere { radius: -1.0 }, "sphere radius"),
            (Shape::Sphere { radius: f64::NAN }, "sphere radius"),
            (Shape::Sphere { radius: 1e40 }, "sphere radius"),
            (Shape::Box { half_size: DVec3::new(1.0, 0.0, 1.0) }, "box half_size"),
            (Shape::Cylinder { radius: 1.0, half_height: f64::INFINITY }, "cylinder half_height"),
            (Shape::Ellipsoid { semi_axes: DVec3::new(1.0, 1.0, -2.0) }, "ellipsoid semi_axes"),
        ] {
            let e = try_lens_mesh(&shape, 16).unwrap_err();
            assert!(lens_mesh(&shape, 16).is_empty());
            assert!(matches!(e, MeshError::LensShape { .. }) && e.to_string().contains(field), "{e}");
            assert!(lens_tessellation_error(&shape, 16).is_err());
        }
        let e = try_lens_mesh(&Shape::Sphere { radius: 1.0 }, MAX_TESSELLATION + 1).unwrap_err();
        assert!(matches!(e, MeshError::LensTessellation { .. }), "{e}");

        let convex = |planes: Vec<(DVec3, f64)>| Shape::Convex { planes, source: "lens.obj".into() };
        let slab = vec![(DVec3::X, 1.0), (-DVec3::X, 1.0), (DVec3::Y, 1.0), (-DVec3::Y, 1.0), (DVec3::Z, 1.0)];
        for (planes, words) in [
            (slab.clone(), "open"),
            (slab[..3].to_vec(), "at least 4"),
            ([slab.clone(), vec![(-DVec3::Z, -2.0)]].concat(), "leaves nothing"),
            ([slab.clone(), vec![(DVec3::ZERO, 1.0)]].concat(), "non-zero normal"),
            (vec![(DVec3::X, 0.0), (DVec3::Y, 0.0), (DVec3::Z, 0.0), (-DVec3::ONE, 0.0)], "cone"),
        ] {
            let e = try_lens_mesh(&convex(planes.clone()), 0).unwrap_err();
            assert!(lens_mesh(&convex(planes), 0).is_empty());
            let text = e.to_string();
            assert!(
                matches!(e, MeshError::LensPlanes { .. }) && text.contains("lens.obj") && text.contains(words),
                "{text}"
            );
        }
        // Non-unit normals and redundant planes describe the same box.
        let mut planes: Vec<(DVec3, f64)> = [slab, vec![(-DVec3::Z, 1.0)]].concat();
        planes.iter_mut().for_each(|p| *p = (p.0 * 3.0, p.1 * 3.0));
        planes.push((DVec3::ONE, 10.0));
        let mesh = try_lens_mesh(&convex(planes), 0).unwrap();
        assert!((mesh.signed_volume() - 8.0).abs() < 1e-5, "{}", mesh.signed_volume());
    }
}
