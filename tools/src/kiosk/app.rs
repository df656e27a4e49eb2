//! The window and the frame loop (winit 0.30): creates the borderless
//! window at (0, 0), runs one frame per loop turn, routes keys to the
//! chords and the mouse to the session, recovers from a lost device by
//! rebuilding the GPU side, and ends on the exit chord, a signal or
//! `--frames`, saving the editing state first.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context as _, Result};
use loupe_engine::gpu::present::FrameOutcome;
use loupe_engine::gpu::GpuError;
use loupe_engine::input::{MouseButton as LMouseButton, MouseEvent};
use loupe_engine::kiosk::{KioskLog, Modifiers, PixelOrder};
use loupe_engine::scene::Scene;
use winit::application::ApplicationHandler;
use winit::dpi::{PhysicalPosition, PhysicalSize};
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, ModifiersState};
use winit::platform::modifier_supplement::KeyEventExtModifierSupplement;
use winit::window::{Window, WindowId, WindowLevel};

use super::bench::{Bench, FrameRecord, Phase, BENCH_BLOCK};
use super::display::{FrameSpec, Gpu};
use super::session::{scripted_camera, scripted_lens, Session};
use super::{KioskArgs, Settings};
use loupe_engine::kiosk::controller::Choice;
use loupe_engine::render::{ViewLevel, ViewWork};

/// Why the kiosk ends.
#[derive(Clone, Debug, PartialEq)]
enum Exit {
    Chord,
    Signal,
    Frames,
    Error(String),
}

struct App<'a> {
    args: &'a KioskArgs,
    settings: Settings,
    session: Session,
    window: Option<Window>,
    gpu: Option<Gpu>,
    stop: Arc<AtomicBool>,
    modifiers: Modifiers,
    exit: Option<Exit>,
    presented: u64,
    last_present: Option<Instant>,
    recoveries: u32,
    view_written: bool,
    bench: Bench,
    /// When a frame last drew a change, and whether the last frame left
    /// every pixel at full quality.
    last_change: Option<Instant>,
    was_complete: bool,
    /// The periods (present to present, ms) of the latest frames that drew
    /// a change, by id, until their GPU times come back.
    periods: std::collections::VecDeque<(u64, f64)>,
}

/// The shortest frame period while nothing is drawn: a kiosk at rest
/// leaves the cores to the tracker instead of presenting the same picture
/// as fast as the swapchain takes it.
const IDLE_PERIOD: Duration = Duration::from_millis(16);

fn key_name(key: &Key) -> Option<String> {
    match key {
        Key::Character(s) => Some(s.to_lowercase()),
        Key::Named(n) => Some(format!("{n:?}").to_lowercase()),
        _ => None,
    }
}

impl App<'_> {
    fn create(&mut self, el: &ActiveEventLoop) -> Result<()> {
        let (w, h) = match self.args.size {
            Some(s) => s,
            None => {
                let m = el.primary_monitor().or_else(|| el.available_monitors().next());
                let s = m.map(|m| m.size()).unwrap_or(PhysicalSize::new(1280, 720));
                (s.width.max(16), s.height.max(16))
            }
        };
        // Placed and sized by hand: in a bare X server (no window manager) a
        // full-screen request does nothing, a position and size do.
        let attrs = Window::default_attributes()
            .with_title("Loupe")
            .with_decorations(false)
            .with_position(PhysicalPosition::new(0, 0))
            .with_inner_size(PhysicalSize::new(w, h))
            .with_window_level(WindowLevel::AlwaysOnTop);
        let window = el.create_window(attrs).context("creating the kiosk window")?;
        window.set_cursor_visible(self.session.failover.cursor_visible());
        let size = window.inner_size();
        let capacity = super::layout_capacity(self.settings.arrangement, size.width.max(w), size.height.max(h));
        let gpu = Gpu::new(
            &window,
            &self.session.scene,
            &self.session.regions,
            capacity,
            self.args.inject_device_loss_at_frame,
        )?;
        self.session.log.event(&format!(
            "device {} ({}), window {}x{} at (0, 0), renderer {}x{}",
            gpu.ctx.caps.device_name, gpu.ctx.caps.driver_info, size.width, size.height, capacity.0, capacity.1
        ));
        self.session.log.event(&gpu.direct_display.describe(&gpu.ctx.caps.device_name));
        let mut gpu = gpu;
        if let Err(e) = self.session.editing.restore(&mut gpu.renderer) {
            self.session.log.event(&format!("editing state not restored: {e:#}"));
        }
        if let Err(e) = self.session.reapply_controls(&mut gpu) {
            self.session.log.event(&format!("lens preset not restored: {e:#}"));
        }
        self.session.order = match gpu.presenter.format {
            ash::vk::Format::R8G8B8A8_UNORM => PixelOrder::Rgba,
            _ => PixelOrder::Bgra,
        };
        self.window = Some(window);
        self.gpu = Some(gpu);
        Ok(())
    }

    /// One frame: input, controller level, record, present, bookkeeping.
    fn frame(&mut self) {
        if self.stop.load(Ordering::SeqCst) && self.exit.is_none() {
            self.exit = Some(Exit::Signal);
        }
        if self.exit.is_some() {
            return;
        }
        let Some(gpu) = &mut self.gpu else { return };
        // The input is read after the older frame in this slot finished,
        // not before: a pose does not age while the frame waits for it.
        if let Err(e) = gpu.presenter.wait_for_slot(&gpu.ctx) {
            return self.gpu_error(e);
        }
        let t_start = Instant::now();
        let frozen = self.args.freeze_after.is_some_and(|n| self.presented >= n);
        let bench = self.args.bench_report.is_some();
        // What moved is worked out by the renderer from the poses themselves.
        // The benchmark holds the input while the view settles and at rest.
        self.session.poll_input(frozen || (bench && self.bench.holds_input()));
        let fixed_block = bench
            && !self.args.bench_adaptive_only
            && self.bench.phase == Phase::Moving
            && (self.bench.moving_frames() / BENCH_BLOCK) % 2 == 1;
        if bench && !self.args.bench_input_lens {
            let t = Duration::from_secs_f64(self.bench.motion_s(t_start));
            if self.args.bench_rotate {
                self.session.view.camera = scripted_camera(&self.session.scene.camera, t);
            } else if let Some(l) = self.session.view.lens.clone() {
                self.session.view.lens = Some(scripted_lens(&self.session.scene, &l, t));
            }
        }
        match gpu.presenter.ensure(&gpu.ctx) {
            Ok(true) => {}
            Ok(false) => return, // minimised
            Err(e) => return self.gpu_error(e),
        }
        let extent = gpu.presenter.extent;
        let hud = self.session.layout.hud;
        if (hud.width, hud.y + hud.height) != (extent.width, extent.height) {
            self.session.log.event(&format!("swapchain {}x{}", extent.width, extent.height));
        }
        self.session.set_extent(self.settings.arrangement, extent.width, extent.height);
        let view = self.session.layout.view;
        if view.width > gpu.capacity.0 || view.height > gpu.capacity.1 {
            // The window grew past the renderer: rebuild the GPU side larger.
            self.session.log.event(&format!("view grew to {}x{}: rebuilding the renderer", view.width, view.height));
            return self.rebuild("resize");
        }
        // The controls' actions and the brush (behind its dead man's switch).
        match self.session.run_controls(gpu, &self.settings.state_path) {
            // A held picture a control changed is written again once complete.
            Ok(changed) => self.view_written &= !(changed && frozen),
            Err(e) => return self.gpu_error(e),
        }
        let camera = self.session.view.camera;
        if let Err(e) = gpu.set_lens(self.session.lens()) {
            return self.gpu_error(e);
        }
        // What changed decides what is drawn, and the controller its level.
        let full = self.session.scene.quality;
        let size = (view.width, view.height);
        let change = gpu.renderer.view_change(&camera, size, &full);
        // The first picture is drawn whole at full quality (start-up, no
        // hand is waiting yet), so everything outside what later changes
        // is at full quality from the start.
        let first = change.whole && self.presented == 0;
        let steering = self.session.adaptive && !fixed_block && !first;
        // A lens's trail at full quality, so that every pixel outside its
        // footprint stays at full quality while it moves: copied from the
        // backdrop where it holds it (no raycast), else raycast always for
        // a trail no larger than the footprint (a move, not a jump), and
        // where the budget holds it.
        let trail_px: u64 = change.trail.iter().map(|r| r.area()).sum();
        let trail_cost = if change.trail_copied { 0 } else { trail_px };
        let level_px = change.level_rect.area();
        let trail = !steering || trail_cost <= level_px || self.session.controller.affords_full(trail_cost, level_px);
        let choice = if steering {
            let (level_px, full_px) =
                if trail { (change.level_rect.area(), trail_cost) } else { (change.rect.area(), 0) };
            self.session.controller.choose(level_px, full_px)
        } else {
            Choice { level: self.session.controller.levels()[0], refine_px: u64::MAX }
        };
        let level = choice.level;
        // The heads-up line tells the quality of what this frame leaves on
        // screen: full once nothing changed and the refinement ends here.
        let complete_after = !change.whole && change.rect.is_empty() && change.coarse_px <= choice.refine_px;
        let shown = if complete_after { self.session.controller.levels()[0] } else { level };
        self.session.draw_overlay(shown, self.session.controller.levels().len());
        let mut overlays = vec![self.session.layout.hud];
        overlays.extend(self.session.layout.slices.iter().map(|s| s.1));
        overlays.extend(self.session.feedback_runs.iter().copied());
        let spec = FrameSpec {
            id: self.presented,
            camera: &camera,
            quality: &full,
            view,
            level: (level.index, ViewLevel { scale: level.scale, quality: self.session.quality(level) }),
            refine_px: choice.refine_px,
            trail,
            overlays: &overlays,
            overlay: &self.session.overlay,
        };
        let t_gpu = Instant::now();
        let (outcome, work, finished) = match gpu.frame(&spec) {
            Ok(r) => r,
            Err(e) => return self.gpu_error(e),
        };
        let gpu_call_ms = t_gpu.elapsed().as_secs_f64() * 1e3;
        let host = gpu.presenter.last_host;
        if let Some(f) = &finished {
            // The GPU's own times of a frame two slots back, tagged with its level.
            if self.session.adaptive {
                self.session.controller.observe(&f.cost);
                // The rest of its period is the host's: the GPU's budget is what remains.
                if let Some(&(_, period)) = self.periods.iter().find(|(id, _)| *id == f.id) {
                    self.session.controller.observe_host(period - f.cost.total_ms);
                }
            }
            if bench {
                self.bench.finished(f.id, &f.passes);
            }
        }
        match outcome {
            FrameOutcome::Presented { suboptimal } => {
                if suboptimal {
                    self.session.log.event("swapchain suboptimal: rebuilt");
                }
            }
            FrameOutcome::Rebuilt => {
                self.session.log.event("swapchain out of date: rebuilt");
                return;
            }
            FrameOutcome::Minimised => return,
        }
        let work = work.unwrap_or_default();
        self.track_refinement(&work);
        if work.level_px == 0 && work.full_px == 0 {
            let since = self.last_present.map_or(Duration::ZERO, |t| t.elapsed());
            if let Some(rest) = IDLE_PERIOD.checked_sub(since) {
                std::thread::sleep(rest);
            }
        }
        let now = Instant::now();
        let ms = self.last_present.map_or(0.0, |t| (now - t).as_secs_f64() * 1e3);
        self.last_present = Some(now);
        if work.level_px > 0 && ms > 0.0 {
            self.periods.push_back((self.presented, ms));
            if self.periods.len() > 8 {
                self.periods.pop_front();
            }
        }
        let latency = self.session.latency.pending.take().map(|t| (now - t).as_secs_f64() * 1e3);
        if let Some(ms) = latency {
            self.session.latency.ms.push(ms);
        }
        if bench {
            let record = FrameRecord {
                phase: self.bench.phase,
                fixed: fixed_block,
                ms,
                level: (work.level_px > 0).then_some(level),
                trail_px: if trail { trail_px } else { 0 },
                work,
                hud_full: shown.index == 0,
                pose_to_present_ms: latency,
                cpu_ms: (t_gpu - t_start).as_secs_f64() * 1e3,
                gpu_call_ms,
                host,
                passes: None,
            };
            if self.bench.presented(record, now, self.args.bench_moving_frames) {
                self.exit = Some(Exit::Frames);
            }
        }
        self.presented += 1;
        if self.presented == 1 {
            self.session.log.event("first frame presented");
        }
        if self.presented > 1 {
            self.session.last_frame_ms = ms;
            self.session.log.frame(ms);
        }
        // Written once the held picture is back at full quality, so that a
        // headless render of the same view is the same image.
        if frozen && !self.view_written && work.complete {
            self.view_written = true;
            // The picture is whole at full quality now, whatever level the
            // frame's change was chosen at: so says the heads-up line.
            self.session.draw_overlay(self.session.controller.levels()[0], self.session.controller.levels().len());
            if let Err(e) = self.write_view(size) {
                self.exit = Some(Exit::Error(format!("{e:#}")));
            }
        }
        if let Some(w) = &self.window {
            w.set_cursor_visible(self.session.failover.cursor_visible());
        }
        if self.args.frames.is_some_and(|n| self.presented >= n) {
            self.exit = Some(Exit::Frames);
        }
    }

    /// Logs (and for the benchmark records) how long after the last change
    /// the view was back at full quality.
    fn track_refinement(&mut self, work: &ViewWork) {
        let now = Instant::now();
        if work.level_px > 0 || work.whole {
            self.last_change = Some(now);
        }
        if work.complete && !self.was_complete {
            if let Some(t) = self.last_change {
                let ms = (now - t).as_secs_f64() * 1e3;
                self.bench.back_to_full_log.push(ms);
                self.session.log.event(&format!("view at full quality {ms:.0} ms after its last change"));
            }
        }
        self.was_complete = work.complete;
    }

    fn gpu_error(&mut self, e: GpuError) {
        match e {
            GpuError::DeviceLost(what) => {
                self.session
                    .log
                    .event(&format!("device lost during {what}: rebuilding the device and every GPU resource"));
                self.rebuild("device loss");
            }
            e => self.exit = Some(Exit::Error(format!("{e}"))),
        }
    }

    /// Tears the GPU side down and builds it again from the CPU side.
    fn rebuild(&mut self, why: &str) {
        let Some(window) = &self.window else { return };
        let t = Instant::now();
        if let Some(gpu) = self.gpu.take() {
            for m in gpu.destroy() {
                eprintln!("validation: {m}");
            }
        }
        let size = window.inner_size();
        let capacity = super::layout_capacity(self.settings.arrangement, size.width, size.height);
        match Gpu::new(window, &self.session.scene, &self.session.regions, capacity, None) {
            Ok(mut g) => {
                // The CPU side's copy: a lost device's memory is not read back.
                if let Err(e) = self.session.editing.restore(&mut g.renderer) {
                    self.exit = Some(Exit::Error(format!("restoring the editing state after {why}: {e:#}")));
                }
                if let Err(e) = self.session.reapply_controls(&mut g) {
                    self.exit = Some(Exit::Error(format!("restoring the lens preset after {why}: {e:#}")));
                }
                self.recoveries += 1;
                self.session.log.event(&format!(
                    "recovered from {why} in {:.0} ms (renderer {}x{}); the view and the editing state are intact",
                    t.elapsed().as_secs_f64() * 1e3,
                    capacity.0,
                    capacity.1
                ));
                self.gpu = Some(g);
            }
            Err(e) => self.exit = Some(Exit::Error(format!("rebuilding after {why}: {e:#}"))),
        }
    }

    fn write_view(&self, render_size: (u32, u32)) -> Result<()> {
        let Some(path) = &self.args.view_out else { return Ok(()) };
        let c = &self.session.view.camera;
        let v = self.session.layout.view;
        let lens = self.session.view.lens.as_ref().map(|l| {
            serde_json::json!({"center": [l.center.x, l.center.y, l.center.z],
                "rotation": [l.rotation.x, l.rotation.y, l.rotation.z, l.rotation.w]})
        });
        let value = serde_json::json!({
            "eye": [c.eye.x, c.eye.y, c.eye.z], "target": [c.target.x, c.target.y, c.target.z],
            "up": [c.up.x, c.up.y, c.up.z], "lens": lens, "lens_region": self.session.lens_region,
            "view": [v.x, v.y, v.width, v.height], "render_size": [render_size.0, render_size.1],
            "hud_height": self.session.layout.hud.height, "frames": self.presented, "recoveries": self.recoveries,
            "hud": self.session.hud_text, "slice": self.session.view.slice, "window": [self.session.layout.hud.width, self.session.layout.hud.y + self.session.layout.hud.height],
        });
        write_atomic(path, serde_json::to_string_pretty(&value)?.as_bytes())
    }

    /// Saves the editing state atomically (a failed save keeps the old file).
    fn save_editing(&mut self, why: &str) {
        if self.session.editing.is_empty() {
            return;
        }
        let path = &self.session.state_path(&self.settings.state_path);
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        match self.session.editing.save(path) {
            Ok(Some(bytes)) => {
                self.session.log.event(&format!("editing state saved to {name} ({bytes} bytes) on {why}"))
            }
            Ok(None) => self.session.log.event(&format!("editing state unedited: nothing saved on {why}")),
            Err(e) => self.session.log.event(&format!("editing state NOT saved to {name} on {why}: {e:#}")),
        }
    }

    fn finish(&mut self) -> Result<()> {
        let why = self.exit.clone().unwrap_or(Exit::Signal);
        self.save_editing("exit");
        self.session.log.flush_times();
        self.session.stop_input();
        // Before the device goes: the report names it.
        let bench = self.args.bench_report.as_ref().map(|p| self.write_bench(p));
        let mut validation = Vec::new();
        if let Some(gpu) = self.gpu.take() {
            validation = gpu.destroy();
        }
        for m in &validation {
            eprintln!("validation: {m}");
        }
        bench.transpose()?;
        let line = match &why {
            Exit::Chord => format!("exit on the key chord {}", self.settings.exit_chord),
            Exit::Signal => "exit on a signal".to_string(),
            Exit::Frames => format!("exit after {} frames", self.presented),
            Exit::Error(e) => format!("exit on an error: {e}"),
        };
        self.session.log.event(&format!("{line}; {} frames, {} device recoveries", self.presented, self.recoveries));
        match why {
            Exit::Error(e) => Err(anyhow!(e)),
            _ => Ok(()),
        }
    }

    fn write_bench(&self, path: &Path) -> Result<()> {
        let script = match (self.args.bench_input_lens, self.args.bench_rotate) {
            (true, _) => "input",
            (false, true) => "rotate",
            (false, false) => "lens",
        };
        let mut value = self.bench.report(self.session.controller.levels(), script);
        let extra = serde_json::json!({
            "schema": "loupe-kiosk-bench/2",
            "device": self.gpu.as_ref().map(|g| g.ctx.caps.device_name.clone()),
            "window": [self.session.layout.hud.width, self.session.layout.hud.y + self.session.layout.hud.height],
            "view": [self.session.layout.view.width, self.session.layout.view.height],
            "budget_ms": self.settings.controller.budget_ms,
            "input": self.session.input_name,
        });
        if let (Some(v), serde_json::Value::Object(e)) = (value.as_object_mut(), extra) {
            v.extend(e);
        }
        write_atomic(path, serde_json::to_string_pretty(&value)?.as_bytes())
    }
}

/// Writes a file atomically, naming it in the error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    loupe_engine::files::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

impl ApplicationHandler for App<'_> {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.window.is_none() {
            if let Err(e) = self.create(el) {
                self.exit = Some(Exit::Error(format!("{e:#}")));
                el.exit();
            }
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            // Lockdown: closing the window is not a way out.
            WindowEvent::CloseRequested => self.session.log.event("close request ignored (kiosk)"),
            WindowEvent::Resized(size) => {
                if let Some(g) = &mut self.gpu {
                    g.presenter.resize((size.width, size.height));
                }
            }
            WindowEvent::ModifiersChanged(m) => {
                let s: ModifiersState = m.state();
                self.modifiers =
                    Modifiers { ctrl: s.control_key(), alt: s.alt_key(), shift: s.shift_key(), logo: s.super_key() };
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed && !event.repeat => {
                if let Some(name) = key_name(&event.key_without_modifiers()) {
                    if self.settings.exit_chord.matches(&name, self.modifiers) {
                        self.exit = Some(Exit::Chord);
                    } else if self.settings.save_chord.matches(&name, self.modifiers) {
                        self.save_editing("the save chord");
                    } else if let Some(a) = self.session.controls.controls.on_key(&name, self.modifiers) {
                        self.session.controls.queued.push(a);
                    }
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.session.mouse_events.push(MouseEvent::Moved { x: position.x, y: position.y, pick: None });
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                self.session.mouse_events.push(MouseEvent::Scrolled { lines });
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let button = match button {
                    MouseButton::Left => LMouseButton::Left,
                    MouseButton::Right => LMouseButton::Right,
                    _ => return,
                };
                self.session.mouse_events.push(MouseEvent::Button { button, pressed: state == ElementState::Pressed });
            }
            _ => {}
        }
        if self.exit.is_some() {
            el.exit();
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        self.frame();
        if self.exit.is_some() {
            el.exit();
        }
    }
}

pub fn run(args: &KioskArgs, settings: Settings, scene: Scene) -> Result<()> {
    let mut log = KioskLog::open(&args.log, Duration::from_secs_f64(args.log_interval_s))
        .with_context(|| format!("opening the log {}", args.log.display()))?;
    let scene_name = args.scene.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    log.event(&format!(
        "start: loupe {} kiosk, scene {scene_name}, input {}, layout {}, {} quality (budget {} ms)",
        env!("CARGO_PKG_VERSION"),
        settings.input,
        format!("{:?}", settings.arrangement).to_lowercase(),
        if settings.adaptive { "adaptive" } else { "fixed full" },
        settings.controller.budget_ms
    ));
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).context("installing the signal handlers")?;
    }
    let session = Session::new(scene, &settings, log)?;
    let el = EventLoop::new().context("connecting to the window system (is DISPLAY set?)")?;
    el.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        args,
        settings,
        session,
        window: None,
        gpu: None,
        stop,
        modifiers: Modifiers::default(),
        exit: None,
        presented: 0,
        last_present: None,
        recoveries: 0,
        view_written: false,
        bench: Bench::new(),
        last_change: None,
        was_complete: false,
        periods: std::collections::VecDeque::new(),
    };
    let ran = el.run_app(&mut app);
    let finished = app.finish();
    ran.context("the window system's event loop")?;
    finished
}
