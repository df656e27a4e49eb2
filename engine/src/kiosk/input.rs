//! Where the kiosk's commands come from, and the fail-over between them:
//! a gesture source (live camera, recording, synthetic script) drives the
//! display while it tracks someone; when tracking is lost, the camera is
//! unplugged or a script ends, the last pose holds, the screen says so, and
//! the mouse works at once. Tracking regained hands control back to the
//! gestures. Plain state: the caller feeds tracking states and mouse
//! activity and is told what to log.

use std::path::PathBuf;

use crate::kinect::{Gesture, TrackingState};

/// The `--input` of `loupe kiosk`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum InputSpec {
    Mouse,
    /// A live depth camera through OpenNI2 (its first device, or this URI).
    Kinect {
        uri: Option<String>,
    },
    /// A Loupe recording (`.ldr`) or a fakenect folder, at its recorded pace.
    Replay(PathBuf),
    /// A synthetic subject performing a scripted gesture, at 30 frames a second.
    Synthetic(Gesture),
}

impl InputSpec {
    /// Parses `mouse`, `kinect`, `kinect:URI`, `replay:FILE` or `synthetic:GESTURE`.
    pub fn parse(text: &str) -> Result<InputSpec, String> {
        let (kind, arg) = match text.split_once(':') {
            Some((k, a)) => (k, Some(a)),
            None => (text, None),
        };
        match (kind, arg) {
            ("mouse", None) => Ok(InputSpec::Mouse),
            ("kinect", None) => Ok(InputSpec::Kinect { uri: None }),
            ("kinect", Some(u)) if !u.is_empty() => Ok(InputSpec::Kinect { uri: Some(u.to_string()) }),
            ("replay", Some(f)) if !f.is_empty() => Ok(InputSpec::Replay(PathBuf::from(f))),
            ("synthetic", Some(g)) => Gesture::parse(g).map(InputSpec::Synthetic).map_err(|e| format!("{text:?}: {e}")),
            _ => {
                let names: Vec<&str> = Gesture::ALL.into_iter().chain(Gesture::SCRIPTS).map(Gesture::name).collect();
                Err(format!(
                    "{text:?}: expected mouse, kinect, kinect:URI, replay:FILE or synthetic:GESTURE ({})",
                    names.join(", ")
                ))
            }
        }
    }

    pub fn is_mouse(&self) -> bool {
        *self == InputSpec::Mouse
    }
}

impl std::fmt::Display for InputSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputSpec::Mouse => write!(f, "mouse"),
            InputSpec::Kinect { uri: None } => write!(f, "kinect"),
            InputSpec::Kinect { uri: Some(u) } => write!(f, "kinect:{u}"),
            InputSpec::Replay(p) => write!(f, "replay:{}", p.display()),
            InputSpec::Synthetic(g) => write!(f, "synthetic:{}", g.name()),
        }
    }
}

/// Which source the display follows now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Active {
    Gestures,
    Mouse,
}

/// The fail-over state.
#[derive(Clone, Debug)]
pub struct Failover {
    /// The configured source is a gesture source (not the mouse).
    gestures: bool,
    state: Option<TrackingState>,
    active: Active,
}

impl Failover {
    pub fn new(spec: &InputSpec) -> Failover {
        let gestures = !spec.is_mouse();
        Failover { gestures, state: None, active: if gestures { Active::Gestures } else { Active::Mouse } }
    }

    pub fn active(&self) -> Active {
        self.active
    }

    /// The gesture source's newest tracking state; returns what to log when it changed.
    pub fn on_state(&mut self, s: TrackingState) -> Option<String> {
        if !self.gestures || self.state == Some(s) {
            return None;
        }
        let was = self.state.replace(s);
        let event = match s {
            TrackingState::Tracking => {
                let back = self.active == Active::Mouse;
                self.active = Active::Gestures;
                match (was, back) {
                    (None, _) => "tracking: person found".to_string(),
                    (_, true) => "tracking regained; gestures take over from the mouse".to_string(),
                    _ => "tracking regained".to_string(),
                }
            }
            TrackingState::Lost => "tracking lost; the last pose holds".to_string(),
            TrackingState::Disconnected => "camera disconnected; the last pose holds, reconnecting".to_string(),
            TrackingState::Ended => "gesture source ended; the last pose holds".to_string(),
        };
        Some(event)
    }

    /// Whether the display follows gesture commands now.
    pub fn accepts_gestures(&self) -> bool {
        self.gestures && self.active == Active::Gestures
    }

    /// The mouse moved or clicked. With a gesture source that is not
    /// tracking, the mouse takes over at once; returns what to log.
    pub fn on_mouse(&mut self) -> Option<String> {
        if self.active == Active::Mouse {
            return None;
        }
        if self.state == Some(TrackingState::Tracking) {
            // Someone is gesturing: a stray mouse must not fight them.
            return None;
        }
        self.active = Active::Mouse;
        Some("input: the mouse takes over while tracking is down".to_string())
    }

    /// Whether mouse events are applied now.
    pub fn accepts_mouse(&self) -> bool {
        self.active == Active::Mouse || self.state != Some(TrackingState::Tracking)
    }

    /// The pointer is shown only while the mouse drives the display.
    pub fn cursor_visible(&self) -> bool {
        self.active == Active::Mouse
    }

    /// The heads-up tracking field, and whether it is a warning.
    pub fn hud(&self) -> (String, bool) {
        if !self.gestures {
            return ("mouse".into(), false);
        }
        let (text, warn) = match self.state {
            None => ("waiting for camera", true),
            Some(TrackingState::Tracking) => ("tracked", false),
            Some(TrackingState::Lost) => ("TRACKING LOST", true),
            Some(TrackingState::Disconnected) => ("CAMERA DISCONNECTED", true),
            Some(TrackingState::Ended) => ("script ended", true),
        };
        let text = if self.active == Active::Mouse { format!("{text}, mouse") } else { text.to_string() };
        (text, warn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_specs_parse_and_print_back() {
        for t in ["mouse", "kinect", "kinect:Dummy", "replay:/tmp/a.ldr", "synthetic:right-sweep"] {
            assert_eq!(InputSpec::parse(t).unwrap().to_string(), t);
        }
        assert!(InputSpec::parse("synthetic:wave").unwrap_err().contains("unknown gesture"));
        assert!(InputSpec::parse("replay:").unwrap_err().contains("expected mouse, kinect"));
        assert!(InputSpec::parse("joystick").is_err());
    }

    #[test]
    fn lost_tracking_shows_and_lets_the_mouse_in_until_tracking_returns() {
        let mut f = Failover::new(&InputSpec::Synthetic(Gesture::RightSweep));
        assert_eq!(f.hud(), ("waiting for camera".into(), true));
        assert!(f.on_state(TrackingState::Tracking).is_some());
        assert!(f.on_state(TrackingState::Tracking).is_none(), "no repeat");
        assert!(f.accepts_gestures() && !f.accepts_mouse() && !f.cursor_visible());
        assert!(f.on_mouse().is_none(), "a tracked person keeps control");
        assert!(f.on_state(TrackingState::Lost).unwrap().contains("lost"));
        assert_eq!(f.hud(), ("TRACKING LOST".into(), true));
        assert!(f.accepts_mouse(), "the mouse works at once");
        assert!(f.on_mouse().unwrap().contains("mouse takes over"));
        assert!(f.cursor_visible() && !f.accepts_gestures());
        assert_eq!(f.hud().0, "TRACKING LOST, mouse");
        assert!(f.on_state(TrackingState::Tracking).unwrap().contains("gestures take over"));
        assert!(f.accepts_gestures() && !f.cursor_visible());
    }

    #[test]
    fn mouse_input_is_always_live() {
        let mut f = Failover::new(&InputSpec::Mouse);
        assert!(f.accepts_mouse() && f.cursor_visible() && !f.accepts_gestures());
        assert!(f.on_state(TrackingState::Lost).is_none());
        assert_eq!(f.hud(), ("mouse".into(), false));
    }
}
