//! The Kinect ingest: from a depth camera (OpenNI2 through its C API, loaded
//! at run time), a Loupe recording, a fakenect dump or a synthetic subject,
//! through the hand/torso tracker, to poses in a lock-free ring that the
//! renderer reads without ever waiting.
//!
//! It owns the camera, the ingest thread and the tracker; it imports
//! nothing from `gpu` or `render` (the renderer consumes `input::Command`s
//! made from these poses).

pub mod accuracy;
pub mod calibration;
pub mod fakenect;
mod fit;
pub mod frame;
mod grid;
mod hands;
pub mod ingest;
pub mod openni;
mod openni_ffi;
pub mod population;
pub mod pose;
pub mod recording;
pub mod replay;
pub mod ring;
mod segment;
mod sensor;
mod shapes;
pub mod synthetic;
pub mod tracker;
pub mod usb;

pub use accuracy::{measure, AccuracyReport, ErrorStats};
pub use calibration::{CalibrationError, ZeroPlane};
pub use fakenect::{FakenectError, FakenectReader};
pub use frame::{CameraModel, CameraOrigin, DepthFrame, DepthSource, Intrinsics, PixelFormat, SourceError};
pub use ingest::{Ingest, IngestConfig, IngestStats};
pub use openni::{
    DeviceInfo, OpenNi, OpenNiError, OpenNiSource, VideoMode, DUMMY_URI, OPENNI2_DEBIAN_PACKAGE, OPENNI2_LIBRARY,
};
pub use pose::{csv_row, Body, Hand, Pose, TrackingState, CSV_HEADER};
pub use recording::{RecordingError, RecordingReader, RecordingWriter};
pub use replay::{Cable, FakenectSource, FileSource, FrameFile, Pace, Paced, RecordingSource, Unpluggable};
pub use ring::{pose_ring, PoseReader, PoseWriter};
pub use synthetic::{
    Gesture, HandsSeen, Physique, Placement, Prop, SensorModel, Subject, SubjectConfig, SubjectSource, Truth,
};
pub use tracker::{Tracker, TrackerConfig};
pub use usb::{UsbCamera, UsbError};
