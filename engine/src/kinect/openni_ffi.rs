//! The raw OpenNI2 C API (OniCAPI.h, OniCTypes.h, OniCEnums.h of OpenNI
//! 2.2), resolved at run time from `libOpenNI2.so.0` with libloading so that
//! Loupe starts where OpenNI2 is not installed. Only `openni.rs` uses this.
//!
//! Debian's OpenNI2 loads its drivers from `OpenNI2/Drivers` beside the
//! library (/etc/openni2/OpenNI.ini may override it) and unloads them in
//! `oniShutdown`, while the Dummy driver's frame thread may still be asleep
//! inside its code: that crashes the process. Pinning every driver with
//! `RTLD_NODELETE` before the first `oniInitialize` keeps their code mapped.

use std::ffi::{c_char, c_int, c_void, CStr};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use libloading::os::unix::Library as UnixLibrary;
use libloading::Library;

pub const ONI_STATUS_OK: c_int = 0;
pub const ONI_STATUS_TIME_OUT: c_int = 102;
pub const ONI_SENSOR_DEPTH: c_int = 3;
pub const ONI_PIXEL_FORMAT_DEPTH_1_MM: c_int = 100;
pub const ONI_PIXEL_FORMAT_DEPTH_100_UM: c_int = 101;
pub const ONI_STREAM_PROPERTY_HORIZONTAL_FOV: c_int = 1;
pub const ONI_STREAM_PROPERTY_VERTICAL_FOV: c_int = 2;
pub const ONI_STREAM_PROPERTY_VIDEO_MODE: c_int = 3;
/// `ONI_CREATE_API_VERSION(2, 2)`.
pub const ONI_API_VERSION: c_int = 2 * 1000 + 2;
pub const ONI_MAX_STR: usize = 256;

pub type OniStatus = c_int;
pub type DeviceHandle = *mut c_void;
pub type StreamHandle = *mut c_void;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct OniVersion {
    pub major: c_int,
    pub minor: c_int,
    pub maintenance: c_int,
    pub build: c_int,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct OniVideoMode {
    pub pixel_format: c_int,
    pub resolution_x: c_int,
    pub resolution_y: c_int,
    pub fps: c_int,
}

#[repr(C)]
pub struct OniSensorInfo {
    pub sensor_type: c_int,
    pub num_supported_video_modes: c_int,
    pub supported_video_modes: *const OniVideoMode,
}

#[repr(C)]
pub struct OniDeviceInfo {
    pub uri: [c_char; ONI_MAX_STR],
    pub vendor: [c_char; ONI_MAX_STR],
    pub name: [c_char; ONI_MAX_STR],
    pub usb_vendor_id: u16,
    pub usb_product_id: u16,
}

#[repr(C)]
pub struct OniFrame {
    pub data_size: c_int,
    pub data: *mut c_void,
    pub sensor_type: c_int,
    pub timestamp: u64,
    pub frame_index: c_int,
    pub width: c_int,
    pub height: c_int,
    pub video_mode: OniVideoMode,
    pub cropping_enabled: c_int,
    pub crop_origin_x: c_int,
    pub crop_origin_y: c_int,
    pub stride: c_int,
}

// The sizes a C compiler gives these structs on x86-64 Linux (checked with
// g++ against Debian's headers).
const _: () = assert!(std::mem::size_of::<OniFrame>() == 80);
const _: () = assert!(std::mem::size_of::<OniDeviceInfo>() == 772);
const _: () = assert!(std::mem::size_of::<OniVideoMode>() == 16);

/// A C string field of a struct (`char[256]`), never reading past its end.
pub fn c_field(field: &[c_char]) -> String {
    let bytes: Vec<u8> = field.iter().take_while(|&&c| c != 0).map(|&c| c as u8).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The OpenNI2 name of a status code, for messages.
pub fn status_name(status: c_int) -> &'static str {
    match status {
        0 => "ONI_STATUS_OK",
        1 => "ONI_STATUS_ERROR",
        2 => "ONI_STATUS_NOT_IMPLEMENTED",
        3 => "ONI_STATUS_NOT_SUPPORTED",
        4 => "ONI_STATUS_BAD_PARAMETER",
        5 => "ONI_STATUS_OUT_OF_FLOW",
        6 => "ONI_STATUS_NO_DEVICE",
        102 => "ONI_STATUS_TIME_OUT",
        _ => "unknown status",
    }
}

/// The entry points Loupe calls, copied out of the library; valid while
/// `_lib` is loaded, which is as long as this struct lives.
pub struct Api {
    pub path: Option<PathBuf>,
    pub initialize: unsafe extern "C" fn(c_int) -> OniStatus,
    pub shutdown: unsafe extern "C" fn(),
    pub get_version: unsafe extern "C" fn() -> OniVersion,
    pub get_extended_error: unsafe extern "C" fn() -> *const c_char,
    pub get_device_list: unsafe extern "C" fn(*mut *mut OniDeviceInfo, *mut c_int) -> OniStatus,
    pub release_device_list: unsafe extern "C" fn(*mut OniDeviceInfo) -> OniStatus,
    pub device_open: unsafe extern "C" fn(*const c_char, *mut DeviceHandle) -> OniStatus,
    pub device_close: unsafe extern "C" fn(DeviceHandle) -> OniStatus,
    pub device_get_info: unsafe extern "C" fn(DeviceHandle, *mut OniDeviceInfo) -> OniStatus,
    pub device_get_sensor_info: unsafe extern "C" fn(DeviceHandle, c_int) -> *const OniSensorInfo,
    pub device_create_stream: unsafe extern "C" fn(DeviceHandle, c_int, *mut StreamHandle) -> OniStatus,
    pub stream_destroy: unsafe extern "C" fn(StreamHandle),
    pub stream_start: unsafe extern "C" fn(StreamHandle) -> OniStatus,
    pub stream_stop: unsafe extern "C" fn(StreamHandle),
    pub stream_set_property: unsafe extern "C" fn(StreamHandle, c_int, *const c_void, c_int) -> OniStatus,
    pub stream_get_property: unsafe extern "C" fn(StreamHandle, c_int, *mut c_void, *mut c_int) -> OniStatus,
    pub stream_read_frame: unsafe extern "C" fn(StreamHandle, *mut *mut OniFrame) -> OniStatus,
    pub wait_for_any_stream: unsafe extern "C" fn(*mut StreamHandle, c_int, *mut c_int, c_int) -> OniStatus,
    pub frame_release: unsafe extern "C" fn(*mut OniFrame),
    _lib: Library,
}

/// Why the library or one of its symbols could not be had.
pub enum LoadFailure {
    Library(String),
    Symbol { symbol: &'static str, reason: String },
}

impl Api {
    pub fn load(library: &str) -> Result<Api, LoadFailure> {
        // SAFETY: loading runs the library's initialisers; OpenNI2's only
        // set up its own globals.
        let lib = unsafe { Library::new(library) }.map_err(|e| LoadFailure::Library(e.to_string()))?;
        macro_rules! sym {
            ($name:literal) => {{
                // SAFETY: the type is the one OniCAPI.h declares for this name.
                let s = unsafe { lib.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| LoadFailure::Symbol { symbol: $name, reason: e.to_string() })?;
                *s
            }};
        }
        let initialize: unsafe extern "C" fn(c_int) -> OniStatus = sym!("oniInitialize");
        let path = library_path(initialize as *const c_void);
        Ok(Api {
            path,
            initialize,
            shutdown: sym!("oniShutdown"),
            get_version: sym!("oniGetVersion"),
            get_extended_error: sym!("oniGetExtendedError"),
            get_device_list: sym!("oniGetDeviceList"),
            release_device_list: sym!("oniReleaseDeviceList"),
            device_open: sym!("oniDeviceOpen"),
            device_close: sym!("oniDeviceClose"),
            device_get_info: sym!("oniDeviceGetInfo"),
            device_get_sensor_info: sym!("oniDeviceGetSensorInfo"),
            device_create_stream: sym!("oniDeviceCreateStream"),
            stream_destroy: sym!("oniStreamDestroy"),
            stream_start: sym!("oniStreamStart"),
            stream_stop: sym!("oniStreamStop"),
            stream_set_property: sym!("oniStreamSetProperty"),
            stream_get_property: sym!("oniStreamGetProperty"),
            stream_read_frame: sym!("oniStreamReadFrame"),
            wait_for_any_stream: sym!("oniWaitForAnyStream"),
            frame_release: sym!("oniFrameRelease"),
            _lib: lib,
        })
    }

    /// `oniGetExtendedError`, empty when OpenNI2 has nothing to add.
    pub fn extended_error(&self) -> String {
        // SAFETY: OpenNI2 returns a NUL-terminated string it owns (or null).
        unsafe {
            let p = (self.get_extended_error)();
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        }
    }

    /// The folder OpenNI2 loads its drivers from, as Debian lays it out.
    pub fn driver_dir(&self) -> Option<PathBuf> {
        Some(self.path.as_ref()?.parent()?.join("OpenNI2").join("Drivers"))
    }
}

/// The file a loaded symbol came from.
fn library_path(symbol: *const c_void) -> Option<PathBuf> {
    // SAFETY: dladdr only reads the loader's tables; `info` is plain data.
    unsafe {
        let mut info: libc::Dl_info = std::mem::zeroed();
        if libc::dladdr(symbol, &mut info) == 0 || info.dli_fname.is_null() {
            return None;
        }
        let name = CStr::from_ptr(info.dli_fname).to_string_lossy().into_owned();
        std::fs::canonicalize(&name).ok().or(Some(PathBuf::from(name)))
    }
}

/// Drivers pinned so far, kept for the life of the process.
static PINNED: OnceLock<Mutex<Vec<(PathBuf, UnixLibrary)>>> = OnceLock::new();

/// Loads every driver in `dir` with `RTLD_NODELETE` (once per file), so
/// `oniShutdown` cannot unmap code that a driver thread still runs. Returns
/// the driver files found.
pub fn pin_drivers(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return found };
    let pinned = PINNED.get_or_init(|| Mutex::new(Vec::new()));
    let mut pinned = pinned.lock().unwrap_or_else(|e| e.into_inner());
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if !(name.starts_with("lib") && name.contains(".so")) {
            continue;
        }
        found.push(path.clone());
        if pinned.iter().any(|(p, _)| *p == path) {
            continue;
        }
        // SAFETY: these are the driver libraries OpenNI2 itself would load;
        // their initialisers only register globals.
        if let Ok(lib) = unsafe { UnixLibrary::open(Some(&path), libc::RTLD_NOW | libc::RTLD_NODELETE) } {
            pinned.push((path, lib));
        }
    }
    found.sort();
    found
}
