//! USB enumeration (rusb) of the depth cameras Loupe knows, so that when
//! OpenNI2 cannot open a device the message names the camera that is
//! plugged in and the OpenNI2 driver it needs. Debian's libopenni2-0 ships
//! the PS1080 driver (PrimeSense, ASUS Xtion) and none for the Kinect.

use rusb::UsbContext;
use thiserror::Error;

/// A camera model and the OpenNI2 driver that serves it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KnownCamera {
    pub vendor_id: u16,
    /// `None` matches any product of the vendor.
    pub product_id: Option<u16>,
    pub name: &'static str,
    /// The OpenNI2 driver that opens it.
    pub driver: &'static str,
    /// Whether Debian's libopenni2-0 ships that driver.
    pub driver_in_debian: bool,
}

const FREENECT: &str = "libfreenect's OpenNI2 driver (libFreenectDriver.so, built from libfreenect with \
                        -DBUILD_OPENNI2_DRIVER=ON, copied into OpenNI2/Drivers)";
const PS1080: &str = "PS1080 (libPS1080.so in OpenNI2/Drivers, shipped by libopenni2-0)";

/// Specific products first: the first match wins.
pub const KNOWN_CAMERAS: &[KnownCamera] = &[
    KnownCamera {
        vendor_id: 0x045e,
        product_id: Some(0x02ae),
        name: "Microsoft Kinect for Xbox 360 (v1) camera",
        driver: FREENECT,
        driver_in_debian: false,
    },
    KnownCamera {
        vendor_id: 0x045e,
        product_id: Some(0x02bf),
        name: "Microsoft Kinect for Windows (v1) camera",
        driver: FREENECT,
        driver_in_debian: false,
    },
    KnownCamera {
        vendor_id: 0x045e,
        product_id: Some(0x02b0),
        name: "Microsoft Kinect (v1) motor: the camera itself is not enumerated (check its power supply)",
        driver: FREENECT,
        driver_in_debian: false,
    },
    KnownCamera {
        vendor_id: 0x045e,
        product_id: Some(0x02c4),
        name: "Microsoft Kinect v2 camera",
        driver: "libfreenect2's OpenNI2 driver (libfreenect2-openni2.so)",
        driver_in_debian: false,
    },
    KnownCamera {
        vendor_id: 0x1d27,
        product_id: Some(0x0600),
        name: "PrimeSense PS1080 sensor (Carmine 1.08, ASUS Xtion PRO)",
        driver: PS1080,
        driver_in_debian: true,
    },
    KnownCamera {
        vendor_id: 0x1d27,
        product_id: Some(0x0601),
        name: "PrimeSense PS1080 sensor (Carmine 1.09, ASUS Xtion PRO LIVE)",
        driver: PS1080,
        driver_in_debian: true,
    },
    KnownCamera {
        vendor_id: 0x1d27,
        product_id: None,
        name: "PrimeSense / ASUS Xtion depth sensor",
        driver: "PS1080 or PSLink (shipped by libopenni2-0)",
        driver_in_debian: true,
    },
    KnownCamera {
        vendor_id: 0x2bc5,
        product_id: None,
        name: "Orbbec depth camera",
        driver: "Orbbec's OpenNI2 driver (liborbbec.so, from Orbbec's OpenNI2 SDK)",
        driver_in_debian: false,
    },
];

/// The known camera with this USB id, if any.
pub fn identify(vendor_id: u16, product_id: u16) -> Option<&'static KnownCamera> {
    KNOWN_CAMERAS.iter().find(|k| k.vendor_id == vendor_id && k.product_id.is_none_or(|p| p == product_id))
}

/// A known depth camera seen on the bus.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UsbCamera {
    pub vendor_id: u16,
    pub product_id: u16,
    pub bus: u8,
    pub address: u8,
    pub model: &'static KnownCamera,
}

impl UsbCamera {
    /// One line: what it is, where, and what OpenNI2 needs to open it.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:04x}:{:04x}) on USB bus {} address {}: needs {}{}",
            self.model.name,
            self.vendor_id,
            self.product_id,
            self.bus,
            self.address,
            self.model.driver,
            if self.model.driver_in_debian { "" } else { "; Debian has no package for it" }
        )
    }
}

#[derive(Debug, Error)]
pub enum UsbError {
    #[error("USB enumeration (libusb) failed: {0}; is /dev/bus/usb readable?")]
    Enumerate(String),
}

/// The known depth cameras on the USB bus, from their device descriptors.
pub fn scan() -> Result<Vec<UsbCamera>, UsbError> {
    // A context of its own: rusb's global one panics where libusb cannot
    // start (no /dev/bus/usb in a container).
    let context = rusb::Context::new().map_err(|e| UsbError::Enumerate(e.to_string()))?;
    let devices = context.devices().map_err(|e| UsbError::Enumerate(e.to_string()))?;
    let mut out = Vec::new();
    for d in devices.iter() {
        let Ok(desc) = d.device_descriptor() else { continue };
        if let Some(model) = identify(desc.vendor_id(), desc.product_id()) {
            out.push(UsbCamera {
                vendor_id: desc.vendor_id(),
                product_id: desc.product_id(),
                bus: d.bus_number(),
                address: d.address(),
                model,
            });
        }
    }
    Ok(out)
}

/// What to tell a person whose OpenNI2 open failed, given the cameras seen.
pub fn advice(cameras: &[UsbCamera]) -> String {
    if cameras.is_empty() {
        return "No known depth camera is on the USB bus (looked for Kinect 045e:02ae, PrimeSense/Xtion 1d27:*, \
                Orbbec 2bc5:*); the URI \"Dummy\" opens OpenNI2's synthetic device"
            .to_string();
    }
    let lines: Vec<String> = cameras.iter().map(UsbCamera::describe).collect();
    format!("USB sees: {}", lines.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifies_kinect_xtion_and_unknown_devices() {
        let k = identify(0x045e, 0x02ae).unwrap();
        assert!(k.name.contains("Kinect") && k.name.contains("v1"));
        assert!(!k.driver_in_debian && k.driver.contains("libfreenect"));
        let x = identify(0x1d27, 0x0601).unwrap();
        assert!(x.driver_in_debian && x.driver.contains("PS1080"));
        // Any other PrimeSense product still maps to the vendor entry.
        assert!(identify(0x1d27, 0x0609).unwrap().name.contains("PrimeSense"));
        assert!(identify(0x045e, 0x0040).is_none(), "a Microsoft mouse is no camera");
        assert!(identify(0x8086, 0x02ae).is_none());
    }

    #[test]
    fn advice_names_the_driver_a_kinect_needs() {
        let cam = UsbCamera {
            vendor_id: 0x045e,
            product_id: 0x02ae,
            bus: 1,
            address: 7,
            model: identify(0x045e, 0x02ae).unwrap(),
        };
        let a = advice(&[cam]);
        assert!(a.contains("045e:02ae") && a.contains("bus 1 address 7"), "{a}");
        assert!(a.contains("libfreenect") && a.contains("Debian has no package"), "{a}");
        assert!(advice(&[]).contains("Dummy"));
    }

    #[test]
    fn scan_lists_only_known_cameras() {
        // The machine may have no USB at all; then the error must say so.
        match scan() {
            Ok(cams) => assert!(cams.iter().all(|c| identify(c.vendor_id, c.product_id).is_some())),
            Err(e) => assert!(e.to_string().contains("USB enumeration"), "{e}"),
        }
    }
}
