//! A depth frame as every source delivers it (millimetres, row-major, 0 =
//! no reading), the camera model that turns its pixels into millimetres,
//! and the `DepthSource` trait that the OpenNI2 device, recordings, fakenect
//! dumps and synthetic subjects all implement.

use glam::DVec3;
use thiserror::Error;

/// How the sensor encoded a depth value. Frames inside Loupe are always
/// millimetres; the original format is kept for reports and recordings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PixelFormat {
    /// OpenNI2 `ONI_PIXEL_FORMAT_DEPTH_1_MM` (100).
    Depth1Mm,
    /// OpenNI2 `ONI_PIXEL_FORMAT_DEPTH_100_UM` (101), converted to mm on read.
    Depth100Um,
    /// Kinect v1 raw 11-bit disparity (fakenect dumps), converted to mm on read.
    Kinect11Bit,
}

impl PixelFormat {
    /// The code stored in recordings: OpenNI2's enum value where it has one.
    pub fn code(self) -> u16 {
        match self {
            PixelFormat::Depth1Mm => 100,
            PixelFormat::Depth100Um => 101,
            PixelFormat::Kinect11Bit => 1011,
        }
    }

    pub fn from_code(code: u16) -> Option<Self> {
        match code {
            100 => Some(PixelFormat::Depth1Mm),
            101 => Some(PixelFormat::Depth100Um),
            1011 => Some(PixelFormat::Kinect11Bit),
            _ => None,
        }
    }
}

/// One depth image. `depth[x + width * y]` is the distance along the
/// camera's optical axis in mm, row 0 at the top; 0 means no reading.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DepthFrame {
    pub width: u32,
    pub height: u32,
    /// Sensor timestamp in microseconds (OpenNI2's unit).
    pub timestamp_us: u64,
    /// The sensor's frame counter.
    pub index: u32,
    /// The format the sensor delivered (values here are already mm).
    pub format: PixelFormat,
    pub depth: Vec<u16>,
}

impl DepthFrame {
    pub fn at(&self, x: u32, y: u32) -> u16 {
        self.depth[(x + self.width * y) as usize]
    }

    pub fn valid_count(&self) -> usize {
        self.depth.iter().filter(|&&d| d != 0).count()
    }
}

/// A pinhole model of the depth camera: camera space has x to the right of
/// the image, y up, z along the optical axis away from the camera, in mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// Kinect v1 depth field of view (horizontal, vertical) in degrees.
pub const KINECT_V1_FOV_DEG: (f64, f64) = (58.5, 45.6);

impl Intrinsics {
    /// The Kinect v1 / PrimeSense depth camera at any resolution of its 4:3 modes.
    pub fn kinect_v1(width: u32, height: u32) -> Self {
        let fx = width as f64 * 0.5 / (KINECT_V1_FOV_DEG.0.to_radians() * 0.5).tan();
        let fy = height as f64 * 0.5 / (KINECT_V1_FOV_DEG.1.to_radians() * 0.5).tan();
        Intrinsics { fx, fy, cx: width as f64 * 0.5, cy: height as f64 * 0.5 }
    }

    /// The camera-space point (mm) seen at pixel centre (`x`, `y`) at depth `z_mm`.
    pub fn unproject(&self, x: f64, y: f64, z_mm: f64) -> DVec3 {
        DVec3::new((x + 0.5 - self.cx) / self.fx * z_mm, -(y + 0.5 - self.cy) / self.fy * z_mm, z_mm)
    }

    /// The pixel coordinates (continuous, pixel centres at .5) of a camera-space point.
    pub fn project(&self, p: DVec3) -> (f64, f64) {
        let z = p.z.max(1e-6);
        (p.x / z * self.fx + self.cx, -p.y / z * self.fy + self.cy)
    }

    /// The unit ray direction through pixel centre (`x`, `y`).
    pub fn ray(&self, x: f64, y: f64) -> DVec3 {
        self.unproject(x, y, 1.0).normalize()
    }

    /// Size in mm of one pixel at depth `z_mm`.
    pub fn pixel_mm(&self, z_mm: f64) -> f64 {
        z_mm / self.fx
    }

    /// A camera with these horizontal and vertical fields of view (radians,
    /// as OpenNI2 reports them) at `width` x `height`, centred.
    pub fn from_fov(width: u32, height: u32, hfov: f64, vfov: f64) -> Self {
        Intrinsics {
            fx: width as f64 * 0.5 / (hfov * 0.5).tan(),
            fy: height as f64 * 0.5 / (vfov * 0.5).tan(),
            cx: width as f64 * 0.5,
            cy: height as f64 * 0.5,
        }
    }

    /// The same camera at another resolution of the same sensor (scaled about the image corner).
    pub fn scaled(&self, from: (u32, u32), to: (u32, u32)) -> Self {
        let (sx, sy) = (to.0 as f64 / from.0.max(1) as f64, to.1 as f64 / from.1.max(1) as f64);
        Intrinsics { fx: self.fx * sx, fy: self.fy * sy, cx: self.cx * sx, cy: self.cy * sy }
    }

    /// Whether every field is a usable number (positive focal lengths).
    pub fn is_valid(&self) -> bool {
        [self.fx, self.fy, self.cx, self.cy].iter().all(|v| v.is_finite()) && self.fx > 1.0 && self.fy > 1.0
    }
}

/// Where a camera model came from.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraOrigin {
    /// The source's own calibration: a dump's device.json, OpenNI2's fields
    /// of view, a recording's header, a synthetic camera.
    Source(String),
    /// The source says nothing: the published Kinect v1 values, and why.
    KinectV1Default(String),
}

/// The camera model of a source's frames, and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraModel {
    pub intrinsics: Intrinsics,
    pub origin: CameraOrigin,
}

impl CameraModel {
    /// The published Kinect v1 model, with the reason it is used.
    pub fn kinect_v1_default(width: u32, height: u32, why: impl Into<String>) -> Self {
        CameraModel {
            intrinsics: Intrinsics::kinect_v1(width, height),
            origin: CameraOrigin::KinectV1Default(why.into()),
        }
    }

    /// One line for reports: the focal lengths and their origin; the
    /// fallback reads as a warning.
    pub fn describe(&self) -> String {
        let k = &self.intrinsics;
        match &self.origin {
            CameraOrigin::Source(from) => {
                format!("camera fx {:.1} fy {:.1} cx {:.1} cy {:.1} px from {from}", k.fx, k.fy, k.cx, k.cy)
            }
            CameraOrigin::KinectV1Default(why) => {
                format!("warning: {why}; using the published Kinect v1 defaults (fx {:.1} fy {:.1} px)", k.fx, k.fy)
            }
        }
    }
}

/// Why a source delivered no frame.
#[derive(Debug, Error)]
pub enum SourceError {
    /// The device went away (unplugged, or its stream was closed under the
    /// reader); `reopen` may bring it back.
    #[error("depth source {source_name}: disconnected: {reason}")]
    Disconnected { source_name: String, reason: String },
    /// No frame came within the wait; the device may still be there.
    #[error("depth source {source_name}: no frame within {waited_ms} ms")]
    Timeout { source_name: String, waited_ms: u64 },
    /// The data itself is broken (a corrupt recording); not retried.
    #[error("depth source {source_name}: {reason}")]
    Broken { source_name: String, reason: String },
}

/// Anything that delivers depth frames. Implementations are used from the
/// ingest thread only, hence `Send` and `&mut self`.
pub trait DepthSource: Send {
    /// The next frame; `Ok(None)` at the end of a finite source (a recording).
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError>;
    /// Closes the device, as an unplug would.
    fn close(&mut self);
    /// Opens the device again after `close` or a disconnection.
    fn reopen(&mut self) -> Result<(), SourceError>;
    /// A short name for messages ("openni2 Dummy", "recording a.ldr").
    fn name(&self) -> String;
    /// The camera model of its `width` x `height` frames, from what the
    /// source itself says; the Kinect v1 defaults, marked as such, where it says nothing.
    fn camera(&self, width: u32, height: u32) -> CameraModel {
        CameraModel::kinect_v1_default(width, height, format!("{} carries no camera calibration", self.name()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unproject_inverts_project() {
        let k = Intrinsics::kinect_v1(320, 240);
        let p = DVec3::new(-312.5, 140.25, 1873.0);
        let (x, y) = k.project(p);
        let q = k.unproject(x - 0.5, y - 0.5, p.z);
        assert!((p - q).length() < 1e-9, "{p} vs {q}");
        // The principal point looks straight ahead.
        let c = k.unproject(159.5, 119.5, 2000.0);
        assert!(c.x.abs() < 1e-9 && c.y.abs() < 1e-9);
    }

    #[test]
    fn kinect_fov_spans_the_image() {
        let k = Intrinsics::kinect_v1(640, 480);
        let edge = k.unproject(-0.5, 239.5, 1000.0);
        let half_angle = (edge.x.abs() / 1000.0).atan().to_degrees();
        assert!((half_angle - 29.25).abs() < 1e-9, "{half_angle}");
    }

    #[test]
    fn pixel_format_codes_round_trip() {
        for f in [PixelFormat::Depth1Mm, PixelFormat::Depth100Um, PixelFormat::Kinect11Bit] {
            assert_eq!(PixelFormat::from_code(f.code()), Some(f));
        }
        assert_eq!(PixelFormat::from_code(7), None);
    }
}
