//! Recordings and fakenect dumps as `DepthSource`s, replayed at the pace
//! they were recorded or as fast as possible, and `Unpluggable`, a wrapper
//! that closes any source under its reader as an unplugged cable would, for
//! fault tests of the ingest.
//!
//! Pacing trusts no timestamp: a frame earlier than the one before it
//! leaves at once, and a jump longer than `MAX_GAP_US` (a corrupt or
//! saturated timestamp) waits one camera period, each with a message.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::fakenect::{FakenectError, FakenectReader};
use super::frame::{CameraModel, DepthFrame, DepthSource, SourceError};
use super::recording::{RecordingError, RecordingReader};

/// How fast a replay delivers frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// At the recorded timestamps' spacing.
    Recorded,
    /// As fast as they decode.
    Fast,
}

/// The longest wait between two frames a replay accepts; a longer gap is
/// a broken timestamp, replayed as one camera period.
pub const MAX_GAP_US: u64 = 2_000_000;
/// One frame at 30 Hz.
const PERIOD_US: u64 = 33_333;
/// Messages kept (and printed) per replay; later ones are only counted.
const MAX_WARNINGS: usize = 8;

/// Sleeps so that frames leave at their timestamps' spacing, clamped.
struct Pacer {
    pace: Pace,
    /// The previous frame's timestamp and when it was due.
    last: Option<(u64, Instant)>,
    frames: u64,
    warnings: Vec<String>,
}

impl Pacer {
    fn new(pace: Pace) -> Pacer {
        Pacer { pace, last: None, frames: 0, warnings: Vec::new() }
    }

    fn warn(&mut self, message: String) {
        if self.warnings.len() < MAX_WARNINGS {
            eprintln!("warning: {message}");
            self.warnings.push(message);
        }
    }

    /// The wait before a frame stamped `timestamp_us`, after the previous one.
    fn gap(&mut self, name: &str, timestamp_us: u64) -> Duration {
        let frame = self.frames;
        self.frames += 1;
        let Some((prev, _)) = self.last else { return Duration::ZERO };
        let gap = if timestamp_us < prev {
            self.warn(format!(
                "{name}: frame {frame} is stamped {timestamp_us} us, before the frame before it ({prev} us); replayed at once"
            ));
            0
        } else if timestamp_us - prev > MAX_GAP_US {
            self.warn(format!(
                "{name}: frame {frame} is stamped {timestamp_us} us, {:.1} s after the frame before it; replayed one period later",
                (timestamp_us - prev) as f64 * 1e-6
            ));
            PERIOD_US
        } else {
            timestamp_us - prev
        };
        Duration::from_micros(gap)
    }

    fn wait(&mut self, name: &str, timestamp_us: u64) {
        let gap = self.gap(name, timestamp_us);
        let now = Instant::now();
        let due = self.last.map_or(now, |(_, d)| d + gap);
        self.last = Some((timestamp_us, due));
        if self.pace == Pace::Recorded && due > now {
            std::thread::sleep(due - now);
        }
    }

    fn restart(&mut self) {
        self.last = None;
        self.frames = 0;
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
        Paced { inner, pacer: Pacer::new(Pace::Recorded) }
    }
}

impl<S: DepthSource> DepthSource for Paced<S> {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        let f = self.inner.next_frame()?;
        if let Some(f) = &f {
            let name = self.inner.name();
            self.pacer.wait(&name, f.timestamp_us);
        }
        Ok(f)
    }

    fn close(&mut self) {
        self.inner.close();
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        self.pacer.restart();
        self.inner.reopen()
    }

    fn name(&self) -> String {
        self.inner.name()
    }

    fn camera(&self, width: u32, height: u32) -> CameraModel {
        self.inner.camera(width, height)
    }
}

/// A file of depth frames that replays front to back.
pub trait FrameFile: Sized {
    type Error: std::error::Error;
    /// How the source names itself ("recording", "fakenect").
    const KIND: &'static str;
    fn open_file(path: &Path) -> Result<Self, Self::Error>;
    fn read_frame(&mut self) -> Result<Option<DepthFrame>, Self::Error>;
    /// The camera the file says its frames were made with.
    fn file_camera(&self, width: u32, height: u32) -> CameraModel;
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
    fn file_camera(&self, _width: u32, _height: u32) -> CameraModel {
        self.camera()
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
    fn file_camera(&self, width: u32, height: u32) -> CameraModel {
        self.camera(width, height)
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
        Ok(FileSource { path: path.to_path_buf(), reader: Some(reader), pacer: Pacer::new(pace) })
    }

    /// The messages about clamped timestamps so far.
    pub fn warnings(&self) -> &[String] {
        &self.pacer.warnings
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
                self.pacer.wait(&name, f.timestamp_us);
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
        self.pacer.restart();
        Ok(())
    }

    fn name(&self) -> String {
        format!("{} {}", R::KIND, self.path.display())
    }

    fn camera(&self, width: u32, height: u32) -> CameraModel {
        match &self.reader {
            Some(r) => r.file_camera(width, height),
            None => CameraModel::kinect_v1_default(width, height, format!("{} is closed", self.name())),
        }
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

    fn camera(&self, width: u32, height: u32) -> CameraModel {
        self.inner.camera(width, height)
    }
}
