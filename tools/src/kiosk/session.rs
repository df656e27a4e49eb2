//! The kiosk's CPU side, kept across device losses: the scene and its
//! region meshes, the view the commands move, the input sources (the
//! ingest thread's pose ring, the gesture and mouse mappings, fail-over),
//! the controls, the quality controller, the log and the overlay image
//! (HUD, slices, and the feedback marks over the 3D view).

use std::f64::consts::TAU;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use glam::DVec3;
use loupe_engine::input::{
    Command, GestureConfig, GestureMapper, GestureView, MouseConfig, MouseEvent, MouseMapper, RightHand,
};
use loupe_engine::kinect::{
    DepthFrame, DepthSource, FakenectSource, Gesture, Ingest, IngestConfig, OpenNi, OpenNiSource, Pace, Paced,
    PoseReader, RecordingSource, SourceError, Subject, SubjectConfig, SubjectSource,
};
use loupe_engine::kiosk::feedback::{self, Feedback};
use loupe_engine::kiosk::hud::{self, bar_height_lines};
use loupe_engine::kiosk::slices::{axial_point, draw_slice};
use loupe_engine::kiosk::{
    layout, layout_lines, pick, Arrangement, Controller, Failover, HudState, InputSpec, KioskLog, Layout, Level, Mode,
    PixelOrder, ViewState, WindowRect,
};
use loupe_engine::render::{region_descs, RegionDesc};
use loupe_engine::scene::{Camera, IntervalSource, Lens, Quality, Scene};

use super::controls::KioskControls;
use super::editing::Editing;
use super::Settings;

/// The gesture side of the input: the ingest thread and its ring.
pub struct Gestures {
    pub ingest: Ingest,
    pub reader: PoseReader,
    pub mapper: GestureMapper,
    /// The newest pose sequence number already mapped.
    seen: Option<u64>,
}

pub(crate) fn open_gestures(spec: &InputSpec, right_hand: RightHand) -> Result<Option<Gestures>> {
    let source: Box<dyn loupe_engine::kinect::DepthSource> = match spec {
        InputSpec::Mouse => return Ok(None),
        InputSpec::Synthetic(g) => {
            let subject = Subject::new(*g, SubjectConfig::default())?;
            Box::new(Paced::new(Looping {
                gesture: *g,
                subject: SubjectSource::new(subject),
                offset_us: 0,
                last_us: 0,
            }))
        }
        InputSpec::Replay(path) => {
            if path.join("INDEX.txt").is_file() {
                Box::new(FakenectSource::open(path, Pace::Recorded)?)
            } else {
                Box::new(RecordingSource::open(path, Pace::Recorded)?)
            }
        }
        InputSpec::Kinect { uri } => {
            let ni = OpenNi::load()?;
            Box::new(OpenNiSource::open(ni, uri.as_deref(), None)?)
        }
    };
    let (ingest, reader) = Ingest::spawn(source, IngestConfig::default());
    let mapper = GestureMapper::new(GestureConfig { right_hand, ..GestureConfig::default() });
    Ok(Some(Gestures { ingest, reader, mapper, seen: None }))
}

/// A synthetic subject performing its gesture over and over, on one clock:
/// a kiosk runs until it is stopped, and so does its scripted input.
struct Looping {
    gesture: Gesture,
    subject: SubjectSource,
    /// Added to the current performance's timestamps (µs).
    offset_us: u64,
    last_us: u64,
}

impl DepthSource for Looping {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        for _ in 0..2 {
            if let Some(mut f) = self.subject.next_frame()? {
                f.timestamp_us += self.offset_us;
                self.last_us = f.timestamp_us;
                return Ok(Some(f));
            }
            // One frame interval after the last, the performance begins again.
            self.offset_us = self.last_us + 33_333;
            let subject = Subject::new(self.gesture, SubjectConfig::default())
                .map_err(|e| SourceError::Broken { source_name: self.name(), reason: e.to_string() })?;
            self.subject = SubjectSource::new(subject);
        }
        Ok(None)
    }

    fn close(&mut self) {
        self.subject.close();
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        self.subject.reopen()
    }

    fn name(&self) -> String {
        format!("{} (looping)", self.subject.name())
    }
}

/// Latency from a pose's arrival to the present of the frame that applied it.
#[derive(Default)]
pub struct Latency {
    pub pending: Option<Instant>,
    pub ms: Vec<f64>,
}

pub struct Session {
    pub scene: Scene,
    pub regions: Vec<RegionDesc>,
    /// Index of the lens region the input moves.
    pub lens_region: Option<usize>,
    pub view: ViewState,
    pub gestures: Option<Gestures>,
    pub mouse: MouseMapper,
    pub mouse_events: Vec<MouseEvent>,
    pub failover: Failover,
    pub controller: Controller,
    pub adaptive: bool,
    pub log: KioskLog,
    pub input_name: String,
    pub latency: Latency,
    pub layout: Layout,
    pub overlay: Vec<u8>,
    pub order: PixelOrder,
    /// Slice pixels are redrawn only when the lens or the layout changed.
    slices_for: Option<(Layout, Option<DVec3>, Option<f64>)>,
    pub last_frame_ms: f64,
    pub editing: Editing,
    pub controls: KioskControls,
    pub arrangement: Arrangement,
    /// HUD lines the layout makes room for: grown when the line needs more, never shrunk.
    hud_lines: u32,
    /// The HUD's lines as last drawn, for the test hook's view file.
    pub hud_text: Vec<String>,
    /// The feedback marks' pixel runs over the 3D view, copied with the overlays.
    pub feedback_runs: Vec<WindowRect>,
    /// Input is frozen (test hook): the held picture has no feedback marks.
    pub frozen: bool,
}

impl Session {
    pub fn new(scene: Scene, settings: &Settings, mut log: KioskLog) -> Result<Session> {
        let regions = region_descs(&scene, &|_, _| {});
        let mut editing = Editing::new(&regions);
        let state_name = settings.state_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if editing.is_empty() {
            log.event("editing: the scene has no selection; no editing state to load or save");
        } else if settings.state_path.exists() {
            match editing.load(&settings.state_path) {
                Ok(()) => log.event(&format!("editing state reloaded from {state_name}")),
                // A state that does not fit is refused whole; the display starts unedited.
                Err(e) => log.event(&format!("editing state {state_name} refused: {e:#}")),
            }
        }
        // The renderer's regions are the selections, then the scene's regions.
        let first_lens = scene.regions.iter().position(|r| matches!(r.source, IntervalSource::Lens(_)));
        let lens_tf = first_lens.map(|i| &scene.regions[i].tf);
        let lens_region = first_lens.map(|i| i + scene.selections.len());
        let lens = first_lens.and_then(|i| match &scene.regions[i].source {
            IntervalSource::Lens(l) => Some(l.clone()),
            IntervalSource::Hull { .. } => None,
        });
        let controls = KioskControls::new(
            &scene.kiosk.controls,
            lens.as_ref().zip(lens_tf),
            &settings.exit_chord,
            &settings.save_chord,
        )?;
        // The first stage's file is where editing starts.
        let state_path = super::controls::stage_path(&settings.state_path, controls.controls.state_name());
        let state_name = state_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if !editing.is_empty() && state_path != settings.state_path && state_path.exists() {
            match editing.load(&state_path) {
                Ok(()) => log.event(&format!("editing state reloaded from {state_name}")),
                Err(e) => log.event(&format!("editing state {state_name} refused: {e:#}")),
            }
        }
        let right_hand = if settings.arrangement == Arrangement::Slice { RightHand::Slice } else { RightHand::Lens };
        let gestures =
            open_gestures(&settings.input, right_hand).with_context(|| format!("--input {}", settings.input))?;
        let view = ViewState::new(scene.camera, lens);
        Ok(Session {
            regions,
            lens_region,
            view,
            gestures,
            mouse: MouseMapper::new(MouseConfig::default(), 1, 1),
            mouse_events: Vec::new(),
            failover: Failover::new(&settings.input),
            controller: Controller::new(settings.controller),
            adaptive: settings.adaptive,
            log,
            input_name: settings.input.to_string(),
            latency: Latency::default(),
            layout: layout(settings.arrangement, 1, 1),
            overlay: Vec::new(),
            order: PixelOrder::Bgra,
            slices_for: None,
            last_frame_ms: 0.0,
            editing,
            controls,
            arrangement: settings.arrangement,
            hud_lines: 1,
            hud_text: Vec::new(),
            feedback_runs: Vec::new(),
            frozen: false,
            scene,
        })
    }

    /// The gesture mapping's view of the scene: the volume's centre and radius.
    fn gesture_view(&self) -> GestureView {
        GestureView {
            camera: self.view.camera,
            target: self.scene.volume.center(),
            radius_mm: self.scene.volume.diagonal() * 0.5,
        }
    }

    /// Drains the pose ring and the queued mouse events into commands;
    /// returns whether the picture moved. `frozen` drops the commands.
    pub fn poll_input(&mut self, frozen: bool) -> bool {
        self.frozen = frozen;
        let mut moved = false;
        let gview = self.gesture_view();
        if let Some(g) = &mut self.gestures {
            g.reader.poll();
            let fresh: Vec<_> = g.reader.history().filter(|p| g.seen.is_none_or(|s| p.seq > s)).copied().collect();
            for pose in fresh {
                g.seen = Some(pose.seq);
                if let Some(e) = self.failover.on_state(pose.state) {
                    self.log.event(&e);
                }
                if self.failover.accepts_gestures() && !frozen {
                    let cmds = g.mapper.update(&pose, &gview);
                    for c in &cmds {
                        moved |= self.view.apply(c);
                    }
                    if !cmds.is_empty() {
                        self.latency.pending = Some(pose.arrived);
                    }
                }
            }
        }
        let events = std::mem::take(&mut self.mouse_events);
        for e in events {
            if let Some(msg) = self.failover.on_mouse() {
                self.log.event(&msg);
            }
            if !self.failover.accepts_mouse() || frozen {
                continue;
            }
            let e = match e {
                MouseEvent::Moved { x, y, .. } => {
                    let v = self.layout.view;
                    let (lx, ly) = (x - v.x as f64, y - v.y as f64);
                    let hit = if v.contains(x, y) {
                        // The surface as edited: the renderer's regions start with the selections.
                        let cuts: Vec<pick::Cut> = self
                            .editing
                            .erased()
                            .map(|(i, deformed)| pick::Cut {
                                mesh: &self.regions[i].mesh,
                                deformed,
                                to_patient: self.regions[i].mesh_to_patient,
                            })
                            .collect();
                        let (vol, tf, cam) = (&self.scene.volume, &self.scene.tf, &self.view.camera);
                        pick::pick(vol, tf, cam, lx, ly, v.width, v.height, &cuts)
                    } else {
                        None
                    };
                    MouseEvent::Moved { x: lx, y: ly, pick: hit }
                }
                other => other,
            };
            let cmds: Vec<Command> = self.mouse.handle(e, &self.view.camera);
            for c in &cmds {
                moved |= self.view.apply(c);
            }
        }
        moved
    }

    /// The scene's quality at a level's step factor.
    pub fn quality(&self, level: Level) -> Quality {
        Quality { step_voxels: self.scene.quality.step_voxels * level.step_factor, ..self.scene.quality }
    }

    /// Lays the window out for a swapchain of `width`×`height`, growing the overlay.
    pub fn set_extent(&mut self, arrangement: Arrangement, width: u32, height: u32) {
        // The heads-up line's room for its widest figures from the first
        // frame on: a bar that grows later makes the kept view start afresh.
        let widest = HudState {
            frame_ms: 9999.9,
            message: Some("M".repeat(40)),
            ..self.hud_state(self.controller.levels()[0], self.controller.levels().len())
        };
        self.hud_lines = self.hud_lines.max(hud::fit(&widest, width, height).len() as u32);
        let l = layout_lines(arrangement, width, height, self.hud_lines);
        if l != self.layout {
            self.layout = l;
            self.mouse.width = self.layout.view.width;
            self.mouse.height = self.layout.view.height;
            self.overlay = vec![0; width as usize * height as usize * 4];
            self.slices_for = None;
        }
    }

    /// What the heads-up line shows for a frame at `level`.
    fn hud_state(&self, level: Level, levels: usize) -> HudState {
        let (tracking, warning) = self.failover.hud();
        HudState {
            mode: match (self.view.editing, self.editing.mode()) {
                (true, Some(loupe_engine::edit::EditMode::Erase)) => Mode::Erase,
                (true, Some(loupe_engine::edit::EditMode::Select)) => Mode::Select,
                _ => Mode::Explore,
            },
            tracking,
            warning,
            input: self.input_name.clone(),
            frame_ms: self.last_frame_ms,
            level: level.index,
            levels,
            scale: level.scale,
            step_factor: level.step_factor,
            stage: self.controls.controls.state_name().map(str::to_string),
            message: self.controls.message(),
        }
    }

    /// Draws the HUD (every frame), the slices (when the lens or the slice
    /// moved) and the feedback marks into the overlay.
    pub fn draw_overlay(&mut self, level: Level, levels: usize) {
        let (w, h) = (self.layout.hud.width, self.layout.hud.y + self.layout.hud.height);
        let slice_layout = self.arrangement == Arrangement::Slice;
        let through = match (&self.view.lens, slice_layout) {
            (_, true) => axial_point(&self.scene.volume, self.view.slice),
            (Some(l), false) => l.center,
            (None, false) => self.scene.volume.center(),
        };
        let key = (self.layout.clone(), Some(through), self.view.lens.as_ref().map(|l| l.shape.bounding_radius()));
        if !self.layout.slices.is_empty() && self.slices_for.as_ref() != Some(&key) {
            let window = match self.scene.tf.transparent_below() {
                Some(lo) if lo.is_finite() => (lo, self.scene.tf.domain().1),
                _ => self.scene.tf.domain(),
            };
            for &(plane, rect) in &self.layout.slices {
                draw_slice(
                    &self.scene.volume,
                    plane,
                    through,
                    window,
                    self.view.lens.as_ref(),
                    &mut self.overlay,
                    w,
                    rect,
                    self.order,
                );
            }
            self.slices_for = Some(key);
        }
        self.feedback_runs.clear();
        if !self.frozen {
            self.draw_feedback(slice_layout.then_some(through.z));
        }
        let state = self.hud_state(level, levels);
        let start = self.layout.hud.y as usize * w as usize * 4;
        let lines = hud::fit(&state, w, h);
        self.hud_text = lines.iter().map(|l| l.iter().map(|t| t.0.as_str()).collect::<Vec<_>>().join(" | ")).collect();
        // Room for the widest figures and a message of 40 letters from the
        // start, so a message coming and going does not move the view; a
        // longer line still makes room for itself from the next frame on.
        let widest = HudState { frame_ms: 9999.9, message: Some("M".repeat(40)), ..state.clone() };
        let room = hud::fit(&widest, w, h).len().max(lines.len()) as u32;
        self.hud_lines = self.hud_lines.max(room);
        if start < self.overlay.len() {
            hud::draw(&state, &mut self.overlay[start..], w, h, self.order);
        }
        debug_assert!(bar_height_lines(h, 1) <= self.layout.hud.height);
    }

    /// The marks over the 3D view: the lens outline, the principal axes
    /// while rotating, the slice plane at height `slice_z`, the hands.
    fn draw_feedback(&mut self, slice_z: Option<f64>) {
        let v = &self.scene.volume;
        let lens = self.lens_region.zip(self.view.lens.as_ref()).map(|(i, l)| {
            let k = self.controls.controls.lens_scale();
            (&self.regions[i].mesh, l.to_patient() * glam::DMat4::from_scale(DVec3::splat(k)))
        });
        let axes = self.view.rotating().then(|| {
            let m = v.patient_to_index().inverse();
            (v.center(), v.diagonal() * 0.5, [m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate()])
        });
        let slice_plane = slice_z.map(|z| {
            let c = v.corners();
            let (x0, x1) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p.x), a.1.max(p.x)));
            let (y0, y1) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p.y), a.1.max(p.y)));
            [DVec3::new(x0, y0, z), DVec3::new(x1, y0, z), DVec3::new(x1, y1, z), DVec3::new(x0, y1, z)]
        });
        let hands = self.gestures.as_ref().map(|g| (g.mapper.hands(), &g.mapper.config.space));
        let f = Feedback { camera: &self.view.camera, view: self.layout.view, lens, axes, slice_plane, hands };
        self.feedback_runs = feedback::draw(&f, &mut self.overlay, self.layout.hud.width, self.order);
    }

    /// The lens region and pose, for the renderer.
    pub fn lens(&self) -> Option<(usize, &Lens)> {
        self.lens_region.zip(self.view.lens.as_ref())
    }

    /// Stops the ingest thread.
    pub fn stop_input(&mut self) {
        if let Some(g) = self.gestures.take() {
            g.ingest.stop();
        }
    }

    pub fn percentile(v: &[f64], p: f64) -> f64 {
        if v.is_empty() {
            return 0.0;
        }
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s[((p / 100.0 * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1]
    }
}

/// A view turn for the benchmark, without a tracker: the two-hand
/// rotation's script (35° about the view's up every 4 s, 25° about its
/// right every 2 s, sinusoidal) about the target, from `base` at t = 0.
pub fn scripted_camera(base: &Camera, t: Duration) -> Camera {
    let t = t.as_secs_f64();
    let (yaw, pitch) = (35.0 * (TAU * t / 4.0).sin(), 25.0 * (TAU * t / 2.0).sin());
    let b = base.basis();
    let r = glam::DQuat::from_axis_angle(b.up, f64::to_radians(yaw))
        * glam::DQuat::from_axis_angle(b.right, f64::to_radians(pitch));
    let inv = r.inverse();
    Camera { eye: base.target + inv * (base.eye - base.target), up: inv * b.up, ..*base }
}

/// A lens path for the benchmark: a circle of a third of the volume's
/// radius about its centre in the view plane, once every four seconds.
pub fn scripted_lens(scene: &Scene, base: &Lens, t: Duration) -> Lens {
    let b = scene.camera.basis();
    let r = scene.volume.diagonal() * 0.5 / 3.0;
    let a = t.as_secs_f64() * std::f64::consts::TAU / 4.0;
    Lens { center: scene.volume.center() + (b.right * a.cos() + b.up * a.sin()) * r, ..base.clone() }
}
