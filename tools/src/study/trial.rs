//! The apparatus without its window: the scenes the trials show, one
//! running trial (its view state, the mouse and gesture mappings, the
//! slider, its error and time), and the runner that walks a participant's
//! schedule, logs each finished trial, asks the questionnaire and feeds a
//! simulated participant's input. The window (`window.rs`) and the
//! headless loop (`mod.rs`) both drive it one frame at a time. No GPU code.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use glam::{DMat3, DQuat, DVec3, EulerRot};
use loupe_engine::input::{
    Command, GestureConfig, GestureMapper, GestureView, MouseButton, MouseConfig, MouseEvent, MouseMapper, RightHand,
};
use loupe_engine::kinect::{Pose, TrackingState};
use loupe_engine::kiosk::ViewState;
use loupe_engine::scene::{parse_scene, Camera, IntervalSource, Scene};
use loupe_engine::screen::WindowRect;

use super::file::{Experiment, ExperimentSpec, Interface, Study};
use super::measure::{lens_error, object_rotation, rotation_error, slice_error, target_rotation};
use super::protocol::{self, derive_seed, Layout, Target, Trial};
use super::sim::{Aim, Input};

/// Which scene a trial shows.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum SceneKey {
    Rotation { training: bool },
    Localization { training: bool, site: usize, lens: bool },
}

/// The window's parts: the user's view (left), the panel (right: the target
/// view, the slice, or nothing), the HUD strip (bottom), the slider (MS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Screen {
    pub width: u32,
    pub height: u32,
    pub view: WindowRect,
    pub panel: WindowRect,
    pub hud: WindowRect,
    pub slider: WindowRect,
}

impl Screen {
    pub fn new(width: u32, height: u32) -> Screen {
        let hud_h = loupe_engine::kiosk::hud::bar_height(height);
        let h = height.saturating_sub(hud_h).max(1);
        let half = (width / 2).max(1);
        let slider_w = (width / 40).max(8);
        Screen {
            width,
            height,
            view: WindowRect::new(0, 0, half, h),
            panel: WindowRect::new(half, 0, width - half, h),
            hud: WindowRect::new(0, h, width, height - h),
            slider: WindowRect::new(width - slider_w, 0, slider_w, h),
        }
    }
}

/// The study's scenes, built once each, and Experiment II's layouts.
pub struct Worlds {
    scenes: HashMap<SceneKey, Scene>,
    volumes: PathBuf,
    pub layouts: HashMap<bool, Layout>,
    rotation: Option<ExperimentSpec>,
}

const BUNNY_TF: &str =
    "color = [[0, 0.92, 0.86, 0.74], [255, 0.92, 0.86, 0.74]]\nopacity = [[0, 0], [90, 0], [150, 0.9], [255, 1]]";
const BODY_TF: &str =
    "color = [[0, 0.8, 0.7, 0.6], [255, 0.8, 0.7, 0.6]]\nopacity = [[0, 0], [60, 0], [80, 1], [255, 1]]";
const LENS_TF: &str =
    "{ color = [[0, 1, 0.9, 0.3], [255, 1, 0.9, 0.3]], opacity = [[0, 0], [200, 0], [230, 1], [255, 1]] }";

impl Worlds {
    pub fn new(study: &Study, logs: &Path) -> Worlds {
        let mut layouts = HashMap::new();
        let mut rotation = None;
        for e in &study.experiments {
            match e.experiment {
                Experiment::Localization => {
                    for training in [false, true] {
                        let seed = derive_seed(study.seed, &["layout", if training { "training" } else { "test" }]);
                        layouts.insert(training, protocol::layout(e, seed));
                    }
                }
                Experiment::Rotation => rotation = Some(e.clone()),
            }
        }
        Worlds { scenes: HashMap::new(), volumes: logs.join("volumes"), layouts, rotation }
    }

    pub fn key(trial: &Trial) -> SceneKey {
        match trial.target {
            Target::Rotation { .. } => SceneKey::Rotation { training: trial.training },
            Target::Location { site } => {
                SceneKey::Localization { training: trial.training, site, lens: trial.interface == Interface::Ml }
            }
        }
    }

    pub fn scene(&mut self, key: &SceneKey) -> Result<&Scene> {
        if !self.scenes.contains_key(key) {
            let scene = self.build(key)?;
            self.scenes.insert(key.clone(), scene);
        }
        Ok(&self.scenes[key])
    }

    fn build(&self, key: &SceneKey) -> Result<Scene> {
        let (path, tf, region) = match key {
            SceneKey::Rotation { training } => {
                let e = self.rotation.as_ref().context("no [rotation] experiment")?;
                let p = if *training { &e.training_dataset } else { &e.dataset };
                (p.clone().context("no dataset")?, BUNNY_TF, String::new())
            }
            SceneKey::Localization { training, site, lens } => {
                let l = &self.layouts[training];
                let name = format!("{}-site{site}-{}.nrrd", if *training { "training" } else { "test" }, l.side);
                let path = self.volumes.join(name);
                if !path.exists() {
                    std::fs::create_dir_all(&self.volumes)?;
                    loupe_engine::volume::save(&protocol::localization_volume(l, *site), &path, true)
                        .with_context(|| format!("writing {}", path.display()))?;
                }
                let c = l.side as f64 * 0.5;
                // A cylinder along the view, longer than the volume is deep: it cuts through
                // the shell in front, as the dissertation's lens did (figure 3.12).
                let region = if *lens {
                    let (r, h) = (l.side as f64 * 0.16, l.side as f64 * 1.8);
                    format!(
                        "[[region]]\nname = \"lens\"\nlens = {{ shape = \"cylinder\", radius = {r}, height = {h}, center = [{c}, {c}, {c}] }}\ntransfer = {LENS_TF}\nshading = true\n"
                    )
                } else {
                    String::new()
                };
                (path, BODY_TF, region)
            }
        };
        let text = format!(
            "[image]\nwidth = 256\nheight = 256\n\n[dataset]\npath = {:?}\n\n[transfer]\n{tf}\n\n[quality]\nstep = 0.75\nshading = true\n\n{region}",
            path.display().to_string()
        );
        let mut scene = parse_scene(&text, Path::new(""), &path.display().to_string())
            .with_context(|| format!("the study scene of {}", path.display()))?;
        // Looking along -z with y up: the view's right and up are the volume's x and y.
        let d = scene.volume.diagonal();
        scene.camera = Camera::looking_at(scene.volume.center(), DVec3::NEG_Z, DVec3::Y, d * 1.9, 30.0);
        Ok(scene)
    }
}

/// One running trial.
pub struct Task {
    pub trial: Trial,
    pub key: SceneKey,
    pub base: Camera,
    pub view: ViewState,
    pub started: f64,
    gestures: GestureMapper,
    mouse: MouseMapper,
    slider_held: bool,
    mouse_over_slider: bool,
    seq: u64,
    advance: bool,
    /// Experiment II: the target's centre (mm), the slice's z range (voxels), the volume.
    target_mm: DVec3,
    depth: f64,
    center: DVec3,
    radius: f64,
    visible: f64,
}

impl Task {
    /// The hands as the trial's gesture mapping last saw them (the markers).
    pub fn hand_pose(&self) -> loupe_engine::input::HandPose {
        self.gestures.hands()
    }

    pub fn new(trial: Trial, worlds: &mut Worlds, screen: &Screen, now: f64) -> Result<Task> {
        let key = Worlds::key(&trial);
        let scene = worlds.scene(&key)?;
        let lens = scene.regions.iter().find_map(|r| match &r.source {
            IntervalSource::Lens(l) => Some(l.clone()),
            IntervalSource::Hull { .. } => None,
        });
        let camera = scene.camera;
        let (center, radius) = (scene.volume.center(), scene.volume.diagonal() * 0.5);
        let depth = scene.volume.dims[2] as f64 - 1.0;
        let right_hand = if trial.interface == Interface::Ks { RightHand::Slice } else { RightHand::Lens };
        let mut target_mm = center;
        let mut visible = 0.0;
        if let Target::Location { site } = trial.target {
            let l = &worlds.layouts[&trial.training];
            target_mm = l.sites[site];
            visible = (l.target_radius.powi(2) - l.distractor_radius.powi(2)).sqrt();
        }
        let mut view = ViewState::new(camera, lens);
        view.slice = 0.5;
        Ok(Task {
            trial,
            key,
            base: camera,
            view,
            started: now,
            gestures: GestureMapper::new(GestureConfig { right_hand, ..GestureConfig::default() }),
            mouse: MouseMapper::new(MouseConfig::default(), screen.view.width, screen.view.height),
            slider_held: false,
            mouse_over_slider: false,
            seq: 0,
            advance: false,
            target_mm,
            depth,
            center,
            radius,
            visible,
        })
    }

    /// Applies one input; returns whether the picture changed.
    pub fn handle(&mut self, input: Input, now: f64, screen: &Screen) -> bool {
        let cmds: Vec<Command> = match input {
            Input::Advance => {
                self.advance = true;
                return false;
            }
            Input::Body(body) => {
                self.seq += 1;
                let pose = Pose {
                    seq: self.seq,
                    timestamp_us: (now * 1e6) as u64,
                    arrived: std::time::Instant::now(),
                    state: TrackingState::Tracking,
                    body: Some(body),
                };
                let gv = GestureView { camera: self.view.camera, target: self.center, radius_mm: self.radius };
                if !self.trial.interface.gestures() {
                    return false;
                }
                self.gestures.update(&pose, &gv)
            }
            Input::Mouse(e) if self.trial.interface == Interface::Ms => return self.slider(e, screen),
            Input::Mouse(e) if self.trial.interface == Interface::Tmr => self.mouse.handle(e, &self.view.camera),
            Input::Mouse(_) => return false,
        };
        let mut moved = false;
        for c in &cmds {
            match c {
                // In the study the edit switch (the left hand raised) is the advance gesture.
                Command::SetEditing(_) => self.advance = true,
                Command::Rotate { .. } | Command::RotateBegin | Command::RotateEnd
                    if self.trial.experiment != Experiment::Rotation => {}
                Command::MoveLens { .. } if self.trial.interface != Interface::Ml => {}
                Command::SetSlice(_) if self.trial.interface != Interface::Ks => {}
                c => moved |= self.view.apply(c),
            }
        }
        moved
    }

    /// The mouse slider (MS): pressed on the slider strip, the slice follows the cursor's height.
    fn slider(&mut self, e: MouseEvent, s: &Screen) -> bool {
        let r = s.slider;
        match e {
            MouseEvent::Button { button: MouseButton::Left, pressed } => {
                self.slider_held = pressed && self.mouse_over_slider;
                false
            }
            MouseEvent::Moved { x, y, .. } => {
                self.mouse_over_slider = r.contains(x, y);
                if self.slider_held {
                    let v = 1.0 - (y - r.y as f64) / r.height.max(1) as f64;
                    self.view.apply(&Command::SetSlice(v))
                } else {
                    false
                }
            }
            MouseEvent::Scrolled { .. } | MouseEvent::Button { button: MouseButton::Right, .. } => false,
        }
    }

    pub fn advanced(&self) -> bool {
        self.advance
    }

    /// The slice's z index.
    pub fn slice_index(&self) -> f64 {
        self.view.slice * self.depth
    }

    /// The error as the dissertation defines it, and its unit.
    pub fn error(&self, screen: &Screen) -> (f64, &'static str) {
        match (self.trial.target, self.trial.interface) {
            (Target::Rotation { x_deg, y_deg }, _) => {
                let user = object_rotation(&self.base, &self.view.camera);
                (rotation_error(target_rotation(x_deg, y_deg), user), "quaternion")
            }
            (Target::Location { .. }, Interface::Ml) => {
                let lens = self.view.lens.as_ref().map_or(self.center, |l| l.center);
                let v = screen.view;
                (lens_error(&self.view.camera, lens, self.target_mm, v.width, v.height), "px")
            }
            (Target::Location { .. }, _) => (slice_error(self.slice_index(), self.target_mm.z), "voxel"),
        }
    }

    /// What a participant sees, in the device's terms (for the simulated participants).
    pub fn aim(&self) -> Aim {
        match self.trial.target {
            Target::Rotation { x_deg, y_deg } => {
                let user = object_rotation(&self.base, &self.view.camera);
                let rest = target_rotation(x_deg, y_deg) * user.inverse();
                let b = self.view.camera.basis();
                let m = DMat3::from_cols(b.right, b.up, -b.forward);
                let in_view = DQuat::from_mat3(&(m.transpose() * DMat3::from_quat(rest) * m));
                let (up, right, _) = in_view.to_euler(EulerRot::YXZ);
                Aim::Rotate { up_deg: up.to_degrees(), right_deg: right.to_degrees() }
            }
            Target::Location { .. } if self.trial.interface == Interface::Ml => {
                let b = self.view.camera.basis();
                let lens = self.view.lens.as_ref().map_or(self.center, |l| l.center);
                let n = |p: DVec3| {
                    ((p - self.center).dot(b.right) / self.radius, (p - self.center).dot(b.up) / self.radius)
                };
                Aim::Lens { now: n(lens), goal: n(self.target_mm), visible: self.visible / self.radius * 2.0 }
            }
            Target::Location { .. } => Aim::Slice {
                now: self.view.slice,
                goal: self.target_mm.z / self.depth,
                visible: self.visible / self.depth,
            },
        }
    }
}

/// A mouse position mapped into the view's pixels (the mouse mapping works in the view).
pub fn to_view(e: MouseEvent, s: &Screen) -> MouseEvent {
    match e {
        MouseEvent::Moved { x, y, pick } if s.view.contains(x, y) => {
            MouseEvent::Moved { x: x - s.view.x as f64, y: y - s.view.y as f64, pick }
        }
        other => other,
    }
}

/// What the runner is doing.
pub enum Stage {
    Trial(Box<Task>),
    /// Asking question `n`; the answer highlighted.
    Question {
        n: usize,
        chosen: usize,
        held_since: Option<f64>,
    },
    Done,
}
