//! `loupe kiosk SCENE`: the operating-room display. A borderless window at
//! (0, 0) the size of the monitor (or `--size`), the 3D view (optionally
//! with axial, coronal and sagittal slices), a heads-up line, gestures or
//! the mouse as input with fail-over, the adaptive quality controller, and
//! the lockdown: no decorations, no cursor unless the mouse drives it, exit
//! only on the key chord or SIGINT/SIGTERM, after saving the editing state.

mod app;
mod bench;
mod controls;
pub(crate) mod display;
mod editing;
pub(crate) mod session;

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use loupe_engine::kiosk::controller::{DEFAULT_FLOOR_SCALE, DEFAULT_FLOOR_STEP};
use loupe_engine::kiosk::{Arrangement, Chord, ControllerConfig, InputSpec};
use loupe_engine::scene::{load_scene, KioskSpec};

#[derive(clap::Args)]
pub struct KioskArgs {
    /// The scene file; the kiosk reads only the datasets it names.
    pub scene: PathBuf,
    /// mouse, kinect, kinect:URI, replay:FILE (.ldr or fakenect folder) or synthetic:GESTURE
    /// [default: the scene's [kiosk] input, else mouse].
    #[arg(long)]
    pub input: Option<String>,
    /// Window size WIDTHxHEIGHT (default: the monitor's).
    #[arg(long, value_parser = crate::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Exit cleanly (status 0, state saved) after this many presented frames.
    #[arg(long)]
    pub frames: Option<u64>,
    /// single (the 3D view), quadrants (3D view with axial, coronal and sagittal slices) or
    /// slice (3D view beside an axial slice the right hand's height moves) [default: the scene's, else single].
    #[arg(long)]
    pub layout: Option<String>,
    /// Frame-time budget of the adaptive quality controller, ms [default: the scene's, else 33].
    #[arg(long)]
    pub budget_ms: Option<f64>,
    /// Lowest render-resolution scale the controller may use, per side [default: the scene's, else 0.125].
    #[arg(long)]
    pub floor_scale: Option<f64>,
    /// Largest sample-step factor the controller may use [default: the scene's, else 4].
    #[arg(long)]
    pub floor_step: Option<f64>,
    /// Always render at full quality (no adaptive controller).
    #[arg(long)]
    pub fixed_quality: bool,
    /// The key chord that ends the kiosk, after saving the editing state
    /// [default: the scene's, else ctrl+alt+q].
    #[arg(long)]
    pub exit_chord: Option<String>,
    /// The key chord that saves the editing state [default: the scene's, else ctrl+alt+s].
    #[arg(long)]
    pub save_chord: Option<String>,
    /// The log file (default: loupe-kiosk.log in the working folder).
    #[arg(long, default_value = "loupe-kiosk.log")]
    pub log: PathBuf,
    /// Where the editing state is saved and reloaded (default: the scene's path with .kiosk-state).
    #[arg(long)]
    pub state: Option<PathBuf>,
    /// Seconds between frame-time reports in the log.
    #[arg(long, default_value_t = 60.0, hide = true)]
    pub log_interval_s: f64,
    /// Test hook: the present of this frame (from 0) reports VK_ERROR_DEVICE_LOST.
    #[arg(long, hide = true)]
    pub inject_device_loss_at_frame: Option<u64>,
    /// Test hook: after this many frames, stop applying input (the picture holds) and
    /// write the view to --view-out.
    #[arg(long, hide = true)]
    pub freeze_after: Option<u64>,
    /// Test hook: the view (camera, lens, render size) of the frame shown, as JSON.
    #[arg(long, hide = true)]
    pub view_out: Option<PathBuf>,
    /// Benchmark: hold the input until the view is at full quality, then drive the lens on a
    /// scripted path, alternate blocks of frames with and without the controller, and write
    /// frame-time percentiles, levels, pose latency and every frame's record as JSON.
    #[arg(long, hide = true)]
    pub bench_report: Option<PathBuf>,
    /// Benchmark: the input moves the lens (or turns the view), not the script.
    #[arg(long, hide = true)]
    pub bench_input_lens: bool,
    /// Benchmark: the script turns the view as the two-hand rotation does (no tracker needed).
    #[arg(long, hide = true)]
    pub bench_rotate: bool,
    /// Benchmark: no blocks without the controller.
    #[arg(long, hide = true)]
    pub bench_adaptive_only: bool,
    /// Benchmark: after this many moving frames the input holds, and the kiosk exits once the
    /// view is back at full quality (the report times it) [default: move until --frames].
    #[arg(long, hide = true)]
    pub bench_moving_frames: Option<u64>,
}

/// The checked settings.
pub struct Settings {
    pub input: InputSpec,
    pub arrangement: Arrangement,
    pub controller: ControllerConfig,
    pub adaptive: bool,
    pub exit_chord: Chord,
    pub save_chord: Chord,
    pub state_path: PathBuf,
}

/// A setting from its flag, else the scene's `[kiosk]` table, else the
/// default; and where it came from, for messages.
fn pick<T: Clone>(flag: &Option<T>, scene: &Option<T>, default: T, name: &str, file: &str) -> (T, String) {
    match (flag, scene) {
        (Some(v), _) => (v.clone(), format!("--{name}")),
        (None, Some(v)) => (v.clone(), format!("{file}: kiosk.{}", name.replace('-', "_"))),
        (None, None) => (default, format!("--{name}")),
    }
}

fn settings(a: &KioskArgs, scene: &KioskSpec) -> Result<Settings> {
    let file = a.scene.display().to_string();
    let (input_text, from) = pick(&a.input, &scene.input, "mouse".into(), "input", &file);
    let mut input = InputSpec::parse(&input_text).map_err(|e| anyhow::anyhow!("{from} {e}"))?;
    // A recording the scene names is relative to the scene's folder.
    if let (InputSpec::Replay(p), None) = (&mut input, &a.input) {
        if p.is_relative() {
            *p = a.scene.parent().unwrap_or(Path::new("")).join(&*p);
        }
    }
    let (layout, from) = pick(&a.layout, &scene.layout, "single".into(), "layout", &file);
    let arrangement = Arrangement::parse(&layout).map_err(|e| anyhow::anyhow!("{from} {e}"))?;
    let controller = ControllerConfig {
        budget_ms: pick(&a.budget_ms, &scene.budget_ms, 33.0, "budget-ms", &file).0,
        min_scale: pick(&a.floor_scale, &scene.floor_scale, DEFAULT_FLOOR_SCALE, "floor-scale", &file).0,
        max_step_factor: pick(&a.floor_step, &scene.floor_step, DEFAULT_FLOOR_STEP, "floor-step", &file).0,
        ..ControllerConfig::default()
    };
    controller
        .validate()
        .map_err(|e| anyhow::anyhow!("--budget-ms/--floor-scale/--floor-step (or {file}'s [kiosk]): {e}"))?;
    let (exit, from) = pick(&a.exit_chord, &scene.exit_chord, "ctrl+alt+q".into(), "exit-chord", &file);
    let exit_chord = Chord::parse(&exit).map_err(|e| anyhow::anyhow!("{from} {e}"))?;
    let (save, from) = pick(&a.save_chord, &scene.save_chord, "ctrl+alt+s".into(), "save-chord", &file);
    let save_chord = Chord::parse(&save).map_err(|e| anyhow::anyhow!("{from} {e}"))?;
    if exit_chord == save_chord {
        bail!("--exit-chord and --save-chord are both {exit_chord}; expected two different chords");
    }
    if let Some((w, h)) = a.size {
        if !(16..=16384).contains(&w) || !(16..=16384).contains(&h) {
            bail!("--size {w}x{h}: expected 16 to 16384 pixels a side");
        }
    }
    if a.frames == Some(0) {
        bail!("--frames: expected at least 1");
    }
    if !(a.log_interval_s.is_finite() && a.log_interval_s > 0.0) {
        bail!("--log-interval-s: expected a positive number of seconds, found {}", a.log_interval_s);
    }
    let state_path = a.state.clone().unwrap_or_else(|| a.scene.with_extension("kiosk-state"));
    Ok(Settings { input, arrangement, controller, adaptive: !a.fixed_quality, exit_chord, save_chord, state_path })
}

/// The renderer size for a window: its 3D view's rectangle.
pub fn layout_capacity(arrangement: Arrangement, width: u32, height: u32) -> (u32, u32) {
    let v = loupe_engine::kiosk::layout(arrangement, width, height).view;
    (v.width, v.height)
}

pub fn run(args: &KioskArgs) -> Result<()> {
    let scene = load_scene(&args.scene)?;
    let settings = settings(args, &scene.kiosk)?;
    app::run(args, settings, scene)
}
