//! The study's window: the kiosk's display code (`kiosk::display::Gpu`) in
//! a window of its own. The user's view on the left; on the right the
//! target view (Experiment I, rendered once per trial), the slice with its
//! slider (MS, KS) or nothing (ML); the object's principal axes drawn
//! through it and the hand markers L and R in their interaction box
//! (figure 3.9); the instructions in the bottom strip; the questionnaire
//! over the whole window at the end. The GPU side is rebuilt when a trial
//! shows another scene.

use std::time::Instant;

use anyhow::{anyhow, bail, Context as _, Result};
use glam::{DQuat, DVec3};
use loupe_engine::gpu::present::FrameOutcome;
use loupe_engine::input::{InteractionSpace, MouseButton as LButton, MouseEvent, RightHand};
use loupe_engine::kinect::TrackingState;
use loupe_engine::kiosk::feedback::{self, Feedback};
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
use super::measure::target_rotation;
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
                // The instruction in full, or in short words where the strip is narrow.
                let (what, short) = match (t.experiment, t.interface.gestures()) {
                    (Experiment::Rotation, true) => (
                        "turn it with both hands to match the right; raise your left hand",
                        "both hands: match the right; left hand up: done",
                    ),
                    (Experiment::Rotation, false) => {
                        ("drag to match the right; press space", "drag to match; space: done")
                    }
                    (_, true) => (
                        "find the largest sphere and centre it; raise your left hand",
                        "centre the largest sphere; left hand up: done",
                    ),
                    (_, false) => {
                        ("find the largest sphere and centre it; press space", "centre the largest sphere; space: done")
                    }
                };
                let kind = if t.training { "training" } else { "trial" };
                let (i, n) = (t.index + 1, self.runner.schedule.len());
                let text = format!("{exp} {} {kind} {i}/{n}: {what}", t.interface.name());
                let text = if (text.len() as u32 + 2) * 8 <= w {
                    text
                } else {
                    format!("{} {i}/{n}: {short}", t.interface.name())
                };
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
                // Figure 3.9: the object's principal axes through it as it
                // is turned, and the hands in their interaction box, drawn
                // over the view as the kiosk draws its feedback.
                let v = &scene.volume;
                let m = v.patient_to_index().inverse();
                let axes = (t.experiment == Experiment::Rotation).then(|| {
                    (v.center(), v.diagonal() * 0.5, [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()])
                });
                let space = InteractionSpace::default();
                let hands = t.interface.gestures().then(|| (task.hand_pose(), &space));
                let marks = Feedback {
                    camera: &task.view.camera,
                    view: screen.view,
                    lens: None,
                    axes,
                    slice_plane: None,
                    hands,
                };
                overlays.extend(feedback::draw(&marks, px, w, order));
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
            id: 0,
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
