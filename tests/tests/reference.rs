//! GPU renderer against the double-precision CPU reference.

use glam::DVec3;
use loupe_engine::mesh::box_mesh;
use loupe_engine::scene::{
    camera_for, demo_transfer_function, preset, Camera, CameraSpec, ColorPoint, Mode, OpacityPoint, Projection,
    Quality, Shading, TransferFunction,
};
use loupe_engine::volume::{self, shepp_logan};
use loupe_tests::{against_reference, crop, dataset, gpu_frame, hull, Bounds, Validated};

const W: u32 = 64;
const H: u32 = 64;

fn phantom_setup() -> (loupe_engine::volume::Volume, loupe_engine::scene::TransferFunction, Camera) {
    let vol = shepp_logan([64, 64, 64], [3.0, 3.0, 3.0]);
    let tf = demo_transfer_function();
    let cam = camera_for(&vol, &CameraSpec::default());
    (vol, tf, cam)
}

fn unjittered() -> Quality {
    Quality { jitter: false, ..Quality::default() }
}

#[test]
fn phantom_matches_reference_same_step_and_fine_step() {
    let v = Validated::new();
    let (vol, tf, cam) = phantom_setup();
    let q = unjittered();
    let f = gpu_frame(v.ctx(), &vol, &tf, &hull(&vol, &tf, 8000), &cam, &q, W, H);
    assert_eq!(f.nonfinite_count(), 0);
    let same = against_reference(&f, &vol, &tf, &cam, &q, q.step_voxels);
    println!("same step: {same:?}");
    // Max per channel: 2x the worst pixel measured on lavapipe, rounded up
    // (`LOUPE_VALIDATION=1 cargo test -p loupe-tests --test reference -- --nocapture`):
    // measured 4.88e-4 3.54e-4 1.72e-4 4.65e-4.
    Bounds { mean: 2e-3, p99: 2e-2, max: [1e-3, 8e-4, 4e-4, 1e-3] }.check(&same, "same step");
    // Against a 10× finer reference the difference is the step's own
    // discretization error (the demo's bands are narrow), not a bug.
    let fine = against_reference(&f, &vol, &tf, &cam, &q, 0.05);
    println!("fine step: {fine:?}");
    // Max per channel: 2x measured (0.203 0.201 0.0694 0.270), rounded up.
    Bounds { mean: 1.5e-2, p99: 0.2, max: [0.5, 0.5, 0.2, 0.6] }.check(&fine, "fine step");
    v.finish();
}

#[test]
fn shaded_orthographic_and_mip_match_reference() {
    let v = Validated::new();
    let (vol, tf, _) = phantom_setup();
    let spec = CameraSpec {
        projection: loupe_engine::scene::ProjectionSpec::Orthographic { height_mm: None },
        ..CameraSpec::default()
    };
    let ortho = camera_for(&vol, &spec);
    assert!(matches!(ortho.projection, Projection::Orthographic { .. }));
    let mesh = hull(&vol, &tf, 8000);
    let shaded = Quality { shading: Some(Shading::default()), ..unjittered() };
    let f = gpu_frame(v.ctx(), &vol, &tf, &mesh, &ortho, &shaded, W, H);
    let e = against_reference(&f, &vol, &tf, &ortho, &shaded, shaded.step_voxels);
    println!("shaded ortho: {e:?}");
    // Max per channel: 2x the worst pixel measured on lavapipe, rounded up
    // (`LOUPE_VALIDATION=1 cargo test -p loupe-tests --test reference -- --nocapture`):
    // measured 1.50e-4 1.24e-4 3.99e-5 2.82e-4.
    Bounds { mean: 5e-3, p99: 5e-2, max: [3e-4, 3e-4, 8e-5, 6e-4] }.check(&e, "shaded ortho");
    let mip = Quality { mode: Mode::Mip, ..unjittered() };
    let cam = camera_for(&vol, &CameraSpec::default());
    let f = gpu_frame(v.ctx(), &vol, &tf, &box_mesh(&vol), &cam, &mip, W, H);
    let e = against_reference(&f, &vol, &tf, &cam, &mip, mip.step_voxels);
    println!("mip: {e:?}");
    // Max: 2x measured (3.23e-5 per colour channel; alpha is 1 on both
    // sides, so 0, bounded by 1e-5), rounded up.
    Bounds { mean: 2e-3, p99: 2e-2, max: [7e-5, 7e-5, 7e-5, 1e-5] }.check(&e, "mip");
    v.finish();
}

#[test]
fn hull_and_box_proxies_give_the_same_image() {
    let v = Validated::new();
    let (vol, tf, cam) = phantom_setup();
    let q = unjittered();
    let a = gpu_frame(v.ctx(), &vol, &tf, &hull(&vol, &tf, 8000), &cam, &q, W, H);
    let b = gpu_frame(v.ctx(), &vol, &tf, &box_mesh(&vol), &cam, &q, W, H);
    let e = loupe_engine::reference::compare(&a.pixels, &b.pixels).unwrap();
    println!("hull vs box: {e:?}");
    assert!(e.max_abs < 1e-4, "{e:?}");
    v.finish();
}

#[test]
fn camera_inside_the_volume() {
    let v = Validated::new();
    let (vol, tf, _) = phantom_setup();
    // Inside the skull, looking forward from behind the centre.
    let c = vol.center();
    let cam = Camera {
        eye: c + DVec3::new(0.0, -20.0, 0.0),
        target: c + DVec3::new(0.0, 40.0, 0.0),
        up: DVec3::Z,
        projection: Projection::Perspective { fov_y_deg: 60.0 },
        near: 1.0,
    };
    let q = unjittered();
    for (name, mesh) in [("hull", hull(&vol, &tf, 8000)), ("box", box_mesh(&vol))] {
        let f = gpu_frame(v.ctx(), &vol, &tf, &mesh, &cam, &q, W, H);
        assert_eq!(f.nonfinite_count(), 0);
        let lit = f.pixels.iter().filter(|p| p[3] > 0.05).count();
        assert!(lit > (W * H / 2) as usize, "{name}: only {lit} pixels see anything from inside");
        let e = against_reference(&f, &vol, &tf, &cam, &q, q.step_voxels);
        println!("inside ({name}): {e:?}");
        // Max per channel: 2x measured (5.26e-4 4.40e-4 2.17e-4 5.63e-4, both
        // proxies), rounded up.
        Bounds { mean: 3e-3, p99: 3e-2, max: [2e-3, 9e-4, 5e-4, 2e-3] }.check(&e, &format!("inside ({name})"));
    }
    v.finish();
}

#[test]
fn head_ct_slab_matches_reference() {
    let path = dataset("head-ct.inv3");
    let ct = volume::load(&path).unwrap_or_else(|e| panic!("{e} (run datasets-scripts/fetch first)"));
    let [x, y, z] = ct.dims;
    // A 24-slice slab through the middle of the head, every voxel kept.
    let slab = crop(&ct, [0, 0, z / 2 - 12], [x, y, z / 2 + 12]);
    let (tf, shading) = preset("CT-Bone").expect("CT-Bone preset");
    let cam = camera_for(&slab, &CameraSpec::default());
    let v = Validated::new();
    for q in [unjittered(), Quality { shading: Some(shading), ..unjittered() }] {
        let f = gpu_frame(v.ctx(), &slab, &tf, &hull(&slab, &tf, 30000), &cam, &q, W, H);
        assert_eq!(f.nonfinite_count(), 0);
        let lit = f.pixels.iter().filter(|p| p[3] > 0.05).count();
        assert!(lit > 200, "the slab shows bone in only {lit} pixels");
        let e = against_reference(&f, &slab, &tf, &cam, &q, q.step_voxels);
        println!("head CT slab (shading {}): {e:?}", q.shading.is_some());
        // Max per channel: 2x the worse of the two measured (unshaded 2.83e-5
        // 9.02e-5 4.41e-5 2.91e-5, shaded 1.13e-4 9.84e-5 8.81e-5 2.91e-5),
        // rounded up.
        let max = [3e-4, 2e-4, 2e-4, 6e-5];
        Bounds { mean: 5e-3, p99: 6e-2, max }.check(&e, &format!("head CT slab (shading {})", q.shading.is_some()));
    }
    v.finish();
}

/// A ball off the optical axis lands where the field of view puts it, on
/// the GPU and in the reference (whose camera model shares no code with
/// `scene::Camera`): a wrong field of view moves it.
#[test]
fn an_off_axis_ball_lands_where_the_field_of_view_puts_it() {
    let v = Validated::new();
    // A 10 mm ball at the origin; the camera 100 mm in front of it along
    // +y, shifted so the ball is 30 mm left of and 20 mm below the axis.
    let vol = loupe_tests::ball(32, [1.0; 3], 10.0);
    let tf = TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [1.0; 3] }],
        vec![OpacityPoint { x: 99.0, a: 0.0 }, OpacityPoint { x: 101.0, a: 1.0 }],
    )
    .unwrap();
    let cam = Camera {
        eye: DVec3::new(30.0, -100.0, 20.0),
        target: DVec3::new(30.0, 0.0, 20.0),
        up: DVec3::Z,
        projection: Projection::Perspective { fov_y_deg: 60.0 },
        near: 1.0,
    };
    // By hand: at depth 100 mm the 64 rows span 2 · 100 · tan(30°) =
    // 115.470 mm, 1.80422 mm a pixel. 30 mm left is 16.628 px left of the
    // centre (32, 32): x = 15.372; 20 mm below is 11.085 px down: y =
    // 43.085. (A sphere's outline off the axis is centred r²/d² = 1 % of
    // that offset further out, 0.2 px: within the tolerance.)
    let expected = (15.372, 43.085);
    let q = unjittered();
    let f = gpu_frame(v.ctx(), &vol, &tf, &box_mesh(&vol), &cam, &q, W, H);
    assert_eq!(f.nonfinite_count(), 0);
    let (mut sx, mut sy, mut sa) = (0.0, 0.0, 0.0);
    for (i, p) in f.pixels.iter().enumerate() {
        let a = p[3] as f64;
        sx += a * ((i as u32 % W) as f64 + 0.5);
        sy += a * ((i as u32 / W) as f64 + 0.5);
        sa += a;
    }
    let centroid = (sx / sa, sy / sa);
    println!("ball centroid {centroid:?}, expected {expected:?}, {sa:.1} px of alpha");
    assert!(sa > 50.0, "the ball covers only {sa} px");
    assert!(
        (centroid.0 - expected.0).abs() < 0.5 && (centroid.1 - expected.1).abs() < 0.5,
        "the ball's centroid is at {centroid:?}, the projection puts it at {expected:?}"
    );
    let e = against_reference(&f, &vol, &tf, &cam, &q, q.step_voxels);
    // An opaque white ball: measured exactly 0 in every statistic (the
    // silhouette falls on the same pixels); 1e-5 leaves f32 rounding room.
    Bounds { mean: 1e-5, p99: 1e-5, max: [1e-5; 4] }.check(&e, "off-axis ball");
    v.finish();
}
