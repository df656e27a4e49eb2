//! The context's coarse proxy (issue 16's turn): a kept-view frame at a
//! lower level, whose pre-pass draws the coarse proxy instead of the
//! context's hull, equals the same frame drawn with the hull alone, on the
//! phantom and on the head CT. The intervals show the coarse proxy was
//! drawn, and a full-resolution frame still draws the hull.

use glam::DQuat;
use loupe_engine::gpu::Context;
use loupe_engine::render::{region_descs, scene_datasets, Method, Renderer, ViewLevel, ViewRequest};
use loupe_engine::scene::{Camera, Quality, Scene};
use loupe_tests::{repo_path, scene_sized, Validated};

const W: u32 = 96;
const H: u32 = 72;

/// Two renderers of `scene`: the first with the context's coarse proxy,
/// the second without it (the context's hull only).
fn renderers(ctx: &Context, scene: &Scene) -> (Renderer, Renderer) {
    let descs = region_descs(scene, &|_, _| {});
    let context = descs.last().unwrap();
    let coarse = context.coarse.as_ref().expect("the scene's context has a coarse proxy");
    assert!(coarse.vertex_count() * 4 < context.mesh.vertex_count(), "{}", coarse.vertex_count());
    let mut fine = descs.clone();
    fine.last_mut().unwrap().coarse = None;
    let build = |descs| Renderer::with_regions(ctx, &scene_datasets(scene), descs, W, H, Method::Segmented).unwrap();
    let (a, b) = (build(descs), build(fine));
    assert!(a.region_memory().mesh_bytes > b.region_memory().mesh_bytes, "the coarse proxy's bytes are counted");
    (a, b)
}

/// A whole-view frame (the view turned) at `scale` of the resolution and
/// `step` times the step, then one at rest that only copies it into the
/// kept view (no refinement): the kept view, and the context's interval
/// layer where that frame drew it.
fn level_frame(ctx: &Context, r: &mut Renderer, scene: &Scene, camera: &Camera, scale: f64, step: f64) -> Frames {
    let level =
        ViewLevel { scale, quality: Quality { step_voxels: scene.quality.step_voxels * step, ..scene.quality } };
    let req = ViewRequest { camera, quality: &scene.quality, size: (W, H), level, refine_px: 0, trail: true };
    r.keep_view(ctx).unwrap();
    let first = r.render_kept(ctx, &req).unwrap();
    assert!(first.whole && first.level_render_px > 0 && first.level_render_px < (W * H) as u64, "{first:?}");
    let layers = r.read_intervals(ctx).unwrap();
    let (w, h) = ((W as f64 * scale).round() as usize, (H as f64 * scale).round() as usize);
    let last = layers.len() - (W * H) as usize;
    let context = (0..h).flat_map(|y| (0..w).map(move |x| last + y * W as usize + x)).map(|i| layers[i]).collect();
    let rest = r.render_kept(ctx, &req).unwrap();
    assert_eq!((rest.level_px, rest.full_px), (0, 0), "{rest:?}");
    (r.read_kept(ctx).unwrap(), context)
}

type Frames = (Vec<[f32; 4]>, Vec<[f32; 4]>);

/// The scene's camera turned by `degrees` about its up axis.
fn turned(camera: &Camera, degrees: f64) -> Camera {
    let q = DQuat::from_axis_angle(camera.up.normalize(), degrees.to_radians());
    Camera { eye: camera.target + q * (camera.eye - camera.target), ..*camera }
}

fn max_diff(a: &[[f32; 4]], b: &[[f32; 4]]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).abs())).fold(0.0, f32::max)
}

fn coarse_frames_equal_fine_frames(scene: &Scene) {
    let v = Validated::new();
    let ctx = v.ctx();
    let (mut coarse, mut fine) = renderers(ctx, scene);
    // The kiosk's turn draws at an eighth with four times the step; at
    // 96×72 a quarter keeps a picture to compare.
    for (degrees, scale, step) in [(0.0, 0.25, 4.0), (35.0, 0.5, 2.0)] {
        let camera = turned(&scene.camera, degrees);
        let (image, layer) = level_frame(ctx, &mut coarse, scene, &camera, scale, step);
        let (fine_image, fine_layer) = level_frame(ctx, &mut fine, scene, &camera, scale, step);
        assert!(image.iter().any(|p| p[3] > 0.1), "scale {scale}: something is drawn");
        let d = max_diff(&image, &fine_image);
        assert!(d <= 1e-6, "scale {scale}: the coarse proxy's frame differs by {d}");
        // The coarse proxy was drawn: its rays start nearer.
        let drawn = (0..layer.len()).filter(|&i| layer[i][0] < 1e30 && fine_layer[i][0] < 1e30);
        let nearer = drawn.clone().filter(|&i| layer[i][0] < fine_layer[i][0] - 1e-3).count();
        assert!(drawn.clone().all(|i| layer[i][0] <= fine_layer[i][0] + 1e-3), "scale {scale}: it encloses the hull");
        assert!(nearer * 4 > drawn.count(), "scale {scale}: {nearer} pixels start nearer");
    }
    // At full resolution both draw the hull.
    let a = coarse.render(ctx, &scene.camera, &scene.quality).unwrap();
    let b = fine.render(ctx, &scene.camera, &scene.quality).unwrap();
    assert_eq!(coarse.read_intervals(ctx).unwrap(), fine.read_intervals(ctx).unwrap());
    assert_eq!(a.pixels, b.pixels);
    coarse.destroy(ctx);
    fine.destroy(ctx);
}

#[test]
fn coarse_proxy_frames_equal_the_hulls_on_the_phantom() {
    coarse_frames_equal_fine_frames(&scene_sized(&repo_path("tools/scenes/phantom-lens.toml"), W, H));
}

#[test]
fn coarse_proxy_frames_equal_the_hulls_on_the_head_ct() {
    coarse_frames_equal_fine_frames(&scene_sized(&repo_path("tools/scenes/head-ct-lens.toml"), W, H));
}
