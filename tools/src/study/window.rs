//! The study's window: the kiosk's display code (`kiosk::display::Gpu`) in
//! a window of its own. The user's view on the left; on the right the
//! target view (Experiment I, rendered once per trial), the slice with its
//! slider (MS, KS) or nothing (ML); an inset in the view's lower right
//! corner with the object's principal axes and the hand markers L and R
//! (figure 3.9); the instructions in the bottom strip; the questionnaire
//! over the whole window at the end. The GPU side is rebuilt when a trial
//! shows another scene.

use std::time::Instant;

use anyhow::{anyhow, bail, Context as _, Result};
use glam::{DQuat, DVec3};
use loupe_engine::gpu::present::FrameOutcome;
use loupe_engine::input::{InteractionSpace, MouseButton as LButton, MouseEvent, RightHand};
use loupe_engine::kinect::TrackingState;
use loupe_engine::kiosk::hud::draw_text;
use loupe_engine::kiosk::slices::{draw_slice, Plane};
use loupe_engine::kiosk::{InputSpec, PixelOrder};
use loupe_engine::render::region_descs;
use loupe_engine::render::ViewLevel;
use loupe_engine::scene::{Camera, IntervalSource};
use loupe_engine::screen::WindowRect;
use winit::application::ApplicationHandler;
use winit::dpi::{PhysicalPosition, PhysicalSize};
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::file::{Experiment, Interface};
use super::measure::{object_rotation, target_rotation};
use super::protocol::Target;
use super::runner::{answer_boxes, Runner};
use super::sim::Input;
use super::trial::{SceneKey, Stage, Worlds};
use super::RunArgs;
use crate::kiosk::display::{FrameSpec, Gpu};
use crate::kiosk::session::{open_gestures, Gestures};

/// Simulated participants' steps per presented frame.
const SIM_STEPS_PER_FRAME: u64 = 4;

struct App<'a> {
    runner: &'a mut Runner,
    simulated: bool,
    window: Option<Window>,
    gpu: Option<(Gpu, SceneKey, Option<usize>)>,
    overlay: Vec<u8>,
    order: PixelOrder,
    inputs: Vec<Input>,
    started: Instant,
    frames: u64,
    /// The trial whose target view is in the panel.
    target_for: Option<u32>,
    hands: Option<(DVec3, DVec3)>,
    error: Option<anyhow::Error>,
    /// A person's gesture source (`--input kinect`, `replay:FILE`, …): the kiosk's ingest thread.
    gestures: Option<Gestures>,
    seen: Option<u64>,
}

/// The camera that shows the object turned by `r`.
fn turned(base: &Camera, r: DQuat) -> Camera {
    let inv = r.inverse();
    Camera { eye: base.target + inv * (base.eye - base.target), up: inv * base.up, ..*base }
}

fn fill(px: &mut [u8], stride: u32, r: WindowRect, rgb: [u8; 3], order: PixelOrder) {
    let c = match order {
        PixelOrder::Bgra => [rgb[2], rgb[1], rgb[0], 255],
        PixelOrder::Rgba => [rgb[0], rgb[1], rgb[2], 255],
    };
    for y in r.y..r.y + r.height {
        for x in r.x..r.x + r.width {
            let i = (y as usize * stride as usize + x as usize) * 4;
            if let Some(p) = px.get_mut(i..i + 4) {
                p.copy_from_slice(&c);
            }
        }
    }
}

fn line(px: &mut [u8], stride: u32, clip: WindowRect, a: (f64, f64), b: (f64, f64), rgb: [u8; 3], order: PixelOrder) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        if clip.contains(x, y) {
            fill(px, stride, WindowRect::new(x as u32, y as u32, 2, 2), rgb, order);
        }
    }
}

impl App<'_> {
    fn now(&self) -> f64 {
        if self.simulated {
            self.frames as f64 * super::SIM_DT
        } else {
            self.started.elapsed().as_secs_f64()
        }
    }

    fn frame(&mut self) -> Result<()> {
        let now = self.now();
        if let Some(g) = &mut self.gestures {
            g.reader.poll();
            for pose in g.reader.history() {
                if self.seen.is_some_and(|s| pose.seq <= s) {
                    continue;
                }
                self.seen = Some(pose.seq);
                if let (TrackingState::Tracking, Some(b)) = (pose.state, pose.body) {
                    self.inputs.push(Input::Body(b));
                }
            }
        }
        let inputs = std::mem::take(&mut self.inputs);
        for i in &inputs {
            if let Input::Body(b) = i {
                let s = InteractionSpace::default();
                self.hands = b.left.zip(b.right).map(|(l, r)| (s.normalize(b, l.position), s.normalize(b, r.position)));
            }
        }
        self.runner.frame(now, inputs)?;
        self.frames += 1;
        if self.simulated {
            // A simulated participant acts on its own clock: several of its steps per presented
            // frame keep a study short on a slow renderer without changing what it does.
            for _ in 1..SIM_STEPS_PER_FRAME {
                if self.runner.finished() {
                    break;
                }
                self.runner.frame(self.now(), Vec::new())?;
                self.frames += 1;
            }
        }
        let Some(window) = &self.window else { return Ok(()) };
        let screen = self.runner.screen;
        // The questionnaire keeps the last scene behind it (or the first, after a resume).
        let key = match (&self.runner.stage, &self.gpu) {
            (Stage::Trial(t), _) => t.key.clone(),
            (Stage::Question { .. }, Some((_, k, _))) => k.clone(),
            (Stage::Question { .. }, None) => Worlds::key(&self.runner.schedule[0]),
            (Stage::Done, _) => return Ok(()),
        };
        if self.gpu.as_ref().is_none_or(|g| g.1 != key) {
            if let Some((g, _, _)) = self.gpu.take() {
                for m in g.destroy() {
                    eprintln!("validation: {m}");
                }
            }
            let scene = self.runner.worlds.scene(&key)?;
            let regions = region_descs(scene, &|_, _| {});
            let lens = scene.regions.iter().position(|r| matches!(r.source, IntervalSource::Lens(_)));
            let gpu = Gpu::new(window, scene, &regions, (screen.view.width, screen.view.height), None)?;
            self.order = match gpu.presenter.format {
                ash::vk::Format::R8G8B8A8_UNORM => PixelOrder::Rgba,
                _ => PixelOrder::Bgra,
            };
            self.gpu = Some((gpu, key.clone(), lens));
            self.target_for = None;
        }
        self.overlay.resize(screen.width as usize * screen.height as usize * 4, 0);
        let scene = self.runner.worlds.scene(&key)?.clone();
        let Some((gpu, _, lens_region)) = &mut self.gpu else { return Ok(()) };
        let order = self.order;
        let (w, px) = (screen.width, &mut self.overlay);
        let mut overlays = vec![screen.hud, screen.panel];
        fill(px, w, screen.hud, [20, 20, 28], order);
        let (camera, lens, text) = match &self.runner.stage {
            Stage::Trial(task) => {
                let t = &task.trial;
                let exp = if t.experiment == Experiment::Rotation { "Experiment I" } else { "Experiment II" };
                let what = match (t.experiment, t.interface.gestures()) {
                    (Experiment::Rotation, true) => "turn it with both hands to match the right; raise your left hand",
                    (Experiment::Rotation, false) => "drag to match the right; press space",
                    (_, true) => "find the largest sphere and centre it; raise your left hand",
                    (_, false) => "find the largest sphere and centre it; press space",
                };
                let text = format!(
                    "{exp} {} {} {}/{}: {what}",
                    t.interface.name(),
                    if t.training { "training" } else { "trial" },
                    t.index + 1,
                    self.runner.schedule.len()
                );
                match t.target {
                    Target::Rotation { x_deg, y_deg } if self.target_for != Some(t.index) => {
                        // The target view, rendered once per trial into the panel.
                        let cam = turned(&task.base, target_rotation(x_deg, y_deg));
                        let f = gpu.renderer.render(&gpu.ctx, &cam, &scene.quality).map_err(|e| anyhow!("{e}"))?;
                        fill(px, w, screen.panel, [0, 0, 0], order);
                        let p = screen.panel;
                        for y in 0..f.height.min(p.height) {
                            for x in 0..f.width.min(p.width) {
                                let c = f.pixels[(y * f.width + x) as usize];
                                let b = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                                let rgb = [b(c[0]), b(c[1]), b(c[2])];
                                fill(px, w, WindowRect::new(p.x + x, p.y + y, 1, 1), rgb, order);
                            }
                        }
                        self.target_for = Some(t.index);
                    }
                    Target::Location { .. } if t.interface != Interface::Ml => {
                        let v = &scene.volume;
                        let through = v.index_to_patient.transform_point3(DVec3::new(
                            v.dims[0] as f64 * 0.5,
                            v.dims[1] as f64 * 0.5,
                            task.slice_index(),
                        ));
                        let p = screen.panel;
                        let img = WindowRect::new(p.x, p.y, p.width - screen.slider.width, p.height);
                        draw_slice(v, Plane::Axial, through, (0.0, 255.0), None, px, w, img, order);
                        fill(px, w, screen.slider, [50, 50, 60], order);
                        let sy = screen.slider.y as f64 + (1.0 - task.view.slice) * screen.slider.height as f64;
                        let knob =
                            WindowRect::new(screen.slider.x, (sy as u32).min(p.height - 4), screen.slider.width, 4);
                        fill(px, w, knob, [230, 200, 60], order);
                    }
                    Target::Location { .. } => fill(px, w, screen.panel, [0, 0, 0], order),
                    _ => {}
                }
                // The inset: principal axes as the object is turned, and the hands.
                let v = screen.view;
                let side = (v.width.min(v.height) / 4).max(24);
                let inset = WindowRect::new(v.x + v.width - side, v.y + v.height - side, side, side);
                fill(px, w, inset, [10, 10, 10], order);
                let r = object_rotation(&task.base, &task.view.camera);
                let c = ((inset.x + side / 2) as f64, (inset.y + side / 2) as f64);
                let b = task.base.basis();
                for (axis, rgb) in [(DVec3::X, [230, 60, 60]), (DVec3::Y, [60, 220, 60]), (DVec3::Z, [80, 120, 250])] {
                    let a = r * axis;
                    let tip = (c.0 + a.dot(b.right) * side as f64 * 0.4, c.1 - a.dot(b.up) * side as f64 * 0.4);
                    line(px, w, inset, c, tip, rgb, order);
                }
                if let Some((l, rh)) = self.hands {
                    for (h, label) in [(l, "L"), (rh, "R")] {
                        let at = (c.0 + h.x * side as f64 * 0.3, c.1 - h.y * side as f64 * 0.3);
                        if inset.contains(at.0, at.1) {
                            let x = (at.0 as u32).min(inset.x + side - 9);
                            let y = (at.1 as u32).min(inset.y + side - 9);
                            fill(px, w, WindowRect::new(x, y, 9, 9), [240, 220, 40], order);
                            draw_text(px, w, screen.height, x, y.saturating_sub(9), label, [240, 220, 40], 1, order);
                        }
                    }
                }
                overlays.push(inset);
                let lens = if t.interface == Interface::Ml { task.view.lens.clone() } else { None };
                (task.view.camera, lens, text)
            }
            Stage::Question { n, chosen, .. } => {
                let q = &self.runner.study.questions[*n];
                let all = WindowRect::new(0, 0, screen.width, screen.hud.y);
                fill(px, w, all, [30, 30, 40], order);
                draw_text(px, w, screen.height, 16, 16, &q.text, [255, 255, 255], 2, order);
                for (k, b) in answer_boxes(&screen, q.answers.len()).iter().enumerate() {
                    let rgb = if k == *chosen { [230, 200, 60] } else { [90, 90, 110] };
                    fill(px, w, *b, rgb, order);
                    draw_text(px, w, screen.height, b.x, b.y + b.height + 6, &q.answers[k], [255, 255, 255], 1, order);
                }
                overlays = vec![all, screen.hud];
                let text = format!(
                    "Question {} of {}: point and click (or raise your left hand)",
                    n + 1,
                    self.runner.study.questions.len()
                );
                (scene.camera, None, text)
            }
            Stage::Done => return Ok(()),
        };
        draw_text(px, w, screen.height, 8, screen.hud.y + 4, &text, [230, 230, 230], 1, order);
        gpu.set_lens(lens_region.zip(lens.as_ref())).map_err(|e| anyhow!("{e}"))?;
        // A trial is judged on what the participant sees: always full quality.
        let spec = FrameSpec {
            camera: &camera,
            quality: &scene.quality,
            view: screen.view,
            level: (0, ViewLevel { scale: 1.0, quality: scene.quality }),
            refine_px: u64::MAX,
            trail: true,
            overlays: &overlays,
            overlay: &self.overlay,
        };
        match gpu.frame(&spec).map_err(|e| anyhow!("{e}"))?.0 {
            FrameOutcome::Presented { .. } | FrameOutcome::Rebuilt | FrameOutcome::Minimised => Ok(()),
        }
    }
}

impl ApplicationHandler for App<'_> {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        let s = self.runner.screen;
        let attrs = Window::default_attributes()
            .with_title("Loupe study")
            .with_decorations(false)
            .with_position(PhysicalPosition::new(0, 0))
            .with_inner_size(PhysicalSize::new(s.width, s.height));
        match el.create_window(attrs).context("creating the study window") {
            Ok(w) => self.window = Some(w),
            Err(e) => {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    fn window_event(&mut self, _el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if self.simulated {
            return;
        }
        match event {
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && !event.repeat
                    && event.logical_key == Key::Named(NamedKey::Space) =>
            {
                self.inputs.push(Input::Advance)
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.inputs.push(Input::Mouse(MouseEvent::Moved { x: position.x, y: position.y, pick: None }))
            }
            WindowEvent::MouseInput { state, button: MouseButton::Left, .. } => {
                self.inputs.push(Input::Mouse(MouseEvent::Button {
                    button: LButton::Left,
                    pressed: state == ElementState::Pressed,
                }))
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        if let Err(e) = self.frame() {
            self.error = Some(e);
        }
        if self.error.is_some() || self.runner.finished() {
            el.exit();
        }
    }
}

pub fn run(runner: &mut Runner, a: &RunArgs) -> Result<()> {
    let spec = InputSpec::parse(&a.input).map_err(|e| anyhow!("--input {e}"))?;
    if a.simulate.is_some() && spec != InputSpec::Mouse {
        bail!("--input {}: a simulated participant makes its own input; expected no --input with --simulate", a.input);
    }
    // The mouse and keyboard always work; a gesture source adds the tracked body.
    // Only the raw poses are read here; each trial maps them with its own interface's mapper.
    let gestures = open_gestures(&spec, RightHand::Lens).with_context(|| format!("--input {}", a.input))?;
    let el = EventLoop::new().context("connecting to the window system (is DISPLAY set?)")?;
    el.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        runner,
        simulated: a.simulate.is_some(),
        window: None,
        gpu: None,
        overlay: Vec::new(),
        order: PixelOrder::Bgra,
        inputs: Vec::new(),
        started: Instant::now(),
        frames: 0,
        target_for: None,
        hands: None,
        error: None,
        gestures,
        seen: None,
    };
    let ran = el.run_app(&mut app);
    if let Some(g) = app.gestures.take() {
        g.ingest.stop();
    }
    if let Some((g, _, _)) = app.gpu.take() {
        let msgs = g.destroy();
        for m in &msgs {
            eprintln!("validation: {m}");
        }
    }
    ran.context("the window system's event loop")?;
    match app.error.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
