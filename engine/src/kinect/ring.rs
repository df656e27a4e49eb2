//! The pose ring between the ingest thread and the renderer: a bounded
//! lock-free queue (crossbeam's `ArrayQueue`) whose `force_push` drops the
//! oldest pose when full, never the newest, so the producer never blocks
//! and memory never grows. The reader drains it into a short local history
//! and keeps the last pose that had a body, whatever state came after.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use crossbeam_queue::ArrayQueue;

use super::pose::{Body, Pose, TrackingState};

struct Shared {
    queue: ArrayQueue<Pose>,
    pushed: AtomicU64,
    dropped: AtomicU64,
}

/// The producer side (one per ring).
pub struct PoseWriter {
    shared: Arc<Shared>,
}

/// The consumer side (one per ring).
pub struct PoseReader {
    shared: Arc<Shared>,
    history: VecDeque<Pose>,
    history_len: usize,
    last_body: Option<(Pose, Body)>,
    read: u64,
}

/// A ring of `capacity` poses; the reader keeps the newest `history_len`.
pub fn pose_ring(capacity: usize, history_len: usize) -> (PoseWriter, PoseReader) {
    let shared = Arc::new(Shared {
        queue: ArrayQueue::new(capacity.max(1)),
        pushed: AtomicU64::new(0),
        dropped: AtomicU64::new(0),
    });
    let history_len = history_len.max(1);
    (
        PoseWriter { shared: shared.clone() },
        PoseReader { shared, history: VecDeque::with_capacity(history_len), history_len, last_body: None, read: 0 },
    )
}

impl PoseWriter {
    /// Publishes a pose without blocking; when the ring is full the oldest
    /// unread pose is dropped (and counted).
    pub fn push(&self, pose: Pose) {
        if self.shared.queue.force_push(pose).is_some() {
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
        }
        self.shared.pushed.fetch_add(1, Ordering::Release);
    }

    pub fn capacity(&self) -> usize {
        self.shared.queue.capacity()
    }

    /// Poses waiting in the ring (never above `capacity`).
    pub fn len(&self) -> usize {
        self.shared.queue.len()
    }

    pub fn is_empty(&self) -> bool {
        self.shared.queue.is_empty()
    }
}

impl PoseReader {
    /// Takes everything published since the last call into the history and
    /// returns the newest pose (the previous newest when nothing arrived).
    /// Does not allocate once the history is full.
    pub fn poll(&mut self) -> Option<&Pose> {
        while let Some(p) = self.shared.queue.pop() {
            self.read += 1;
            if let Some(b) = p.body {
                self.last_body = Some((p, b));
            }
            if self.history.len() == self.history_len {
                self.history.pop_front();
            }
            self.history.push_back(p);
        }
        self.history.back()
    }

    /// The newest pose seen by `poll`.
    pub fn latest(&self) -> Option<&Pose> {
        self.history.back()
    }

    /// The newest state seen by `poll`.
    pub fn state(&self) -> Option<TrackingState> {
        self.history.back().map(|p| p.state)
    }

    /// The last body tracked, and its pose, even after tracking was lost or
    /// the device disconnected.
    pub fn last_body(&self) -> Option<&(Pose, Body)> {
        self.last_body.as_ref()
    }

    /// The last poses read, oldest first.
    pub fn history(&self) -> impl ExactSizeIterator<Item = &Pose> + '_ {
        self.history.iter()
    }

    /// Poses published, dropped unread, and read so far.
    pub fn counts(&self) -> (u64, u64, u64) {
        (self.shared.pushed.load(Ordering::Acquire), self.shared.dropped.load(Ordering::Relaxed), self.read)
    }

    pub fn capacity(&self) -> usize {
        self.shared.queue.capacity()
    }

    /// Poses waiting in the ring.
    pub fn pending(&self) -> usize {
        self.shared.queue.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    fn pose(seq: u64) -> Pose {
        Pose { seq, timestamp_us: seq * 33_333, arrived: Instant::now(), state: TrackingState::Lost, body: None }
    }

    #[test]
    fn full_ring_drops_the_oldest_and_keeps_the_newest() {
        let (w, mut r) = pose_ring(4, 3);
        for s in 0..10 {
            w.push(pose(s));
        }
        assert_eq!(w.len(), 4);
        assert_eq!(r.poll().unwrap().seq, 9);
        let seqs: Vec<u64> = r.history().map(|p| p.seq).collect();
        assert_eq!(seqs, vec![7, 8, 9], "history keeps the newest, in order");
        assert_eq!(r.counts(), (10, 6, 4));
        // Nothing new: the newest stays readable.
        assert_eq!(r.poll().unwrap().seq, 9);
    }
}
