//! Simulated participants, for tests and pilots: scripted mouse events and
//! tracked-body poses that go through the same mappings as a person's
//! (`MouseMapper`, `GestureMapper`). Each trial: a reaction time, then
//! strokes towards what the participant sees (an aimed movement with
//! multiplicative motor noise, minimum-jerk, its duration by Fitts' law),
//! a check, more strokes while the error is above the participant's
//! tolerance, then the advance (space bar, or the left hand raised). For
//! Experiment II a sweep comes first, until the target shows. `care`
//! trades speed for accuracy: a careful participant has a smaller
//! tolerance and longer strokes. Every trial's generator is seeded from the
//! participant's seed and the trial's index, so a resumed study replays
//! the same trials. No GPU code.

use glam::DVec3;
use loupe_engine::input::{InteractionSpace, MouseButton, MouseEvent};
use loupe_engine::kinect::{Body, Hand};
use loupe_engine::rng::SplitMix64;

use super::file::{Interface, SimSpec};
use super::protocol::derive_seed;

/// What the participant acts on, in the device's own terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Aim {
    /// The grab-relative rotation (degrees about the view's up and right) that would match the target.
    Rotate { up_deg: f64, right_deg: f64 },
    /// Slice position now and where the target's centre is (0..1), and
    /// within how far of it the target shows as the largest disc.
    Slice { now: f64, goal: f64, visible: f64 },
    /// Magic Lens: the hand's interaction coordinates (x, y) now, those
    /// that would centre the lens on the target, and the distance within
    /// which the target shows in the lens.
    Lens { now: (f64, f64), goal: (f64, f64), visible: f64 },
}

/// One input event for the apparatus.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input {
    Mouse(MouseEvent),
    Body(Body),
    /// The advance key.
    Advance,
}

/// Where the simulated person stands (camera mm) and how wide they are.
const TORSO: DVec3 = DVec3::new(0.0, 0.0, 2000.0);
const WIDTH_MM: f64 = 400.0;

/// A hand at interaction coordinates `n` (inverse of `InteractionSpace::normalize`).
fn hand_at(n: DVec3) -> DVec3 {
    let s = InteractionSpace::default();
    let origin = TORSO + DVec3::new(0.0, s.up_mm, -s.forward_mm);
    origin + DVec3::new(-n.x, n.y, -n.z) * WIDTH_MM
}

fn body(left: DVec3, right: DVec3) -> Body {
    let conf = |p| Some(Hand { position: hand_at(p), confidence: 1.0 });
    Body {
        torso: TORSO,
        left_shoulder: TORSO + DVec3::new(WIDTH_MM * 0.5, 250.0, 0.0),
        right_shoulder: TORSO + DVec3::new(-WIDTH_MM * 0.5, 250.0, 0.0),
        shoulder_width_mm: WIDTH_MM,
        torso_confidence: 1.0,
        left: conf(left),
        right: conf(right),
    }
}

/// Hands at rest, by the body behind the interaction box.
const REST_L: DVec3 = DVec3::new(-0.5, -0.6, -1.6);
const REST_R: DVec3 = DVec3::new(0.5, -0.6, -1.6);

fn min_jerk(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// A movement from `from` to `to` (device units) starting at `t0`, lasting `dur`.
#[derive(Clone, Copy, Debug)]
struct Stroke {
    t0: f64,
    dur: f64,
    from: (f64, f64),
    to: (f64, f64),
}

impl Stroke {
    fn at(&self, t: f64) -> (f64, f64) {
        let s = min_jerk((t - self.t0) / self.dur);
        (self.from.0 + (self.to.0 - self.from.0) * s, self.from.1 + (self.to.1 - self.from.1) * s)
    }
}

#[derive(Clone, Copy, Debug)]
enum Phase {
    /// Reacting until this time.
    Wait(f64),
    /// Moving (and, for a sweep, looking).
    Move { stroke: Stroke, sweep: bool },
    /// Letting go (mouse up, hands out) until this time.
    Release(f64),
    /// Advance sent.
    Done,
}

/// One simulated participant in one trial.
pub struct Participant {
    spec: SimSpec,
    interface: Interface,
    rng: SplitMix64,
    phase: Phase,
    strokes: u32,
    /// Experiment II: whether the target has been seen.
    found: bool,
    sweep_leg: u32,
    /// The view's centre for mouse strokes, and its height.
    view: (f64, f64, f64),
    /// The slider's x and its top and bottom y (MS).
    slider: (f64, f64, f64),
    /// Rotation strokes drag this far per degree (TMR).
    px_per_deg: f64,
    /// The hands' last interaction coordinates.
    left: DVec3,
    right: DVec3,
    raise_until: Option<f64>,
}

impl Participant {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        spec: SimSpec,
        seed: u64,
        trial: u32,
        interface: Interface,
        now: f64,
        view: (f64, f64, f64),
        slider: (f64, f64, f64),
        px_per_deg: f64,
    ) -> Participant {
        let mut rng = SplitMix64::new(derive_seed(seed, &["trial", &trial.to_string()]));
        let reaction = reaction(&spec, &mut rng);
        Participant {
            spec,
            interface,
            rng,
            phase: Phase::Wait(now + reaction),
            strokes: 0,
            found: false,
            sweep_leg: 0,
            view,
            slider,
            px_per_deg,
            left: REST_L,
            right: REST_R,
            raise_until: None,
        }
    }

    /// Tolerance in device units (degrees, slice fraction, hand coordinates).
    fn tolerance(&self) -> f64 {
        let scale = 1.6 - self.spec.care;
        match self.interface {
            Interface::K2hr | Interface::Tmr => 3.0 * scale,
            Interface::Ms | Interface::Ks => 0.012 * scale,
            Interface::Ml => 0.03 * scale,
        }
    }

    /// The inputs of this frame at time `now`, given what the participant sees.
    pub fn step(&mut self, now: f64, aim: Aim) -> Vec<Input> {
        let mut out = Vec::new();
        match self.phase {
            Phase::Done => {}
            Phase::Wait(until) if now < until => {}
            Phase::Wait(_) => self.plan(now, aim, &mut out),
            Phase::Move { stroke, sweep } => {
                let p = stroke.at(now);
                self.emit(p, true, &mut out);
                let seen = match aim {
                    Aim::Slice { now: s, goal, visible } => (s - goal).abs() < visible,
                    Aim::Lens { now: n, goal, visible } => {
                        ((n.0 - goal.0).powi(2) + (n.1 - goal.1).powi(2)).sqrt() < visible
                    }
                    Aim::Rotate { .. } => false,
                };
                if sweep && seen {
                    // Seen: stop here after a reaction, then aim.
                    self.found = true;
                    self.phase = Phase::Release(now + reaction(&self.spec, &mut self.rng) * 0.5);
                } else if now >= stroke.t0 + stroke.dur + 0.15 {
                    self.phase = Phase::Release(now + 0.1);
                }
            }
            Phase::Release(until) => {
                self.release(&mut out);
                if now >= until {
                    self.phase = Phase::Wait(now + reaction(&self.spec, &mut self.rng) * 0.6);
                }
            }
        }
        if let Some(t) = self.raise_until {
            // The left hand raised above the shoulder: the gestures' advance.
            let up = if now < t { DVec3::new(-0.6, 1.4, -1.6) } else { REST_L };
            out.push(Input::Body(body(up, self.right)));
        }
        out
    }

    fn noisy(&mut self, from: f64, to: f64) -> f64 {
        from + (to - from) * (1.0 + self.spec.noise * self.rng.gaussian()) + self.spec.noise * 0.1 * self.rng.gaussian()
    }

    /// Fitts' law: a + b·log2(1 + D/W), in seconds.
    fn duration(&self, distance: f64) -> f64 {
        let w = self.tolerance().max(1e-6);
        (0.25 + 0.18 * (1.0 + distance / w).log2()) * (0.6 + 0.8 * self.spec.care)
    }

    fn plan(&mut self, now: f64, aim: Aim, out: &mut Vec<Input>) {
        let (from, to, dist, sweep) = match aim {
            Aim::Rotate { up_deg, right_deg } => {
                let d = up_deg.hypot(right_deg);
                ((0.0, 0.0), (self.noisy(0.0, up_deg), self.noisy(0.0, right_deg)), d, false)
            }
            Aim::Slice { now: s, goal, .. } if self.found => {
                ((s, 0.0), (self.noisy(s, goal), 0.0), (goal - s).abs(), false)
            }
            Aim::Slice { now: s, .. } => {
                // Sweep to the far end from wherever the slice is, then back.
                let end = if self.sweep_leg.is_multiple_of(2) == (s < 0.5) { 1.0 } else { 0.0 };
                self.sweep_leg += 1;
                ((s, 0.0), (end, 0.0), (end - s).abs() * 0.3, true)
            }
            Aim::Lens { now: n, goal, .. } if self.found => {
                let to = (self.noisy(n.0, goal.0), self.noisy(n.1, goal.1));
                (n, to, (goal.0 - n.0).hypot(goal.1 - n.1), false)
            }
            Aim::Lens { now: n, .. } => {
                // A serpentine over the volume: three rows, left to right and back.
                let row = [0.4, 0.0, -0.4][(self.sweep_leg / 2 % 3) as usize];
                let x = if self.sweep_leg.is_multiple_of(2) { 0.6 } else { -0.6 };
                self.sweep_leg += 1;
                (n, (x, row), 0.5, true)
            }
        };
        let done = match aim {
            Aim::Rotate { .. } => dist < self.tolerance(),
            _ => self.found && dist < self.tolerance(),
        };
        if done || self.strokes >= 8 || self.sweep_leg > 12 {
            out.push(Input::Advance);
            if self.interface.gestures() {
                self.raise_until = Some(now + 0.4);
            }
            self.phase = Phase::Done;
            return;
        }
        self.strokes += u32::from(!sweep);
        let dur = if sweep { 1.2 + 0.8 * self.spec.care } else { self.duration(dist) };
        let stroke = Stroke { t0: now, dur, from, to };
        self.begin(from, out);
        self.phase = Phase::Move { stroke, sweep };
    }

    /// The stroke's first events: press the button, or bring the hands in.
    fn begin(&mut self, from: (f64, f64), out: &mut Vec<Input>) {
        match self.interface {
            Interface::Tmr => {
                let (cx, cy, _) = self.view;
                out.push(Input::Mouse(MouseEvent::Moved { x: cx, y: cy, pick: None }));
                out.push(Input::Mouse(MouseEvent::Button { button: MouseButton::Left, pressed: true }));
            }
            Interface::Ms => {
                let (x, top, bottom) = self.slider;
                let y = bottom - from.0 * (bottom - top);
                out.push(Input::Mouse(MouseEvent::Moved { x, y, pick: None }));
                out.push(Input::Mouse(MouseEvent::Button { button: MouseButton::Left, pressed: true }));
            }
            _ => self.emit(from, true, out),
        }
    }

    /// The device at stroke value `p`.
    fn emit(&mut self, p: (f64, f64), held: bool, out: &mut Vec<Input>) {
        let tremor = self.spec.noise * 0.01;
        let mut jitter = || tremor * self.rng.gaussian();
        match self.interface {
            Interface::Tmr => {
                let (cx, cy, _) = self.view;
                let k = self.px_per_deg;
                out.push(Input::Mouse(MouseEvent::Moved { x: cx + p.0 * k, y: cy + p.1 * k, pick: None }));
            }
            Interface::Ms => {
                let (x, top, bottom) = self.slider;
                out.push(Input::Mouse(MouseEvent::Moved { x, y: bottom - p.0 * (bottom - top), pick: None }));
            }
            Interface::K2hr => {
                let (yaw, pitch) = (p.0.to_radians(), p.1.to_radians());
                let d = DVec3::new(pitch.cos() * yaw.cos(), pitch.sin(), pitch.cos() * yaw.sin()) * 0.5;
                let c = DVec3::new(jitter(), jitter(), 0.2 + jitter());
                (self.left, self.right) = (c - d, c + d);
                let _ = held;
                out.push(Input::Body(body(self.left, self.right)));
            }
            Interface::Ks => {
                // The slice is 0.5 + height / (1.5 shoulder widths) above the torso.
                let h = (p.0 - 0.5) * 1.5 * WIDTH_MM;
                let s = InteractionSpace::default();
                self.right = DVec3::new(0.5 + jitter(), (h - s.up_mm) / WIDTH_MM + jitter(), 0.2);
                out.push(Input::Body(body(REST_L, self.right)));
            }
            Interface::Ml => {
                self.right = DVec3::new(p.0 + jitter(), p.1 + jitter(), 0.0);
                out.push(Input::Body(body(REST_L, self.right)));
            }
        }
    }

    /// Let go: the button up, or the hands out of the box (straight back, so nothing turns).
    fn release(&mut self, out: &mut Vec<Input>) {
        match self.interface {
            Interface::Tmr | Interface::Ms => {
                out.push(Input::Mouse(MouseEvent::Button { button: MouseButton::Left, pressed: false }))
            }
            Interface::K2hr => {
                let back = DVec3::new(0.0, 0.0, -1.8);
                out.push(Input::Body(body(self.left + back, self.right + back)));
            }
            // The slice and the lens stay where the right hand left them.
            Interface::Ks | Interface::Ml => out.push(Input::Body(body(REST_L, self.right))),
        }
    }

    /// The questionnaire: an answer from 0 to `n - 1`, its input, for a question.
    pub fn answer(seed: u64, question: usize, n: usize) -> usize {
        let mut rng = SplitMix64::new(derive_seed(seed, &["question", &question.to_string()]));
        // Leaning to the easy end, as the dissertation's answers did.
        ((rng.uniform().powf(1.6)) * n as f64).floor().min(n as f64 - 1.0) as usize
    }
}

fn reaction(spec: &SimSpec, rng: &mut SplitMix64) -> f64 {
    // Log-normal around the mean, σ 0.25.
    (spec.reaction_s.ln() + 0.25 * rng.gaussian()).exp().clamp(0.1, 3.0)
}
