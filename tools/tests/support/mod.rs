//! What the kiosk's tests under Xvfb share: an X server of their own on a
//! free display number (killed when dropped, also on failure), the
//! `loupe kiosk` process on it with its log, view file and state file in
//! a scratch folder, screenshots of the root window (ImageMagick's
//! `import`), key presses (xdotool), and the headless renders of the view
//! the kiosk reports, to compare the screen with.
//!
//! Each test binary (`kiosk.rs`, `kiosk_controls.rs`, `kiosk_bench.rs`) includes it as
//! `mod support;`; what one of them does not use is allowed to stay unused.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use glam::{DQuat, DVec3};
use loupe_engine::edit::load_state;
use loupe_engine::render::Renderer;
use loupe_engine::scene::{load_scene, Camera, IntervalSource, Scene};
use loupe_tests::Validated;

/// One kiosk at a time: they share two cores.
pub static SERIAL: Mutex<()> = Mutex::new(());

/// An RGB screenshot: width, height, 8-bit pixels.
pub type Shot = (u32, u32, Vec<u8>);

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-kiosk-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An Xvfb server, killed when dropped.
pub struct Xvfb {
    child: Child,
    pub display: String,
}

impl Xvfb {
    pub fn start(width: u32, height: u32) -> Xvfb {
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

    pub fn screenshot(&self, path: &Path) -> Shot {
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

    pub fn xdotool(&self, args: &[&str]) {
        let out = Command::new("xdotool")
            .env("DISPLAY", &self.display)
            .args(args)
            .output()
            .expect("xdotool (Debian: xdotool) on PATH");
        assert!(out.status.success(), "xdotool {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }

    /// Gives the kiosk's window the keyboard: no window manager does.
    pub fn focus_kiosk(&self) {
        self.xdotool(&["search", "--name", "^Loupe$", "windowfocus", "--sync"]);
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
pub struct Kiosk {
    pub child: Child,
    pub dir: PathBuf,
}

impl Kiosk {
    pub fn start(x: &Xvfb, dir: &Path, scene: &Path, args: &[&str]) -> Kiosk {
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

    pub fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("kiosk.log")).unwrap_or_default()
    }

    /// Waits for a file the kiosk writes, failing with its log if it exits first.
    pub fn wait_for(&mut self, what: impl Fn(&Kiosk) -> bool, label: &str) {
        self.wait_for_within(what, label, Duration::from_secs(120));
    }

    /// As [`Kiosk::wait_for`], failing after `limit`.
    pub fn wait_for_within(&mut self, what: impl Fn(&Kiosk) -> bool, label: &str, limit: Duration) {
        let t = Instant::now();
        while !what(self) {
            if let Ok(Some(status)) = self.child.try_wait() {
                let out = self.child.wait_with_output_ref();
                panic!("the kiosk exited ({status}) before {label}:\n{out}\nlog:\n{}", self.log());
            }
            assert!(t.elapsed() < limit, "timed out waiting for {label}; log:\n{}", self.log());
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    pub fn signal(&self, sig: &str) {
        let ok = Command::new("kill").args([sig, &self.child.id().to_string()]).status().unwrap().success();
        assert!(ok, "kill {sig}");
    }

    /// Waits for the exit; returns the status, stderr and the log.
    pub fn finish(mut self) -> (std::process::ExitStatus, String, String) {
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

    /// SIGTERM, then a clean exit with no validation message.
    pub fn end_cleanly(self) {
        self.signal("-TERM");
        let (status, err, log) = self.finish();
        assert!(status.success() && !err.contains("validation:"), "{status}:\n{err}\nlog:\n{log}");
    }
}

pub trait OutputRef {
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

pub fn v3(j: &serde_json::Value) -> DVec3 {
    DVec3::new(j[0].as_f64().unwrap(), j[1].as_f64().unwrap(), j[2].as_f64().unwrap())
}

/// The headless render of the view the kiosk reported, as 8-bit RGB.
pub fn headless(scene_path: &Path, view: &serde_json::Value) -> Shot {
    headless_with_state(scene_path, view, None)
}

/// As [`headless`], with a saved editing state loaded onto the selections.
pub fn headless_with_state(scene_path: &Path, view: &serde_json::Value, state: Option<&Path>) -> Shot {
    headless_scene(load_scene(scene_path).unwrap(), view, state)
}

/// The scene with the camera and the lens the kiosk reported.
pub fn scene_at_view(mut scene: Scene, view: &serde_json::Value) -> Scene {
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
    scene
}

/// As [`headless_with_state`], for a scene already loaded (and changed).
pub fn headless_scene(scene: Scene, view: &serde_json::Value, state: Option<&Path>) -> Shot {
    let scene = scene_at_view(scene, view);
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
pub fn compare_view(shot: &Shot, view: &serde_json::Value, reference: &Shot) -> (u8, f64) {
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
pub fn view_part(shot: &Shot, view: &serde_json::Value) -> Vec<u8> {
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
pub fn held_screenshot(x: &Xvfb, path: &Path, view: &serde_json::Value) -> Shot {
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

pub fn read_view(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("view.json")).unwrap()).unwrap()
}

pub fn lens_scene() -> PathBuf {
    repo().join("tools/scenes/phantom-lens.toml")
}

/// Deletes the view file, runs `act`, and waits for the kiosk to write it
/// again (a held picture a control changed, back at full quality).
pub fn after_view_rewrite(k: &mut Kiosk, dir: &Path, label: &str, act: impl FnOnce()) -> serde_json::Value {
    std::fs::remove_file(dir.join("view.json")).unwrap();
    act();
    k.wait_for(|k| k.dir.join("view.json").exists(), label);
    read_view(dir)
}

/// Presses the save chord and waits for the `n`th save; returns the state file's bytes.
pub fn save_by_chord(x: &Xvfb, k: &mut Kiosk, n: usize) -> Vec<u8> {
    x.xdotool(&["key", "ctrl+alt+s"]);
    k.wait_for(|k| k.log().matches("on the save chord").count() >= n, "the save");
    let log = k.log();
    assert!(!log.contains("unedited: nothing saved"), "no edit before the save chord:\n{log}");
    std::fs::read(k.dir.join("kiosk.state")).unwrap()
}
