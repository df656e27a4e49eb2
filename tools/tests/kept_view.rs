//! The kiosk's kept view, headless through the Renderer API: after lens
//! moves, a brush stroke and a region's transfer-function change, each
//! drawn only where it changed the picture (at a coarse level, then
//! refined tile by tile), the kept image equals a fresh full render of the
//! same state within one 8-bit level everywhere; a moving lens's trail is
//! copied from the backdrop (the view without the lens) once that is
//! filled, and raycast again when a change of another region empties it;
//! rest frames after the first reuse its pre-pass; at rest nothing is
//! raycast.

use std::path::Path;

use glam::DVec3;
use loupe_engine::gpu::Context;
use loupe_engine::render::{Frame, InsideTest, Renderer, ViewLevel, ViewRequest, ViewWork, TILE};
use loupe_engine::scene::{Lens, Scene};
use loupe_tests::{repo_path, scene_sized, Validated};

const W: u32 = 96;
const H: u32 = 72;

/// A kept-view frame at a coarse level (half the resolution, twice the
/// step) refining `refine_px` full-quality pixels.
fn frame(ctx: &Context, r: &mut Renderer, scene: &Scene, refine_px: u64) -> ViewWork {
    let coarse = ViewLevel {
        scale: 0.5,
        quality: loupe_engine::scene::Quality { step_voxels: scene.quality.step_voxels * 2.0, ..scene.quality },
    };
    let req = ViewRequest {
        camera: &scene.camera,
        quality: &scene.quality,
        size: (W, H),
        level: coarse,
        refine_px,
        trail: true,
    };
    r.render_kept(ctx, &req).unwrap()
}

/// Refines until every pixel is at full quality and nothing is left to
/// draw (the backdrop filled too); returns the frames it took.
fn settle(ctx: &Context, r: &mut Renderer, scene: &Scene) -> usize {
    let mut complete = false;
    // Whether the last frame's last pre-pass drew the whole view's layers
    // (a rest frame refining the view, no backdrop after it; never with a
    // selection, whose layers keep what earlier frames drew).
    let mut held = false;
    let selections = r.selection_count() > 0;
    for n in 1..100 {
        let w = frame(ctx, r, scene, 1500);
        assert_eq!(w.level_px, 0, "at rest only refinement");
        let refines = w.full_px > w.backdrop_px && !selections;
        assert_eq!(w.layers_reused, refines && held, "rest frames after the first reuse its layers: {w:?}");
        held = (held || refines) && w.backdrop_px == 0;
        assert!(w.full_px <= 1500 + (TILE * TILE) as u64, "a piece of at most the budget and a tile: {w:?}");
        assert!(!complete || w.complete, "once complete the view stays so: {w:?}");
        assert!(w.backdrop_px == 0 || w.complete, "the view is refined before its backdrop: {w:?}");
        complete = w.complete;
        if w.idle {
            return n;
        }
    }
    panic!("never back at full quality");
}

fn kept_rgb8(ctx: &Context, r: &Renderer) -> Vec<u8> {
    let pixels = r.read_kept(ctx).unwrap();
    Frame { width: W, height: H, pixels, times: Vec::new(), cpu_ms: 0.0 }.to_rgb8()
}

fn max_diff(a: &[u8], b: &[u8]) -> u8 {
    a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0)
}

/// The same state rendered afresh by a new renderer, `prepare` making it.
fn fresh(ctx: &Context, scene: &Scene, prepare: impl FnOnce(&mut Renderer)) -> Vec<u8> {
    let mut r = Renderer::for_scene(ctx, scene, &|_, _| {}).unwrap();
    prepare(&mut r);
    let f = r.render(ctx, &scene.camera, &scene.quality).unwrap();
    r.destroy(ctx);
    f.to_rgb8()
}

fn lens_of(scene: &Scene, i: usize) -> Lens {
    match &scene.regions[i].source {
        loupe_engine::scene::IntervalSource::Lens(l) => l.clone(),
        _ => panic!("region {i} is a lens"),
    }
}

#[test]
fn lens_moves_and_a_transfer_function_change_redraw_their_footprint_and_refine_to_the_fresh_render() {
    let v = Validated::new();
    let ctx = v.ctx();
    let scene = scene_sized(&repo_path("tools/scenes/phantom-lens.toml"), W, H);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    r.keep_view(ctx).unwrap();
    // The first frame draws everything, coarse; refinement is needed.
    let first = frame(ctx, &mut r, &scene, 0);
    assert!(first.whole && !first.complete && first.level_px == (W * H) as u64, "{first:?}");
    let base = lens_of(&scene, 0);
    let unrefined = kept_rgb8(ctx, &r);
    assert!(max_diff(&unrefined, &fresh(ctx, &scene, |_| {})) > 1, "a coarse frame differs: the test can tell");
    settle(ctx, &mut r, &scene);
    assert!(max_diff(&kept_rgb8(ctx, &r), &fresh(ctx, &scene, |_| {})) <= 1);
    // At rest nothing is raycast.
    let rest = frame(ctx, &mut r, &scene, 1500);
    assert_eq!((rest.level_px, rest.full_px, rest.complete), (0, 0, true), "{rest:?}");

    // Several lens moves, each only its old and new footprint, then rest.
    let mut lens = base.clone();
    for step in 1..=4 {
        lens.center = base.center + DVec3::new(6.0 * step as f64, 0.0, -4.0 * step as f64);
        r.set_lens(0, &lens).unwrap();
        let change = r.view_change(&scene.camera, (W, H), &scene.quality);
        let w = frame(ctx, &mut r, &scene, 0);
        assert!(!w.whole && w.level_px > 0 && w.level_px < (W * H) as u64, "move {step}: {w:?}");
        // The trail it leaves is copied from the backdrop: nothing outside
        // its footprint is coarse, and nothing besides it is raycast.
        assert!(change.trail_copied && w.copied_px > 0 && w.full_px == 0, "move {step}: {w:?} {change:?}");
        assert_eq!(w.level_px, change.level_rect.area(), "move {step}: {w:?} {change:?}");
        assert_eq!(w.coarse_outside_px, 0, "move {step}: {w:?}");
    }
    settle(ctx, &mut r, &scene);
    let moved = fresh(ctx, &scene, |f| f.set_lens(0, &lens).unwrap());
    let d = max_diff(&kept_rgb8(ctx, &r), &moved);
    assert!(d <= 1, "after lens moves: kept vs fresh differ by {d} levels");
    assert!(max_diff(&moved, &fresh(ctx, &scene, |_| {})) > 1, "the lens moved in the picture");

    // The lens region takes the context's transfer function: its footprint only.
    r.set_region_transfer_function(ctx, 0, &scene.tf).unwrap();
    let change = r.view_change(&scene.camera, (W, H), &scene.quality);
    assert!(!change.whole && change.rect.area() < (W * H) as u64, "{change:?}");
    frame(ctx, &mut r, &scene, 0);
    settle(ctx, &mut r, &scene);
    let recoloured = fresh(ctx, &scene, |f| {
        f.set_lens(0, &lens).unwrap();
        f.set_region_transfer_function(ctx, 0, &scene.tf).unwrap();
    });
    let d = max_diff(&kept_rgb8(ctx, &r), &recoloured);
    assert!(d <= 1, "after a transfer-function change: kept vs fresh differ by {d} levels");

    // The context takes the lens's first transfer function: the backdrop
    // no longer shows it, so the next move raycasts its trail, and the
    // backdrop fills again at rest.
    let context = r.region_count() - 1;
    r.set_region_transfer_function(ctx, context, &scene.regions[0].tf).unwrap();
    frame(ctx, &mut r, &scene, 0);
    settle(ctx, &mut r, &scene);
    let mut lens2 = lens.clone();
    for step in 1..=2 {
        lens2.center = lens.center + DVec3::new(-5.0 * step as f64, 0.0, 3.0 * step as f64);
        r.set_lens(0, &lens2).unwrap();
        let w = frame(ctx, &mut r, &scene, 0);
        assert!(w.copied_px > 0 && w.full_px == 0, "move {step} after the backdrop refilled: {w:?}");
    }
    r.set_region_transfer_function(ctx, context, &scene.tf).unwrap();
    frame(ctx, &mut r, &scene, 0);
    lens2.center += DVec3::new(4.0, 0.0, 0.0);
    r.set_lens(0, &lens2).unwrap();
    let w = frame(ctx, &mut r, &scene, 0);
    assert!(w.copied_px == 0 && w.full_px > 0, "the backdrop was emptied: the trail is raycast: {w:?}");
    settle(ctx, &mut r, &scene);
    let swapped = fresh(ctx, &scene, |f| {
        f.set_lens(0, &lens2).unwrap();
        f.set_region_transfer_function(ctx, 0, &scene.tf).unwrap();
    });
    let d = max_diff(&kept_rgb8(ctx, &r), &swapped);
    assert!(d <= 1, "after moves with the backdrop refilled and emptied: kept vs fresh differ by {d} levels");
    r.destroy(ctx);
    v.finish();
}

/// A phantom with an erase selection on its own hull and a lens to brush with.
fn edit_scene(dir: &Path) -> Scene {
    let p = dir.join("edit.toml");
    let tf = "color = [[0, 0, 0, 0], [0.2, 0.85, 0.55, 0.5], [1, 0.95, 0.93, 0.88]]\n\
              opacity = [[0, 0], [0.12, 0], [0.19, 0.01], [1, 0.05]]\n";
    let text = format!(
        "[image]\nwidth = {W}\nheight = {H}\n[dataset]\nphantom = {{ dims = [40, 40, 40], spacing = [4, 4, 4] }}\n\
         [transfer]\n{tf}[[selection]]\nname = \"cut\"\nmode = \"erase\"\nvertices = 4000\n\
         [[region]]\nname = \"brush\"\nlens = {{ shape = \"sphere\", radius = 30, center = [0, -60, 0] }}\n\
         [region.transfer]\n{tf}"
    );
    std::fs::write(&p, text).unwrap();
    scene_sized(&p, W, H)
}

#[test]
fn a_brush_stroke_redraws_its_pixels_and_the_kept_view_equals_the_fresh_render() {
    let dir = std::env::temp_dir().join(format!("loupe-kept-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = edit_scene(&dir);
    let v = Validated::new();
    let ctx = v.ctx();
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    r.keep_view(ctx).unwrap();
    frame(ctx, &mut r, &scene, 0);
    settle(ctx, &mut r, &scene);
    let before = kept_rgb8(ctx, &r);
    // The renderer's regions: the selection, then the lens, then the context.
    let brush = lens_of(&scene, 0);
    let report = r.apply_stroke(ctx, 0, std::slice::from_ref(&brush), &scene.camera, InsideTest::Analytic).unwrap();
    assert!(!report.record.is_empty(), "the stroke moved vertices");
    let w = frame(ctx, &mut r, &scene, 0);
    assert!(!w.whole && w.full_px > 0 && w.full_px < (W * H) as u64, "only the stroke's pixels: {w:?}");
    settle(ctx, &mut r, &scene);
    let positions = r.selection_positions(0).unwrap();
    let after = fresh(ctx, &scene, |f| f.set_selection_positions(0, &positions).unwrap());
    let kept = kept_rgb8(ctx, &r);
    let d = max_diff(&kept, &after);
    assert!(d <= 1, "after a stroke: kept vs fresh differ by {d} levels");
    assert!(max_diff(&before, &after) > 1, "the stroke changed the picture");
    r.destroy(ctx);
    v.finish();
    let _ = std::fs::remove_dir_all(&dir);
}
