//! The tests' DICOM writer is [`crate::volume::dicom::synth`] (shared
//! with the fuzzer's corpus); here, the scratch folders the tests write in.

use std::path::PathBuf;

pub use crate::volume::dicom::synth::*;

/// A fresh folder under the system's temporary folder.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-dicom-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}
