//! The ingest thread: reads a `DepthSource`, tracks each frame and
//! publishes a pose per frame into the pose ring. When the source
//! disconnects it publishes `Disconnected`, closes it and tries to reopen it
//! at an interval until it returns or the ingest is stopped; a finite
//! source ends with `Ended`. Nothing here waits on the consumer.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::frame::{CameraOrigin, DepthSource, Intrinsics, SourceError};
use super::pose::{Pose, TrackingState};
use super::ring::{pose_ring, PoseReader, PoseWriter};
use super::tracker::{Tracker, TrackerConfig};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IngestConfig {
    /// Poses the ring holds before the oldest is dropped.
    pub ring_capacity: usize,
    /// Poses the reader keeps as history.
    pub history: usize,
    /// Wait between reopen attempts of a disconnected source.
    pub reconnect_every: Duration,
    pub tracker: TrackerConfig,
    /// Overrides the depth camera's model; when `None`, the source's own
    /// (`DepthSource::camera`), which falls back to the Kinect v1 defaults
    /// with one warning.
    pub intrinsics: Option<Intrinsics>,
}

impl Default for IngestConfig {
    fn default() -> Self {
        IngestConfig {
            ring_capacity: 64,
            history: 32,
            reconnect_every: Duration::from_millis(200),
            tracker: TrackerConfig::default(),
            intrinsics: None,
        }
    }
}

/// Counters the ingest thread keeps, readable at any time.
#[derive(Debug, Default)]
pub struct IngestStats {
    pub frames: AtomicU64,
    pub tracked: AtomicU64,
    pub disconnects: AtomicU64,
    pub reconnects: AtomicU64,
    /// Frame arrival to pose published, summed and largest, in ns.
    pub latency_ns_sum: AtomicU64,
    pub latency_ns_max: AtomicU64,
    last_error: Mutex<Option<String>>,
    camera: Mutex<Option<String>>,
}

impl IngestStats {
    /// Mean time from a frame's arrival to its pose being readable.
    pub fn mean_latency(&self) -> Duration {
        let n = self.frames.load(Ordering::Relaxed).max(1);
        Duration::from_nanos(self.latency_ns_sum.load(Ordering::Relaxed) / n)
    }

    /// The camera model in use and where it came from (`CameraModel::describe`).
    pub fn camera(&self) -> Option<String> {
        self.camera.lock().map(|e| e.clone()).unwrap_or(None)
    }

    /// The last source error, if any.
    pub fn last_error(&self) -> Option<String> {
        self.last_error.lock().map(|e| e.clone()).unwrap_or(None)
    }
}

/// A running ingest; dropping it stops the thread.
pub struct Ingest {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    stats: Arc<IngestStats>,
}

impl Ingest {
    /// Starts the ingest thread on `source`; the reader is the renderer's end of the ring.
    pub fn spawn(source: Box<dyn DepthSource>, config: IngestConfig) -> (Ingest, PoseReader) {
        let (writer, reader) = pose_ring(config.ring_capacity, config.history);
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(IngestStats::default());
        let (s, st) = (stop.clone(), stats.clone());
        let thread = std::thread::Builder::new()
            .name("loupe-kinect".into())
            .spawn(move || run(source, config, writer, &s, &st))
            .ok();
        (Ingest { stop, thread, stats }, reader)
    }

    pub fn stats(&self) -> &IngestStats {
        &self.stats
    }

    /// Whether the thread has ended (a finite source ran out, or it broke).
    pub fn is_finished(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    /// Stops the thread and waits for it.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Ingest {
    fn drop(&mut self) {
        self.halt();
    }
}

fn run(
    mut source: Box<dyn DepthSource>,
    config: IngestConfig,
    out: PoseWriter,
    stop: &AtomicBool,
    stats: &IngestStats,
) {
    let mut tracker = Tracker::new(config.tracker);
    // The camera per frame size, asked of the source once per size.
    let mut camera: Option<(u32, u32, Intrinsics)> = None;
    let mut seq = 0u64;
    let mut publish = |state: TrackingState, timestamp_us: u64, arrived: Instant, body| {
        out.push(Pose { seq, timestamp_us, arrived, state, body });
        seq += 1;
    };
    let note = |e: &SourceError| {
        if let Ok(mut l) = stats.last_error.lock() {
            *l = Some(e.to_string());
        }
    };
    while !stop.load(Ordering::SeqCst) {
        match source.next_frame() {
            Ok(Some(frame)) => {
                let arrived = Instant::now();
                let k = match (config.intrinsics, camera) {
                    (Some(k), _) => k,
                    (None, Some((w, h, k))) if (w, h) == (frame.width, frame.height) => k,
                    (None, _) => {
                        let model = source.camera(frame.width, frame.height);
                        if matches!(model.origin, CameraOrigin::KinectV1Default(_)) {
                            eprintln!("{}", model.describe());
                        }
                        if let Ok(mut c) = stats.camera.lock() {
                            *c = Some(model.describe());
                        }
                        camera = Some((frame.width, frame.height, model.intrinsics));
                        model.intrinsics
                    }
                };
                let body = tracker.track_with(&frame, &k);
                let state = if body.is_some() { TrackingState::Tracking } else { TrackingState::Lost };
                publish(state, frame.timestamp_us, arrived, body);
                let ns = arrived.elapsed().as_nanos().min(u64::MAX as u128) as u64;
                stats.frames.fetch_add(1, Ordering::Relaxed);
                stats.tracked.fetch_add(body.is_some() as u64, Ordering::Relaxed);
                stats.latency_ns_sum.fetch_add(ns, Ordering::Relaxed);
                stats.latency_ns_max.fetch_max(ns, Ordering::Relaxed);
            }
            Ok(None) => {
                publish(TrackingState::Ended, 0, Instant::now(), None);
                return;
            }
            Err(e @ SourceError::Timeout { .. }) => {
                note(&e);
                publish(TrackingState::Lost, 0, Instant::now(), None);
            }
            Err(e @ SourceError::Broken { .. }) => {
                note(&e);
                publish(TrackingState::Ended, 0, Instant::now(), None);
                return;
            }
            Err(e @ SourceError::Disconnected { .. }) => {
                note(&e);
                stats.disconnects.fetch_add(1, Ordering::Relaxed);
                publish(TrackingState::Disconnected, 0, Instant::now(), None);
                source.close();
                loop {
                    if stop.load(Ordering::SeqCst) {
                        return;
                    }
                    std::thread::sleep(config.reconnect_every);
                    match source.reopen() {
                        Ok(()) => {
                            stats.reconnects.fetch_add(1, Ordering::Relaxed);
                            break;
                        }
                        Err(e) => note(&e),
                    }
                }
            }
        }
    }
}
