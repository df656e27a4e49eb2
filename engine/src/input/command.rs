//! The commands the renderer consumes, whichever device made them: the
//! gesture mapping and the mouse mapping both produce these, so the
//! renderer has one input path.
//!
//! Rotations are about the current view's axes, with the right-hand rule:
//! a positive `about_up_deg` turns the side facing the viewer to the right,
//! a positive `about_right_deg` turns it down. They are relative to the
//! orientation when the rotation began (`RotateBegin`), so a grab never
//! makes the object jump.

use glam::DVec3;

use crate::kinect::TrackingState;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// The camera's tracking state changed (gesture input only).
    Tracking(TrackingState),
    /// A hand entered (true) or the last hand left (false) the interaction box.
    Engaged(bool),
    /// Put the lens (or brush) centre here, in patient mm, its axis along `axis` (unit).
    MoveLens {
        centre: DVec3,
        axis: DVec3,
    },
    /// Editing (the lens paints or erases) on or off.
    SetEditing(bool),
    RotateBegin,
    Rotate {
        about_up_deg: f64,
        about_right_deg: f64,
    },
    RotateEnd,
    /// Slice position, 0 at the bottom of its range to 1 at the top.
    SetSlice(f64),
}
