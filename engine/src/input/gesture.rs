//! Gestures to commands, as the dissertation mapped them: the virtual
//! origin is a fixed offset in front of the torso and the scale is the
//! shoulder width; the right hand moves the lens (or brush), or the slice
//! by its height relative to the torso; editing is on only while the left
//! hand is raised above the shoulder (a dead man's switch: lowering it, or
//! losing it, stops the brush at once); both hands in the box rotate the volume from
//! the hand-to-hand vector, as if holding it by its sides (its azimuth
//! turns it about the view's vertical axis, its elevation about the
//! horizontal axis). Every joint is smoothed by a One Euro filter first.

use glam::DVec3;

use super::command::Command;
use super::engage::{Engagement, InteractionSpace};
use super::one_euro::{OneEuro, OneEuro3, OneEuroConfig};
use crate::kinect::{Body, Pose, TrackingState};
use crate::scene::Camera;

/// What the right hand drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RightHand {
    Lens,
    Slice,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GestureConfig {
    pub space: InteractionSpace,
    pub filter: OneEuroConfig,
    pub right_hand: RightHand,
    /// The left hand counts as raised this many shoulder widths above its
    /// shoulder, and as lowered again below `lower_at`.
    pub raise_at: f64,
    pub lower_at: f64,
    /// One shoulder width of hand motion moves the lens this many volume radii.
    pub lens_gain: f64,
    /// The slice runs from bottom to top over this many shoulder widths of hand height.
    pub slice_span: f64,
    /// Frames a lost hand stays engaged.
    pub grace_frames: u32,
    /// Hands below this confidence count as lost.
    pub min_confidence: f64,
}

impl Default for GestureConfig {
    fn default() -> Self {
        GestureConfig {
            space: InteractionSpace::default(),
            filter: OneEuroConfig::default(),
            right_hand: RightHand::Lens,
            raise_at: 0.25,
            lower_at: 0.05,
            lens_gain: 1.0,
            slice_span: 1.5,
            grace_frames: 4,
            min_confidence: 0.05,
        }
    }
}

/// The view the commands are made for: the camera, and the volume's centre
/// and radius (mm) that the interaction box is mapped onto.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GestureView {
    pub camera: Camera,
    pub target: DVec3,
    pub radius_mm: f64,
}

/// The hands, as the mapping last saw them (smoothed), for the controls
/// and the on-screen markers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HandPose {
    /// Interaction coordinates of each hand (None: not tracked).
    pub left: Option<DVec3>,
    pub right: Option<DVec3>,
    /// Whether each hand is in the interaction box.
    pub left_engaged: bool,
    pub right_engaged: bool,
    /// Both hands are turning the volume.
    pub rotating: bool,
}

/// Turns a stream of poses into commands.
pub struct GestureMapper {
    pub config: GestureConfig,
    torso: OneEuro3,
    width: OneEuro,
    left: OneEuro3,
    right: OneEuro3,
    left_shoulder_y: OneEuro,
    engage_left: Engagement,
    engage_right: Engagement,
    engaged: bool,
    raised: bool,
    editing: bool,
    rotating: Option<(f64, f64)>,
    state: Option<TrackingState>,
    hands: HandPose,
}

/// Azimuth and elevation (degrees) of the left-to-right hand vector in
/// interaction coordinates (x right, y up, z towards the screen).
pub fn hand_angles(left: DVec3, right: DVec3) -> (f64, f64) {
    let d = right - left;
    let yaw = d.z.atan2(d.x).to_degrees();
    let pitch = d.y.atan2((d.x * d.x + d.z * d.z).sqrt()).to_degrees();
    (yaw, pitch)
}

impl GestureMapper {
    pub fn new(config: GestureConfig) -> Self {
        let f = config.filter;
        GestureMapper {
            config,
            torso: OneEuro3::new(f),
            width: OneEuro::new(f),
            left: OneEuro3::new(f),
            right: OneEuro3::new(f),
            left_shoulder_y: OneEuro::new(f),
            engage_left: Engagement::default(),
            engage_right: Engagement::default(),
            engaged: false,
            raised: false,
            editing: false,
            rotating: None,
            state: None,
            hands: HandPose::default(),
        }
    }

    pub fn editing(&self) -> bool {
        self.editing
    }

    pub fn hands(&self) -> HandPose {
        self.hands
    }

    /// The commands one pose yields, in the order the renderer should apply them.
    pub fn update(&mut self, pose: &Pose, view: &GestureView) -> Vec<Command> {
        let mut out = Vec::new();
        if self.state != Some(pose.state) {
            self.state = Some(pose.state);
            out.push(Command::Tracking(pose.state));
        }
        let body = match (pose.state, pose.body) {
            (TrackingState::Tracking, Some(b)) => Some(b),
            _ => None,
        };
        let c = self.config;
        let t = pose.timestamp_us as f64 * 1e-6;
        let smoothed = body.map(|b| {
            let usable = |h: Option<crate::kinect::Hand>| h.filter(|h| h.confidence >= c.min_confidence);
            let mut s = Body {
                torso: self.torso.filter(b.torso, t),
                shoulder_width_mm: self.width.filter(b.shoulder_width_mm, t),
                ..b
            };
            s.left_shoulder.y = self.left_shoulder_y.filter(b.left_shoulder.y, t);
            s.left = usable(b.left).map(|h| crate::kinect::Hand { position: self.left.filter(h.position, t), ..h });
            s.right = usable(b.right).map(|h| crate::kinect::Hand { position: self.right.filter(h.position, t), ..h });
            s
        });
        let norm = |b: &Body, h: Option<crate::kinect::Hand>| h.map(|h| c.space.normalize(b, h.position));
        let (nl, nr) = match &smoothed {
            Some(b) => (norm(b, b.left), norm(b, b.right)),
            None => (None, None),
        };
        let left_in = self.engage_left.update(&c.space, nl, c.grace_frames);
        let right_in = self.engage_right.update(&c.space, nr, c.grace_frames);
        let engaged = left_in || right_in;
        // Engaging comes before what the hands do; disengaging after the rotation ends.
        let disengaged = self.engaged && !engaged;
        if engaged && !self.engaged {
            out.push(Command::Engaged(true));
        }
        self.engaged = engaged;

        // Editing: on while the left hand is above its shoulder (with
        // hysteresis), off the moment it comes down or is lost.
        let left = smoothed
            .as_ref()
            .and_then(|b| b.left.map(|h| (h.position.y - b.left_shoulder.y) / b.shoulder_width_mm.max(1.0)));
        self.raised = match left {
            Some(above) => {
                if self.raised {
                    above >= c.lower_at
                } else {
                    above > c.raise_at
                }
            }
            None => false,
        };
        if self.raised != self.editing {
            self.editing = self.raised;
            out.push(Command::SetEditing(self.editing));
        }

        // Both hands: rotation, relative to the angles when the grab began.
        match (left_in && right_in, nl.zip(nr), self.rotating) {
            (true, Some((l, r)), None) => {
                self.rotating = Some(hand_angles(l, r));
                out.push(Command::RotateBegin);
                out.push(Command::Rotate { about_up_deg: 0.0, about_right_deg: 0.0 });
            }
            (true, Some((l, r)), Some((yaw0, pitch0))) => {
                let (yaw, pitch) = hand_angles(l, r);
                out.push(Command::Rotate { about_up_deg: wrap_deg(yaw - yaw0), about_right_deg: pitch - pitch0 });
            }
            (false, _, Some(_)) => {
                self.rotating = None;
                out.push(Command::RotateEnd);
            }
            _ => {}
        }
        if disengaged {
            out.push(Command::Engaged(false));
        }
        self.hands = HandPose {
            left: nl,
            right: nr,
            left_engaged: left_in,
            right_engaged: right_in,
            rotating: self.rotating.is_some(),
        };
        if self.rotating.is_some() {
            return out;
        }

        // The right hand alone: the lens, or the slice.
        if let (true, Some(n), Some(b)) = (right_in, nr, &smoothed) {
            match c.right_hand {
                RightHand::Lens => {
                    let basis = view.camera.basis();
                    let n = n.clamp(DVec3::splat(-1.5), DVec3::splat(1.5));
                    let offset =
                        (basis.right * n.x + basis.up * n.y + basis.forward * n.z) * view.radius_mm * c.lens_gain;
                    out.push(Command::MoveLens { centre: view.target + offset, axis: basis.forward });
                }
                RightHand::Slice => {
                    let h = b.right.map_or(b.torso.y, |h| h.position.y);
                    let s = 0.5 + (h - b.torso.y) / (b.shoulder_width_mm.max(1.0) * c.slice_span);
                    out.push(Command::SetSlice(s.clamp(0.0, 1.0)));
                }
            }
        }
        out
    }
}

/// An angle difference folded into (-180, 180].
fn wrap_deg(a: f64) -> f64 {
    let r = (a + 180.0).rem_euclid(360.0) - 180.0;
    if r == -180.0 {
        180.0
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_angles_of_level_and_turned_hands() {
        let (y, p) = hand_angles(DVec3::new(-1.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0));
        assert!(y.abs() < 1e-12 && p.abs() < 1e-12);
        // The right hand pushed towards the screen turns the object about the vertical axis.
        let (y, p) = hand_angles(DVec3::new(-1.0, 0.0, -1.0), DVec3::new(1.0, 0.0, 1.0));
        assert!((y - 45.0).abs() < 1e-12 && p.abs() < 1e-12);
        let (y, p) = hand_angles(DVec3::new(-1.0, -0.5, 0.0), DVec3::new(1.0, 0.5, 0.0));
        assert!(y.abs() < 1e-12 && (p - 26.565051177).abs() < 1e-6);
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
    }

    /// Poses at 30 a second: the right hand in front of the chest, the
    /// left by the thigh except in frames `raised` (above the shoulder).
    fn left_raise_poses(raised: std::ops::Range<u64>, frames: u64) -> Vec<Pose> {
        use crate::kinect::Hand;
        let t0 = std::time::Instant::now();
        (0..frames)
            .map(|i| {
                let left_y = if raised.contains(&i) { 80.0 + 0.6 * 380.0 } else { -450.0 };
                let body = Body {
                    torso: DVec3::new(100.0, -150.0, 2000.0),
                    left_shoulder: DVec3::new(290.0, 80.0, 2000.0),
                    right_shoulder: DVec3::new(-90.0, 80.0, 2000.0),
                    shoulder_width_mm: 380.0,
                    torso_confidence: 1.0,
                    left: Some(Hand { position: DVec3::new(330.0, left_y, 1950.0), confidence: 1.0 }),
                    right: Some(Hand { position: DVec3::new(0.0, -100.0, 1600.0), confidence: 1.0 }),
                };
                Pose { seq: i, timestamp_us: i * 33_333, arrived: t0, state: TrackingState::Tracking, body: Some(body) }
            })
            .collect()
    }

    #[test]
    fn the_brush_is_on_exactly_while_the_left_hand_is_raised() {
        let view = GestureView {
            camera: Camera::looking_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 500.0, 30.0),
            target: DVec3::ZERO,
            radius_mm: 100.0,
        };
        let mut m = GestureMapper::new(GestureConfig::default());
        let mut editing = Vec::new();
        let mut moved_lens = 0;
        for pose in left_raise_poses(20..50, 80) {
            for c in m.update(&pose, &view) {
                match c {
                    Command::SetEditing(on) => editing.push((pose.seq, on)),
                    Command::MoveLens { .. } => moved_lens += 1,
                    _ => {}
                }
            }
            assert_eq!(m.editing(), m.hands().left.is_some() && m.raised, "frame {}", pose.seq);
        }
        assert!(moved_lens > 60, "the right hand keeps the lens: {moved_lens}");
        // One switch on shortly after the raise (the filter lags a frame or
        // two) and one off shortly after the hand comes down: never a toggle.
        assert_eq!(editing.len(), 2, "{editing:?}");
        let (on_at, off_at) = (editing[0], editing[1]);
        assert!(on_at.1 && (20..24).contains(&on_at.0), "{editing:?}");
        assert!(!off_at.1 && (50..54).contains(&off_at.0), "{editing:?}");
        // Losing the person mid-raise stops the brush at once.
        let mut m = GestureMapper::new(GestureConfig::default());
        let mut poses = left_raise_poses(0..40, 30);
        poses[25].state = TrackingState::Lost;
        poses[25].body = None;
        let mut last = None;
        for p in &poses[..26] {
            for c in m.update(p, &view) {
                if let Command::SetEditing(on) = c {
                    last = Some((p.seq, on));
                }
            }
        }
        assert_eq!(last, Some((25, false)), "tracking lost: editing off in that frame");
    }
}
