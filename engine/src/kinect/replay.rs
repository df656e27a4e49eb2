//! Recordings and fakenect dumps as `DepthSource`s, replayed at the pace
//! they were recorded or as fast as possible, and `Unpluggable`, a wrapper
//! that closes any source under its reader as an unplugged cable would, for
//! fault tests of the ingest.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::fakenect::{FakenectError, FakenectReader};
use super::frame::{DepthFrame, DepthSource, SourceError};
use super::recording::{RecordingError, RecordingReader};

/// How fast a replay delivers frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// At the recorded timestamps' spacing.
    Recorded,
    /// As fast as they decode.
    Fast,
}

/// Sleeps so that frames leave at their timestamps' spacing.
struct Pacer {
    pace: Pace,
    origin: Option<(Instant, u64)>,
}

impl Pacer {
    fn wait(&mut self, timestamp_us: u64) {
        if self.pace == Pace::Fast {
            return;
        }
        let (start, first) = *self.origin.get_or_insert((Instant::now(), timestamp_us));
        let due = start + Duration::from_micros(timestamp_us.saturating_sub(first));
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

/// A Loupe recording (`.ldr`) as a source; reopening starts it again.
pub struct RecordingSource {
    path: PathBuf,
    reader: Option<RecordingReader>,
    pacer: Pacer,
}

impl RecordingSource {
    pub fn open(path: &Path, pace: Pace) -> Result<Self, RecordingError> {
        let reader = RecordingReader::open(path)?;
        Ok(RecordingSource { path: path.to_path_buf(), reader: Some(reader), pacer: Pacer { pace, origin: None } })
    }
}

impl DepthSource for RecordingSource {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        let name = self.name();
        let reader = self
            .reader
            .as_mut()
            .ok_or_else(|| SourceError::Disconnected { source_name: name.clone(), reason: "closed".into() })?;
        match reader.next_frame() {
            Ok(Some(f)) => {
                self.pacer.wait(f.timestamp_us);
                Ok(Some(f))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(SourceError::Broken { source_name: name, reason: e.to_string() }),
        }
    }

    fn close(&mut self) {
        self.reader = None;
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        let reader = RecordingReader::open(&self.path)
            .map_err(|e| SourceError::Broken { source_name: self.name(), reason: e.to_string() })?;
        self.reader = Some(reader);
        self.pacer.origin = None;
        Ok(())
    }

    fn name(&self) -> String {
        format!("recording {}", self.path.display())
    }
}

/// A fakenect dump folder as a source.
pub struct FakenectSource {
    dir: PathBuf,
    reader: Option<FakenectReader>,
    pacer: Pacer,
}

impl FakenectSource {
    pub fn open(dir: &Path, pace: Pace) -> Result<Self, FakenectError> {
        let reader = FakenectReader::open(dir)?;
        Ok(FakenectSource { dir: dir.to_path_buf(), reader: Some(reader), pacer: Pacer { pace, origin: None } })
    }
}

impl DepthSource for FakenectSource {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        let name = self.name();
        let reader = self
            .reader
            .as_mut()
            .ok_or_else(|| SourceError::Disconnected { source_name: name.clone(), reason: "closed".into() })?;
        match reader.next_frame() {
            Ok(Some(f)) => {
                self.pacer.wait(f.timestamp_us);
                Ok(Some(f))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(SourceError::Broken { source_name: name, reason: e.to_string() }),
        }
    }

    fn close(&mut self) {
        self.reader = None;
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        let reader = FakenectReader::open(&self.dir)
            .map_err(|e| SourceError::Broken { source_name: self.name(), reason: e.to_string() })?;
        self.reader = Some(reader);
        self.pacer.origin = None;
        Ok(())
    }

    fn name(&self) -> String {
        format!("fakenect {}", self.dir.display())
    }
}

/// The cable of an `Unpluggable` source: unplug and replug from any thread.
#[derive(Clone, Debug, Default)]
pub struct Cable {
    unplugged: Arc<AtomicBool>,
}

impl Cable {
    pub fn unplug(&self) {
        self.unplugged.store(true, Ordering::SeqCst);
    }

    pub fn plug(&self) {
        self.unplugged.store(false, Ordering::SeqCst);
    }

    pub fn is_plugged(&self) -> bool {
        !self.unplugged.load(Ordering::SeqCst)
    }
}

/// Wraps a source so that unplugging its `Cable` really closes it (for
/// OpenNI2: destroys the stream and closes the device) under the reader,
/// and reopening fails until the cable is plugged back in.
pub struct Unpluggable<S: DepthSource> {
    inner: S,
    cable: Cable,
    closed: bool,
}

impl<S: DepthSource> Unpluggable<S> {
    pub fn new(inner: S) -> (Self, Cable) {
        let cable = Cable::default();
        (Unpluggable { inner, cable: cable.clone(), closed: false }, cable)
    }
}

impl<S: DepthSource> DepthSource for Unpluggable<S> {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        if !self.cable.is_plugged() && !self.closed {
            self.inner.close();
            self.closed = true;
        }
        self.inner.next_frame()
    }

    fn close(&mut self) {
        self.inner.close();
        self.closed = true;
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        if !self.cable.is_plugged() {
            return Err(SourceError::Disconnected {
                source_name: self.name(),
                reason: "the device is unplugged".into(),
            });
        }
        self.inner.reopen()?;
        self.closed = false;
        Ok(())
    }

    fn name(&self) -> String {
        self.inner.name()
    }
}
