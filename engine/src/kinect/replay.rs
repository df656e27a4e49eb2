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

/// Any source delivered at its frames' timestamp spacing (a synthetic
/// subject renders as fast as it can; a display wants it in real time).
pub struct Paced<S: DepthSource> {
    inner: S,
    pacer: Pacer,
}

impl<S: DepthSource> Paced<S> {
    pub fn new(inner: S) -> Self {
        Paced { inner, pacer: Pacer { pace: Pace::Recorded, origin: None } }
    }
}

impl<S: DepthSource> DepthSource for Paced<S> {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        let f = self.inner.next_frame()?;
        if let Some(f) = &f {
            self.pacer.wait(f.timestamp_us);
        }
        Ok(f)
    }

    fn close(&mut self) {
        self.inner.close();
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        self.pacer.origin = None;
        self.inner.reopen()
    }

    fn name(&self) -> String {
        self.inner.name()
    }
}

/// A file of depth frames that replays front to back.
pub trait FrameFile: Sized {
    type Error: std::error::Error;
    /// How the source names itself ("recording", "fakenect").
    const KIND: &'static str;
    fn open_file(path: &Path) -> Result<Self, Self::Error>;
    fn read_frame(&mut self) -> Result<Option<DepthFrame>, Self::Error>;
}

impl FrameFile for RecordingReader {
    type Error = RecordingError;
    const KIND: &'static str = "recording";
    fn open_file(path: &Path) -> Result<Self, RecordingError> {
        RecordingReader::open(path)
    }
    fn read_frame(&mut self) -> Result<Option<DepthFrame>, RecordingError> {
        self.next_frame()
    }
}

impl FrameFile for FakenectReader {
    type Error = FakenectError;
    const KIND: &'static str = "fakenect";
    fn open_file(path: &Path) -> Result<Self, FakenectError> {
        FakenectReader::open(path)
    }
    fn read_frame(&mut self) -> Result<Option<DepthFrame>, FakenectError> {
        self.next_frame()
    }
}

/// A frame file as a source, paced; reopening starts it again.
pub struct FileSource<R: FrameFile> {
    path: PathBuf,
    reader: Option<R>,
    pacer: Pacer,
}

/// A Loupe recording (`.ldr`) as a source.
pub type RecordingSource = FileSource<RecordingReader>;
/// A fakenect dump folder as a source.
pub type FakenectSource = FileSource<FakenectReader>;

impl<R: FrameFile> FileSource<R> {
    pub fn open(path: &Path, pace: Pace) -> Result<Self, R::Error> {
        let reader = R::open_file(path)?;
        Ok(FileSource { path: path.to_path_buf(), reader: Some(reader), pacer: Pacer { pace, origin: None } })
    }
}

impl<R: FrameFile + Send> DepthSource for FileSource<R> {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        let name = self.name();
        let reader = self
            .reader
            .as_mut()
            .ok_or_else(|| SourceError::Disconnected { source_name: name.clone(), reason: "closed".into() })?;
        match reader.read_frame() {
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
        let reader = R::open_file(&self.path)
            .map_err(|e| SourceError::Broken { source_name: self.name(), reason: e.to_string() })?;
        self.reader = Some(reader);
        self.pacer.origin = None;
        Ok(())
    }

    fn name(&self) -> String {
        format!("{} {}", R::KIND, self.path.display())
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
