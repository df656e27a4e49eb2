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

impl TrackingState {
    /// The state's name in reports and CSV files.
    pub fn name(self) -> &'static str {
        match self {
            TrackingState::Tracking => "tracking",
            TrackingState::Lost => "lost",
            TrackingState::Disconnected => "disconnected",
            TrackingState::Ended => "ended",
        }
    }
}

/// The columns of a replay's CSV (`loupe kinect replay --csv`): one row per
/// depth frame, joints in camera mm as documented above, empty when lost.
pub const CSV_HEADER: &str = "frame,device_index,timestamp_us,time_s,state,\
torso_x,torso_y,torso_z,left_shoulder_x,left_shoulder_y,left_shoulder_z,\
right_shoulder_x,right_shoulder_y,right_shoulder_z,\
left_hand_x,left_hand_y,left_hand_z,left_hand_confidence,\
right_hand_x,right_hand_y,right_hand_z,right_hand_confidence";

/// One CSV row: `frame` is the row's position in the replay, `index` and
/// `timestamp_us` the frame's own.
pub fn csv_row(frame: u64, index: u32, timestamp_us: u64, state: TrackingState, body: Option<&Body>) -> String {
    let point = |p: Option<DVec3>| p.map_or(",,".to_string(), |p| format!("{:.1},{:.1},{:.1}", p.x, p.y, p.z));
    let hand = |h: Option<Hand>| match h {
        Some(h) => format!("{},{:.2}", point(Some(h.position)), h.confidence),
        None => ",,,".to_string(),
    };
    format!(
        "{frame},{index},{timestamp_us},{:.6},{},{},{},{},{},{}",
        timestamp_us as f64 * 1e-6,
        state.name(),
        point(body.map(|b| b.torso)),
        point(body.map(|b| b.left_shoulder)),
        point(body.map(|b| b.right_shoulder)),
        hand(body.and_then(|b| b.left)),
        hand(body.and_then(|b| b.right)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_have_the_header_columns_and_empty_cells_when_lost() {
        let columns = CSV_HEADER.split(',').count();
        let b = Body {
            torso: DVec3::new(1.0, 2.0, 2000.0),
            left_shoulder: DVec3::new(180.0, 230.0, 2000.0),
            right_shoulder: DVec3::new(-180.0, 230.0, 2000.0),
            shoulder_width_mm: 360.0,
            torso_confidence: 1.0,
            left: None,
            right: Some(Hand { position: DVec3::new(-150.0, 20.0, 1600.0), confidence: 0.5 }),
        };
        let row = csv_row(3, 77, 100_000, TrackingState::Tracking, Some(&b));
        assert_eq!(row.split(',').count(), columns, "{row}");
        assert!(row.starts_with("3,77,100000,0.100000,tracking,1.0,2.0,2000.0,180.0,"), "{row}");
        assert!(row.ends_with(",,,,-150.0,20.0,1600.0,0.50"), "left lost, right seen: {row}");
        let lost = csv_row(4, 78, 133_333, TrackingState::Lost, None);
        assert_eq!(lost.split(',').count(), columns);
        assert!(lost.starts_with("4,78,133333,0.133333,lost,,,"), "{lost}");
    }
}
