//! What the tracker publishes per frame: the tracking state and, when a
//! person is seen, the torso, shoulders and hands in camera millimetres
//! (x to the image's right, y up, z away from the camera). "Left" and
//! "right" are the person's own sides: facing the camera, their right hand
//! appears on the image's left (smaller x). Plain `Copy` data, so the pose
//! ring never allocates.

use std::time::Instant;

use glam::DVec3;

/// Where the ingest stands; a consumer keeps its last body across states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TrackingState {
    /// A person is tracked in this frame.
    Tracking,
    /// Frames arrive, but no person is found in this one.
    Lost,
    /// The device is gone; the ingest is trying to reopen it.
    Disconnected,
    /// A finite source (a recording) has ended.
    Ended,
}

/// A tracked hand and how sure the tracker is (0..1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hand {
    pub position: DVec3,
    pub confidence: f64,
}

/// One person's tracked joints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Centre of the torso (inside the body, not its front surface).
    pub torso: DVec3,
    pub left_shoulder: DVec3,
    pub right_shoulder: DVec3,
    pub shoulder_width_mm: f64,
    pub torso_confidence: f64,
    /// `None`: that hand is lost in this frame (reported, not guessed).
    pub left: Option<Hand>,
    pub right: Option<Hand>,
}

/// One published pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Published order, from 0, without gaps at the producer.
    pub seq: u64,
    /// The frame's sensor timestamp (µs); 0 for state-only poses.
    pub timestamp_us: u64,
    /// When the frame reached the ingest thread: the consumer's latency is
    /// `Instant::now() - arrived` when it reads the pose.
    pub arrived: Instant,
    pub state: TrackingState,
    pub body: Option<Body>,
}
