//! The Magic Lens and regions: the segmented raycast against the reference,
//! against itself without a lens, and against the two baselines.

use glam::{DQuat, DVec3};
use loupe_engine::render::{Method, Renderer};
use loupe_engine::scene::{
    demo_transfer_function, Camera, ColorPoint, IntervalSource, Lens, OpacityPoint, Projection, Region, Shape,
    TransferFunction,
};
use loupe_engine::volume::{shepp_logan, Volume, Voxels};
use loupe_tests::{gpu_scene, scene_of, scene_vs_reference, Bounds, Validated};

fn lens_region(name: &str, shape: Shape, center: DVec3, tf: TransferFunction) -> Region {
    Region {
        name: name.into(),
        source: IntervalSource::Lens(Lens { shape, center, rotation: DQuat::IDENTITY }),
        dataset: 0,
        tf,
        shading: None,
    }
}

fn constant(n: u32, extent_mm: f64, value: u8) -> Volume {
    let s = extent_mm / n as f64;
    let c = -(n as f64 - 1.0) * 0.5 * s;
    Volume::axis_aligned([n; 3], [s; 3], [c; 3], Voxels::U8(vec![value; (n * n * n) as usize]))
}

fn flat(rgb: f64, a: f64) -> TransferFunction {
    TransferFunction::new(vec![ColorPoint { x: 0.0, rgb: [rgb; 3] }], vec![OpacityPoint { x: 0.0, a }]).unwrap()
}

fn bone() -> TransferFunction {
    TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [1.0, 0.9, 0.7] }, ColorPoint { x: 1.0, rgb: [1.0, 1.0, 1.0] }],
        vec![OpacityPoint { x: 0.5, a: 0.0 }, OpacityPoint { x: 0.9, a: 0.8 }],
    )
    .unwrap()
}

#[test]
fn sphere_lens_silhouette_is_the_analytic_disc_at_any_volume_resolution() {
    let v = Validated::new();
    let size = 64u32;
    let (r, view) = (20.0, 100.0);
    let mut counts = Vec::new();
    for n in [8u32, 64] {
        let vol = constant(n, 80.0, 100);
        let lens = lens_region("lens", Shape::Sphere { radius: r }, DVec3::ZERO, flat(1.0, 1.0));
        let mut scene = scene_of(vol, flat(0.0, 0.0), vec![lens], vec![], size);
        scene.camera = Camera {
            eye: DVec3::new(0.0, -300.0, 0.0),
            target: DVec3::ZERO,
            up: DVec3::Z,
            projection: Projection::Orthographic { height_mm: view },
            near: 1.0,
        };
        let f = gpu_scene(v.ctx(), &scene, Method::Segmented);
        assert_eq!(f.nonfinite_count(), 0);
        // Every pixel whose centre is more than a pixel inside (outside) the
        // analytic disc is covered (clear).
        let px = view / size as f64;
        let mut wrong = 0;
        let mut covered = 0;
        for y in 0..size {
            for x in 0..size {
                let cx = ((x as f64 + 0.5) / size as f64 - 0.5) * view;
                let cy = ((y as f64 + 0.5) / size as f64 - 0.5) * view;
                let d = (cx * cx + cy * cy).sqrt() - r;
                let a = f.pixels[(y * size + x) as usize][3];
                covered += (a > 0.5) as i32;
                if (d < -px && a < 0.99) || (d > px && a > 0.01) {
                    wrong += 1;
                }
            }
        }
        assert_eq!(wrong, 0, "{n}³ volume: {wrong} pixels more than a pixel off the disc");
        counts.push(covered);
    }
    println!("covered pixels at 8³ and 64³: {counts:?}");
    assert!((counts[0] - counts[1]).abs() <= 8, "{counts:?}");
    v.finish();
}

#[test]
fn a_lens_with_the_context_transfer_function_leaves_no_seam() {
    let v = Validated::new();
    let vol = shepp_logan([48; 3], [4.0; 3]);
    let tf = demo_transfer_function();
    let plain = scene_of(vol.clone(), tf.clone(), vec![], vec![], 48);
    let lens = lens_region("same", Shape::Sphere { radius: 40.0 }, DVec3::new(10.0, -20.0, 5.0), tf.clone());
    let with = scene_of(vol, tf, vec![lens], vec![], 48);
    let a = gpu_scene(v.ctx(), &plain, Method::Segmented);
    let b = gpu_scene(v.ctx(), &with, Method::Segmented);
    let e = loupe_engine::reference::compare(&a.pixels, &b.pixels).unwrap();
    println!("with vs without an identical lens: {e:?}");
    assert!(e.max_abs < 1e-4, "{e:?}");
    let r = scene_vs_reference(&b, &with, with.quality.step_voxels);
    println!("lens scene vs reference: {r:?}");
    // Max per channel: 2x the worst pixel measured on lavapipe, rounded up
    // (`LOUPE_VALIDATION=1 cargo test -p loupe-tests --test lens -- --nocapture`):
    // measured 2.85e-4 3.65e-4 1.62e-4 4.46e-4.
    Bounds { mean: 3e-3, p99: 4e-2, max: [6e-4, 8e-4, 4e-4, 9e-4] }.check(&r, "lens scene");
    v.finish();
}

/// Phantom context, bone-like lens at various poses; GPU vs reference.
/// The step (voxels) of the GPU-vs-reference lens comparisons.
const FINE: f64 = 0.1;

/// `max` bounds the worst pixel per channel: 2x the value measured on
/// lavapipe, rounded up (`LOUPE_VALIDATION=1 cargo test -p loupe-tests
/// --test lens -- --nocapture` prints it), given beside each case.
fn lens_case(v: &Validated, name: &str, shape: Shape, center: DVec3, camera: Option<Camera>, max: [f64; 4]) {
    let vol = shepp_logan([40; 3], [4.0; 3]);
    let lens = lens_region(name, shape, center, bone());
    let mut scene = scene_of(vol, demo_transfer_function(), vec![lens], vec![], 40);
    if let Some(c) = camera {
        scene.camera = c;
    }
    // The reference gives each sample cell wholly to the region owning its
    // sample point; the GPU splits the cell at the exact boundary. At a fine
    // step on both the two agree up to that boundary cell.
    scene.quality.step_voxels = FINE;
    let f = gpu_scene(v.ctx(), &scene, Method::Segmented);
    assert_eq!(f.nonfinite_count(), 0, "{name}");
    let e = scene_vs_reference(&f, &scene, FINE);
    println!("{name}: {e:?}");
    Bounds { mean: 1e-3, p99: 1e-2, max }.check(&e, name);
}

#[test]
fn lens_extremes_agree_with_the_reference() {
    let v = Validated::new();
    let half = 80.0; // the phantom volume spans ±80 mm
    let s = |r: f64| Shape::Sphere { radius: r };
    // Measured 7.00e-3 8.12e-3 3.79e-3 9.89e-3.
    lens_case(&v, "central", s(40.0), DVec3::ZERO, None, [0.02, 0.02, 8e-3, 0.02]);
    // Measured 9.55e-5 8.34e-5 4.01e-5 1.11e-4 (as "wholly outside").
    let clear = [2e-4, 2e-4, 9e-5, 3e-4];
    lens_case(&v, "tangent to the volume", s(30.0), DVec3::new(half + 30.0, 0.0, 0.0), None, clear);
    // Measured 2.82e-2 2.74e-2 2.77e-2 2.72e-2.
    lens_case(&v, "partly outside", s(40.0), DVec3::new(half, 0.0, 10.0), None, [0.06; 4]);
    lens_case(&v, "wholly outside", s(20.0), DVec3::new(3.0 * half, 0.0, 0.0), None, clear);
    // Measured 1.02e-5 9.68e-6 8.97e-6 1.02e-5.
    lens_case(&v, "larger than the volume", s(4.0 * half), DVec3::ZERO, None, [3e-5, 2e-5, 2e-5, 3e-5]);
    // Measured 2.50e-2 2.35e-2 2.22e-2 2.41e-2.
    let flat_box = Shape::Box { half_size: DVec3::new(50.0, 0.05, 50.0) };
    lens_case(&v, "very flat box", flat_box, DVec3::ZERO, None, [0.05; 4]);
    // Measured 2.72e-3 1.64e-3 3.06e-4 2.36e-3.
    let cylinder = Shape::Cylinder { radius: 25.0, half_height: 60.0 };
    lens_case(&v, "cylinder", cylinder, DVec3::ZERO, None, [6e-3, 4e-3, 7e-4, 5e-3]);
    // Measured 8.48e-4 8.87e-4 6.65e-4 1.29e-3.
    let ellipsoid = Shape::Ellipsoid { semi_axes: DVec3::new(50.0, 20.0, 30.0) };
    lens_case(&v, "ellipsoid", ellipsoid, DVec3::ZERO, None, [2e-3, 2e-3, 2e-3, 3e-3]);
    let inside = Camera {
        eye: DVec3::new(0.0, -60.0, 0.0),
        target: DVec3::ZERO,
        up: DVec3::Z,
        projection: Projection::Perspective { fov_y_deg: 70.0 },
        near: 0.5,
    };
    // Measured 3.54e-4 2.72e-4 2.16e-4 4.52e-4.
    let max = [8e-4, 6e-4, 5e-4, 1e-3];
    lens_case(&v, "containing the camera", s(40.0), DVec3::new(0.0, -55.0, 0.0), Some(inside), max);
    let grazing = Camera {
        eye: DVec3::new(-400.0, -30.0, 0.0),
        target: DVec3::new(0.0, -30.0, 0.0),
        up: DVec3::Z,
        projection: Projection::Orthographic { height_mm: 200.0 },
        near: 1.0,
    };
    lens_case(
        &v,
        "grazing view",
        Shape::Box { half_size: DVec3::new(60.0, 10.0, 60.0) },
        DVec3::new(0.0, -40.0, 0.0),
        Some(grazing),
        // Measured 5.50e-4 4.28e-4 2.14e-4 5.97e-4.
        [2e-3, 9e-4, 5e-4, 2e-3],
    );
    v.finish();
}

#[test]
fn a_lens_far_from_the_origin() {
    let v = Validated::new();
    let mut vol = shepp_logan([40; 3], [4.0; 3]);
    let offset = DVec3::new(1e5, -1e5, 1e5);
    vol.index_to_patient.w_axis += offset.extend(0.0);
    let lens = lens_region("far", Shape::Sphere { radius: 40.0 }, offset, bone());
    let mut scene = scene_of(vol, demo_transfer_function(), vec![lens], vec![], 40);
    scene.quality.step_voxels = FINE;
    let f = gpu_scene(v.ctx(), &scene, Method::Segmented);
    assert_eq!(f.nonfinite_count(), 0);
    let e = scene_vs_reference(&f, &scene, FINE);
    println!("far lens: {e:?}");
    // Max per channel: 2x the worst pixel measured on lavapipe, rounded up
    // (`LOUPE_VALIDATION=1 cargo test -p loupe-tests --test lens -- --nocapture`):
    // measured 7.00e-3 8.12e-3 3.79e-3 9.89e-3.
    Bounds { mean: 1e-3, p99: 1e-2, max: [0.02, 0.02, 8e-3, 0.02] }.check(&e, "far lens");
    v.finish();
}

#[test]
fn moving_the_lens_a_tenth_of_a_millimetre_changes_the_image_smoothly() {
    let v = Validated::new();
    let vol = shepp_logan([40; 3], [4.0; 3]);
    let lens = lens_region("lens", Shape::Sphere { radius: 40.0 }, DVec3::ZERO, bone());
    let scene = scene_of(vol, demo_transfer_function(), vec![lens.clone()], vec![], 40);
    let mut r = Renderer::for_scene(v.ctx(), &scene, &|_, _| {}).unwrap();
    let mut frames = Vec::new();
    for i in 0..4 {
        let mut l = match &lens.source {
            IntervalSource::Lens(l) => l.clone(),
            _ => unreachable!(),
        };
        l.center.x += 0.1 * i as f64;
        r.set_lens(0, &l).unwrap();
        frames.push(r.render(v.ctx(), &scene.camera, &scene.quality).unwrap());
    }
    r.destroy(v.ctx());
    let diffs: Vec<f64> = frames
        .windows(2)
        .map(|w| loupe_engine::reference::compare(&w[0].pixels, &w[1].pixels).unwrap().max_abs)
        .collect();
    println!("max pixel change per 0.1 mm: {diffs:?}");
    for d in &diffs {
        // 0.1 mm is 1/20 of a pixel here (4 mm voxels, 40 px over ~320 mm):
        // no pixel may jump.
        assert!(*d < 0.15, "{diffs:?}");
    }
    assert!(diffs.iter().any(|&d| d > 0.0), "the lens did not move the image at all");
    v.finish();
}

#[test]
fn eight_regions_with_coincident_endpoints() {
    let v = Validated::new();
    let vol = shepp_logan([32; 3], [5.0; 3]);
    let regions: Vec<Region> = (0..7)
        .map(|i| lens_region(&format!("same{i}"), Shape::Box { half_size: DVec3::splat(40.0) }, DVec3::ZERO, bone()))
        .collect();
    let mut scene = scene_of(vol, demo_transfer_function(), regions, vec![], 32);
    scene.quality.step_voxels = FINE;
    let f = gpu_scene(v.ctx(), &scene, Method::Segmented);
    assert_eq!(f.nonfinite_count(), 0);
    let e = scene_vs_reference(&f, &scene, FINE);
    println!("8 regions: {e:?}");
    // Max per channel: 2x the worst pixel measured on lavapipe, rounded up
    // (`LOUPE_VALIDATION=1 cargo test -p loupe-tests --test lens -- --nocapture`):
    // measured 1.67e-2 1.53e-2 1.74e-2 1.39e-2.
    Bounds { mean: 1e-3, p99: 1e-2, max: [0.04, 0.04, 0.04, 0.03] }.check(&e, "8 regions");
    v.finish();
}

#[test]
fn baselines_render_the_same_scene() {
    let v = Validated::new();
    let vol = shepp_logan([48; 3], [4.0; 3]);
    let regions = vec![
        lens_region("sphere", Shape::Sphere { radius: 35.0 }, DVec3::new(-20.0, 0.0, 0.0), bone()),
        lens_region(
            "box",
            Shape::Box { half_size: DVec3::new(30.0, 30.0, 20.0) },
            DVec3::new(20.0, 0.0, 10.0),
            flat(0.3, 0.02),
        ),
    ];
    let scene = scene_of(vol, demo_transfer_function(), regions, vec![], 48);
    let seg = gpu_scene(v.ctx(), &scene, Method::Segmented);
    let branch = gpu_scene(v.ctx(), &scene, Method::Branching);
    let mask = gpu_scene(v.ctx(), &scene, Method::Mask { resolution: 96 });
    let eb = loupe_engine::reference::compare(&seg.pixels, &branch.pixels).unwrap();
    let em = loupe_engine::reference::compare(&seg.pixels, &mask.pixels).unwrap();
    println!("branching vs segmented: {eb:?}\nmask (96) vs segmented: {em:?}");
    // Branching decides per sample cell: it differs from the exact split
    // only in the cells a boundary cuts.
    assert!(eb.mean_abs < 5e-3 && eb.p99_abs < 6e-2, "{eb:?}");
    // The mask adds its own boundary aliasing (half a label voxel).
    assert!(em.mean_abs < 1.5e-2 && em.p99_abs < 0.2, "{em:?}");
    v.finish();
}

#[test]
fn changing_a_region_transfer_function_needs_no_rebuild() {
    let v = Validated::new();
    let vol = shepp_logan([32; 3], [5.0; 3]);
    let lens = lens_region("lens", Shape::Sphere { radius: 50.0 }, DVec3::ZERO, bone());
    let scene = scene_of(vol, demo_transfer_function(), vec![lens], vec![], 32);
    let mut r = Renderer::for_scene(v.ctx(), &scene, &|_, _| {}).unwrap();
    let a = r.render(v.ctx(), &scene.camera, &scene.quality).unwrap();
    r.set_region_transfer_function(v.ctx(), 0, &flat(1.0, 1.0)).unwrap();
    let b = r.render(v.ctx(), &scene.camera, &scene.quality).unwrap();
    r.destroy(v.ctx());
    let mut changed = scene.clone();
    changed.regions[0].tf = flat(1.0, 1.0);
    let fresh = gpu_scene(v.ctx(), &changed, Method::Segmented);
    assert!(loupe_engine::reference::compare(&a.pixels, &b.pixels).unwrap().max_abs > 0.1);
    assert!(loupe_engine::reference::compare(&b.pixels, &fresh.pixels).unwrap().max_abs < 1e-6);
    v.finish();
}

#[test]
fn two_registered_datasets_line_up() {
    let v = Validated::new();
    // The same ball sampled on two grids; the second is stored 25 mm off and
    // registered back by a translation.
    let ball = |n: u32, s: f64, shift: f64| {
        let mut vol = loupe_tests::ball(n, [s; 3], 20.0);
        vol.index_to_patient.w_axis.x += shift;
        vol
    };
    let ct = ball(40, 2.0, 0.0);
    let mut mri = ball(27, 3.0, 25.0);
    mri.index_to_patient = glam::DMat4::from_translation(DVec3::new(-25.0, 0.0, 0.0)) * mri.index_to_patient;
    let ramp = TransferFunction::ramp(50.0, 200.0);
    let lens = Region {
        name: "mri".into(),
        source: IntervalSource::Lens(Lens {
            shape: Shape::Sphere { radius: 30.0 },
            center: DVec3::new(15.0, 0.0, 0.0),
            rotation: DQuat::IDENTITY,
        }),
        dataset: 1,
        tf: ramp.clone(),
        shading: None,
    };
    let mut scene = scene_of(ct, ramp, vec![lens], vec![mri], 48);
    scene.quality.step_voxels = FINE;
    let f = gpu_scene(v.ctx(), &scene, Method::Segmented);
    assert_eq!(f.nonfinite_count(), 0);
    let e = scene_vs_reference(&f, &scene, FINE);
    println!("two datasets: {e:?}");
    // Max per channel: 2x the worst pixel measured on lavapipe, rounded up
    // (`LOUPE_VALIDATION=1 cargo test -p loupe-tests --test lens -- --nocapture`):
    // measured 4.80e-3 4.80e-3 4.80e-3 1.23e-3.
    Bounds { mean: 1e-3, p99: 1e-2, max: [0.01, 0.01, 0.01, 3e-3] }.check(&e, "two datasets");
    // Lined up: the silhouette is one round ball, symmetric left to right.
    let row = 24 * 48;
    let lit: Vec<usize> = (0..48).filter(|&x| f.pixels[row + x][3] > 0.5).collect();
    let (a, b) = (lit[0] as i32, *lit.last().unwrap() as i32);
    assert!((a + b - 47).abs() <= 1, "ball spans {a}..{b}: the datasets do not line up");
    v.finish();
}

#[test]
fn a_dataset_shaped_region_on_a_second_dataset_matches_the_reference() {
    let v = Validated::new();
    // A hull region on dataset 1 (a copy of the context's grid), with a
    // transfer function of its own that shows everything the context's does
    // and more: in the gap between the region's hull and its iso-surface
    // the GPU gives the ray to the (clear) region and the reference to the
    // context, which is clear there too, so the two must agree.
    let ctx_vol = shepp_logan([40; 3], [4.0; 3]);
    let tf = demo_transfer_function();
    let region_tf = TransferFunction::ramp(0.1, 1.0);
    assert!(region_tf.transparent_below().unwrap() <= tf.transparent_below().unwrap());
    let region = Region {
        name: "hull".into(),
        source: IntervalSource::Hull { vertices: 4000 },
        dataset: 1,
        tf: region_tf,
        shading: None,
    };
    let mut scene = scene_of(ctx_vol.clone(), tf, vec![region], vec![ctx_vol], 40);
    scene.quality.step_voxels = FINE;
    let f = gpu_scene(v.ctx(), &scene, Method::Segmented);
    assert_eq!(f.nonfinite_count(), 0);
    let e = scene_vs_reference(&f, &scene, FINE);
    println!("hull region on a second dataset: {e:?}");
    // Max per channel: 2x the worst pixel measured on lavapipe, rounded up
    // (`LOUPE_VALIDATION=1 cargo test -p loupe-tests --test lens -- --nocapture`):
    // measured 2.88e-5 2.88e-5 2.88e-5 2.84e-5.
    Bounds { mean: 1e-3, p99: 1e-2, max: [6e-5; 4] }.check(&e, "hull region on a second dataset");
    v.finish();
}

#[test]
fn overlapping_lenses_with_different_transfer_functions_match_the_reference() {
    let v = Validated::new();
    let vol = shepp_logan([40; 3], [4.0; 3]);
    // A bone sphere spanning x in [-55, 15] mm and a faint grey box spanning
    // [-10, 50]: the first in priority order owns the overlap.
    let sphere = lens_region("sphere", Shape::Sphere { radius: 35.0 }, DVec3::new(-20.0, 0.0, 0.0), bone());
    let cube = lens_region(
        "box",
        Shape::Box { half_size: DVec3::new(30.0, 30.0, 20.0) },
        DVec3::new(20.0, 0.0, 10.0),
        flat(0.3, 0.05),
    );
    let mut frames = Vec::new();
    for (name, regions) in [("sphere first", vec![sphere.clone(), cube.clone()]), ("box first", vec![cube, sphere])] {
        let mut scene = scene_of(vol.clone(), demo_transfer_function(), regions, vec![], 40);
        scene.quality.step_voxels = FINE;
        let f = gpu_scene(v.ctx(), &scene, Method::Segmented);
        assert_eq!(f.nonfinite_count(), 0, "{name}");
        let e = scene_vs_reference(&f, &scene, FINE);
        // Mean and p99 as for the single lenses; max per channel 2x the
        // worse order measured (1.42e-2 7.40e-3 1.51e-3 1.10e-2), rounded up.
        Bounds { mean: 1e-3, p99: 1e-2, max: [0.03, 0.02, 4e-3, 0.03] }.check(&e, name);
        frames.push(f);
    }
    // The order decides the overlap, so the test sees who owns it.
    let swapped = loupe_engine::reference::compare(&frames[0].pixels, &frames[1].pixels).unwrap();
    println!("sphere first vs box first: {swapped:?}");
    assert!(swapped.max_abs > 0.1, "the lenses do not overlap in the image: {swapped:?}");
    v.finish();
}
