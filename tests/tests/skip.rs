//! Empty-space skipping: the same image with and without it (on the
//! phantom, the head CT's scene files, a lens with the context's transfer
//! function), fewer samples with it, a mask that follows a transfer
//! function change, and a roofline that leaps where the raycast leaps.

use std::path::Path;

use glam::{DQuat, DVec3};
use loupe_engine::render::{Frame, Method, Renderer};
use loupe_engine::scene::{
    demo_transfer_function, load_scene, IntervalSource, Lens, OpacityPoint, Proxy, Quality, Region, Scene, Shading,
    Shape, TransferFunction,
};
use loupe_engine::volume::shepp_logan;
use loupe_tests::{scene_of, Validated};

fn render(ctx: &loupe_engine::gpu::Context, scene: &Scene, method: Method, skip: bool) -> Frame {
    let mut r = Renderer::for_scene_with(ctx, scene, method, &|_, _| {}).expect("renderer");
    let f = r.render(ctx, &scene.camera, &Quality { skip, ..scene.quality }).expect("frame");
    println!("  {}: brick ranges built in {:.2} ms", scene.source, r.skip_times().0);
    r.destroy(ctx);
    f
}

fn max_diff(a: &Frame, b: &Frame) -> f64 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).abs() as f64))
        .fold(0.0, f64::max)
}

fn samples(f: &Frame) -> f64 {
    f.pixels.iter().map(|p| p[0] as f64).sum()
}

/// Skipping on and off: the same image within 1e-6, and fewer samples on.
/// Returns the fraction of the samples skipping keeps.
fn same_image_fewer_samples(v: &Validated, scene: &Scene, what: &str) -> f64 {
    let (on, off) = (render(v.ctx(), scene, Method::Segmented, true), render(v.ctx(), scene, Method::Segmented, false));
    let d = max_diff(&on, &off);
    let lit = off.pixels.iter().filter(|p| p[3] > 0.05).count();
    let kept = samples(&render(v.ctx(), scene, Method::SampleCount, true))
        / samples(&render(v.ctx(), scene, Method::SampleCount, false));
    println!("{what}: skipping on vs off max {d:.2e}, {lit} lit pixels, {:.1} % of the samples kept", kept * 100.0);
    assert!(lit > 100, "{what}: only {lit} lit pixels");
    assert!(d <= 1e-6, "{what}: skipping changed the image by {d}");
    kept
}

#[test]
fn skipping_changes_no_image_on_the_phantom() {
    let v = Validated::new();
    let mut scene = scene_of(shepp_logan([64; 3], [3.0; 3]), demo_transfer_function(), vec![], vec![], 64);
    // In the box, the air around the head is skipped; in the hull (the
    // skull) the brain's haze shows in every brick, so little is.
    for (proxy, shading, most) in
        [(Proxy::Box, None, 0.8), (Proxy::Hull { vertices: 8000 }, Some(Shading::default()), 1.0)]
    {
        scene.proxy = proxy;
        scene.quality.shading = shading;
        let kept = same_image_fewer_samples(&v, &scene, &format!("phantom, {proxy:?}, shading {}", shading.is_some()));
        assert!(kept < most, "skipping kept {kept} of the samples");
    }
    v.finish();
}

#[test]
fn skipping_changes_no_image_on_the_head_ct() {
    let v = Validated::new();
    for name in ["head-ct.toml", "head-ct-skin.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/scenes").join(name);
        let mut scene = load_scene(&path).unwrap_or_else(|e| panic!("{e} (run datasets-scripts/fetch first)"));
        (scene.width, scene.height) = (64, 64);
        let kept = same_image_fewer_samples(&v, &scene, name);
        assert!(kept < 1.0, "{name}: skipping skipped nothing");
    }
    v.finish();
}

#[test]
fn a_lens_with_the_context_transfer_function_still_leaves_no_seam() {
    let v = Validated::new();
    let tf = demo_transfer_function();
    let vol = shepp_logan([48; 3], [4.0; 3]);
    let plain = scene_of(vol.clone(), tf.clone(), vec![], vec![], 48);
    let lens = Region {
        name: "same".into(),
        source: IntervalSource::Lens(Lens {
            shape: Shape::Sphere { radius: 40.0 },
            center: DVec3::new(10.0, -20.0, 5.0),
            rotation: DQuat::IDENTITY,
        }),
        dataset: 0,
        tf: tf.clone(),
        shading: None,
    };
    let with = scene_of(vol, tf, vec![lens], vec![], 48);
    let a = render(v.ctx(), &plain, Method::Segmented, false);
    let b = render(v.ctx(), &with, Method::Segmented, true);
    let d = max_diff(&a, &b);
    println!("an identical lens, skipping on, vs no lens, skipping off: max {d:.2e}");
    // The bound of the test without skipping (lens.rs).
    assert!(d < 1e-4, "{d}");
    v.finish();
}

#[test]
fn the_mask_follows_a_transfer_function_change() {
    let v = Validated::new();
    let vol = shepp_logan([48; 3], [4.0; 3]);
    // First only the skull shows, so the brain's bricks are hidden; then
    // only the brain: a stale mask would leave it out.
    let band = |lo: f64, hi: f64| {
        let mut tf = demo_transfer_function();
        tf.opacity = vec![
            OpacityPoint { x: lo - 0.01, a: 0.0 },
            OpacityPoint { x: lo, a: 0.05 },
            OpacityPoint { x: hi, a: 0.05 },
            OpacityPoint { x: hi + 0.01, a: 0.0 },
        ];
        tf
    };
    let (skull, brain): (TransferFunction, TransferFunction) = (band(0.9, 1.0), band(0.15, 0.25));
    let mut scene = scene_of(vol, skull, vec![], vec![], 48);
    scene.proxy = Proxy::Box;
    let mut r = Renderer::for_scene_with(v.ctx(), &scene, Method::Segmented, &|_, _| {}).expect("renderer");
    let q = Quality { skip: true, ..scene.quality };
    let before = r.render(v.ctx(), &scene.camera, &q).expect("frame");
    r.set_transfer_function(v.ctx(), &brain).expect("new transfer function");
    let after = r.render(v.ctx(), &scene.camera, &q).expect("frame");
    let (build_ms, update_ms) = r.skip_times();
    r.destroy(v.ctx());
    scene.tf = brain;
    let fresh = render(v.ctx(), &scene, Method::Segmented, false);
    let (changed, d) = (max_diff(&before, &after), max_diff(&after, &fresh));
    println!("brick ranges {build_ms:.2} ms, mask rebuild {update_ms:?} ms; after vs fresh {d:.2e}");
    assert!(changed > 0.01, "the change showed nothing ({changed})");
    assert!(update_ms.is_some_and(|t| t >= 0.0));
    assert!(d <= 1e-6, "after a transfer function change: {d}");
    v.finish();
}

/// The roofline marches the raycast's samples: with skipping on and off,
/// jittered, every pixel takes as many samples as the sample-count mode
/// counted for it (the two are different shader variants, so the brick
/// walk must make the same decisions in both).
#[test]
fn the_roofline_takes_the_samples_the_raycast_takes() {
    let v = Validated::new();
    let mut phantom = scene_of(shepp_logan([64; 3], [3.0; 3]), demo_transfer_function(), vec![], vec![], 64);
    phantom.quality.jitter = true;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/scenes/head-ct-skin.toml");
    let mut head = load_scene(&path).unwrap_or_else(|e| panic!("{e} (run datasets-scripts/fetch first)"));
    (head.width, head.height) = (64, 64);
    for (what, mut scene) in [("phantom, box", phantom.clone()), ("phantom, hull", phantom), ("head CT, skin", head)] {
        if what == "phantom, box" {
            scene.proxy = Proxy::Box;
        }
        for skip in [true, false] {
            let q = Quality { skip, ..scene.quality };
            let counted = render(v.ctx(), &scene, Method::SampleCount, skip);
            let mut r = Renderer::for_scene_with(v.ctx(), &scene, Method::Roofline, &|_, _| {}).expect("renderer");
            let total = r.fit_roofline(v.ctx(), &scene.camera, &q).expect("fit");
            let roof = r.render(v.ctx(), &scene.camera, &q).expect("frame");
            r.destroy(v.ctx());
            let differ = counted.pixels.iter().zip(&roof.pixels).filter(|(c, f)| c[0] != f[3]).count();
            println!("{what}, skip {skip}: {total} samples, {differ} pixels take another count in the roofline");
            assert!(total > 10_000, "{what}: only {total} samples");
            assert_eq!(total as f64, samples(&counted));
            assert_eq!(differ, 0, "{what}, skip {skip}: the roofline's samples differ from the raycast's");
        }
    }
    v.finish();
}
