//! `loupe kiosk` under Xvfb with lavapipe: the test starts its own X
//! server on a free display number (killed at the end, also on failure),
//! runs the `loupe` binary on it, screenshots the root window with
//! ImageMagick's `import` and compares the 3D view with a headless render
//! of the same view (the HUD strip excluded), injects a device loss, resizes
//! the window and ends the kiosk with its key chord (xdotool) and SIGTERM;
//! undoes and redoes a stroke and cycles the lens preset by key chord
//! against the headless renders of those states, and checks the HUD fits
//! an 800-pixel window.
//!
//! It lives in the tools crate because it needs the `loupe` binary
//! (`CARGO_BIN_EXE_loupe`); the headless side uses the engine directly.
//! The X server, the kiosk process and the headless renders are in
//! `support/`, shared with `kiosk_controls.rs`.

mod support;

use std::path::{Path, PathBuf};
use std::time::Duration;

use loupe_engine::scene::{load_scene, IntervalSource};
use support::*;

/// Starts a kiosk on a gesture script, holds the picture after a few frames,
/// screenshots it and checks it against the headless render; returns the kiosk.
fn held_picture_matches(x: &Xvfb, dir: &Path, extra: &[&str]) -> (Kiosk, serde_json::Value) {
    let scene = lens_scene();
    let mut args = vec!["--input", "synthetic:right-sweep", "--size", "160x120", "--freeze-after", "6"];
    args.extend_from_slice(extra);
    let mut k = Kiosk::start(x, dir, &scene, &args);
    k.wait_for(|k| k.dir.join("view.json").exists(), "the held view");
    let view = read_view(dir);
    let shot = held_screenshot(x, &dir.join("shot.png"), &view);
    assert_eq!((shot.0, shot.1), (160, 120));
    let reference = headless(&scene, &view);
    let (max, mean) = compare_view(&shot, &view, &reference);
    // 8-bit quantization of the same f32 image: at most one level apart.
    assert!(max <= 1 && mean < 0.05, "screen vs headless: max {max}, mean {mean}");
    // The HUD strip is below the view, dark, with text.
    let hud_y = 120 - view["hud_height"].as_u64().unwrap() as u32;
    assert!(view["view"][3].as_u64().unwrap() as u32 <= hud_y, "the view ends above the strip");
    let row = (hud_y + 6) * 160 * 3;
    assert!((0..160 * 3).any(|i| shot.2[(row + i) as usize] > 200), "HUD text drawn");
    (k, view)
}

#[test]
fn the_screen_shows_the_headless_render_of_the_same_view_and_sigterm_exits_cleanly() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(160, 120);
    let dir = scratch("screen");
    let (k, view) = held_picture_matches(&x, &dir, &[]);
    assert!(view["lens"].is_object(), "the scene's lens is reported");
    k.signal("-TERM");
    let (status, err, log) = k.finish();
    assert!(status.success(), "exit status {status}; stderr:\n{err}");
    assert!(!err.contains("validation:"), "validation messages:\n{err}");
    for line in ["start: loupe", "VK_KHR_display", "tracking: person found", "frame times over", "exit on a signal"] {
        assert!(log.contains(line), "log lacks {line:?}:\n{log}");
    }
}

#[test]
fn after_an_injected_device_loss_the_quadrant_layout_is_rebuilt_and_the_picture_is_the_same() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(160, 120);
    let dir = scratch("device-loss");
    let (k, view) = held_picture_matches(&x, &dir, &["--inject-device-loss-at-frame", "3", "--layout", "quadrants"]);
    assert_eq!(view["view"][2], 80, "the 3D view takes the top-left quadrant");
    // The slices mark the lens: its outline in yellow in each of the other quadrants.
    let shot = x.screenshot(&dir.join("quadrants.png"));
    // The quadrants share the rows above the HUD strip (as tall as its lines need).
    let th = (120 - view["hud_height"].as_u64().unwrap() as u32) / 2;
    let yellow_in = |x0: u32, y0: u32| {
        (y0..y0 + th).any(|y| (x0..x0 + 80).any(|x| shot.2[((y * 160 + x) * 3) as usize..][..3] == [255, 210, 0]))
    };
    assert!(yellow_in(80, 0) && yellow_in(0, th) && yellow_in(80, th), "lens outline in axial, coronal, sagittal");
    assert_eq!(view["recoveries"], 1, "one rebuild");
    let log = k.log();
    assert!(log.contains("device lost during vkQueuePresentKHR (injected)"), "{log}");
    assert!(log.contains("recovered from device loss"), "{log}");
    k.signal("-INT");
    let (status, err, _) = k.finish();
    assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}");
}

#[test]
fn the_exit_chord_ends_the_kiosk_and_frames_n_exits_by_itself() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(200, 150);
    let dir = scratch("chord");
    let mut k =
        Kiosk::start(&x, &dir, &lens_scene(), &["--input", "mouse", "--size", "160x120", "--freeze-after", "3"]);
    k.wait_for(|k| k.dir.join("view.json").exists(), "the first frames");
    // No window manager gives the window the keyboard: focus it by hand.
    x.xdotool(&["search", "--name", "^Loupe$", "windowfocus", "--sync"]);
    x.xdotool(&["key", "ctrl+alt+w"]);
    std::thread::sleep(Duration::from_millis(500));
    assert!(k.child.try_wait().unwrap().is_none(), "another chord does not end it");
    x.xdotool(&["key", "ctrl+alt+q"]);
    let (status, err, log) = k.finish();
    assert!(status.success(), "{status}:\n{err}");
    assert!(log.contains("exit on the key chord ctrl+alt+q"), "{log}");

    let dir = scratch("frames");
    let k = Kiosk::start(&x, &dir, &lens_scene(), &["--input", "mouse", "--size", "64x48", "--frames", "4"]);
    let (status, err, log) = k.finish();
    assert!(status.success(), "{status}:\n{err}");
    assert!(log.contains("exit after 4 frames"), "{log}");
}

#[test]
fn a_resized_window_rebuilds_its_swapchain_and_fills_the_new_size() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(200, 150);
    let dir = scratch("resize");
    let mut k = Kiosk::start(&x, &dir, &lens_scene(), &["--input", "mouse", "--size", "160x120"]);
    k.wait_for(|k| k.log().contains("first frame presented"), "the window");
    x.xdotool(&["search", "--name", "^Loupe$", "windowsize", "100", "80"]);
    k.wait_for(|k| k.log().contains("swapchain 100x80"), "the rebuilt swapchain");
    std::thread::sleep(Duration::from_millis(1500));
    let shot = x.screenshot(&dir.join("shot.png"));
    let px = |x: u32, y: u32| &shot.2[((y * shot.0 + x) * 3) as usize..((y * shot.0 + x) * 3 + 3) as usize];
    // Outside the shrunk window: the black root.
    assert_eq!(px(150, 20), &[0, 0, 0]);
    assert_eq!(px(20, 110), &[0, 0, 0]);
    // The HUD strip now ends at row 80.
    let hud_rows: Vec<u32> = (60..100).filter(|&y| px(2, y) == [16, 16, 16]).collect();
    assert_eq!(hud_rows.last(), Some(&79), "{hud_rows:?}");
    k.signal("-TERM");
    let (status, err, _) = k.finish();
    assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}");
}

/// A small phantom scene with an erase selection and a large lens; its
/// `[kiosk]` table names the input and the exit chord. The brush (110 mm
/// over a 192 mm phantom) reaches the phantom's visible part wherever the
/// synthetic right hand puts it: with 80 mm, moving the brush about 20 mm (the
/// tracker putting the torso 40 mm deeper, its breadth 8 % wider) left it
/// carving only where nothing shows.
fn edit_scene(dir: &Path) -> PathBuf {
    let p = dir.join("edit.toml");
    let tf = "color = [[0, 0, 0, 0], [0.2, 0.85, 0.55, 0.5], [1, 0.95, 0.93, 0.88]]\n\
              opacity = [[0, 0], [0.12, 0], [0.19, 0.01], [1, 0.05]]\n";
    let text = format!(
        "[image]\nwidth = 160\nheight = 120\n[dataset]\nphantom = {{ dims = [48, 48, 48], spacing = [4, 4, 4] }}\n\
         [transfer]\n{tf}[[selection]]\nname = \"cut\"\nmode = \"erase\"\nvertices = 8000\n\
         [[region]]\nname = \"brush\"\nlens = {{ shape = \"sphere\", radius = 110, center = [0, -40, 0] }}\n\
         [region.transfer]\n{tf}[kiosk]\ninput = \"synthetic:left-raise\"\nexit_chord = \"ctrl+alt+x\"\n"
    );
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn editing_survives_a_device_loss_and_the_exit_chord_saves_it_for_the_next_start() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(160, 120);
    let dir = scratch("editing");
    let scene = edit_scene(&dir);
    // The left hand goes up (editing on) while the right hand moves the
    // brush; the device is lost mid-edit; the picture is held afterwards.
    let args = ["--size", "160x120", "--inject-device-loss-at-frame", "25"];
    // Held after 150 frames: the synthetic poses come at 30 a second on a
    // thread of their own, and on a loaded machine the raise came after 60.
    let mut k = Kiosk::start(&x, &dir, &scene, &[&args[..], &["--freeze-after", "150"]].concat());
    k.wait_for(|k| k.dir.join("view.json").exists(), "the held view");
    let view = read_view(&dir);
    assert_eq!(view["recoveries"], 1, "one rebuild");
    let shot = held_screenshot(&x, &dir.join("shot.png"), &view);
    x.xdotool(&["search", "--name", "^Loupe$", "windowfocus", "--sync"]);
    x.xdotool(&["key", "ctrl+alt+x"]);
    let (status, err, log) = k.finish();
    assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}\n{log}");
    let lines = [
        "input synthetic:left-raise",
        "recovered from device loss",
        "editing state saved to kiosk.state",
        "exit on the key chord ctrl+alt+x",
    ];
    for line in lines {
        assert!(log.contains(line), "log lacks {line:?}:\n{log}");
    }
    let state = dir.join("kiosk.state");
    let bytes = std::fs::read(&state).unwrap();
    assert!(bytes.starts_with(b"LOUPEST1") && bytes.len() > 24 + 20, "an edited state: {} bytes", bytes.len());
    // What the screen holds is the saved state, rendered headless: the
    // edits made before the loss came through it.
    let edited = headless_with_state(&scene, &view, Some(&state));
    let (max, mean) = compare_view(&shot, &view, &edited);
    assert!(max <= 1 && mean < 0.05, "screen vs headless with the saved state: max {max}, mean {mean}");
    let unedited = headless(&scene, &view);
    let (_, apart) = compare_view(&shot, &view, &unedited);
    // How much the brush carved depends on how many frames ran while the
    // synthetic hand was raised (its poses come at 30 a second, whatever
    // the kiosk's frame rate): on a loaded machine fewer (0.246 seen on a
    // fresh CI machine). Any edit is far above the 0.05 the screen may
    // differ from its own state, and an unedited picture is at 0.
    assert!(apart > 0.15, "the picture shows no edit (mean {apart} from the unedited render)");
    // The next start of the same scene reloads it.
    let k = Kiosk::start(&x, &dir, &scene, &["--input", "mouse", "--size", "160x120", "--frames", "3"]);
    let (status, err, log) = k.finish();
    assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}");
    assert!(log.contains("editing state reloaded from kiosk.state"), "{log}");
}

#[test]
fn undo_then_redo_by_key_chord_returns_the_screen_to_the_headless_renders_of_those_states() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(160, 120);
    let dir = scratch("undo");
    let scene = edit_scene(&dir);
    // The left hand is raised (and the brush carves) within the first 150
    // frames (a fresh CI machine once saw no raise within 60); then the picture holds.
    let mut k = Kiosk::start(&x, &dir, &scene, &["--size", "160x120", "--freeze-after", "150"]);
    k.wait_for(|k| k.dir.join("view.json").exists(), "the held view");
    x.xdotool(&["search", "--name", "^Loupe$", "windowfocus", "--sync"]);
    let edited = save_by_chord(&x, &mut k, 1);
    let state = dir.join("kiosk.state");
    let mut shots = Vec::new();
    for (chord, word, n) in [("ctrl+z", "undo", 2), ("ctrl+y", "redo", 3)] {
        let view = after_view_rewrite(&mut k, &dir, word, || x.xdotool(&["key", chord]));
        assert!(k.log().contains(&format!("control {word}: {word}: ")), "{word} moved vertices:\n{}", k.log());
        let bytes = save_by_chord(&x, &mut k, n);
        let shot = held_screenshot(&x, &dir.join(format!("{word}.png")), &view);
        let (max, mean) = compare_view(&shot, &view, &headless_with_state(&scene, &view, Some(&state)));
        assert!(max <= 1 && mean < 0.05, "after {word}: screen vs headless of its state: max {max}, mean {mean}");
        shots.push((bytes, compare_view(&shot, &view, &headless(&scene, &view)).1));
    }
    let (undone, redone) = (&shots[0], &shots[1]);
    assert_ne!(undone.0, edited, "the undo changed the state");
    assert_eq!(redone.0, edited, "the redo brought the edited state back, bit for bit");
    assert!(redone.1 > undone.1, "the redone picture is further from the unedited one ({} vs {})", redone.1, undone.1);
    x.xdotool(&["key", "ctrl+alt+x"]);
    let (status, err, _) = k.finish();
    assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}");
}

#[test]
fn preset_cycling_shows_the_headless_render_with_the_next_preset() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(160, 120);
    let dir = scratch("preset");
    let scene = dir.join("presets.toml");
    let red = "{ color = [[0, 1, 0.1, 0.1], [1, 1, 0.2, 0.1]], opacity = [[0, 0], [0.15, 0], [0.2, 0.4], [1, 0.4]] }";
    let text = std::fs::read_to_string(lens_scene()).unwrap();
    std::fs::write(&scene, format!("{text}\n[kiosk]\nlens_presets = [{red}]\n")).unwrap();
    // With the mouse, the lens stays where the scene puts it: a window through the forehead.
    let mut k = Kiosk::start(&x, &dir, &scene, &["--input", "mouse", "--size", "160x120", "--freeze-after", "3"]);
    k.wait_for(|k| k.dir.join("view.json").exists(), "the held view");
    x.xdotool(&["search", "--name", "^Loupe$", "windowfocus", "--sync"]);
    let view = after_view_rewrite(&mut k, &dir, "the next preset", || x.xdotool(&["key", "ctrl+p"]));
    assert!(k.log().contains("control next_preset: lens: preset 1"), "{}", k.log());
    let shot = held_screenshot(&x, &dir.join("shot.png"), &view);
    // Headless: the scene with the lens region's transfer function replaced by the preset.
    let mut with_preset = load_scene(&scene).unwrap();
    let preset = with_preset.kiosk.controls.presets[0].tf.clone();
    let lens = with_preset.regions.iter_mut().find(|r| matches!(r.source, IntervalSource::Lens(_))).unwrap();
    lens.tf = preset;
    let (max, mean) = compare_view(&shot, &view, &headless_scene(with_preset, &view, None));
    assert!(max <= 1 && mean < 0.05, "screen vs headless with the preset: max {max}, mean {mean}");
    // The lens covers part of the view: there the picture differs a lot, elsewhere not at all.
    let (most, apart) = compare_view(&shot, &view, &headless(&scene, &view));
    assert!(most > 50 && apart > 0.15, "the preset shows: max {most}, mean {apart} from the scene's own lens");
    k.signal("-TERM");
    let (status, err, _) = k.finish();
    assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}");
}

#[test]
fn the_heads_up_line_fits_an_800_pixel_window() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(800, 600);
    let dir = scratch("hud");
    let args = ["--input", "synthetic:right-sweep", "--size", "800x600", "--freeze-after", "4", "--floor-scale", "0.1"];
    let mut k = Kiosk::start(&x, &dir, &lens_scene(), &args);
    k.wait_for(|k| k.dir.join("view.json").exists(), "the held view");
    let view = read_view(&dir);
    let lines: Vec<String> = view["hud"].as_array().unwrap().iter().map(|l| l.as_str().unwrap().to_string()).collect();
    let text = lines.join(" ");
    for part in ["EXPLORE", "right-sweep", "ms", "full"] {
        assert!(text.contains(part), "{part:?} missing from {lines:?}");
    }
    // 16-pixel glyphs from x = 8: every line ends inside the window.
    for l in &lines {
        assert!(8 + 16 * l.chars().count() as u32 <= 800, "{l:?} runs past 800 pixels");
    }
    let hud_h = view["hud_height"].as_u64().unwrap() as u32;
    assert!(hud_h >= 16 * lines.len() as u32, "the strip holds {} lines: {hud_h} rows", lines.len());
    // On screen: text in every line's band of the strip, none in its last 4 columns.
    let shot = x.screenshot(&dir.join("shot.png"));
    let bright = |x0: u32, x1: u32, y0: u32, y1: u32| {
        (y0..y1).any(|y| (x0..x1).any(|x| shot.2[((y * 800 + x) * 3) as usize..][..3].iter().any(|&c| c > 100)))
    };
    let top = 600 - hud_h;
    for i in 0..lines.len() as u32 {
        assert!(bright(0, 800, top + 2 + 20 * i, top + 18 + 20 * i), "line {i} drawn");
    }
    assert!(!bright(796, 800, top, 600), "nothing at the right edge");
    k.signal("-TERM");
    let (status, err, _) = k.finish();
    assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}");
}
