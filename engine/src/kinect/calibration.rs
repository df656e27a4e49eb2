//! Where depth and rays come from: the Kinect v1's zero-plane calibration
//! (what libfreenect reads from the device and fakenect stores in a dump's
//! `device.json`), turned into millimetres as libfreenect's
//! `freenect_raw_to_mm` does and into the focal length it implies, and the
//! published Kinect v1 values used only when a source says nothing.
//!
//! Pure arithmetic and parsing; it touches no device.

use std::path::{Path, PathBuf};

use thiserror::Error;

use super::frame::Intrinsics;

/// The raw value the Kinect v1 reports where it has no depth.
pub const KINECT_NO_DEPTH: u16 = 2047;
/// libfreenect's largest metric depth (`FREENECT_DEPTH_MM_MAX_VALUE`).
pub const MAX_METRIC_MM: f64 = 10000.0;
/// The zero plane's pixel size is that of the 1280-wide sensor; depth modes
/// are that image cropped to 1280x960 and halved (libfreenect's
/// `freenect_camera_to_world`), so a 640-wide frame's pixel is two of them.
const SENSOR_TO_640: f64 = 2.0;

/// The constants of libfreenect's `freenect_raw_to_mm`.
const PARAMETER_COEFFICIENT: f64 = 4.0;
const SHIFT_SCALE: f64 = 10.0;
const PIXEL_SIZE_FACTOR: f64 = 1.0;
const S2D_CONST_OFFSET: f64 = 0.375;

/// A Kinect v1's zero-plane calibration, in libfreenect's units: the
/// distances in cm, the pixel size in mm, the shift offset in raw units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ZeroPlane {
    /// Distance of the reference plane the disparity is measured against (cm).
    pub reference_distance: f64,
    /// Size of a sensor pixel at the reference plane (mm, 1280-wide sensor).
    pub reference_pixel_size: f64,
    /// Baseline from the IR camera to the projector (cm).
    pub dcmos_emitter_dist: f64,
    /// The device's shift offset (raw disparity units).
    pub const_shift: f64,
}

impl ZeroPlane {
    /// The values most Kinect v1 units report (libfreenect's issue threads
    /// and fakenect dumps): the fallback when a source carries none.
    pub const KINECT_V1_DEFAULT: ZeroPlane = ZeroPlane {
        reference_distance: 120.0,
        reference_pixel_size: 0.1042,
        dcmos_emitter_dist: 7.5,
        const_shift: 200.0,
    };

    /// Raw 11-bit disparity to mm, exactly as libfreenect's
    /// `freenect_raw_to_mm` (including its truncation to an integer); 0 for
    /// no reading or a value outside 1..10000 mm.
    pub fn raw_to_mm(&self, raw: u16) -> u16 {
        if raw >= KINECT_NO_DEPTH {
            return 0;
        }
        let mm = self.raw_to_mm_f64(raw as f64);
        if (1.0..=MAX_METRIC_MM).contains(&mm) {
            mm as u16
        } else {
            0
        }
    }

    /// The continuous form of `raw_to_mm` (no truncation).
    pub fn raw_to_mm_f64(&self, raw: f64) -> f64 {
        let fixed_ref_x = (raw - PARAMETER_COEFFICIENT * self.const_shift / PIXEL_SIZE_FACTOR) / PARAMETER_COEFFICIENT
            - S2D_CONST_OFFSET;
        let metric = fixed_ref_x * self.reference_pixel_size * PIXEL_SIZE_FACTOR;
        SHIFT_SCALE * (metric * self.reference_distance / (self.dcmos_emitter_dist - metric) + self.reference_distance)
    }

    /// The raw disparity (continuous) that reads as `mm`: the inverse of `raw_to_mm_f64`.
    pub fn mm_to_raw_f64(&self, mm: f64) -> f64 {
        let d = mm / SHIFT_SCALE;
        let metric = (d - self.reference_distance) * self.dcmos_emitter_dist / d;
        let fixed_ref_x = metric / (self.reference_pixel_size * PIXEL_SIZE_FACTOR);
        (fixed_ref_x + S2D_CONST_OFFSET) * PARAMETER_COEFFICIENT
            + PARAMETER_COEFFICIENT * self.const_shift / PIXEL_SIZE_FACTOR
    }

    /// The raw value whose `raw_to_mm` is nearest `mm`; `KINECT_NO_DEPTH` for 0.
    pub fn mm_to_raw(&self, mm: u16) -> u16 {
        if mm == 0 {
            return KINECT_NO_DEPTH;
        }
        // raw_to_mm truncates: aim at the middle of the millimetre.
        let raw = self.mm_to_raw_f64(mm as f64 + 0.5);
        if !raw.is_finite() {
            return KINECT_NO_DEPTH;
        }
        let r = raw.round().clamp(0.0, (KINECT_NO_DEPTH - 1) as f64) as u16;
        // Of the neighbours, the one that reads back nearest.
        [r.saturating_sub(1), r, (r + 1).min(KINECT_NO_DEPTH - 1)]
            .into_iter()
            .min_by_key(|&c| (self.raw_to_mm(c) as i32 - mm as i32).abs())
            .unwrap_or(r)
    }

    /// The focal length in pixels of a `width`-pixel-wide depth frame:
    /// libfreenect's `freenect_camera_to_world` maps a pixel offset to
    /// `2 * reference_pixel_size * z / reference_distance` at 640 wide.
    pub fn focal_px(&self, width: u32) -> f64 {
        // libfreenect's own formula, units as it has them (its pixel-size and
        // distance units differ by the same factor its depth formula's 10 restores).
        let f640 = self.reference_distance / (SENSOR_TO_640 * self.reference_pixel_size);
        f640 * width as f64 / 640.0
    }

    /// The pinhole model of a `width` x `height` frame of this camera.
    pub fn intrinsics(&self, width: u32, height: u32) -> Intrinsics {
        let f = self.focal_px(width);
        Intrinsics { fx: f, fy: f, cx: width as f64 * 0.5, cy: height as f64 * 0.5 }
    }

    fn check(&self, path: &Path) -> Result<(), CalibrationError> {
        let bad = |field: &'static str, found: f64, expected: &'static str| {
            Err(CalibrationError::Field { path: path.to_path_buf(), field, found: found.to_string(), expected })
        };
        if !(self.reference_distance.is_finite() && self.reference_distance > 10.0 && self.reference_distance < 1000.0)
        {
            return bad("reg_info.zero_plane_info.reference_distance", self.reference_distance, "10..1000 (cm)");
        }
        if !(self.reference_pixel_size.is_finite()
            && self.reference_pixel_size > 0.01
            && self.reference_pixel_size < 1.0)
        {
            return bad("reg_info.zero_plane_info.reference_pixel_size", self.reference_pixel_size, "0.01..1 (mm)");
        }
        if !(self.dcmos_emitter_dist.is_finite() && self.dcmos_emitter_dist > 1.0 && self.dcmos_emitter_dist < 30.0) {
            return bad("reg_info.zero_plane_info.dcmos_emitter_distance", self.dcmos_emitter_dist, "1..30 (cm)");
        }
        if !(self.const_shift.is_finite() && self.const_shift > 0.0 && self.const_shift < 2047.0) {
            return bad("const_shift", self.const_shift, "0..2047 (raw units)");
        }
        Ok(())
    }

    /// Reads the zero plane from a fakenect `device.json` (the layout
    /// fakenect's `record` writes: `reg_info.zero_plane_info.{reference_distance,
    /// reference_pixel_size, dcmos_emitter_distance}` and a top-level `const_shift`).
    pub fn from_device_json(path: &Path) -> Result<ZeroPlane, CalibrationError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| CalibrationError::Io { path: path.to_path_buf(), source })?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| CalibrationError::Json { path: path.to_path_buf(), reason: e.to_string() })?;
        let number = |ptr: &str, field: &'static str| {
            v.pointer(ptr).and_then(serde_json::Value::as_f64).ok_or_else(|| CalibrationError::Field {
                path: path.to_path_buf(),
                field,
                found: v.pointer(ptr).map_or("missing".into(), |x| x.to_string()),
                expected: "a number",
            })
        };
        let z = ZeroPlane {
            reference_distance: number(
                "/reg_info/zero_plane_info/reference_distance",
                "reg_info.zero_plane_info.reference_distance",
            )?,
            reference_pixel_size: number(
                "/reg_info/zero_plane_info/reference_pixel_size",
                "reg_info.zero_plane_info.reference_pixel_size",
            )?,
            dcmos_emitter_dist: number(
                "/reg_info/zero_plane_info/dcmos_emitter_distance",
                "reg_info.zero_plane_info.dcmos_emitter_distance",
            )?,
            const_shift: number("/const_shift", "const_shift")?,
        };
        z.check(path)?;
        Ok(z)
    }

    /// The `device.json` fakenect would write for this calibration (only
    /// the fields Loupe reads; fakenect itself reads missing ones as 0).
    pub fn to_device_json(&self) -> String {
        let v = serde_json::json!({
            "reg_info": {
                "zero_plane_info": {
                    "reference_distance": self.reference_distance,
                    "reference_pixel_size": self.reference_pixel_size,
                    "dcmos_emitter_distance": self.dcmos_emitter_dist,
                    "dcmos_rcmos_distance": 2.4,
                }
            },
            "const_shift": self.const_shift,
        });
        serde_json::to_string_pretty(&v).unwrap_or_default()
    }
}

#[derive(Debug, Error)]
pub enum CalibrationError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not JSON: {reason}")]
    Json { path: PathBuf, reason: String },
    #[error("{path}: {field} is {found}, expected {expected}")]
    Field { path: PathBuf, field: &'static str, found: String, expected: &'static str },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_zero_plane_matches_the_tangent_fit_and_the_kinect_focal_length() {
        let z = ZeroPlane::KINECT_V1_DEFAULT;
        // raw 800 is about 1.19 m, raw 1000 about 3.8 m on any Kinect v1.
        assert!((1185..1205).contains(&z.raw_to_mm(800)), "{}", z.raw_to_mm(800));
        assert!((3700..3950).contains(&z.raw_to_mm(1000)), "{}", z.raw_to_mm(1000));
        assert_eq!(z.raw_to_mm(KINECT_NO_DEPTH), 0);
        // About 576 px at 640 wide: a 58 degree horizontal field of view.
        let f = z.focal_px(640);
        assert!((f - 575.8).abs() < 0.5, "{f}");
        assert!((z.focal_px(320) - f / 2.0).abs() < 1e-9);
        for mm in [600u16, 1000, 1500, 2000, 3000, 4000] {
            let back = z.raw_to_mm(z.mm_to_raw(mm));
            let tol = 1 + (mm as f64 * mm as f64 * 2.9e-6) as i32;
            assert!((back as i32 - mm as i32).abs() <= tol, "{mm} -> {back}");
            assert!((z.raw_to_mm_f64(z.mm_to_raw_f64(mm as f64)) - mm as f64).abs() < 1e-6);
        }
    }
}
