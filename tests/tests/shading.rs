//! The cheaper shading options (`Quality::gradient`, `Quality::shade_floor`):
//! each against the f64 reference that models it, within the bound of the
//! central-difference test (reference.rs), and each one's own error against
//! the exact central-difference reference printed beside it, bounded.

use loupe_engine::render::Renderer;
use loupe_engine::scene::{camera_for, demo_transfer_function, CameraSpec, Gradient, Quality, Shading};
use loupe_engine::volume::shepp_logan;
use loupe_tests::{against_reference, gpu_frame, hull, Bounds, Validated};

#[test]
fn every_shading_option_stays_within_its_bound_of_the_reference() {
    let v = Validated::new();
    let vol = shepp_logan([64, 64, 64], [3.0, 3.0, 3.0]);
    let tf = demo_transfer_function();
    let cam = camera_for(&vol, &CameraSpec::default());
    let mesh = hull(&vol, &tf, 8000);
    let exact =
        Quality { jitter: false, shading: Some(Shading::default()), gradient: Gradient::Central, ..Quality::default() };
    // (gradient, floor, bound on the error against the exact reference: the
    // option's own approximation, 2x what was measured on lavapipe with
    // `--nocapture`, rounded up). On this staircase phantom one-sided
    // differences turn some normals around (max 0.53), so forward ones are
    // bounded by their mean and 99th percentile: measured 3.3e-3, 6.9e-2.
    let b = |mean, p99, max| Bounds { mean, p99, max };
    let options = [
        (Gradient::Central, 0.0, b(5e-3, 5e-2, [1e-3, 8e-4, 3e-4, 1e-3])),
        (Gradient::Central, 0.004, b(3e-3, 5e-2, [0.12, 8e-2, 7e-2, 1e-3])),
        (Gradient::Forward, 0.0, b(7e-3, 0.14, [1.0, 1.0, 1.0, 1e-3])),
        (Gradient::Forward, 0.004, b(7e-3, 0.14, [1.0, 1.0, 1.0, 1e-3])),
        // The gradient volume's 10-bit codes: measured 1.16e-5, 1.21e-4,
        // worst pixel 2.9e-2 2.0e-2 5.2e-3; with the floor as central's.
        (Gradient::Volume, 0.0, b(2.4e-5, 2.5e-4, [5.8e-2, 4e-2, 1.1e-2, 1e-3])),
        (Gradient::Volume, 0.004, b(2.1e-3, 4.7e-2, [0.12, 8e-2, 7e-2, 1e-3])),
    ];
    for (gradient, shade_floor, own) in options {
        let q = Quality { gradient, shade_floor, ..exact };
        let f = gpu_frame(v.ctx(), &vol, &tf, &mesh, &cam, &q, 64, 64);
        let what = format!("{gradient:?}, floor {shade_floor}");
        // Against the reference with the same option: the GPU's own error,
        // 2x the worst measured over the six (5.2e-4 4.5e-4 2.3e-4 4.7e-4;
        // the gradient volume's 4.6e-4 3.9e-4 2.2e-4 4.7e-4).
        let e = against_reference(&f, &vol, &tf, &cam, &q, q.step_voxels);
        Bounds { mean: 5e-3, p99: 5e-2, max: [1.1e-3, 1e-3, 5e-4, 1e-3] }.check(&e, &format!("{what} vs its model"));
        // Against the exact (central, every sample shaded) reference.
        let e = against_reference(&f, &vol, &tf, &cam, &exact, q.step_voxels);
        own.check(&e, &format!("{what} vs exact"));
    }
    v.finish();
}

/// The gradient volume is built once, at the first frame that needs it,
/// holds 4 bytes a voxel, and is freed with the renderer (the validated
/// run fails on a leak).
#[test]
fn the_gradient_volume_is_built_once_and_its_memory_reported() {
    let v = Validated::new();
    let vol = shepp_logan([40, 36, 30], [3.0, 3.0, 3.0]);
    let tf = demo_transfer_function();
    let cam = camera_for(&vol, &CameraSpec::default());
    let mesh = hull(&vol, &tf, 4000);
    let shaded =
        Quality { jitter: false, shading: Some(Shading::default()), gradient: Gradient::Central, ..Quality::default() };
    let mut r = Renderer::new(v.ctx(), &vol, &tf, &mesh.positions, &mesh.indices, 32, 32).expect("renderer");
    r.render(v.ctx(), &cam, &shaded).expect("frame");
    assert_eq!(r.gradient_info(), (0, None), "central differences need no gradient volume");
    let q = Quality { gradient: Gradient::Volume, ..shaded };
    let unshaded = Quality { shading: None, ..q };
    r.render(v.ctx(), &cam, &unshaded).expect("frame");
    assert_eq!(r.gradient_info().0, 0, "an unshaded frame needs no gradient volume");
    let first = r.render(v.ctx(), &cam, &q).expect("frame");
    let (bytes, ms) = r.gradient_info();
    assert_eq!(bytes, 40 * 36 * 30 * 4);
    assert!(ms.is_some());
    let again = r.render(v.ctx(), &cam, &q).expect("frame");
    assert_eq!(r.gradient_info(), (bytes, ms), "built once");
    assert_eq!(first.pixels, again.pixels);
    r.destroy(v.ctx());
    v.finish();
}
