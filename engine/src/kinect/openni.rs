//! OpenNI2 through its C API: initialize, list devices, open the default
//! device or a URI (`Dummy` opens OpenNI2's built-in synthetic device, which
//! is not in the device list), create and start the depth stream, read
//! frames with their timestamps and pixel format, and shut down in order
//! (stream, device, library) when the last handle drops.
//!
//! OpenNI2 handles are used from one thread at a time (the ingest thread);
//! the wrappers are `Send` but not `Sync`.

use std::ffi::{c_int, c_void, CString};
use std::path::PathBuf;
use std::sync::Arc;

use thiserror::Error;

use super::frame::{CameraModel, CameraOrigin, DepthFrame, DepthSource, Intrinsics, PixelFormat, SourceError};
use super::openni_ffi::{self as ffi, Api, LoadFailure};
use super::usb;

/// The shared object Loupe loads.
pub const OPENNI2_LIBRARY: &str = "libOpenNI2.so.0";
/// The Debian package that ships it (with the PS1080, PSLink, file and Dummy drivers).
pub const OPENNI2_DEBIAN_PACKAGE: &str = "libopenni2-0";
/// OpenNI2's URI for its built-in synthetic device.
pub const DUMMY_URI: &str = "Dummy";

#[derive(Debug, Error)]
pub enum OpenNiError {
    #[error(
        "OpenNI2 library {library} could not be loaded ({reason}); install the Debian package {package} \
         (apt-get install {package})"
    )]
    LibraryMissing { library: String, reason: String, package: &'static str },
    #[error("OpenNI2 library {library} has no symbol {symbol} ({reason}); expected OpenNI 2.2 (Debian {package})")]
    MissingSymbol { library: String, symbol: &'static str, reason: String, package: &'static str },
    #[error("OpenNI2 {call} failed with {status_name} ({status}): {detail}")]
    Call { call: &'static str, status: i32, status_name: &'static str, detail: String },
    #[error("OpenNI2 could not open device {uri}: {detail}. {advice}")]
    Open { uri: String, detail: String, advice: String },
    #[error("OpenNI2 device {uri} has no depth sensor")]
    NoDepthSensor { uri: String },
    #[error(
        "OpenNI2 device {uri} has no depth mode {width}x{height} in DEPTH_1_MM or DEPTH_100_UM; it offers {offered}"
    )]
    NoSuchMode { uri: String, width: u32, height: u32, offered: String },
    #[error("OpenNI2 frame from {uri}: {field} is {found}, expected {expected}")]
    BadFrame { uri: String, field: &'static str, found: String, expected: String },
    #[error("OpenNI2 device {uri}: no frame within {waited_ms} ms")]
    Timeout { uri: String, waited_ms: u64 },
}

/// A description of a device from `oniGetDeviceList` or `oniDeviceGetInfo`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceInfo {
    pub uri: String,
    pub vendor: String,
    pub name: String,
    pub usb_vendor_id: u16,
    pub usb_product_id: u16,
}

/// A depth video mode a device offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VideoMode {
    /// OpenNI2's `OniPixelFormat` code.
    pub pixel_format: i32,
    pub width: u32,
    pub height: u32,
    pub fps: u32,
}

impl VideoMode {
    fn depth_format(&self) -> Option<PixelFormat> {
        match self.pixel_format {
            ffi::ONI_PIXEL_FORMAT_DEPTH_1_MM => Some(PixelFormat::Depth1Mm),
            ffi::ONI_PIXEL_FORMAT_DEPTH_100_UM => Some(PixelFormat::Depth100Um),
            _ => None,
        }
    }
}

/// One initialization of OpenNI2 (`oniInitialize`); the matching
/// `oniShutdown` runs when the last clone, device and stream are gone.
#[derive(Clone)]
pub struct OpenNi {
    rt: Arc<Runtime>,
}

struct Runtime {
    api: Api,
    drivers: Vec<PathBuf>,
}

impl Drop for Runtime {
    fn drop(&mut self) {
        // SAFETY: every device and stream holds an Arc to this runtime, so
        // none is left open when it drops.
        unsafe { (self.api.shutdown)() }
    }
}

fn load_error(library: &str, f: LoadFailure) -> OpenNiError {
    match f {
        LoadFailure::Library(reason) => {
            OpenNiError::LibraryMissing { library: library.to_string(), reason, package: OPENNI2_DEBIAN_PACKAGE }
        }
        LoadFailure::Symbol { symbol, reason } => {
            OpenNiError::MissingSymbol { library: library.to_string(), symbol, reason, package: OPENNI2_DEBIAN_PACKAGE }
        }
    }
}

impl OpenNi {
    /// Loads `libOpenNI2.so.0` and initializes it.
    pub fn load() -> Result<OpenNi, OpenNiError> {
        OpenNi::load_from(OPENNI2_LIBRARY)
    }

    /// Loads OpenNI2 from `library` (a name for the loader's search, or a path).
    pub fn load_from(library: &str) -> Result<OpenNi, OpenNiError> {
        let api = Api::load(library).map_err(|f| load_error(library, f))?;
        let drivers = api.driver_dir().map(|d| ffi::pin_drivers(&d)).unwrap_or_default();
        // SAFETY: plain call; the version constant is the one the structs above match.
        let status = unsafe { (api.initialize)(ffi::ONI_API_VERSION) };
        if status != ffi::ONI_STATUS_OK {
            let detail = api.extended_error();
            // SAFETY: OpenNI2 counts initializations; a failed one still needs its shutdown.
            unsafe { (api.shutdown)() };
            return Err(call_error("oniInitialize", status, detail));
        }
        Ok(OpenNi { rt: Arc::new(Runtime { api, drivers }) })
    }

    /// The library's version (major, minor, maintenance, build).
    pub fn version(&self) -> (i32, i32, i32, i32) {
        // SAFETY: plain call returning a struct by value.
        let v = unsafe { (self.rt.api.get_version)() };
        (v.major, v.minor, v.maintenance, v.build)
    }

    /// Where the library was loaded from, when the loader says.
    pub fn library_path(&self) -> Option<PathBuf> {
        self.rt.api.path.clone()
    }

    /// The driver files found beside the library.
    pub fn drivers(&self) -> &[PathBuf] {
        &self.rt.drivers
    }

    /// `oniGetDeviceList`: the connected devices (the Dummy device is not listed).
    pub fn devices(&self) -> Result<Vec<DeviceInfo>, OpenNiError> {
        let api = &self.rt.api;
        let mut list: *mut ffi::OniDeviceInfo = std::ptr::null_mut();
        let mut n: c_int = 0;
        // SAFETY: OpenNI2 allocates the list; it is released below.
        let status = unsafe { (api.get_device_list)(&mut list, &mut n) };
        if status != ffi::ONI_STATUS_OK {
            return Err(call_error("oniGetDeviceList", status, api.extended_error()));
        }
        let mut out = Vec::new();
        if !list.is_null() {
            for i in 0..n.max(0) as usize {
                // SAFETY: the list holds `n` entries.
                out.push(device_info(unsafe { &*list.add(i) }));
            }
            // SAFETY: releasing the list OpenNI2 gave us, once.
            unsafe { (api.release_device_list)(list) };
        }
        Ok(out)
    }

    /// `oniDeviceOpen` on `uri`, or on the first device when `None`. When
    /// that fails, the error says which depth cameras USB sees and which
    /// OpenNI2 driver each needs.
    pub fn open(&self, uri: Option<&str>) -> Result<Device, OpenNiError> {
        let api = &self.rt.api;
        let shown = uri.unwrap_or("(default device)").to_string();
        let c_uri = match uri {
            Some(u) => Some(CString::new(u).map_err(|_| OpenNiError::Open {
                uri: shown.clone(),
                detail: "the URI contains a NUL byte".into(),
                advice: String::new(),
            })?),
            None => None,
        };
        let mut handle: ffi::DeviceHandle = std::ptr::null_mut();
        let ptr = c_uri.as_ref().map_or(std::ptr::null(), |c| c.as_ptr());
        // SAFETY: a NUL-terminated URI (or null for any device) and an out pointer.
        let status = unsafe { (api.device_open)(ptr, &mut handle) };
        if status != ffi::ONI_STATUS_OK || handle.is_null() {
            let mut detail = api.extended_error();
            if detail.trim().is_empty() {
                detail = ffi::status_name(status).to_string();
            }
            let advice = match usb::scan() {
                Ok(cams) => usb::advice(&cams),
                Err(e) => format!("USB enumeration failed too: {e}"),
            };
            return Err(OpenNiError::Open { uri: shown, detail: detail.trim().to_string(), advice });
        }
        let mut raw: ffi::OniDeviceInfo = empty_info();
        // SAFETY: a valid handle and an out struct of the declared layout.
        let info = if unsafe { (api.device_get_info)(handle, &mut raw) } == ffi::ONI_STATUS_OK {
            device_info(&raw)
        } else {
            DeviceInfo { uri: shown, vendor: String::new(), name: String::new(), usb_vendor_id: 0, usb_product_id: 0 }
        };
        Ok(Device { inner: Arc::new(DeviceInner { rt: self.rt.clone(), handle, info }) })
    }
}

fn empty_info() -> ffi::OniDeviceInfo {
    ffi::OniDeviceInfo {
        uri: [0; ffi::ONI_MAX_STR],
        vendor: [0; ffi::ONI_MAX_STR],
        name: [0; ffi::ONI_MAX_STR],
        usb_vendor_id: 0,
        usb_product_id: 0,
    }
}

fn device_info(raw: &ffi::OniDeviceInfo) -> DeviceInfo {
    DeviceInfo {
        uri: ffi::c_field(&raw.uri),
        vendor: ffi::c_field(&raw.vendor),
        name: ffi::c_field(&raw.name),
        usb_vendor_id: raw.usb_vendor_id,
        usb_product_id: raw.usb_product_id,
    }
}

fn call_error(call: &'static str, status: i32, detail: String) -> OpenNiError {
    let detail = if detail.trim().is_empty() { "no extended error".to_string() } else { detail.trim().to_string() };
    OpenNiError::Call { call, status, status_name: ffi::status_name(status), detail }
}

/// An open device; closed (`oniDeviceClose`) when it and its streams drop.
pub struct Device {
    inner: Arc<DeviceInner>,
}

struct DeviceInner {
    rt: Arc<Runtime>,
    handle: ffi::DeviceHandle,
    info: DeviceInfo,
}

// SAFETY: OpenNI2 device handles may be used from any thread; Loupe uses
// each from one thread at a time (no `Sync`).
unsafe impl Send for DeviceInner {}
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: the last stream of this device is already destroyed.
        unsafe { (self.rt.api.device_close)(self.handle) };
    }
}

impl Device {
    pub fn info(&self) -> &DeviceInfo {
        &self.inner.info
    }

    /// The depth modes the device offers (`oniDeviceGetSensorInfo`).
    pub fn depth_modes(&self) -> Vec<VideoMode> {
        let api = &self.inner.rt.api;
        // SAFETY: a valid handle; the returned info is owned by the device.
        let info = unsafe { (api.device_get_sensor_info)(self.inner.handle, ffi::ONI_SENSOR_DEPTH) };
        if info.is_null() {
            return Vec::new();
        }
        // SAFETY: `info` points to a live OniSensorInfo with that many modes.
        unsafe {
            let info = &*info;
            (0..info.num_supported_video_modes.max(0) as usize)
                .map(|i| {
                    let m = *info.supported_video_modes.add(i);
                    VideoMode {
                        pixel_format: m.pixel_format,
                        width: m.resolution_x.max(0) as u32,
                        height: m.resolution_y.max(0) as u32,
                        fps: m.fps.max(0) as u32,
                    }
                })
                .collect()
        }
    }

    /// Creates and starts the depth stream, in the device's default mode or
    /// in a millimetre mode of the given size.
    pub fn start_depth(&self, size: Option<(u32, u32)>) -> Result<DepthStream, OpenNiError> {
        let api = &self.inner.rt.api;
        let uri = self.inner.info.uri.clone();
        let modes = self.depth_modes();
        if modes.is_empty() {
            return Err(OpenNiError::NoDepthSensor { uri });
        }
        let chosen = match size {
            Some((w, h)) => Some(
                *modes.iter().find(|m| m.width == w && m.height == h && m.depth_format().is_some()).ok_or_else(
                    || OpenNiError::NoSuchMode {
                        uri: uri.clone(),
                        width: w,
                        height: h,
                        offered: modes
                            .iter()
                            .map(|m| format!("{}x{}@{} format {}", m.width, m.height, m.fps, m.pixel_format))
                            .collect::<Vec<_>>()
                            .join(", "),
                    },
                )?,
            ),
            None => None,
        };
        let mut handle: ffi::StreamHandle = std::ptr::null_mut();
        // SAFETY: a valid device handle and an out pointer.
        let status = unsafe { (api.device_create_stream)(self.inner.handle, ffi::ONI_SENSOR_DEPTH, &mut handle) };
        if status != ffi::ONI_STATUS_OK || handle.is_null() {
            return Err(call_error("oniDeviceCreateStream", status, api.extended_error()));
        }
        let stream = DepthStream { device: self.inner.clone(), handle, started: false };
        // A device with a single mode is already in it (the Dummy driver
        // does not implement setting the mode at all).
        if let Some(m) = chosen.filter(|_| modes.len() > 1) {
            let mode = ffi::OniVideoMode {
                pixel_format: m.pixel_format,
                resolution_x: m.width as c_int,
                resolution_y: m.height as c_int,
                fps: m.fps as c_int,
            };
            // SAFETY: the property takes an OniVideoMode of exactly this size.
            let status = unsafe {
                (api.stream_set_property)(
                    handle,
                    ffi::ONI_STREAM_PROPERTY_VIDEO_MODE,
                    &mode as *const ffi::OniVideoMode as *const c_void,
                    std::mem::size_of::<ffi::OniVideoMode>() as c_int,
                )
            };
            if status != ffi::ONI_STATUS_OK {
                return Err(call_error("oniStreamSetProperty(VIDEO_MODE)", status, api.extended_error()));
            }
        }
        let mut stream = stream;
        // SAFETY: a valid stream handle.
        let status = unsafe { (api.stream_start)(handle) };
        if status != ffi::ONI_STATUS_OK {
            return Err(call_error("oniStreamStart", status, api.extended_error()));
        }
        stream.started = true;
        Ok(stream)
    }
}

/// A started depth stream; stopped and destroyed when dropped.
pub struct DepthStream {
    device: Arc<DeviceInner>,
    handle: ffi::StreamHandle,
    started: bool,
}

// SAFETY: as for devices: used from one thread at a time.
unsafe impl Send for DepthStream {}

/// How long a driver's frame thread may take to notice a stop. OpenNI2's
/// Dummy driver only clears a flag in `stop` and never joins its thread,
/// which sleeps 33 ms between frames: destroying the stream sooner frees
/// memory that thread still reads.
const STOP_SETTLE: std::time::Duration = std::time::Duration::from_millis(100);

impl Drop for DepthStream {
    fn drop(&mut self) {
        let api = &self.device.rt.api;
        // SAFETY: the handle is valid and destroyed exactly once, before its device closes.
        unsafe {
            if self.started {
                (api.stream_stop)(self.handle);
                std::thread::sleep(STOP_SETTLE);
            }
            (api.stream_destroy)(self.handle);
        }
    }
}

/// Releases a frame however its reading ends.
struct FrameGuard<'a> {
    api: &'a Api,
    frame: *mut ffi::OniFrame,
}

impl Drop for FrameGuard<'_> {
    fn drop(&mut self) {
        // SAFETY: the frame came from oniStreamReadFrame and is released once.
        unsafe { (self.api.frame_release)(self.frame) }
    }
}

impl DepthStream {
    /// Waits up to `timeout_ms` for the next frame and copies it out in mm.
    pub fn read(&mut self, timeout_ms: u64) -> Result<DepthFrame, OpenNiError> {
        let api = &self.device.rt.api;
        let uri = &self.device.info.uri;
        let mut handle = self.handle;
        let mut which: c_int = -1;
        // SAFETY: an array of one valid stream handle and an out index.
        let status =
            unsafe { (api.wait_for_any_stream)(&mut handle, 1, &mut which, timeout_ms.min(i32::MAX as u64) as c_int) };
        if status == ffi::ONI_STATUS_TIME_OUT {
            return Err(OpenNiError::Timeout { uri: uri.clone(), waited_ms: timeout_ms });
        }
        if status != ffi::ONI_STATUS_OK {
            return Err(call_error("oniWaitForAnyStream", status, api.extended_error()));
        }
        let mut raw: *mut ffi::OniFrame = std::ptr::null_mut();
        // SAFETY: a started stream with a frame ready, and an out pointer.
        let status = unsafe { (api.stream_read_frame)(self.handle, &mut raw) };
        if status != ffi::ONI_STATUS_OK || raw.is_null() {
            return Err(call_error("oniStreamReadFrame", status, api.extended_error()));
        }
        let guard = FrameGuard { api, frame: raw };
        // SAFETY: OpenNI2 keeps the frame alive until it is released by the guard.
        let f = unsafe { &*guard.frame };
        let bad = |field: &'static str, found: String, expected: String| OpenNiError::BadFrame {
            uri: uri.clone(),
            field,
            found,
            expected,
        };
        let format = match f.video_mode.pixel_format {
            ffi::ONI_PIXEL_FORMAT_DEPTH_1_MM => PixelFormat::Depth1Mm,
            ffi::ONI_PIXEL_FORMAT_DEPTH_100_UM => PixelFormat::Depth100Um,
            other => {
                return Err(bad("pixelFormat", other.to_string(), "DEPTH_1_MM (100) or DEPTH_100_UM (101)".into()))
            }
        };
        if f.width <= 0 || f.height <= 0 || f.width > 4096 || f.height > 4096 {
            return Err(bad("width x height", format!("{}x{}", f.width, f.height), "1..4096 each".into()));
        }
        let (w, h) = (f.width as usize, f.height as usize);
        let stride = if f.stride > 0 { f.stride as usize } else { w * 2 };
        if stride < w * 2 || (f.data_size.max(0) as usize) < stride * (h - 1) + w * 2 || f.data.is_null() {
            return Err(bad(
                "dataSize",
                format!("{} (stride {})", f.data_size, f.stride),
                format!("at least {} for {w}x{h} 16-bit pixels", stride * (h - 1) + w * 2),
            ));
        }
        let mut depth = Vec::with_capacity(w * h);
        for y in 0..h {
            // SAFETY: the row lies inside `dataSize` bytes (checked above);
            // unaligned reads because OpenNI2 promises no alignment.
            let row = unsafe { (f.data as *const u8).add(y * stride) };
            for x in 0..w {
                let v = unsafe { std::ptr::read_unaligned(row.add(x * 2) as *const u16) };
                depth.push(match format {
                    PixelFormat::Depth100Um => ((v as u32 + 5) / 10) as u16,
                    _ => v,
                });
            }
        }
        Ok(DepthFrame {
            width: w as u32,
            height: h as u32,
            timestamp_us: f.timestamp,
            index: f.frame_index.max(0) as u32,
            format,
            depth,
        })
    }

    pub fn uri(&self) -> &str {
        &self.device.info.uri
    }

    /// The depth stream's horizontal and vertical fields of view (radians),
    /// as the driver reports them; `None` where it reports none or nonsense.
    pub fn fov(&self) -> Option<(f64, f64)> {
        let api = &self.device.rt.api;
        let get = |id: c_int| {
            let mut v: f32 = 0.0;
            let mut size = std::mem::size_of::<f32>() as c_int;
            // SAFETY: a valid stream handle; both FOV properties are one float.
            let status =
                unsafe { (api.stream_get_property)(self.handle, id, &mut v as *mut f32 as *mut c_void, &mut size) };
            let ok = status == ffi::ONI_STATUS_OK && size == std::mem::size_of::<f32>() as c_int;
            (ok && v.is_finite() && v > 0.05 && v < 3.0).then_some(v as f64)
        };
        Some((get(ffi::ONI_STREAM_PROPERTY_HORIZONTAL_FOV)?, get(ffi::ONI_STREAM_PROPERTY_VERTICAL_FOV)?))
    }
}

/// OpenNI2 as a `DepthSource`: opens `uri` (or the default device), reads
/// with a timeout so an unplugged device never blocks the ingest thread,
/// and reopens on request.
pub struct OpenNiSource {
    ni: OpenNi,
    uri: Option<String>,
    size: Option<(u32, u32)>,
    timeout_ms: u64,
    stream: Option<DepthStream>,
}

impl OpenNiSource {
    pub fn open(ni: OpenNi, uri: Option<&str>, size: Option<(u32, u32)>) -> Result<OpenNiSource, OpenNiError> {
        let mut s = OpenNiSource { ni, uri: uri.map(str::to_string), size, timeout_ms: 2000, stream: None };
        s.start()?;
        Ok(s)
    }

    fn start(&mut self) -> Result<(), OpenNiError> {
        let device = self.ni.open(self.uri.as_deref())?;
        self.stream = Some(device.start_depth(self.size)?);
        Ok(())
    }
}

impl DepthSource for OpenNiSource {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        let name = self.name();
        let Some(stream) = self.stream.as_mut() else {
            return Err(SourceError::Disconnected { source_name: name, reason: "the stream is closed".into() });
        };
        match stream.read(self.timeout_ms) {
            Ok(f) => Ok(Some(f)),
            Err(OpenNiError::Timeout { waited_ms, .. }) => Err(SourceError::Timeout { source_name: name, waited_ms }),
            Err(e) => Err(SourceError::Disconnected { source_name: name, reason: e.to_string() }),
        }
    }

    fn close(&mut self) {
        self.stream = None;
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        self.stream = None;
        self.start().map_err(|e| SourceError::Disconnected { source_name: self.name(), reason: e.to_string() })
    }

    fn name(&self) -> String {
        format!("openni2 {}", self.uri.as_deref().unwrap_or("(default device)"))
    }

    fn camera(&self, width: u32, height: u32) -> CameraModel {
        match self.stream.as_ref().and_then(DepthStream::fov) {
            Some((h, v)) => CameraModel {
                intrinsics: Intrinsics::from_fov(width, height, h, v),
                origin: CameraOrigin::Source(format!(
                    "{}'s depth stream fields of view ({:.1} x {:.1} degrees)",
                    self.name(),
                    h.to_degrees(),
                    v.to_degrees()
                )),
            },
            None => {
                CameraModel::kinect_v1_default(width, height, format!("{} reports no depth field of view", self.name()))
            }
        }
    }
}
