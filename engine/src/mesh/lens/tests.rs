//! Tests of the lens meshes: every primitive closed, convex, on its surface
//! and converging; the tessellation error against the geometry; convex OBJs
//! round-tripped; and every refusal naming its file.

use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

use glam::{DMat4, DVec3};

use super::*;
use crate::mesh::test_rng::Lcg;
use crate::mesh::{write_obj, Mesh, MeshError};
use crate::scene::Shape;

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
    let positions =
        vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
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
