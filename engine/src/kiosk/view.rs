//! What the commands change: the camera, orbiting the volume's centre
//! (rotations relative to the orientation when the grab began, as
//! `input::Command` defines them), the lens pose, the slice position and
//! the editing switch. It also says whether a frame moved anything, which
//! is what the quality controller needs.

use glam::{DQuat, DVec3};

use crate::input::Command;
use crate::kinect::TrackingState;
use crate::scene::{Camera, Lens};

/// The interactive part of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewState {
    pub camera: Camera,
    /// The moving lens (the scene's first lens region), if the scene has one.
    pub lens: Option<Lens>,
    /// Slice position, 0..1 from the bottom.
    pub slice: f64,
    pub editing: bool,
    /// The newest tracking state a command reported.
    pub tracking: Option<TrackingState>,
    /// The camera when the current rotation began.
    grab: Option<Camera>,
}

impl ViewState {
    pub fn new(camera: Camera, lens: Option<Lens>) -> ViewState {
        ViewState { camera, lens, slice: 0.5, editing: false, tracking: None, grab: None }
    }

    /// Whether a rotation is under way (its principal axes are shown).
    pub fn rotating(&self) -> bool {
        self.grab.is_some()
    }

    /// Applies one command; returns whether the picture changed (the lens
    /// or the camera moved, or the slice did).
    pub fn apply(&mut self, c: &Command) -> bool {
        match *c {
            Command::Tracking(s) => {
                self.tracking = Some(s);
                false
            }
            Command::Engaged(_) => false,
            Command::MoveLens { centre, axis } => {
                let Some(lens) = &mut self.lens else { return false };
                if !centre.is_finite() || !axis.is_finite() || axis.length_squared() < 1e-12 {
                    return false;
                }
                let rotation = DQuat::from_rotation_arc(DVec3::Z, axis.normalize());
                let moved = (lens.center - centre).length() > 1e-6 || lens.rotation.dot(rotation).abs() < 1.0 - 1e-12;
                lens.center = centre;
                lens.rotation = rotation;
                moved
            }
            Command::SetEditing(on) => {
                let changed = self.editing != on;
                self.editing = on;
                changed
            }
            Command::RotateBegin => {
                self.grab = Some(self.camera);
                false
            }
            Command::Rotate { about_up_deg, about_right_deg } => {
                let Some(base) = self.grab else { return false };
                if !about_up_deg.is_finite() || !about_right_deg.is_finite() {
                    return false;
                }
                let b = base.basis();
                // The object turns by R; the camera turns by R⁻¹ about the target.
                let r = DQuat::from_axis_angle(b.up, about_up_deg.to_radians())
                    * DQuat::from_axis_angle(b.right, about_right_deg.to_radians());
                let inv = r.inverse();
                let next = Camera { eye: base.target + inv * (base.eye - base.target), up: inv * b.up, ..base };
                let moved = (next.eye - self.camera.eye).length() > 1e-9 || (next.up - self.camera.up).length() > 1e-12;
                self.camera = next;
                moved
            }
            Command::RotateEnd => {
                self.grab = None;
                false
            }
            Command::SetSlice(s) => {
                let s = if s.is_finite() { s.clamp(0.0, 1.0) } else { self.slice };
                let moved = (s - self.slice).abs() > 1e-9;
                self.slice = s;
                moved
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Shape;

    fn state() -> ViewState {
        let cam = Camera::looking_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 100.0, 30.0);
        let lens = Lens { shape: Shape::Sphere { radius: 5.0 }, center: DVec3::ZERO, rotation: DQuat::IDENTITY };
        ViewState::new(cam, Some(lens))
    }

    #[test]
    fn rotation_turns_the_object_right_and_is_relative_to_the_grab() {
        let mut v = state();
        // Eye at -y looking +y, up +z: the viewer-facing side is -y, right is +x... the camera's
        // right is forward × up = y × z = +x.
        assert!(!v.apply(&Command::Rotate { about_up_deg: 10.0, about_right_deg: 0.0 }), "no grab, no turn");
        v.apply(&Command::RotateBegin);
        assert!(v.rotating());
        assert!(v.apply(&Command::Rotate { about_up_deg: 90.0, about_right_deg: 0.0 }));
        // The object turned 90° to the right: the camera now sees what was on the object's left (-x side).
        assert!((v.camera.eye - DVec3::new(-100.0, 0.0, 0.0)).length() < 1e-9, "{}", v.camera.eye);
        // Relative to the grab: the same angle again changes nothing.
        assert!(!v.apply(&Command::Rotate { about_up_deg: 90.0, about_right_deg: 0.0 }));
        v.apply(&Command::Rotate { about_up_deg: 0.0, about_right_deg: 0.0 });
        assert!((v.camera.eye - DVec3::new(0.0, -100.0, 0.0)).length() < 1e-9);
        // Turning it down shows its top: the eye rises.
        v.apply(&Command::Rotate { about_up_deg: 0.0, about_right_deg: 30.0 });
        assert!(v.camera.eye.z > 49.0, "{}", v.camera.eye);
        v.apply(&Command::RotateEnd);
        assert!(!v.apply(&Command::Rotate { about_up_deg: 5.0, about_right_deg: 0.0 }));
    }

    #[test]
    fn the_lens_follows_and_reports_motion_only_when_it_moves() {
        let mut v = state();
        let c = Command::MoveLens { centre: DVec3::new(1.0, 2.0, 3.0), axis: DVec3::X };
        assert!(v.apply(&c));
        assert!(!v.apply(&c), "same pose: no motion");
        let lens = v.lens.as_ref().unwrap();
        assert!((lens.rotation * DVec3::Z - DVec3::X).length() < 1e-12, "local z along the axis");
        assert!(!v.apply(&Command::MoveLens { centre: DVec3::NAN, axis: DVec3::X }), "NaN ignored");
        assert_eq!(v.lens.as_ref().unwrap().center, DVec3::new(1.0, 2.0, 3.0));
        let mut none = ViewState::new(v.camera, None);
        assert!(!none.apply(&c), "no lens in the scene: nothing moves");
    }

    #[test]
    fn editing_slice_and_tracking() {
        let mut v = state();
        assert!(v.apply(&Command::SetEditing(true)) && v.editing);
        assert!(!v.apply(&Command::SetEditing(true)));
        assert!(v.apply(&Command::SetSlice(2.0)) && v.slice == 1.0);
        assert!(!v.apply(&Command::Tracking(TrackingState::Lost)));
        assert_eq!(v.tracking, Some(TrackingState::Lost));
    }
}
