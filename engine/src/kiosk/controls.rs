//! The kiosk's controls, apart from the window and the GPU: which key chord
//! and which hand pose fires each action (undo, redo, the lens region's
//! next transfer-function preset, a larger or smaller lens, the next saved
//! state of the procedure), the state those actions step through, the
//! dead man's switch that lets the brush edit only while the left hand is
//! raised, and the short message the heads-up line shows when one fires.
//! Plain state: the caller feeds key presses, hand positions and whether
//! the brush is on, and does on the GPU what it is told.

use glam::DVec3;

use super::chord::{Chord, Modifiers};
pub use crate::input::HandPose;
use crate::scene::TransferFunction;

/// What a control does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Action {
    Undo,
    Redo,
    NextPreset,
    GrowLens,
    ShrinkLens,
    NextState,
}

impl Action {
    pub const ALL: [Action; 6] =
        [Action::Undo, Action::Redo, Action::NextPreset, Action::GrowLens, Action::ShrinkLens, Action::NextState];

    /// The key in the scene's `[kiosk.chords]` and `[kiosk.gestures]` tables.
    pub fn key(self) -> &'static str {
        match self {
            Action::Undo => "undo",
            Action::Redo => "redo",
            Action::NextPreset => "next_preset",
            Action::GrowLens => "grow_lens",
            Action::ShrinkLens => "shrink_lens",
            Action::NextState => "next_state",
        }
    }

    pub fn default_chord(self) -> &'static str {
        match self {
            Action::Undo => "ctrl+z",
            Action::Redo => "ctrl+y",
            Action::NextPreset => "ctrl+p",
            Action::GrowLens => "ctrl+pageup",
            Action::ShrinkLens => "ctrl+pagedown",
            Action::NextState => "ctrl+n",
        }
    }

    pub fn default_trigger(self) -> Trigger {
        use Side::*;
        use Zone::*;
        let t = |side, zone| Trigger { side, zone };
        match self {
            Action::Undo => t(Left, Out),
            Action::Redo => t(Left, OutLow),
            Action::NextPreset => t(Left, Forward),
            Action::GrowLens => t(Right, Out),
            Action::ShrinkLens => t(Right, OutLow),
            Action::NextState => t(Right, Forward),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    Left,
    Right,
}

/// Where a hand is held, outside the interaction box (so holding it there
/// neither moves the lens nor starts a two-hand rotation), in the
/// interaction space's shoulder widths: x to the person's right, y up, z
/// towards the screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Zone {
    /// Out to the hand's own side at about shoulder height.
    Out,
    /// Out to its side and low.
    OutLow,
    /// Pushed towards the screen past the box's front.
    Forward,
}

/// A hand held in a zone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Trigger {
    pub side: Side,
    pub zone: Zone,
}

/// The trigger names the scene's `[kiosk.gestures]` table takes.
pub const TRIGGER_NAMES: [&str; 6] =
    ["left-out", "left-out-low", "left-forward", "right-out", "right-out-low", "right-forward"];

/// How far beyond the box's side (|x|) and front (z) a zone starts, and
/// how far back a hand must come before the same trigger fires again.
const ZONE_SIDE: f64 = 1.35;
const ZONE_FRONT: f64 = 0.95;
const ZONE_RELEASE: f64 = 0.15;

impl Trigger {
    /// Parses `left-out`, `right-forward`...; `none` is no trigger.
    pub fn parse(text: &str) -> Result<Option<Trigger>, String> {
        if text == "none" {
            return Ok(None);
        }
        let (side, zone) = match text.split_once('-') {
            Some(("left", z)) => (Side::Left, z),
            Some(("right", z)) => (Side::Right, z),
            _ => (Side::Left, ""),
        };
        let zone = match zone {
            "out" => Zone::Out,
            "out-low" => Zone::OutLow,
            "forward" => Zone::Forward,
            _ => return Err(format!("one of {}, or none", TRIGGER_NAMES.join(", "))),
        };
        Ok(Some(Trigger { side, zone }))
    }

    pub fn name(self) -> String {
        let side = if self.side == Side::Left { "left" } else { "right" };
        let zone = match self.zone {
            Zone::Out => "out",
            Zone::OutLow => "out-low",
            Zone::Forward => "forward",
        };
        format!("{side}-{zone}")
    }

    /// Whether a hand at `n` (interaction coordinates) is in the zone;
    /// `release` widens nothing and shrinks the zone's thresholds, so a
    /// hand on the edge does not fire twice.
    fn holds(self, n: DVec3, release: f64) -> bool {
        // Out to the hand's own side: the person's left is -x.
        let outward = if self.side == Side::Left { -n.x } else { n.x };
        match self.zone {
            Zone::Out => outward > ZONE_SIDE - release && (-0.4..0.6).contains(&n.y),
            Zone::OutLow => outward > ZONE_SIDE - release && n.y <= -0.4 && n.y > -1.4,
            Zone::Forward => n.z > ZONE_FRONT - release && n.x.abs() < 1.2,
        }
    }
}

/// A transfer function the lens region can show, by the name the HUD gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedPreset {
    pub name: String,
    pub tf: TransferFunction,
}

/// What the scene's `[kiosk]` table says about the controls (`None` and
/// empty lists: the defaults).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControlsSpec {
    /// Chords that replace an action's default.
    pub chords: Vec<(Action, Chord)>,
    /// Triggers that replace an action's default (`None`: no gesture).
    pub gestures: Vec<(Action, Option<Trigger>)>,
    /// The lens region's presets, after its own transfer function.
    pub presets: Vec<NamedPreset>,
    /// The procedure's stages, each a saved state.
    pub states: Vec<String>,
    /// Each grow multiplies the lens's size by this, each shrink divides.
    pub lens_step: Option<f64>,
    /// The undo log's memory budget, MiB.
    pub undo_budget_mb: Option<f64>,
}

/// The lens is kept between these multiples of its size in the scene.
pub const LENS_SCALE_RANGE: (f64, f64) = (0.25, 4.0);
pub const DEFAULT_LENS_STEP: f64 = 1.15;
pub const DEFAULT_UNDO_BUDGET_MB: f64 = 64.0;
/// A trigger fires after the hand has been held still in its zone this
/// long: a hand passing through (raising the left hand sweeps through the
/// zones at its side) fires nothing.
pub const DWELL_S: f64 = 0.4;
/// Still: within this many shoulder widths of where the hold began.
pub const STILL: f64 = 0.12;
/// How long the HUD shows what fired.
pub const MESSAGE_S: f64 = 3.0;

/// What the caller does for an action that fired.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    Undo,
    Redo,
    /// Show preset `index` of [`Controls::preset_names`] in the lens region
    /// (0: the region's own transfer function).
    Preset(usize),
    /// The lens at this multiple of its size in the scene.
    LensScale(f64),
    /// Save the editing state into stage `from`, then load stage `to`.
    SwitchState {
        from: usize,
        to: usize,
    },
    /// Nothing can happen; the HUD says why.
    Nothing(String),
}

/// The brush's stroke boundaries, for the undo log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrokeEdge {
    Begin,
    End,
}

#[derive(Clone, Debug)]
struct Binding {
    action: Action,
    chord: Chord,
    trigger: Option<Trigger>,
    /// Since when the hand has been held still in the zone (s), where, and
    /// whether it fired there.
    held_since: Option<f64>,
    anchor: DVec3,
    fired: bool,
}

/// The controls' state.
#[derive(Clone, Debug)]
pub struct Controls {
    bindings: Vec<Binding>,
    preset_names: Vec<String>,
    preset: usize,
    states: Vec<String>,
    state: usize,
    lens_step: f64,
    lens_scale: f64,
    /// The brush is held off after an undo or redo until the hand is lowered.
    suspended: bool,
    stroke_open: bool,
    message: Option<(String, f64)>,
}

impl Controls {
    /// `own_tf_name` names the lens region's own transfer function, the
    /// first of the presets cycled through.
    pub fn new(spec: &ControlsSpec, own_tf_name: &str) -> Result<Controls, String> {
        let mut bindings = Vec::new();
        for action in Action::ALL {
            let chord = match spec.chords.iter().find(|c| c.0 == action) {
                Some((_, c)) => c.clone(),
                None => Chord::parse(action.default_chord())?,
            };
            let trigger = match spec.gestures.iter().find(|g| g.0 == action) {
                Some((_, t)) => *t,
                None => Some(action.default_trigger()),
            };
            bindings.push(Binding { action, chord, trigger, held_since: None, anchor: DVec3::ZERO, fired: false });
        }
        for (i, a) in bindings.iter().enumerate() {
            for b in &bindings[i + 1..] {
                if a.chord == b.chord {
                    return Err(format!(
                        "kiosk.chords: {} and {} are both {}; expected a chord per action",
                        a.action.key(),
                        b.action.key(),
                        a.chord
                    ));
                }
                if a.trigger.is_some() && a.trigger == b.trigger {
                    return Err(format!(
                        "kiosk.gestures: {} and {} are both {}; expected a gesture per action",
                        a.action.key(),
                        b.action.key(),
                        a.trigger.map(|t| t.name()).unwrap_or_default()
                    ));
                }
            }
        }
        let mut preset_names = vec![own_tf_name.to_string()];
        preset_names.extend(spec.presets.iter().map(|p| p.name.clone()));
        let lens_step = spec.lens_step.unwrap_or(DEFAULT_LENS_STEP);
        if !(lens_step.is_finite() && lens_step > 1.0) {
            return Err(format!("kiosk.lens_step: expected a number above 1, found {lens_step}"));
        }
        Ok(Controls {
            bindings,
            preset_names,
            preset: 0,
            states: spec.states.clone(),
            state: 0,
            lens_step,
            lens_scale: 1.0,
            suspended: false,
            stroke_open: false,
            message: None,
        })
    }

    /// The chords in use, for the log.
    pub fn chords(&self) -> Vec<(Action, &Chord)> {
        self.bindings.iter().map(|b| (b.action, &b.chord)).collect()
    }

    /// Whether a chord is taken by a control (the exit and save chords must not be).
    pub fn uses_chord(&self, chord: &Chord) -> Option<Action> {
        self.bindings.iter().find(|b| &b.chord == chord).map(|b| b.action)
    }

    pub fn preset_names(&self) -> &[String] {
        &self.preset_names
    }

    pub fn preset(&self) -> usize {
        self.preset
    }

    pub fn lens_scale(&self) -> f64 {
        self.lens_scale
    }

    /// The current stage's name, if the scene lists stages.
    pub fn state_name(&self) -> Option<&str> {
        self.states.get(self.state).map(String::as_str)
    }

    pub fn states(&self) -> &[String] {
        &self.states
    }

    /// The action a key press fires, if any.
    pub fn on_key(&self, key: &str, modifiers: Modifiers) -> Option<Action> {
        self.bindings.iter().find(|b| b.chord.matches(key, modifiers)).map(|b| b.action)
    }

    /// The actions the hands fire at `t` seconds: each once its hand has
    /// stayed still `DWELL_S` in its zone, and again only after it left it.
    pub fn on_hands(&mut self, hands: &HandPose, t: f64) -> Vec<Action> {
        let mut out = Vec::new();
        for b in &mut self.bindings {
            let Some(trigger) = b.trigger else { continue };
            let hand = if trigger.side == Side::Left { hands.left } else { hands.right };
            let release = if b.held_since.is_some() { ZONE_RELEASE } else { 0.0 };
            match hand.filter(|n| trigger.holds(*n, release)) {
                Some(n) => {
                    if b.held_since.is_none() || (n - b.anchor).length() > STILL {
                        (b.held_since, b.anchor) = (Some(t), n);
                    }
                    let since = b.held_since.unwrap_or(t);
                    if !b.fired && t - since >= DWELL_S {
                        b.fired = true;
                        out.push(b.action);
                    }
                }
                None => {
                    b.held_since = None;
                    b.fired = false;
                }
            }
        }
        out
    }

    /// Steps the state an action changes and says what the caller must do.
    pub fn apply(&mut self, action: Action) -> Effect {
        match action {
            Action::Undo | Action::Redo => {
                // The hand may still be raised: the brush must not redo at
                // once what was just undone.
                self.suspended = true;
                if action == Action::Undo {
                    Effect::Undo
                } else {
                    Effect::Redo
                }
            }
            Action::NextPreset => {
                if self.preset_names.len() < 2 {
                    return Effect::Nothing("no presets (kiosk.lens_presets)".into());
                }
                self.preset = (self.preset + 1) % self.preset_names.len();
                Effect::Preset(self.preset)
            }
            Action::GrowLens | Action::ShrinkLens => {
                let k = if action == Action::GrowLens { self.lens_step } else { 1.0 / self.lens_step };
                let (lo, hi) = LENS_SCALE_RANGE;
                let next = (self.lens_scale * k).clamp(lo, hi);
                if (next - self.lens_scale).abs() < 1e-12 {
                    return Effect::Nothing(format!("lens at its limit (x{:.2})", self.lens_scale));
                }
                self.lens_scale = next;
                Effect::LensScale(next)
            }
            Action::NextState => {
                if self.states.len() < 2 {
                    return Effect::Nothing("no stages (kiosk.states)".into());
                }
                let from = self.state;
                self.state = (self.state + 1) % self.states.len();
                Effect::SwitchState { from, to: self.state }
            }
        }
    }

    /// The dead man's switch: whether the brush edits this frame, given
    /// whether editing is on (the left hand raised, the mouse's edit
    /// button held). Lowering the hand ends a suspension.
    pub fn brush_on(&mut self, editing: bool) -> bool {
        if !editing {
            self.suspended = false;
        }
        editing && !self.suspended
    }

    /// Where a stroke begins or ends, given whether the brush is on this
    /// frame: a stroke is one raise of the hand.
    pub fn stroke(&mut self, brush_on: bool) -> Option<StrokeEdge> {
        match (self.stroke_open, brush_on) {
            (false, true) => {
                self.stroke_open = true;
                Some(StrokeEdge::Begin)
            }
            (true, false) => {
                self.stroke_open = false;
                Some(StrokeEdge::End)
            }
            _ => None,
        }
    }

    /// Shows `text` on the heads-up line from `now` (s) for `MESSAGE_S`.
    pub fn say(&mut self, text: impl Into<String>, now: f64) {
        self.message = Some((text.into(), now + MESSAGE_S));
    }

    /// The message on the heads-up line at `now`, if any.
    pub fn message(&self, now: f64) -> Option<&str> {
        self.message.as_ref().filter(|m| now < m.1).map(|m| m.0.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controls(spec: &ControlsSpec) -> Controls {
        Controls::new(spec, "scene").unwrap()
    }

    fn tf() -> TransferFunction {
        TransferFunction::ramp(0.0, 1.0)
    }

    #[test]
    fn default_chords_fire_their_actions_and_the_scene_can_replace_them() {
        let c = controls(&ControlsSpec::default());
        let ctrl = Modifiers { ctrl: true, ..Default::default() };
        assert_eq!(c.on_key("z", ctrl), Some(Action::Undo));
        assert_eq!(c.on_key("y", ctrl), Some(Action::Redo));
        assert_eq!(c.on_key("pageup", ctrl), Some(Action::GrowLens));
        assert_eq!(c.on_key("z", Modifiers::default()), None);
        let spec =
            ControlsSpec { chords: vec![(Action::Undo, Chord::parse("ctrl+alt+u").unwrap())], ..Default::default() };
        let c = controls(&spec);
        assert_eq!(c.on_key("z", ctrl), None);
        assert_eq!(c.on_key("u", Modifiers { alt: true, ..ctrl }), Some(Action::Undo));
        let clash =
            ControlsSpec { chords: vec![(Action::Undo, Chord::parse("ctrl+y").unwrap())], ..Default::default() };
        assert!(Controls::new(&clash, "scene").unwrap_err().contains("undo and redo are both ctrl+y"));
    }

    #[test]
    fn triggers_parse_and_fire_once_per_hold_after_the_dwell() {
        assert_eq!(Trigger::parse("left-out-low").unwrap().unwrap().name(), "left-out-low");
        assert_eq!(Trigger::parse("none").unwrap(), None);
        assert!(Trigger::parse("left-up").unwrap_err().contains("left-out, left-out-low"));
        let mut c = controls(&ControlsSpec::default());
        // The left hand out to its side (the person's left is -x), at shoulder height.
        let out = HandPose { left: Some(DVec3::new(-1.5, 0.1, 0.0)), ..Default::default() };
        assert!(c.on_hands(&out, 0.0).is_empty(), "not before the dwell");
        assert!(c.on_hands(&out, 0.3).is_empty());
        assert_eq!(c.on_hands(&out, 0.41), vec![Action::Undo]);
        assert!(c.on_hands(&out, 1.0).is_empty(), "once per hold");
        // Back a little, still within the release margin: no second fire.
        let edge = HandPose { left: Some(DVec3::new(-1.25, 0.1, 0.0)), ..Default::default() };
        assert!(c.on_hands(&edge, 1.1).is_empty() && c.on_hands(&out, 1.5).is_empty());
        // Into the box and out again: it fires again.
        let home = HandPose { left: Some(DVec3::new(-0.5, 0.0, 0.0)), ..Default::default() };
        c.on_hands(&home, 2.0);
        c.on_hands(&out, 2.1);
        assert_eq!(c.on_hands(&out, 2.6), vec![Action::Undo]);
        // A hand sweeping through the zone at 1.5 shoulder widths a second fires nothing.
        c.on_hands(&home, 3.0);
        for i in 0..60 {
            let swept = HandPose { left: Some(DVec3::new(-1.4 - 0.05 * i as f64, 0.1, 0.0)), ..Default::default() };
            assert!(c.on_hands(&swept, 3.0 + i as f64 / 30.0).is_empty(), "frame {i}");
        }
        // The right hand out low shrinks; pushed forward switches the state.
        let low = HandPose { right: Some(DVec3::new(1.5, -0.7, 0.0)), ..Default::default() };
        c.on_hands(&low, 5.0);
        assert_eq!(c.on_hands(&low, 5.5), vec![Action::ShrinkLens]);
        let fwd = HandPose { right: Some(DVec3::new(0.3, 0.0, 1.1)), ..Default::default() };
        c.on_hands(&fwd, 6.0);
        assert_eq!(c.on_hands(&fwd, 6.5), vec![Action::NextState]);
        // A gesture the scene turned off never fires.
        let spec = ControlsSpec { gestures: vec![(Action::Undo, None)], ..Default::default() };
        let mut c = controls(&spec);
        c.on_hands(&out, 0.0);
        assert!(c.on_hands(&out, 1.0).is_empty());
    }

    #[test]
    fn presets_lens_size_and_states_step_and_wrap() {
        let spec = ControlsSpec {
            presets: vec![NamedPreset { name: "a".into(), tf: tf() }, NamedPreset { name: "b".into(), tf: tf() }],
            states: vec!["approach".into(), "resection".into()],
            lens_step: Some(2.0),
            ..Default::default()
        };
        let mut c = controls(&spec);
        assert_eq!(c.preset_names(), ["scene", "a", "b"]);
        assert_eq!(c.apply(Action::NextPreset), Effect::Preset(1));
        assert_eq!(c.apply(Action::NextPreset), Effect::Preset(2));
        assert_eq!(c.apply(Action::NextPreset), Effect::Preset(0), "back to the region's own");
        assert_eq!(c.apply(Action::GrowLens), Effect::LensScale(2.0));
        assert_eq!(c.apply(Action::GrowLens), Effect::LensScale(4.0));
        assert!(matches!(c.apply(Action::GrowLens), Effect::Nothing(m) if m.contains("limit")));
        assert_eq!(c.apply(Action::ShrinkLens), Effect::LensScale(2.0));
        assert_eq!(c.state_name(), Some("approach"));
        assert_eq!(c.apply(Action::NextState), Effect::SwitchState { from: 0, to: 1 });
        assert_eq!(c.apply(Action::NextState), Effect::SwitchState { from: 1, to: 0 });
        let mut bare = controls(&ControlsSpec::default());
        assert!(matches!(bare.apply(Action::NextPreset), Effect::Nothing(_)));
        assert!(matches!(bare.apply(Action::NextState), Effect::Nothing(_)));
        assert!(Controls::new(&ControlsSpec { lens_step: Some(1.0), ..Default::default() }, "s").is_err());
    }

    #[test]
    fn the_brush_edits_only_while_the_hand_is_raised_and_not_right_after_an_undo() {
        let mut c = controls(&ControlsSpec::default());
        // Raised, then lowered: one stroke, open exactly while raised.
        let raised = [false, true, true, true, false, false];
        let mut edges = Vec::new();
        let mut on = Vec::new();
        for &r in &raised {
            let b = c.brush_on(r);
            on.push(b);
            edges.extend(c.stroke(b));
        }
        assert_eq!(on, raised, "the brush follows the hand frame by frame");
        assert_eq!(edges, vec![StrokeEdge::Begin, StrokeEdge::End]);
        // An undo with the hand up holds the brush off until it comes down.
        assert!(c.brush_on(true));
        assert_eq!(c.apply(Action::Undo), Effect::Undo);
        assert!(!c.brush_on(true), "suspended");
        assert!(!c.brush_on(false));
        assert!(c.brush_on(true), "a new raise edits again");
    }

    #[test]
    fn messages_last_a_few_seconds() {
        let mut c = controls(&ControlsSpec::default());
        assert_eq!(c.message(0.0), None);
        c.say("undo: 120 vertices", 10.0);
        assert_eq!(c.message(11.0), Some("undo: 120 vertices"));
        assert_eq!(c.message(10.0 + MESSAGE_S), None);
    }
}
