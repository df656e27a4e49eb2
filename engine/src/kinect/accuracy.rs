//! The tracker's accuracy against the truth of a synthetic subject: per
//! hand, the share of frames tracked and the mean, 95th-percentile and
//! largest position error in mm over the tracked frames; the torso and the
//! shoulder width likewise. Also the tracker's time per frame, for reports
//! only (tests assert accuracy, never time).

use std::time::Instant;

use serde::Serialize;

use super::synthetic::{Gesture, Subject, SubjectConfig, SyntheticError};
use super::tracker::{Tracker, TrackerConfig};

/// Error statistics of one tracked quantity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorStats {
    pub frames: usize,
    pub tracked: usize,
    pub mean_mm: f64,
    pub p95_mm: f64,
    pub max_mm: f64,
}

impl ErrorStats {
    /// From the errors of the tracked frames, out of `frames`.
    pub fn from_errors(frames: usize, mut errors: Vec<f64>) -> ErrorStats {
        errors.sort_unstable_by(f64::total_cmp);
        let tracked = errors.len();
        if tracked == 0 {
            return ErrorStats { frames, tracked, mean_mm: 0.0, p95_mm: 0.0, max_mm: 0.0 };
        }
        let p95 = errors[((tracked as f64 * 0.95).ceil() as usize).clamp(1, tracked) - 1];
        ErrorStats {
            frames,
            tracked,
            mean_mm: errors.iter().sum::<f64>() / tracked as f64,
            p95_mm: p95,
            max_mm: errors[tracked - 1],
        }
    }

    /// Tracked frames over all frames.
    pub fn tracked_share(&self) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            self.tracked as f64 / self.frames as f64
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AccuracyReport {
    pub gesture: String,
    pub width: u32,
    pub height: u32,
    pub frames: usize,
    pub left_hand: ErrorStats,
    pub right_hand: ErrorStats,
    pub torso: ErrorStats,
    pub shoulder_width: ErrorStats,
    /// Mean tracker time per frame (this build, this machine).
    pub tracker_ms_mean: f64,
    pub tracker_ms_max: f64,
}

/// Runs the tracker over a gesture script and compares it with the truth.
pub fn measure(
    gesture: Gesture,
    subject: SubjectConfig,
    tracker: TrackerConfig,
) -> Result<AccuracyReport, SyntheticError> {
    let s = Subject::new(gesture, subject)?;
    let mut t = Tracker::new(tracker);
    let (mut le, mut re, mut te, mut se) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut total_ms, mut max_ms) = (0.0f64, 0.0f64);
    let frames = s.len() as usize;
    for (frame, truth) in s {
        let start = Instant::now();
        let body = t.track(&frame);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        total_ms += ms;
        max_ms = max_ms.max(ms);
        let Some(b) = body else { continue };
        te.push((b.torso - truth.torso).length());
        se.push((b.shoulder_width_mm - truth.shoulder_width()).abs());
        if let Some(h) = b.left {
            le.push((h.position - truth.left_hand).length());
        }
        if let Some(h) = b.right {
            re.push((h.position - truth.right_hand).length());
        }
    }
    Ok(AccuracyReport {
        gesture: gesture.name().to_string(),
        width: subject.width,
        height: subject.height,
        frames,
        left_hand: ErrorStats::from_errors(frames, le),
        right_hand: ErrorStats::from_errors(frames, re),
        torso: ErrorStats::from_errors(frames, te),
        shoulder_width: ErrorStats::from_errors(frames, se),
        tracker_ms_mean: if frames > 0 { total_ms / frames as f64 } else { 0.0 },
        tracker_ms_max: max_ms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_and_mean_of_known_errors() {
        let s = ErrorStats::from_errors(25, (1..=20).map(f64::from).collect());
        assert_eq!(s.tracked, 20);
        assert_eq!(s.mean_mm, 10.5);
        assert_eq!(s.p95_mm, 19.0);
        assert_eq!(s.max_mm, 20.0);
        assert_eq!(s.tracked_share(), 0.8);
        assert_eq!(ErrorStats::from_errors(3, vec![]).tracked, 0);
    }
}
