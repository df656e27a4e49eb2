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
