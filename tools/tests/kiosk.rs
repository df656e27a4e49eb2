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

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use glam::{DQuat, DVec3};
use loupe_engine::edit::load_state;
use loupe_engine::render::Renderer;
use loupe_engine::scene::{load_scene, Camera, IntervalSource};
use loupe_tests::Validated;

/// One kiosk at a time: they share two cores.
static SERIAL: Mutex<()> = Mutex::new(());

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-kiosk-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An Xvfb server, killed when dropped.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start(width: u32, height: u32) -> Xvfb {
        // A display number with no lock file and no socket is free.
        let n = (90..400)
            .find(|n| {
                !Path::new(&format!("/tmp/.X{n}-lock")).exists() && !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
            })
            .expect("a free X display number");
        let child = Command::new("Xvfb")
            .args([format!(":{n}"), "-screen".into(), "0".into(), format!("{width}x{height}x24")])
            .args(["-nolisten", "tcp", "-br"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb (Debian: xvfb) on PATH");
        let x = Xvfb { child, display: format!(":{n}") };
        let socket = format!("/tmp/.X11-unix/X{n}");
        let t = Instant::now();
        while !Path::new(&socket).exists() {
            assert!(t.elapsed() < Duration::from_secs(20), "Xvfb {} did not start", x.display);
            std::thread::sleep(Duration::from_millis(50));
        }
        x
    }

    fn screenshot(&self, path: &Path) -> (u32, u32, Vec<u8>) {
        let out = Command::new("import")
            .env("DISPLAY", &self.display)
            .args(["-window", "root", "-depth", "8"])
            .arg(format!("PNG24:{}", path.display()))
            .output()
            .expect("ImageMagick import (Debian: imagemagick) on PATH");
        assert!(out.status.success(), "import: {}", String::from_utf8_lossy(&out.stderr));
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb, "an 8-bit RGB screenshot");
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    fn xdotool(&self, args: &[&str]) {
        let out = Command::new("xdotool")
            .env("DISPLAY", &self.display)
            .args(args)
            .output()
            .expect("xdotool (Debian: xdotool) on PATH");
        assert!(out.status.success(), "xdotool {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        // SIGTERM lets Xvfb remove its lock file and socket; SIGKILL would not.
        let _ = Command::new("kill").arg(self.child.id().to_string()).status();
        let t = Instant::now();
        while matches!(self.child.try_wait(), Ok(None)) && t.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A running kiosk, killed when dropped if still running.
struct Kiosk {
    child: Child,
    dir: PathBuf,
}

impl Kiosk {
    fn start(x: &Xvfb, dir: &Path, scene: &Path, args: &[&str]) -> Kiosk {
        let child = Command::new(env!("CARGO_BIN_EXE_loupe"))
            .env("DISPLAY", &x.display)
            .env("LOUPE_VALIDATION", "1")
            .arg("kiosk")
            .arg(scene)
            .arg("--log")
            .arg(dir.join("kiosk.log"))
            .arg("--view-out")
            .arg(dir.join("view.json"))
            .arg("--state")
            .arg(dir.join("kiosk.state"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the loupe binary");
        Kiosk { child, dir: dir.to_path_buf() }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("kiosk.log")).unwrap_or_default()
    }

    /// Waits for a file the kiosk writes, failing with its log if it exits first.
    fn wait_for(&mut self, what: impl Fn(&Kiosk) -> bool, label: &str) {
        let t = Instant::now();
        while !what(self) {
            if let Ok(Some(status)) = self.child.try_wait() {
                let out = self.child.wait_with_output_ref();
                panic!("the kiosk exited ({status}) before {label}:\n{out}\nlog:\n{}", self.log());
            }
            assert!(t.elapsed() < Duration::from_secs(120), "timed out waiting for {label}; log:\n{}", self.log());
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill").args([sig, &self.child.id().to_string()]).status().unwrap().success();
        assert!(ok, "kill {sig}");
    }

    /// Waits for the exit; returns the status, stderr and the log.
    fn finish(mut self) -> (std::process::ExitStatus, String, String) {
        let t = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                let err = self.child.wait_with_output_ref();
                return (s, err, self.log());
            }
            assert!(t.elapsed() < Duration::from_secs(60), "the kiosk did not exit; log:\n{}", self.log());
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

trait OutputRef {
    fn wait_with_output_ref(&mut self) -> String;
}

impl OutputRef for Child {
    fn wait_with_output_ref(&mut self) -> String {
        use std::io::Read;
        let mut s = String::new();
        if let Some(e) = self.stderr.as_mut() {
            let _ = e.read_to_string(&mut s);
        }
        s
    }
}

impl Drop for Kiosk {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn v3(j: &serde_json::Value) -> DVec3 {
    DVec3::new(j[0].as_f64().unwrap(), j[1].as_f64().unwrap(), j[2].as_f64().unwrap())
}

/// The headless render of the view the kiosk reported, as 8-bit RGB.
fn headless(scene_path: &Path, view: &serde_json::Value) -> (u32, u32, Vec<u8>) {
    headless_with_state(scene_path, view, None)
}

/// As [`headless`], with a saved editing state loaded onto the selections.
fn headless_with_state(scene_path: &Path, view: &serde_json::Value, state: Option<&Path>) -> (u32, u32, Vec<u8>) {
    headless_scene(load_scene(scene_path).unwrap(), view, state)
}

/// As [`headless_with_state`], for a scene already loaded (and changed).
fn headless_scene(
    mut scene: loupe_engine::scene::Scene,
    view: &serde_json::Value,
    state: Option<&Path>,
) -> (u32, u32, Vec<u8>) {
    scene.camera = Camera { eye: v3(&view["eye"]), target: v3(&view["target"]), up: v3(&view["up"]), ..scene.camera };
    if let (Some(i), Some(l)) = (view["lens_region"].as_u64(), view["lens"].as_object()) {
        // The renderer's regions are the selections, then the scene's regions.
        let i = i as usize - scene.selections.len();
        let IntervalSource::Lens(lens) = &mut scene.regions[i].source else { panic!("region {i} is a lens") };
        lens.center = v3(&l["center"]);
        let q = &l["rotation"];
        lens.rotation = DQuat::from_xyzw(
            q[0].as_f64().unwrap(),
            q[1].as_f64().unwrap(),
            q[2].as_f64().unwrap(),
            q[3].as_f64().unwrap(),
        );
    }
    let size = &view["render_size"];
    scene.width = size[0].as_u64().unwrap() as u32;
    scene.height = size[1].as_u64().unwrap() as u32;
    let v = Validated::new();
    let mut r = Renderer::for_scene(v.ctx(), &scene, &|_, _| {}).unwrap();
    if let Some(path) = state {
        let state = load_state(path, &r.expected_selections()).unwrap();
        r.restore_state(&state).unwrap();
    }
    let f = r.render(v.ctx(), &scene.camera, &scene.quality).unwrap();
    r.destroy(v.ctx());
    v.finish();
    (f.width, f.height, f.to_rgb8())
}

/// Largest and mean channel difference between the screenshot's view
/// rectangle and the headless image.
fn compare_view(shot: &(u32, u32, Vec<u8>), view: &serde_json::Value, reference: &(u32, u32, Vec<u8>)) -> (u8, f64) {
    let r = &view["view"];
    let (w, h) = (r[2].as_u64().unwrap() as u32, r[3].as_u64().unwrap() as u32);
    assert_eq!((reference.0, reference.1), (w, h), "rendered at full resolution, the size of the view");
    let part = view_part(shot, view);
    let (max, sum) = part.iter().zip(&reference.2).fold((0u8, 0u64), |(max, sum), (a, b)| {
        let d = a.abs_diff(*b);
        (max.max(d), sum + d as u64)
    });
    (max, sum as f64 / (w * h * 3) as f64)
}

/// The screenshot's view rectangle, as an image of its own.
fn view_part(shot: &(u32, u32, Vec<u8>), view: &serde_json::Value) -> Vec<u8> {
    let r = &view["view"];
    let at = |i: usize| r[i].as_u64().unwrap() as u32;
    let (x0, y0, w, h) = (at(0), at(1), at(2), at(3));
    (y0..y0 + h)
        .flat_map(|y| shot.2[((y * shot.0 + x0) * 3) as usize..((y * shot.0 + x0 + w) * 3) as usize].to_vec())
        .collect()
}

/// A screenshot of the held picture once it is on screen: the view file is
/// written when its frame is submitted, which lavapipe may still be
/// drawing, so shots are taken until the view rectangle stops changing
/// (the HUD's figures below it may go on changing).
fn held_screenshot(x: &Xvfb, path: &Path, view: &serde_json::Value) -> (u32, u32, Vec<u8>) {
    let mut shot = x.screenshot(path);
    for _ in 0..20 {
        std::thread::sleep(Duration::from_millis(100));
        let next = x.screenshot(path);
        if view_part(&next, view) == view_part(&shot, view) {
            return next;
        }
        shot = next;
    }
    shot
}

fn read_view(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("view.json")).unwrap()).unwrap()
}

fn lens_scene() -> PathBuf {
    repo().join("tools/scenes/phantom-lens.toml")
}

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
/// `[kiosk]` table names the input and the exit chord.
fn edit_scene(dir: &Path) -> PathBuf {
    let p = dir.join("edit.toml");
    let tf = "color = [[0, 0, 0, 0], [0.2, 0.85, 0.55, 0.5], [1, 0.95, 0.93, 0.88]]\n\
              opacity = [[0, 0], [0.12, 0], [0.19, 0.01], [1, 0.05]]\n";
    let text = format!(
        "[image]\nwidth = 160\nheight = 120\n[dataset]\nphantom = {{ dims = [48, 48, 48], spacing = [4, 4, 4] }}\n\
         [transfer]\n{tf}[[selection]]\nname = \"cut\"\nmode = \"erase\"\nvertices = 8000\n\
         [[region]]\nname = \"brush\"\nlens = {{ shape = \"sphere\", radius = 80, center = [0, -40, 0] }}\n\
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
    let mut k = Kiosk::start(&x, &dir, &scene, &[&args[..], &["--freeze-after", "60"]].concat());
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

/// Deletes the view file, runs `act`, and waits for the kiosk to write it
/// again (a held picture a control changed, back at full quality).
fn after_view_rewrite(k: &mut Kiosk, dir: &Path, label: &str, act: impl FnOnce()) -> serde_json::Value {
    std::fs::remove_file(dir.join("view.json")).unwrap();
    act();
    k.wait_for(|k| k.dir.join("view.json").exists(), label);
    read_view(dir)
}

/// Presses the save chord and waits for the `n`th save; returns the state file's bytes.
fn save_by_chord(x: &Xvfb, k: &mut Kiosk, n: usize) -> Vec<u8> {
    x.xdotool(&["key", "ctrl+alt+s"]);
    k.wait_for(|k| k.log().matches("on the save chord").count() >= n, "the save");
    std::fs::read(k.dir.join("kiosk.state")).unwrap()
}

#[test]
fn undo_then_redo_by_key_chord_returns_the_screen_to_the_headless_renders_of_those_states() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let x = Xvfb::start(160, 120);
    let dir = scratch("undo");
    let scene = edit_scene(&dir);
    // The left hand is raised (and the brush carves) within the first 60 frames; then the picture holds.
    let mut k = Kiosk::start(&x, &dir, &scene, &["--size", "160x120", "--freeze-after", "60"]);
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
