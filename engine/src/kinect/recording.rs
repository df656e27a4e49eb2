//! Loupe's depth recordings (`.ldr`): a versioned header, then one record
//! per frame, then an end marker, every part with its own CRC-32, so a
//! truncated or corrupt file is caught at the frame where it breaks after
//! the frames before it have been delivered.
//!
//! Layout (little-endian):
//! - header, 28 bytes: magic `LOUPEDR\0`, version u16 (2), codec u16 (1),
//!   width u32, height u32, pixel format u16 (OpenNI2 code), reserved u16,
//!   CRC-32 u32 of the 24 bytes before it.
//! - camera (version 2 on), 40 bytes: tag `CAM\0`, the intrinsics the
//!   frames were made with as f64 fx, fy, cx, cy (pixels), CRC-32 u32 of
//!   the 32 bytes. Version 1 files have none and read with the Kinect v1
//!   defaults, marked as such.
//! - frame: tag `FRM\0`, index u32, timestamp µs u64, payload length u32,
//!   payload, CRC-32 u32 of index..payload.
//! - end: tag `END\0`, frame count u32, CRC-32 u32 of the count.
//!
//! Codec 1: each pixel minus its left neighbour (the pixel above for column
//! 0), zigzag-coded, split into a low-byte and a high-byte plane, deflated.
//! Depth varies smoothly, so the high plane is almost all zeros.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use flate2::read::DeflateDecoder;
use flate2::write::DeflateEncoder;
use flate2::{Compression, Crc};
use thiserror::Error;

use super::frame::{CameraModel, CameraOrigin, DepthFrame, Intrinsics, PixelFormat};

pub const MAGIC: [u8; 8] = *b"LOUPEDR\0";
pub const VERSION: u16 = 2;
/// The first version, without the camera block; still read.
pub const VERSION_WITHOUT_CAMERA: u16 = 1;
pub const CODEC_DELTA_DEFLATE: u16 = 1;
const FRAME_TAG: [u8; 4] = *b"FRM\0";
const END_TAG: [u8; 4] = *b"END\0";
const CAMERA_TAG: [u8; 4] = *b"CAM\0";
const HEADER_LEN: u64 = 28;
const CAMERA_LEN: u64 = 40;
/// Where the first frame starts in a file this version writes.
pub const FIRST_FRAME_OFFSET: u64 = HEADER_LEN + CAMERA_LEN;
/// Larger than any depth camera's frame; guards allocations on corrupt input.
pub const MAX_SIDE: u32 = 4096;

#[derive(Debug, Error)]
pub enum RecordingError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a Loupe depth recording: the file starts with {found:?}, expected the magic {expected:?}")]
    Magic { path: PathBuf, found: Vec<u8>, expected: &'static [u8] },
    #[error("{path}: header field {field} is {found}, expected {expected}")]
    Header { path: PathBuf, field: &'static str, found: String, expected: String },
    #[error("{path}: frame {frame} (byte {offset}) is truncated: the file ends inside its {field}")]
    Truncated { path: PathBuf, frame: u64, offset: u64, field: &'static str },
    #[error("{path}: frame {frame} (byte {offset}) is corrupt: {field} is {found}, expected {expected}")]
    Corrupt { path: PathBuf, frame: u64, offset: u64, field: &'static str, found: String, expected: String },
    #[error("{path}: frame {frame} is {width}x{height}, but the recording is {rec_width}x{rec_height}")]
    FrameSize { path: PathBuf, frame: u64, width: u32, height: u32, rec_width: u32, rec_height: u32 },
}

fn crc(parts: &[&[u8]]) -> u32 {
    let mut c = Crc::new();
    for p in parts {
        c.update(p);
    }
    c.sum()
}

/// Codec 1, encoding side.
pub fn encode(width: u32, depth: &[u16]) -> Vec<u8> {
    let w = width as usize;
    let n = depth.len();
    let mut planes = vec![0u8; n * 2];
    for i in 0..n {
        let pred = if i % w != 0 {
            depth[i - 1]
        } else if i >= w {
            depth[i - w]
        } else {
            0
        };
        let d = depth[i].wrapping_sub(pred) as i16;
        let z = ((d << 1) ^ (d >> 15)) as u16;
        planes[i] = z as u8;
        planes[n + i] = (z >> 8) as u8;
    }
    let mut enc = DeflateEncoder::new(Vec::with_capacity(n / 2), Compression::new(3));
    // Writing into a Vec cannot fail.
    let _ = enc.write_all(&planes);
    enc.finish().unwrap_or_default()
}

/// Codec 1, decoding side; `None` when the payload does not inflate to
/// exactly `width * height` pixels.
pub fn decode(width: u32, height: u32, payload: &[u8]) -> Option<Vec<u16>> {
    let n = (width as usize) * (height as usize);
    let mut planes = Vec::with_capacity(n * 2);
    let mut dec = DeflateDecoder::new(payload).take(n as u64 * 2 + 1);
    dec.read_to_end(&mut planes).ok()?;
    if planes.len() != n * 2 {
        return None;
    }
    let w = width as usize;
    let mut depth = vec![0u16; n];
    for i in 0..n {
        let z = planes[i] as u16 | (planes[n + i] as u16) << 8;
        let d = ((z >> 1) as i16) ^ -((z & 1) as i16);
        let pred = if i % w != 0 {
            depth[i - 1]
        } else if i >= w {
            depth[i - w]
        } else {
            0
        };
        depth[i] = pred.wrapping_add(d as u16);
    }
    Some(depth)
}

/// Writes a recording; `finish` writes the end marker (a recording without
/// it reads as truncated).
pub struct RecordingWriter {
    path: PathBuf,
    out: BufWriter<File>,
    width: u32,
    height: u32,
    frames: u32,
}

impl RecordingWriter {
    /// A recording of `width` x `height` frames made with the camera `k`.
    pub fn create(
        path: &Path,
        width: u32,
        height: u32,
        format: PixelFormat,
        k: &Intrinsics,
    ) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io { path: path.to_path_buf(), source };
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(RecordingError::Header {
                path: path.to_path_buf(),
                field: "width x height",
                found: format!("{width}x{height}"),
                expected: format!("1..{MAX_SIDE} each"),
            });
        }
        if !k.is_valid() {
            return Err(RecordingError::Header {
                path: path.to_path_buf(),
                field: "camera intrinsics",
                found: format!("{k:?}"),
                expected: "finite values, focal lengths above 1 px".into(),
            });
        }
        let mut out = BufWriter::new(File::create(path).map_err(io)?);
        let mut h = Vec::with_capacity(HEADER_LEN as usize);
        h.extend_from_slice(&MAGIC);
        h.extend_from_slice(&VERSION.to_le_bytes());
        h.extend_from_slice(&CODEC_DELTA_DEFLATE.to_le_bytes());
        h.extend_from_slice(&width.to_le_bytes());
        h.extend_from_slice(&height.to_le_bytes());
        h.extend_from_slice(&format.code().to_le_bytes());
        h.extend_from_slice(&0u16.to_le_bytes());
        let c = crc(&[&h]);
        h.extend_from_slice(&c.to_le_bytes());
        h.extend_from_slice(&CAMERA_TAG);
        let mut cam = Vec::with_capacity(32);
        for v in [k.fx, k.fy, k.cx, k.cy] {
            cam.extend_from_slice(&v.to_le_bytes());
        }
        h.extend_from_slice(&cam);
        h.extend_from_slice(&crc(&[&cam]).to_le_bytes());
        out.write_all(&h).map_err(io)?;
        Ok(RecordingWriter { path: path.to_path_buf(), out, width, height, frames: 0 })
    }

    pub fn write(&mut self, frame: &DepthFrame) -> Result<(), RecordingError> {
        if frame.width != self.width
            || frame.height != self.height
            || frame.depth.len() != (self.width * self.height) as usize
        {
            return Err(RecordingError::FrameSize {
                path: self.path.clone(),
                frame: self.frames as u64,
                width: frame.width,
                height: frame.height,
                rec_width: self.width,
                rec_height: self.height,
            });
        }
        let payload = encode(self.width, &frame.depth);
        let index = frame.index.to_le_bytes();
        let ts = frame.timestamp_us.to_le_bytes();
        let len = (payload.len() as u32).to_le_bytes();
        let c = crc(&[&index, &ts, &len, &payload]);
        let io = |source| RecordingError::Io { path: self.path.clone(), source };
        for part in [&FRAME_TAG[..], &index, &ts, &len, &payload, &c.to_le_bytes()] {
            self.out.write_all(part).map_err(io)?;
        }
        self.frames += 1;
        Ok(())
    }

    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Writes the end marker and flushes; returns the frame count.
    pub fn finish(mut self) -> Result<u32, RecordingError> {
        let count = self.frames.to_le_bytes();
        let c = crc(&[&count]);
        let io = |source| RecordingError::Io { path: self.path.clone(), source };
        for part in [&END_TAG[..], &count, &c.to_le_bytes()] {
            self.out.write_all(part).map_err(io)?;
        }
        self.out.flush().map_err(io)?;
        Ok(self.frames)
    }
}

/// Reads a recording frame by frame; an iterator that yields the error at
/// the frame where the file breaks, then stops.
pub struct RecordingReader {
    path: PathBuf,
    input: BufReader<File>,
    pub width: u32,
    pub height: u32,
    pub format: PixelFormat,
    /// The stored camera; `None` in a version 1 file.
    pub intrinsics: Option<Intrinsics>,
    offset: u64,
    frame: u64,
    done: bool,
}

/// Reads exactly `buf.len()` bytes; `Ok(false)` when the file ended first.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<bool> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => return Ok(false),
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(true)
}

impl RecordingReader {
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let p = path.to_path_buf();
        let io = |source| RecordingError::Io { path: p.clone(), source };
        let mut input = BufReader::new(File::open(path).map_err(io)?);
        let mut h = [0u8; HEADER_LEN as usize];
        let mut got = 0;
        while got < h.len() {
            match input.read(&mut h[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io(e)),
            }
        }
        if got < 8 || h[..8] != MAGIC {
            return Err(RecordingError::Magic { path: p, found: h[..got.min(8)].to_vec(), expected: &MAGIC });
        }
        if got < h.len() {
            return Err(RecordingError::Header {
                path: p.clone(),
                field: "length",
                found: format!("{got} bytes"),
                expected: format!("a {HEADER_LEN}-byte header"),
            });
        }
        let u16_at = |o: usize| u16::from_le_bytes([h[o], h[o + 1]]);
        let u32_at = |o: usize| u32::from_le_bytes([h[o], h[o + 1], h[o + 2], h[o + 3]]);
        let header =
            |field, found: String, expected: String| RecordingError::Header { path: p.clone(), field, found, expected };
        let stored = u32_at(24);
        let actual = crc(&[&h[..24]]);
        if stored != actual {
            return Err(header("crc32", format!("{stored:08x}"), format!("{actual:08x} (the header's checksum)")));
        }
        let version = u16_at(8);
        if version != VERSION && version != VERSION_WITHOUT_CAMERA {
            return Err(header("version", version.to_string(), format!("{VERSION_WITHOUT_CAMERA} or {VERSION}")));
        }
        if u16_at(10) != CODEC_DELTA_DEFLATE {
            return Err(header("codec", u16_at(10).to_string(), format!("{CODEC_DELTA_DEFLATE} (delta + deflate)")));
        }
        let (width, height) = (u32_at(12), u32_at(16));
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(header("width x height", format!("{width}x{height}"), format!("1..{MAX_SIDE} each")));
        }
        let format = PixelFormat::from_code(u16_at(20))
            .ok_or_else(|| header("pixel format", u16_at(20).to_string(), "100, 101 or 1011".into()))?;
        let mut offset = HEADER_LEN;
        let mut intrinsics = None;
        if version >= VERSION {
            let mut cam = [0u8; CAMERA_LEN as usize];
            if !read_full(&mut input, &mut cam).map_err(io)? {
                return Err(RecordingError::Truncated { path: p, frame: 0, offset, field: "camera block" });
            }
            if cam[..4] != CAMERA_TAG {
                return Err(header("camera tag", format!("{:?}", &cam[..4]), format!("{CAMERA_TAG:?}")));
            }
            let stored = u32::from_le_bytes([cam[36], cam[37], cam[38], cam[39]]);
            let actual = crc(&[&cam[4..36]]);
            if stored != actual {
                return Err(header("camera crc32", format!("{stored:08x}"), format!("{actual:08x}")));
            }
            let f = |i: usize| f64::from_le_bytes(cam[4 + 8 * i..12 + 8 * i].try_into().unwrap_or_default());
            let k = Intrinsics { fx: f(0), fy: f(1), cx: f(2), cy: f(3) };
            if !k.is_valid() {
                return Err(header("camera intrinsics", format!("{k:?}"), "finite, focal lengths above 1 px".into()));
            }
            intrinsics = Some(k);
            offset += CAMERA_LEN;
        }
        Ok(RecordingReader { path: p, input, width, height, format, intrinsics, offset, frame: 0, done: false })
    }

    /// The camera the frames were made with; a version 1 file says nothing,
    /// and gets the Kinect v1 defaults, marked as such.
    pub fn camera(&self) -> CameraModel {
        match self.intrinsics {
            Some(k) => CameraModel {
                intrinsics: k,
                origin: CameraOrigin::Source(format!("the header of {}", self.path.display())),
            },
            None => CameraModel::kinect_v1_default(
                self.width,
                self.height,
                format!("recording {} is version 1 and stores no camera", self.path.display()),
            ),
        }
    }

    fn truncated(&self, field: &'static str) -> RecordingError {
        RecordingError::Truncated { path: self.path.clone(), frame: self.frame, offset: self.offset, field }
    }

    fn corrupt(&self, field: &'static str, found: String, expected: String) -> RecordingError {
        RecordingError::Corrupt {
            path: self.path.clone(),
            frame: self.frame,
            offset: self.offset,
            field,
            found,
            expected,
        }
    }

    fn read_part(&mut self, buf: &mut [u8], field: &'static str) -> Result<(), RecordingError> {
        match read_full(&mut self.input, buf) {
            Ok(true) => Ok(()),
            Ok(false) => Err(self.truncated(field)),
            Err(source) => Err(RecordingError::Io { path: self.path.clone(), source }),
        }
    }

    /// The next frame, `Ok(None)` after a valid end marker.
    pub fn next_frame(&mut self) -> Result<Option<DepthFrame>, RecordingError> {
        let mut tag = [0u8; 4];
        self.read_part(&mut tag, "record tag (the end marker is missing)")?;
        if tag == END_TAG {
            let mut rest = [0u8; 8];
            self.read_part(&mut rest, "end marker")?;
            let count = u32::from_le_bytes([rest[0], rest[1], rest[2], rest[3]]);
            let stored = u32::from_le_bytes([rest[4], rest[5], rest[6], rest[7]]);
            if stored != crc(&[&rest[..4]]) || count as u64 != self.frame {
                return Err(self.corrupt(
                    "end marker",
                    format!("count {count}"),
                    format!("{} frames, checksummed", self.frame),
                ));
            }
            return Ok(None);
        }
        if tag != FRAME_TAG {
            return Err(self.corrupt("record tag", format!("{tag:?}"), format!("{FRAME_TAG:?} or {END_TAG:?}")));
        }
        let mut fixed = [0u8; 16];
        self.read_part(&mut fixed, "frame header")?;
        let index = u32::from_le_bytes(fixed[0..4].try_into().unwrap_or_default());
        let ts = u64::from_le_bytes(fixed[4..12].try_into().unwrap_or_default());
        let len = u32::from_le_bytes(fixed[12..16].try_into().unwrap_or_default());
        // A deflated frame is never far larger than its raw pixels.
        let limit = self.width as u64 * self.height as u64 * 3 + 1024;
        if len as u64 > limit {
            return Err(self.corrupt("payload length", len.to_string(), format!("at most {limit}")));
        }
        let mut payload = vec![0u8; len as usize];
        self.read_part(&mut payload, "payload")?;
        let mut stored = [0u8; 4];
        self.read_part(&mut stored, "checksum")?;
        let stored = u32::from_le_bytes(stored);
        let actual = crc(&[&fixed, &payload]);
        if stored != actual {
            return Err(self.corrupt("crc32", format!("{stored:08x}"), format!("{actual:08x}")));
        }
        let depth = decode(self.width, self.height, &payload).ok_or_else(|| {
            self.corrupt(
                "payload",
                "a stream that does not inflate".into(),
                format!("{}x{} pixels", self.width, self.height),
            )
        })?;
        self.offset += 4 + 16 + len as u64 + 4;
        self.frame += 1;
        Ok(Some(DepthFrame {
            width: self.width,
            height: self.height,
            timestamp_us: ts,
            index,
            format: self.format,
            depth,
        }))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Iterator for RecordingReader {
    type Item = Result<DepthFrame, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        match self.next_frame() {
            Ok(Some(f)) => Some(Ok(f)),
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(i: u32, w: u32, h: u32) -> DepthFrame {
        let depth = (0..w * h)
            .map(|p| {
                let (x, y) = (p % w, p / w);
                if (x * 7 + y * 3 + i).is_multiple_of(23) {
                    0
                } else {
                    (1500 + x * 3 + y * 2 + i * 11 + (p.wrapping_mul(2654435761) >> 28)) as u16
                }
            })
            .collect();
        DepthFrame {
            width: w,
            height: h,
            timestamp_us: 33_333 * i as u64 + 17,
            index: i,
            format: PixelFormat::Depth1Mm,
            depth,
        }
    }

    #[test]
    fn codec_round_trips_extremes() {
        let depth = vec![0, 65535, 1, 65534, 32768, 0, 0, 12345, 65535, 0, 7, 8];
        assert_eq!(decode(4, 3, &encode(4, &depth)).unwrap(), depth);
        assert!(decode(4, 4, &encode(4, &depth)).is_none(), "wrong pixel count is refused");
    }

    #[test]
    fn truncation_at_a_frame_boundary_is_reported_after_the_frames() {
        let dir = std::env::temp_dir().join(format!("loupe-rec-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.ldr");
        let k = Intrinsics::kinect_v1(16, 8);
        let mut w = RecordingWriter::create(&path, 16, 8, PixelFormat::Depth1Mm, &k).unwrap();
        for i in 0..3 {
            w.write(&frame(i, 16, 8)).unwrap();
        }
        // No finish(): the end marker is missing, as after a crash.
        drop(w);
        let got: Vec<_> = RecordingReader::open(&path).unwrap().collect();
        assert_eq!(got.len(), 4);
        for (i, f) in got[..3].iter().enumerate() {
            assert_eq!(f.as_ref().unwrap(), &frame(i as u32, 16, 8));
        }
        let err = got[3].as_ref().unwrap_err().to_string();
        assert!(err.contains("frame 3") && err.contains("end marker is missing"), "{err}");
        let mut w = RecordingWriter::create(&path, 16, 8, PixelFormat::Depth1Mm, &k).unwrap();
        assert!(w.write(&frame(0, 8, 8)).unwrap_err().to_string().contains("8x8"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_camera_is_stored_and_version_1_files_still_read() {
        let dir = std::env::temp_dir().join(format!("loupe-rec-cam-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cam.ldr");
        let k = Intrinsics { fx: 301.25, fy: 299.5, cx: 161.0, cy: 118.75 };
        let mut w = RecordingWriter::create(&path, 16, 8, PixelFormat::Depth1Mm, &k).unwrap();
        w.write(&frame(0, 16, 8)).unwrap();
        w.finish().unwrap();
        let r = RecordingReader::open(&path).unwrap();
        assert_eq!(r.intrinsics, Some(k));
        assert!(matches!(r.camera().origin, CameraOrigin::Source(_)));
        // The same file as version 1 wrote it: no camera block.
        let bytes = std::fs::read(&path).unwrap();
        let mut v1 = bytes[..24].to_vec();
        v1[8..10].copy_from_slice(&VERSION_WITHOUT_CAMERA.to_le_bytes());
        let c = crc(&[&v1]);
        v1.extend_from_slice(&c.to_le_bytes());
        v1.extend_from_slice(&bytes[FIRST_FRAME_OFFSET as usize..]);
        let old = dir.join("old.ldr");
        std::fs::write(&old, v1).unwrap();
        let mut r = RecordingReader::open(&old).unwrap();
        assert_eq!(r.intrinsics, None);
        let cam = r.camera();
        assert!(cam.describe().contains("version 1") && cam.describe().contains("Kinect v1 defaults"));
        assert_eq!(cam.intrinsics, Intrinsics::kinect_v1(16, 8));
        assert_eq!(r.next_frame().unwrap().unwrap(), frame(0, 16, 8));
        assert!(r.next_frame().unwrap().is_none());
        // Nonsense intrinsics are refused when writing.
        let bad = Intrinsics { fx: f64::NAN, ..k };
        let e = RecordingWriter::create(&path, 16, 8, PixelFormat::Depth1Mm, &bad).err().unwrap().to_string();
        assert!(e.contains("camera intrinsics"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
