//! Replays libfreenect "fakenect" dumps, so recordings made with existing
//! Kinect tools play in Loupe. A dump is a folder with `INDEX.txt`, one file
//! name per line: `d-<wall seconds>-<device timestamp>.pgm` for depth
//! (`r-….ppm` colour and `a-….dump` accelerometer lines are skipped). Each
//! depth file is a PGM header `P5 640 480 65535\n` followed by raw 16-bit
//! values in the recording machine's byte order (little-endian on x86, as
//! fakenect's `fwrite` leaves them, not PGM's big-endian), holding the
//! Kinect's 11-bit disparity (2047 = no reading), converted here to mm.
//!
//! Newer dumps carry the camera's registration in `device.json`; its zero
//! plane gives both the millimetres (libfreenect's `freenect_raw_to_mm`) and
//! the focal length. Only a dump without it falls back to the published
//! Kinect v1 values, and says so once (`camera()`'s origin).

use std::path::{Path, PathBuf};

use thiserror::Error;

pub use super::calibration::KINECT_NO_DEPTH;
use super::calibration::{CalibrationError, ZeroPlane};
use super::frame::{CameraModel, CameraOrigin, DepthFrame, PixelFormat};

#[derive(Debug, Error)]
pub enum FakenectError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path} line {line}: {found:?} is not a fakenect file name; expected <type>-<seconds>-<timestamp>.<ext>")]
    IndexLine { path: PathBuf, line: usize, found: String },
    #[error("{path} (depth frame {frame}): {field} is {found}, expected {expected}")]
    Pgm { path: PathBuf, frame: u64, field: &'static str, found: String, expected: String },
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
}

/// Raw disparity to mm with the published Kinect v1 zero plane (for dumps
/// without `device.json`); 0 where the sensor saw nothing.
pub fn raw_to_mm(raw: u16) -> u16 {
    ZeroPlane::KINECT_V1_DEFAULT.raw_to_mm(raw)
}

/// The inverse of `raw_to_mm`, for writing dumps of synthetic subjects.
pub fn mm_to_raw(mm: u16) -> u16 {
    ZeroPlane::KINECT_V1_DEFAULT.mm_to_raw(mm)
}

/// The largest wall-clock second accepted in a file name (year 5138):
/// anything beyond is a corrupt name, not a time.
const MAX_WALL_S: f64 = 1e11;

struct Entry {
    file: String,
    wall_s: f64,
    device_ts: u32,
}

/// The depth frames of a fakenect dump, in index order.
pub struct FakenectReader {
    dir: PathBuf,
    entries: Vec<Entry>,
    next: usize,
    first_wall_s: Option<f64>,
    /// From `device.json`, or the default when the dump has none.
    zero_plane: ZeroPlane,
    /// Where `zero_plane` came from.
    origin: CameraOrigin,
    /// The last timestamp handed out, so that time never runs backwards.
    last_ts: u64,
    warnings: Vec<String>,
}

impl FakenectReader {
    pub fn open(dir: &Path) -> Result<Self, FakenectError> {
        let index = dir.join("INDEX.txt");
        let text =
            std::fs::read_to_string(&index).map_err(|source| FakenectError::Io { path: index.clone(), source })?;
        let mut entries = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            let bad = || FakenectError::IndexLine { path: index.clone(), line: n + 1, found: line.to_string() };
            let mut parts = line.splitn(3, '-');
            let kind = parts.next().ok_or_else(bad)?;
            // A time, not "nan", "inf" or a number past any clock.
            let wall: f64 = parts
                .next()
                .and_then(|s| s.parse().ok())
                .filter(|w: &f64| w.is_finite() && (0.0..MAX_WALL_S).contains(w))
                .ok_or_else(bad)?;
            let rest = parts.next().ok_or_else(bad)?;
            let ts: u32 = rest.split('.').next().and_then(|s| s.parse().ok()).ok_or_else(bad)?;
            if kind == "d" {
                entries.push(Entry { file: line.to_string(), wall_s: wall, device_ts: ts });
            } else if !matches!(kind, "r" | "a") {
                return Err(bad());
            }
        }
        let json = dir.join("device.json");
        let (zero_plane, origin) = if json.is_file() {
            (ZeroPlane::from_device_json(&json)?, CameraOrigin::Source(json.display().to_string()))
        } else {
            (
                ZeroPlane::KINECT_V1_DEFAULT,
                CameraOrigin::KinectV1Default(format!(
                    "fakenect dump {} has no device.json (an older recording)",
                    dir.display()
                )),
            )
        };
        Ok(FakenectReader {
            dir: dir.to_path_buf(),
            entries,
            next: 0,
            first_wall_s: None,
            zero_plane,
            origin,
            last_ts: 0,
            warnings: Vec::new(),
        })
    }

    /// The zero plane depth is converted with.
    pub fn zero_plane(&self) -> ZeroPlane {
        self.zero_plane
    }

    /// The camera of a `width` x `height` frame of this dump.
    pub fn camera(&self, width: u32, height: u32) -> CameraModel {
        CameraModel { intrinsics: self.zero_plane.intrinsics(width, height), origin: self.origin.clone() }
    }

    /// What was clamped so far (timestamps running backwards).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Number of depth frames listed in the index.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The next depth frame in mm; timestamps are microseconds since the
    /// dump's first depth frame (from the wall-clock seconds in its name).
    pub fn next_frame(&mut self) -> Result<Option<DepthFrame>, FakenectError> {
        let Some(e) = self.entries.get(self.next) else { return Ok(None) };
        let frame_no = self.next as u64;
        let path = self.dir.join(&e.file);
        let bytes = std::fs::read(&path).map_err(|source| FakenectError::Io { path: path.clone(), source })?;
        let pgm = |field, found: String, expected: String| FakenectError::Pgm {
            path: path.clone(),
            frame: frame_no,
            field,
            found,
            expected,
        };
        let (w, h, maxval, data) = parse_pgm_header(&bytes).ok_or_else(|| {
            pgm(
                "header",
                format!("{:?}", String::from_utf8_lossy(&bytes[..bytes.len().min(20)])),
                "P5 <w> <h> 65535".into(),
            )
        })?;
        if maxval != 65535 {
            return Err(pgm("maxval", maxval.to_string(), "65535 (16-bit samples)".into()));
        }
        if w == 0 || h == 0 || w > 4096 || h > 4096 {
            return Err(pgm("width x height", format!("{w}x{h}"), "1..4096 each".into()));
        }
        let n = (w * h) as usize;
        if data.len() < n * 2 {
            return Err(pgm("pixel data", format!("{} bytes", data.len()), format!("{} bytes for {w}x{h}", n * 2)));
        }
        let mut depth = Vec::with_capacity(n);
        for i in 0..n {
            let raw = u16::from_le_bytes([data[2 * i], data[2 * i + 1]]);
            if raw > KINECT_NO_DEPTH {
                return Err(pgm(
                    "sample",
                    format!("{raw} at pixel {i}"),
                    "an 11-bit Kinect disparity (0..2047) in little-endian order".into(),
                ));
            }
            depth.push(self.zero_plane.raw_to_mm(raw));
        }
        let first = *self.first_wall_s.get_or_insert(e.wall_s);
        let mut ts = ((e.wall_s - first).max(0.0) * 1e6).round() as u64;
        if ts < self.last_ts || e.wall_s < first {
            self.warnings.push(format!(
                "{}: depth frame {frame_no} ({}) is earlier than the frame before it; clamped to its time",
                self.dir.display(),
                e.file
            ));
            ts = self.last_ts;
        }
        self.last_ts = ts;
        self.next += 1;
        Ok(Some(DepthFrame {
            width: w,
            height: h,
            timestamp_us: ts,
            index: e.device_ts,
            format: PixelFormat::Kinect11Bit,
            depth,
        }))
    }
}

/// `P5 <w> <h> <maxval>` and a single whitespace byte, then the samples.
fn parse_pgm_header(bytes: &[u8]) -> Option<(u32, u32, u32, &[u8])> {
    if bytes.len() < 2 || &bytes[..2] != b"P5" {
        return None;
    }
    let mut pos = 2;
    let mut fields = [0u32; 3];
    for f in &mut fields {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && bytes[pos].is_ascii_digit() {
            pos += 1;
        }
        *f = std::str::from_utf8(&bytes[start..pos]).ok()?.parse().ok()?;
    }
    if pos >= bytes.len() || !bytes[pos].is_ascii_whitespace() {
        return None;
    }
    Some((fields[0], fields[1], fields[2], &bytes[pos + 1..]))
}

/// Writes frames as a fakenect dump (11-bit raw, little-endian), as
/// fakenect's `record` would, converting mm with the default zero plane
/// and writing no `device.json` (an older dump); for tests and exports.
pub fn write_dump(dir: &Path, frames: &[DepthFrame], start_wall_s: f64) -> Result<(), FakenectError> {
    write_dump_with(dir, frames, start_wall_s, None)
}

/// `write_dump` for a camera with its own zero plane, stored in `device.json`.
pub fn write_dump_with(
    dir: &Path,
    frames: &[DepthFrame],
    start_wall_s: f64,
    zero_plane: Option<&ZeroPlane>,
) -> Result<(), FakenectError> {
    let plane = zero_plane.copied().unwrap_or(ZeroPlane::KINECT_V1_DEFAULT);
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| FakenectError::Io { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut index = String::new();
    for f in frames {
        let wall = start_wall_s + f.timestamp_us as f64 * 1e-6;
        let name = format!("d-{wall:.6}-{}.pgm", f.index);
        let mut bytes = format!("P5 {} {} 65535\n", f.width, f.height).into_bytes();
        for &d in &f.depth {
            bytes.extend_from_slice(&plane.mm_to_raw(d).to_le_bytes());
        }
        let path = dir.join(&name);
        std::fs::write(&path, bytes).map_err(io(&path))?;
        index.push_str(&name);
        index.push('\n');
        // fakenect interleaves accelerometer snapshots; they must be skipped.
        index.push_str(&format!("a-{wall:.6}-{}.dump\n", f.index));
        std::fs::write(dir.join(format!("a-{wall:.6}-{}.dump", f.index)), [0u8; 20]).map_err(io(dir))?;
    }
    if let Some(z) = zero_plane {
        let path = dir.join("device.json");
        std::fs::write(&path, z.to_device_json()).map_err(io(&path))?;
    }
    let path = dir.join("INDEX.txt");
    std::fs::write(&path, index).map_err(io(&path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_disparity_maps_to_known_distances() {
        // libfreenect's formula with the default zero plane; 2047 is the Kinect's "no reading".
        assert_eq!(raw_to_mm(0), 317);
        assert_eq!(raw_to_mm(2047), 0);
        let d800 = raw_to_mm(800);
        let d1000 = raw_to_mm(1000);
        assert!((1185..1205).contains(&d800), "{d800}");
        assert!((3700..3900).contains(&d1000), "{d1000}");
        for mm in [500u16, 1000, 2000, 3000, 4000] {
            let back = raw_to_mm(mm_to_raw(mm));
            // One raw step is ~3 mm at 1 m and ~40 mm at 4 m.
            let tol = 1 + (mm as f64 * mm as f64 * 2.9e-6) as i32;
            assert!((back as i32 - mm as i32).abs() <= tol, "{mm} -> {back}");
        }
    }

    #[test]
    fn pgm_header_parses_and_rejects() {
        let mut b = b"P5 2 1 65535\n".to_vec();
        b.extend_from_slice(&[1, 0, 2, 0]);
        let (w, h, m, data) = parse_pgm_header(&b).unwrap();
        assert_eq!((w, h, m, data.len()), (2, 1, 65535, 4));
        assert!(parse_pgm_header(b"P6 2 1 255\n").is_none());
        assert!(parse_pgm_header(b"P5 2 x 255\n").is_none());
    }
}
