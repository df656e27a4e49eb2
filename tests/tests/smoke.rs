use glam::DVec3;
use loupe_engine::render::Renderer;
use loupe_engine::scene::{Camera, Quality, TransferFunction};
use loupe_tests::{ball, box_mesh, Validated};

#[test]
fn renders_a_ball_validation_clean() {
    let v = Validated::new();
    let ctx = v.ctx();
    let vol = ball(32, [1.0; 3], 10.0);
    let tf = TransferFunction::ramp(50.0, 200.0);
    let (p, i) = box_mesh(&vol);
    let mut r = Renderer::new(ctx, &vol, &tf, &p, &i, 48, 48).unwrap();
    let cam = Camera::looking_at(vol.center(), DVec3::Y, DVec3::Z, 80.0, 30.0);
    let f = r.render(ctx, &cam, &Quality::default()).unwrap();
    let centre = f.pixels[24 * 48 + 24];
    let corner = f.pixels[0];
    println!("centre {centre:?} corner {corner:?} times {:?}", f.times);
    assert!(centre[3] > 0.9);
    assert!(corner[3] < 0.01);
    assert_eq!(f.nonfinite_count(), 0);
    r.destroy(ctx);
    v.finish();
}

/// The pre-pass keeps the nearest front face in R and the farthest face in
/// A, for a plain and for a reflected (negative determinant) affine.
#[test]
fn intervals_hold_entry_and_exit_for_plain_and_reflected_affines() {
    let v = Validated::new();
    let ctx = v.ctx();
    let tf = TransferFunction::ramp(50.0, 200.0);
    for reflect in [false, true] {
        let mut vol = ball(32, [1.0; 3], 10.0);
        if reflect {
            vol.index_to_patient.x_axis = -vol.index_to_patient.x_axis;
            vol.index_to_patient.w_axis.x = -vol.index_to_patient.w_axis.x;
        }
        let (p, i) = box_mesh(&vol);
        let mut r = Renderer::new(ctx, &vol, &tf, &p, &i, 33, 33).unwrap();
        let cam = Camera::looking_at(vol.center(), DVec3::Y, DVec3::Z, 80.0, 30.0);
        r.render(ctx, &cam, &Quality::default()).unwrap();
        let iv = r.read_intervals(ctx).unwrap();
        let c = iv[16 * 33 + 16];
        // The box spans ±16 mm around the centre, 80 mm from the eye.
        assert!((c[0] - 64.0).abs() < 0.05, "reflected {reflect}: entry {c:?}");
        assert!((c[1] - 96.0).abs() < 0.05, "reflected {reflect}: nearest back face {c:?}");
        assert!((c[3] - 96.0).abs() < 0.05, "reflected {reflect}: exit {c:?}");
        assert!(iv[0][3] < 0.0, "a corner pixel misses the box: {:?}", iv[0]);
        r.destroy(ctx);
    }
    v.finish();
}
