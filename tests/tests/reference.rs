//! GPU renderer against the double-precision CPU reference.

use glam::DVec3;
use loupe_engine::mesh::box_mesh;
use loupe_engine::scene::{
    camera_for, demo_transfer_function, preset, Camera, CameraSpec, Mode, Projection, Quality, Shading,
};
use loupe_engine::volume::{self, shepp_logan};
use loupe_tests::{against_reference, crop, dataset, gpu_frame, hull, Validated};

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
    assert!(same.mean_abs < 2e-3 && same.p99_abs < 2e-2, "{same:?}");
    // Against a 10× finer reference the difference is the step's own
    // discretization error (the demo's bands are narrow), not a bug.
    let fine = against_reference(&f, &vol, &tf, &cam, &q, 0.05);
    println!("fine step: {fine:?}");
    assert!(fine.mean_abs < 1.5e-2 && fine.p99_abs < 0.2, "{fine:?}");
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
    assert!(e.mean_abs < 5e-3 && e.p99_abs < 5e-2, "{e:?}");
    let mip = Quality { mode: Mode::Mip, ..unjittered() };
    let cam = camera_for(&vol, &CameraSpec::default());
    let f = gpu_frame(v.ctx(), &vol, &tf, &box_mesh(&vol), &cam, &mip, W, H);
    let e = against_reference(&f, &vol, &tf, &cam, &mip, mip.step_voxels);
    println!("mip: {e:?}");
    assert!(e.mean_abs < 2e-3 && e.p99_abs < 2e-2, "{e:?}");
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
        assert!(e.mean_abs < 3e-3 && e.p99_abs < 3e-2, "{name}: {e:?}");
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
        assert!(e.mean_abs < 5e-3 && e.p99_abs < 6e-2, "{e:?}");
    }
    v.finish();
}
