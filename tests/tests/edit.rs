//! Volume editing on the GPU against the f64 reference: the brush pass
//! moves a selection's deformable mesh, the selection region erases (or
//! shows another dataset in) what lies between its two meshes, and undo,
//! redo and saved states restore the positions bit for bit.

use glam::{DQuat, DVec3};
use loupe_engine::edit::{load_state, save_state, EditMode, UndoLog};
use loupe_engine::reference::{compare, render_edited, ImageError};
use loupe_engine::render::{Frame, InsideTest, Renderer, Repeat};
use loupe_engine::scene::{
    demo_transfer_function, ColorPoint, IntervalSource, Lens, OpacityPoint, Quality, Region, Scene, Selection, Shape,
    TransferFunction,
};
use loupe_engine::volume::shepp_logan;
use loupe_tests::{assert_worst_pixel, scene_of, Validated};

const SIZE: u32 = 160;

fn sphere(radius: f64, center: DVec3) -> Lens {
    Lens { shape: Shape::Sphere { radius }, center, rotation: DQuat::IDENTITY }
}

/// The phantom (192 mm across) seen from the front, with the given
/// selections above `regions`.
fn phantom_scene(selections: Vec<Selection>, regions: Vec<Region>) -> Scene {
    sized_scene(128, SIZE, selections, regions)
}

/// As [`phantom_scene`], with `n`³ voxels and `size`² pixels.
fn sized_scene(n: u32, size: u32, selections: Vec<Selection>, regions: Vec<Region>) -> Scene {
    let vol = shepp_logan([n; 3], [192.0 / n as f64; 3]);
    let mut scene = scene_of(vol, demo_transfer_function(), regions, vec![], size);
    scene.quality = Quality { jitter: false, ert_threshold: 1.0, ..scene.quality };
    scene.selections = selections;
    scene
}

/// A brush that cuts the phantom's front surface (y ≈ -88 mm on the axis).
fn surface_brush() -> Lens {
    sphere(45.0, DVec3::new(0.0, -75.0, 0.0))
}

fn reference(scene: &Scene, edits: &[Vec<Lens>]) -> Vec<[f64; 4]> {
    render_edited(scene, edits, &scene.quality, scene.width, scene.height, 0.0).pixels
}

fn render(ctx: &loupe_engine::gpu::Context, r: &mut Renderer, scene: &Scene) -> Frame {
    let f = r.render(ctx, &scene.camera, &scene.quality).unwrap();
    assert_eq!(f.nonfinite_count(), 0);
    f
}

/// The lens as a see-through region (the context's transfer function), so
/// the depth inside test has its layer and the image is as without it.
fn lens_region(lens: &Lens) -> Region {
    Region {
        name: "brush".into(),
        source: IntervalSource::Lens(lens.clone()),
        dataset: 0,
        tf: demo_transfer_function(),
        shading: None,
    }
}

fn changed_pixels(a: &Frame, b: &Frame) -> usize {
    a.pixels.iter().zip(&b.pixels).filter(|(x, y)| (0..4).any(|c| (x[c] - y[c]).abs() > 1e-3)).count()
}

fn error(frame: &Frame, reference: &[[f64; 4]]) -> ImageError {
    compare(&frame.pixels, reference).expect("same size")
}

/// Mean error over the pixels where the reference's edit changed the image.
fn error_where_edited(frame: &Frame, before: &[[f64; 4]], after: &[[f64; 4]]) -> (f64, usize) {
    let mut sum = 0.0;
    let mut n = 0;
    for ((g, b), a) in frame.pixels.iter().zip(before).zip(after) {
        if (0..4).any(|c| (a[c] - b[c]).abs() > 1e-3) {
            sum += (0..4).map(|c| (g[c] as f64 - a[c]).abs()).sum::<f64>() / 4.0;
            n += 1;
        }
    }
    (if n > 0 { sum / n as f64 } else { 0.0 }, n)
}

#[test]
fn erase_matches_the_reference_and_converges_with_vertex_count() {
    let v = Validated::new();
    let ctx = v.ctx();
    let brush = surface_brush();
    let mut errors = Vec::new();
    // The worst pixel per channel, bounded by 2x the value measured on
    // lavapipe, rounded up to two digits (`LOUPE_VALIDATION=1 cargo test -p
    // loupe-tests --test edit -- --nocapture`): measured 0.139 0.161 0.0898
    // 0.189 (4176 vertices), 0.132 0.114 0.0898 0.131 (7382), 0.0960 0.116
    // 0.0878 0.149 (16122), 0.0742 0.0777 0.0747 0.0737 (64026).
    let bounds = [
        (4_000u32, [0.28, 0.33, 0.18, 0.38]),
        (7_000, [0.27, 0.23, 0.18, 0.27]),
        (16_000, [0.20, 0.24, 0.18, 0.30]),
        (64_000, [0.15, 0.16, 0.15, 0.15]),
    ];
    for (vertices, max) in bounds {
        let scene = phantom_scene(vec![Selection::erase("erased", vertices)], vec![]);
        let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
        let report = r.apply_stroke(ctx, 0, std::slice::from_ref(&brush), &scene.camera, InsideTest::Analytic).unwrap();
        let frame = r.render(ctx, &scene.camera, &scene.quality).unwrap();
        assert_eq!(frame.nonfinite_count(), 0);
        let before = reference(&scene, &[]);
        let after = reference(&scene, &[vec![brush.clone()]]);
        let (edited, pixels) = error_where_edited(&frame, &before, &after);
        let whole = error(&frame, &after);
        let n = r.selection_mesh(0).unwrap().vertex_count();
        println!(
            "{n} vertices: {} moved, error where edited {edited:.4} over {pixels} px, image mean {:.2e} max {:.3}",
            report.record.len(),
            whole.mean_abs,
            whole.max_abs
        );
        assert!(report.record.len() > 50, "{n} vertices: the brush moved only {}", report.record.len());
        assert!(whole.mean_abs < 5e-4, "{n} vertices: image mean error {:.2e}", whole.mean_abs);
        println!("{n} vertices: worst pixel {:?}", whole.max_covered);
        assert_worst_pixel(&whole, max, &format!("{n} vertices"));
        errors.push((n, edited));
        r.destroy(ctx);
    }
    // The boundary of what the mesh takes narrows as the mesh refines.
    for w in errors.windows(2) {
        assert!(w[1].0 > w[0].0, "vertex counts {:?}", errors);
        assert!(w[1].1 < w[0].1, "the error did not shrink from {} to {} vertices: {errors:?}", w[0].0, w[1].0);
    }
    assert!(errors[3].1 < errors[0].1 / 4.0, "{errors:?}");
    v.finish();
}

#[test]
fn both_inside_tests_match_the_reference() {
    let v = Validated::new();
    let ctx = v.ctx();
    let brush = surface_brush();
    let scene = sized_scene(64, 64, vec![Selection::erase("erased", 16_000)], vec![lens_region(&brush)]);
    let before = reference(&scene, &[]);
    let after = reference(&scene, &[vec![brush.clone()]]);
    let mut moved = Vec::new();
    for test in [InsideTest::Analytic, InsideTest::Depth] {
        let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
        assert_eq!(r.selection_shares_proxy(0), Some(false), "a 16k selection over an 8k proxy draws its own");
        let report = r.apply_stroke(ctx, 0, std::slice::from_ref(&brush), &scene.camera, test).unwrap();
        let frame = render(ctx, &mut r, &scene);
        let (edited, n) = error_where_edited(&frame, &before, &after);
        let whole = error(&frame, &after);
        println!(
            "{test:?}: {} vertices moved, brush {:?} ms, error where edited {edited:.4} ({n} px), mean {:.2e}",
            report.record.len(),
            report.brush_ms,
            whole.mean_abs
        );
        assert!(whole.mean_abs < 1e-3 && edited < 0.02, "{test:?}: {whole:?}, edited {edited}");
        println!("{test:?}: worst pixel {:?}", whole.max_covered);
        // 2x the worst pixel measured (0.0503 0.0583 0.0299 0.0660, either
        // test), rounded up to two digits.
        assert_worst_pixel(&whole, [0.11, 0.12, 0.06, 0.14], &format!("{test:?}"));
        moved.push(report.record.indices().to_vec());
        r.destroy(ctx);
    }
    // The depth image is a pixel's accuracy: the two tests move nearly the same vertices.
    let (a, d) = (&moved[0], &moved[1]);
    let common = a.iter().filter(|i| d.binary_search(i).is_ok()).count();
    assert!(
        common as f64 > 0.8 * a.len().max(d.len()) as f64,
        "analytic {} depth {} common {common}",
        a.len(),
        d.len()
    );
    v.finish();
}

#[test]
fn successive_strokes_dig_deeper() {
    let v = Validated::new();
    let ctx = v.ctx();
    let first = surface_brush();
    // Behind the first: it reaches only what the first left as the surface.
    let second = sphere(30.0, DVec3::new(0.0, -20.0, 0.0));
    let scene = sized_scene(64, 64, vec![Selection::erase("erased", 16_000)], vec![]);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    // Alone, the second lens holds none of the front surface: it may move
    // the hull's inner surfaces (around the ventricles) but not the image.
    let untouched = render(ctx, &mut r, &scene);
    let original = r.selection_positions(0).unwrap();
    r.apply_stroke(ctx, 0, std::slice::from_ref(&second), &scene.camera, InsideTest::Analytic).unwrap();
    assert_eq!(render(ctx, &mut r, &scene).pixels, untouched.pixels, "a lens behind the surface changed the image");
    r.set_selection_positions(0, &original).unwrap();
    let s1 = r.apply_stroke(ctx, 0, std::slice::from_ref(&first), &scene.camera, InsideTest::Analytic).unwrap();
    let one = render(ctx, &mut r, &scene);
    let s2 = r.apply_stroke(ctx, 0, std::slice::from_ref(&second), &scene.camera, InsideTest::Analytic).unwrap();
    let two = render(ctx, &mut r, &scene);
    assert!(!s1.record.is_empty() && !s2.record.is_empty());
    // The second stroke moves vertices the first left on its back face
    // (and inner surfaces inside it).
    let again = s2.record.indices().iter().filter(|i| s1.record.indices().binary_search(i).is_ok()).count();
    assert!(again > 100, "{again} of {} were moved by the first stroke", s2.record.len());
    assert!(changed_pixels(&one, &two) > 20, "the second stroke changed {} pixels", changed_pixels(&one, &two));
    let e1 = error(&one, &reference(&scene, &[vec![first.clone()]]));
    let e2 = error(&two, &reference(&scene, &[vec![first.clone(), second.clone()]]));
    println!("one stroke: {e1:?}\ntwo strokes: {e2:?}");
    assert!(e1.mean_abs < 1e-3 && e2.mean_abs < 1e-3, "{e1:?} {e2:?}");
    // 2x the worst pixel measured (0.0503 0.0583 0.0284 0.0660 after either
    // stroke), rounded up to two digits.
    assert_worst_pixel(&e1, [0.11, 0.12, 0.06, 0.14], "one stroke");
    assert_worst_pixel(&e2, [0.11, 0.12, 0.06, 0.14], "two strokes");
    // Where the second stroke changes the reference, the GPU follows it.
    let (r1, r12) = (reference(&scene, &[vec![first.clone()]]), reference(&scene, &[vec![first, second]]));
    let (to_deeper, n) = error_where_edited(&two, &r1, &r12);
    let to_shallow = error_where_edited(&two, &r12, &r1).0;
    println!("over the {n} pixels the second stroke changes: error {to_deeper:.4}, against one stroke {to_shallow:.4}");
    assert!(n > 20 && to_shallow > 3.0 * to_deeper, "the second stroke dug no deeper");
    r.destroy(ctx);
    v.finish();
}

/// A brush held at one pose moves vertices for a few applications, then
/// nothing: from then on it is skipped, and run anyway (`Repeat::Run`, the
/// benchmark's edit-N) it still moves nothing, so the positions and the
/// image stay the skipped brush's, bit for bit.
#[test]
fn a_held_brush_run_again_moves_nothing_and_keeps_the_image() {
    let v = Validated::new();
    let ctx = v.ctx();
    let scene = sized_scene(64, 64, vec![Selection::erase("erased", 8000)], vec![]);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    let unedited = render(ctx, &mut r, &scene);
    let brush = surface_brush();
    let apply = |r: &mut Renderer, repeat| {
        r.brush_with(ctx, 0, &brush, None, &scene.camera, InsideTest::Analytic, repeat).unwrap()
    };
    let first = apply(&mut r, Repeat::Skip).expect("a first application runs");
    assert!(!first.is_empty(), "the brush cuts the surface");
    let mut skipped_after = None;
    for k in 1..10 {
        if apply(&mut r, Repeat::Skip).is_none() {
            skipped_after = Some(k);
            break;
        }
        render(ctx, &mut r, &scene);
    }
    assert!(skipped_after.is_some(), "the held brush still moved vertices after 10 applications");
    let held = render(ctx, &mut r, &scene);
    assert!(changed_pixels(&unedited, &held) > 20);
    let positions = r.selection_positions(0).unwrap();
    let bits = |p: &[[f32; 3]]| p.iter().map(|v| v.map(f32::to_bits)).collect::<Vec<_>>();
    for k in 0..3 {
        let moved = apply(&mut r, Repeat::Run).expect("run anyway");
        assert!(moved.is_empty(), "run again {k}: moved {} vertices", moved.len());
        assert_eq!(bits(&r.selection_positions(0).unwrap()), bits(&positions), "run again {k}");
        assert_same(&render(ctx, &mut r, &scene), &held, &format!("run again {k}"));
    }
    // Having run again, it is still a brush that moved nothing.
    assert!(apply(&mut r, Repeat::Skip).is_none());
    r.destroy(ctx);
    v.finish();
}

#[test]
fn undo_redo_undo_returns_the_exact_buffer() {
    let v = Validated::new();
    let ctx = v.ctx();
    let scene = sized_scene(48, 48, vec![Selection::erase("erased", 8000)], vec![]);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    // The selection is built on the proxy hull itself (8000 vertices both).
    assert_eq!(r.selection_shares_proxy(0), Some(true));
    let mut log = UndoLog::new(1 << 20);
    let original = r.selection_positions(0).unwrap();
    let before = render(ctx, &mut r, &scene);
    let poses = [surface_brush(), sphere(30.0, DVec3::new(20.0, -75.0, 10.0))];
    let report = r.apply_stroke_logged(ctx, 0, &poses, &scene.camera, InsideTest::Analytic, &mut log).unwrap();
    println!("{} vertices moved, {} bytes in the undo step", report.record.len(), report.record.bytes());
    assert_eq!(log.bytes(), report.record.bytes());
    let edited_positions = r.selection_positions(0).unwrap();
    let edited = render(ctx, &mut r, &scene);
    assert!(changed_pixels(&before, &edited) > 20);
    let bits = |p: &[[f32; 3]]| p.iter().map(|v| v.map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(r.undo(&mut log).unwrap(), Some(report.record.len()));
    assert_eq!(bits(&r.selection_positions(0).unwrap()), bits(&original));
    assert_eq!(render(ctx, &mut r, &scene).pixels, before.pixels, "undo did not restore the image");
    assert_eq!(r.redo(&mut log).unwrap(), Some(report.record.len()));
    assert_eq!(bits(&r.selection_positions(0).unwrap()), bits(&edited_positions));
    assert_eq!(render(ctx, &mut r, &scene).pixels, edited.pixels, "redo did not restore the edit");
    r.undo(&mut log).unwrap();
    assert_eq!(bits(&r.selection_positions(0).unwrap()), bits(&original));
    assert_eq!(r.undo(&mut log).unwrap(), None, "nothing more to undo");
    r.destroy(ctx);
    v.finish();
}

#[test]
fn saved_states_round_trip_and_bad_files_are_refused() {
    let v = Validated::new();
    let ctx = v.ctx();
    let dir = std::env::temp_dir().join(format!("loupe-edit-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = sized_scene(48, 48, vec![Selection::erase("erased", 8000)], vec![]);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    r.apply_stroke(ctx, 0, &[surface_brush()], &scene.camera, InsideTest::Analytic).unwrap();
    let edited = r.selection_positions(0).unwrap();
    let edited_frame = render(ctx, &mut r, &scene);
    let path = dir.join("state.loupestate");
    let t = std::time::Instant::now();
    let bytes = save_state(&path, &r.editing_state().unwrap()).unwrap();
    println!("saved {bytes} bytes in {:.2} ms", t.elapsed().as_secs_f64() * 1e3);

    // Onto a fresh renderer of the same scene: the same positions and image.
    let mut fresh = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    let state = load_state(&path, &fresh.expected_selections()).unwrap();
    fresh.restore_state(&state).unwrap();
    assert_eq!(fresh.selection_positions(0).unwrap(), edited);
    assert_eq!(render(ctx, &mut fresh, &scene).pixels, edited_frame.pixels);

    // Truncated and corrupted files are refused; the renderer keeps its state.
    let good = std::fs::read(&path).unwrap();
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    for (name, bytes) in [("truncated", &good[..good.len() - 7]), ("corrupted", &flipped[..])] {
        let bad = dir.join(format!("{name}.loupestate"));
        std::fs::write(&bad, bytes).unwrap();
        let err = load_state(&bad, &r.expected_selections()).unwrap_err().to_string();
        println!("{name}: {err}");
        assert!(err.contains(&bad.display().to_string()), "{name}: the message names no file: {err}");
        assert_eq!(r.selection_positions(0).unwrap(), edited, "{name}: the state changed");
    }
    // A state made for another mesh is refused on load and on restore.
    let other = sized_scene(48, 48, vec![Selection::erase("erased", 2000)], vec![]);
    let mut o = Renderer::for_scene(ctx, &other, &|_, _| {}).unwrap();
    let err = load_state(&path, &o.expected_selections()).unwrap_err().to_string();
    assert!(err.contains("vertex") || err.contains("hash"), "{err}");
    let before = o.selection_positions(0).unwrap();
    assert!(o.restore_state(&state).is_err());
    assert_eq!(o.selection_positions(0).unwrap(), before);
    for x in [r, fresh, o] {
        x.destroy(ctx);
    }
    std::fs::remove_dir_all(&dir).ok();
    v.finish();
}

#[test]
fn strokes_at_the_edge_outside_and_larger_than_the_volume() {
    let v = Validated::new();
    let ctx = v.ctx();
    let scene = sized_scene(48, 48, vec![Selection::erase("erased", 8000)], vec![]);
    // The last of each case bounds the worst pixel per channel: 2x the value
    // measured on lavapipe, rounded up (`--nocapture` prints it): edge
    // 5.53e-4 3.65e-4 3.05e-4 6.55e-4, top 0.202 0.176 0.0468 0.236, outside
    // 2.85e-4 3.65e-4 1.62e-4 4.46e-4; larger and larger-box measured 0,
    // bounded by 1e-5.
    let cases = [
        // Half outside the volume's box, across its front face, still
        // cutting the phantom's surface; and across its top face.
        ("edge", sphere(20.0, DVec3::new(0.0, -100.0, 0.0)), false, [2e-3, 8e-4, 7e-4, 2e-3]),
        ("top", sphere(30.0, DVec3::new(0.0, -60.0, 96.0)), false, [0.5, 0.4, 0.1, 0.5]),
        ("outside", sphere(30.0, DVec3::new(400.0, 0.0, 0.0)), true, [6e-4, 8e-4, 4e-4, 9e-4]),
        ("larger", sphere(400.0, DVec3::new(0.0, 0.0, 0.0)), false, [1e-5; 4]),
        (
            "larger-box",
            Lens { shape: Shape::Box { half_size: DVec3::splat(300.0) }, ..surface_brush() },
            false,
            [1e-5; 4],
        ),
    ];
    for (name, lens, none, max) in cases {
        let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
        let before = render(ctx, &mut r, &scene);
        let report = r.apply_stroke(ctx, 0, std::slice::from_ref(&lens), &scene.camera, InsideTest::Analytic).unwrap();
        let after = render(ctx, &mut r, &scene);
        let positions = r.selection_positions(0).unwrap();
        assert!(positions.iter().all(|p| p.iter().all(|c| c.is_finite())), "{name}: a non-finite position");
        let e = error(&after, &reference(&scene, &[vec![lens.clone()]]));
        println!("{name}: {} moved, {} px changed, {e:?}", report.record.len(), changed_pixels(&before, &after));
        if none {
            assert!(report.record.is_empty(), "{name}: moved {}", report.record.len());
            assert_eq!(after.pixels, before.pixels, "{name}: the image changed");
        } else {
            assert!(!report.record.is_empty(), "{name}: moved nothing");
        }
        assert!(e.mean_abs < 2e-3, "{name}: {e:?}");
        assert_worst_pixel(&e, max, name);
        r.destroy(ctx);
    }
    v.finish();
}

/// A second phantom over the same 192 mm, sampled differently, and a red
/// transfer function for it.
fn second_dataset() -> (loupe_engine::volume::Volume, TransferFunction) {
    let tf = TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [1.0, 0.1, 0.1] }],
        vec![OpacityPoint { x: 0.1, a: 0.0 }, OpacityPoint { x: 0.15, a: 0.08 }],
    )
    .unwrap();
    (shepp_logan([40; 3], [4.8; 3]), tf)
}

#[test]
fn a_selection_showing_a_second_dataset_matches_the_reference() {
    let v = Validated::new();
    let ctx = v.ctx();
    let (mri, red) = second_dataset();
    let select = Selection {
        name: "vessels".into(),
        mode: EditMode::Select,
        dataset: 1,
        tf: red,
        shading: None,
        vertices: 8000,
    };
    let mut scene = sized_scene(48, 48, vec![select], vec![]);
    scene.datasets.push(mri);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    let brush = surface_brush();
    r.apply_stroke(ctx, 0, std::slice::from_ref(&brush), &scene.camera, InsideTest::Analytic).unwrap();
    let frame = render(ctx, &mut r, &scene);
    let before = reference(&scene, &[]);
    let after = reference(&scene, &[vec![brush]]);
    let (edited, n) = error_where_edited(&frame, &before, &after);
    let e = error(&frame, &after);
    println!("select: {n} px show the second dataset, error there {edited:.4}, {e:?}");
    assert!(n > 50, "only {n} pixels show the selection");
    // Red inside: the selected pixels lean to red in both.
    let reddish = |p: [f64; 4]| p[0] > p[1] + 0.05;
    let red_px = frame.pixels.iter().filter(|p| reddish(p.map(f64::from))).count();
    assert!(red_px > n / 2, "{red_px} red pixels of {n}");
    assert!(e.mean_abs < 1e-3 && edited < 0.03, "{e:?}, edited {edited}");
    // 2x the worst pixel measured (0.337 0.323 0.101 0.317), rounded up.
    assert_worst_pixel(&e, [0.7, 0.7, 0.3, 0.7], "select");
    r.destroy(ctx);
    v.finish();
}

#[test]
fn two_selections_keep_their_priority() {
    let v = Validated::new();
    let ctx = v.ctx();
    let (mri, red) = second_dataset();
    let select = Selection {
        name: "shown".into(),
        mode: EditMode::Select,
        dataset: 1,
        tf: red,
        shading: None,
        vertices: 16_000,
    };
    let mut scene = sized_scene(64, 64, vec![select, Selection::erase("erased", 16_000)], vec![]);
    scene.datasets.push(mri);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    assert_eq!((r.selection_count(), r.selection_mode(1)), (2, Some(EditMode::Erase)));
    // Overlapping strokes: erase on the left, select on the right; where
    // both carved, the select selection (first) wins.
    let erase = sphere(35.0, DVec3::new(-20.0, -75.0, 0.0));
    let shown = sphere(35.0, DVec3::new(20.0, -75.0, 0.0));
    r.apply_stroke(ctx, 1, std::slice::from_ref(&erase), &scene.camera, InsideTest::Analytic).unwrap();
    r.apply_stroke(ctx, 0, std::slice::from_ref(&shown), &scene.camera, InsideTest::Analytic).unwrap();
    let frame = render(ctx, &mut r, &scene);
    let e = error(&frame, &reference(&scene, &[vec![shown.clone()], vec![erase.clone()]]));
    let swapped = error(&frame, &reference(&scene, &[vec![erase], vec![shown]]));
    println!("two selections: {e:?}; with the strokes swapped {swapped:?}");
    // Rim pixels, where the mesh decides per vertex, differ most (red
    // against erased); the swapped priority is an order of magnitude worse.
    assert!(e.mean_abs < 2e-3, "{e:?}");
    // The worst pixel measured is 0.864 0.594 0.150 0.844 (a rim pixel red
    // against erased): blue 2x rounded up, the others halfway to 1 (where 2x
    // would bound nothing), rounded up.
    assert_worst_pixel(&e, [0.94, 0.8, 0.3, 0.93], "two selections");
    assert!(swapped.mean_abs > 5.0 * e.mean_abs, "the test cannot tell the selections apart");
    r.destroy(ctx);
    v.finish();
}

/// Fails with the number of pixels whose bits differ.
fn assert_same(a: &Frame, b: &Frame, what: &str) {
    let bits = |p: &[f32; 4]| p.map(f32::to_bits);
    let differ = a.pixels.iter().zip(&b.pixels).filter(|(x, y)| bits(x) != bits(y)).count();
    assert_eq!(differ, 0, "{what}: {differ} pixels differ");
}

/// The pre-pass draws a selection's layer only where its displaced
/// triangles reach, and while the camera holds only where a stroke changed
/// it; the raycast draws the selections only where one is open (stencil
/// routing). A renderer that took strokes, a camera move and an undo frame
/// by frame shows, at every step, exactly the image a new renderer shows
/// for the same positions with its full variant drawing every pixel.
#[test]
fn partial_redraws_match_a_fresh_renderer() {
    let v = Validated::new();
    let ctx = v.ctx();
    // One selection on the proxy itself (8000 vertices), one with its own
    // kept mesh, each with its own transfer function so both show.
    let mut marked = Selection::erase("marked", 2000);
    marked.mode = EditMode::Select;
    marked.tf = TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [0.9, 0.2, 0.1] }, ColorPoint { x: 1.0, rgb: [0.9, 0.2, 0.1] }],
        vec![OpacityPoint { x: 0.0, a: 0.0 }, OpacityPoint { x: 0.15, a: 0.0 }, OpacityPoint { x: 0.2, a: 0.05 }],
    )
    .unwrap();
    let scene = sized_scene(64, 96, vec![Selection::erase("erased", 8000), marked], vec![]);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    assert_eq!(r.selection_shares_proxy(0), Some(true));
    assert_eq!(r.selection_shares_proxy(1), Some(false));
    let fresh = |camera: &loupe_engine::scene::Camera, r: &Renderer| {
        let mut f = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
        f.set_routing(false);
        for k in 0..2 {
            f.set_selection_positions(k, &r.selection_positions(k).unwrap()).unwrap();
        }
        let frame = f.render(ctx, camera, &scene.quality).unwrap();
        f.destroy(ctx);
        frame
    };
    let unedited = render(ctx, &mut r, &scene);
    assert_same(&unedited, &fresh(&scene.camera, &r), "unedited");
    let mut log = UndoLog::new(1 << 22);
    let camera = scene.camera;
    let path =
        |x: f64, z: f64| (0..3).map(|k| sphere(30.0, DVec3::new(x + 8.0 * k as f64, -80.0, z))).collect::<Vec<_>>();
    let mut frames = Vec::new();
    for (selection, x, z) in [(0, -40.0, 10.0), (1, 10.0, -20.0), (0, -30.0, -30.0)] {
        r.apply_stroke_logged(ctx, selection, &path(x, z), &camera, InsideTest::Analytic, &mut log).unwrap();
        let frame = render(ctx, &mut r, &scene);
        assert_same(&frame, &fresh(&camera, &r), &format!("after a stroke on selection {selection} at x {x}"));
        frames.push(frame);
    }
    assert!(changed_pixels(&unedited, &frames[0]) > 50 && changed_pixels(&frames[0], &frames[1]) > 50);
    assert!(changed_pixels(&frames[1], &frames[2]) > 20);
    // The camera moves (everything is drawn anew), then comes back.
    let mut moved = camera;
    moved.eye += DVec3::new(15.0, 0.0, 5.0);
    let turned = r.render(ctx, &moved, &scene.quality).unwrap();
    assert_same(&turned, &fresh(&moved, &r), "after a camera move");
    assert_same(&render(ctx, &mut r, &scene), &frames[2], "back at the first camera");
    // Undo the last stroke: the image of two strokes, bit for bit.
    r.undo(&mut log).unwrap();
    assert_same(&render(ctx, &mut r, &scene), &frames[1], "after an undo");
    r.undo(&mut log).unwrap();
    r.undo(&mut log).unwrap();
    assert_same(&render(ctx, &mut r, &scene), &unedited, "all undone");
    r.destroy(ctx);
    v.finish();
}

/// A display that records a view and then fails to submit it hands the
/// recording back unsubmitted: the renderer's images keep the states they
/// had and the selection's layer is not taken as drawn, so the next frame
/// draws the stroke as a renderer that never saw the recording would.
#[test]
fn a_view_never_submitted_leaves_the_renderer_as_it_was() {
    use ash::vk;
    let v = Validated::new();
    let ctx = v.ctx();
    let scene = sized_scene(64, 96, vec![Selection::erase("erased", 8000)], vec![]);
    let mut r = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    let camera = scene.camera;
    render(ctx, &mut r, &scene);
    let stroke: Vec<Lens> = (0..3).map(|k| sphere(30.0, DVec3::new(-40.0 + 8.0 * k as f64, -80.0, 10.0))).collect();
    r.apply_stroke(ctx, 0, &stroke, &camera, InsideTest::Analytic).unwrap();
    let d = &ctx.device;
    let info = vk::CommandPoolCreateInfo::default().queue_family_index(ctx.queue_family);
    let pool = unsafe { d.create_command_pool(&info, None) }.unwrap();
    let alloc = vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(1);
    let cmd = unsafe { d.allocate_command_buffers(&alloc) }.unwrap()[0];
    unsafe { d.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default()) }.unwrap();
    let view = r.record_view(ctx, cmd, &camera, &scene.quality, r.size()).unwrap();
    unsafe { d.end_command_buffer(cmd) }.unwrap();
    r.view_submitted(view, false);
    unsafe { d.destroy_command_pool(pool, None) };
    let frame = render(ctx, &mut r, &scene);
    let mut fresh = Renderer::for_scene(ctx, &scene, &|_, _| {}).unwrap();
    fresh.set_routing(false);
    fresh.set_selection_positions(0, &r.selection_positions(0).unwrap()).unwrap();
    let expected = fresh.render(ctx, &camera, &scene.quality).unwrap();
    fresh.destroy(ctx);
    assert_same(&frame, &expected, "after a view that was never submitted");
    r.destroy(ctx);
    v.finish();
}
