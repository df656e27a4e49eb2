//! The interaction space in front of the person: a virtual origin at a
//! fixed offset in front of the torso, axes scaled by the shoulder width
//! (so whoever stands wherever works in the space before them), and the
//! interaction box in it, with hysteresis so a hand on its edge does not
//! flicker in and out.

use glam::DVec3;

use crate::kinect::Body;

/// Where the interaction space sits relative to the torso.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InteractionSpace {
    /// The virtual origin lies this far in front of the torso centre (towards the camera).
    pub forward_mm: f64,
    /// And this far above it.
    pub up_mm: f64,
    /// The box, in shoulder widths from the origin: (min, max) along the
    /// person's right, up, and towards the camera.
    pub right: (f64, f64),
    pub up: (f64, f64),
    pub forward: (f64, f64),
    /// How far (shoulder widths) a hand must leave the box to disengage.
    pub margin: f64,
}

impl Default for InteractionSpace {
    fn default() -> Self {
        InteractionSpace {
            forward_mm: 420.0,
            up_mm: 30.0,
            right: (-1.2, 1.2),
            up: (-0.8, 0.5),
            forward: (-0.6, 0.8),
            margin: 0.1,
        }
    }
}

impl InteractionSpace {
    /// A camera-space point (mm) in the person's interaction coordinates:
    /// x to their right, y up, z towards the camera (into the screen they
    /// face), in shoulder widths from the virtual origin.
    pub fn normalize(&self, body: &Body, p: DVec3) -> DVec3 {
        let origin = body.torso + DVec3::new(0.0, self.up_mm, -self.forward_mm);
        let d = (p - origin) / body.shoulder_width_mm.max(1.0);
        // Facing the camera, the person's right is the camera's -x and their forward is -z.
        DVec3::new(-d.x, d.y, -d.z)
    }

    /// Whether a normalized point lies in the box grown by `grow`.
    pub fn contains(&self, n: DVec3, grow: f64) -> bool {
        let inside = |v: f64, (lo, hi): (f64, f64)| v >= lo - grow && v <= hi + grow;
        inside(n.x, self.right) && inside(n.y, self.up) && inside(n.z, self.forward)
    }
}

/// One hand's engagement: in when it enters the box, out when it leaves
/// the grown box or has been lost for more than `grace` frames.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Engagement {
    pub engaged: bool,
    lost_frames: u32,
}

impl Engagement {
    /// Updates with this frame's normalized hand (None: lost); returns the new state.
    pub fn update(&mut self, space: &InteractionSpace, hand: Option<DVec3>, grace: u32) -> bool {
        match hand {
            Some(n) => {
                self.lost_frames = 0;
                self.engaged = if self.engaged { space.contains(n, space.margin) } else { space.contains(n, 0.0) };
            }
            None => {
                self.lost_frames += 1;
                if self.lost_frames > grace {
                    self.engaged = false;
                }
            }
        }
        self.engaged
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body() -> Body {
        Body {
            torso: DVec3::new(100.0, -150.0, 2000.0),
            left_shoulder: DVec3::new(290.0, 80.0, 2000.0),
            right_shoulder: DVec3::new(-90.0, 80.0, 2000.0),
            shoulder_width_mm: 380.0,
            torso_confidence: 1.0,
            left: None,
            right: None,
        }
    }

    #[test]
    fn normalized_axes_follow_the_person() {
        let s = InteractionSpace::default();
        let b = body();
        let origin = b.torso + DVec3::new(0.0, s.up_mm, -s.forward_mm);
        assert!(s.normalize(&b, origin).length() < 1e-12);
        // One shoulder width to the person's right is camera -x.
        let n = s.normalize(&b, origin + DVec3::new(-380.0, 0.0, 0.0));
        assert!((n - DVec3::X).length() < 1e-12, "{n}");
        // Towards the camera is +z.
        let n = s.normalize(&b, origin + DVec3::new(0.0, 0.0, -190.0));
        assert!((n - DVec3::new(0.0, 0.0, 0.5)).length() < 1e-12, "{n}");
    }

    #[test]
    fn hysteresis_holds_a_hand_on_the_edge() {
        let s = InteractionSpace::default();
        let mut e = Engagement::default();
        assert!(!e.update(&s, Some(DVec3::new(1.25, 0.0, 0.0)), 3), "outside: not engaged");
        assert!(e.update(&s, Some(DVec3::new(1.15, 0.0, 0.0)), 3), "inside: engaged");
        assert!(e.update(&s, Some(DVec3::new(1.25, 0.0, 0.0)), 3), "within the margin: still engaged");
        assert!(!e.update(&s, Some(DVec3::new(1.35, 0.0, 0.0)), 3), "past the margin: out");
        assert!(e.update(&s, Some(DVec3::ZERO), 3));
        for _ in 0..3 {
            assert!(e.update(&s, None, 3), "a few lost frames are bridged");
        }
        assert!(!e.update(&s, None, 3), "then the hand counts as gone");
    }
}
