//! `[dataset]` keys for DICOM data: `series` and `allow_irregular`.

use super::super::*;
use crate::volume::{DicomOptions, SeriesPick};

const TRANSFER: &str = "[transfer]\npreset = \"CT-Bone\"\n";

fn spec(dataset: &str) -> Result<SceneSpec, String> {
    parse_scene_spec(&format!("[dataset]\n{dataset}\n{TRANSFER}"), "ct.toml").map_err(|e| e.to_string())
}

#[test]
fn series_and_allow_irregular_make_a_dicom_dataset() {
    let s = spec("path = \"study\"\nseries = 2\nallow_irregular = true").expect("parses");
    let options =
        DicomOptions { series: Some(SeriesPick::Number(2)), allow_irregular: true, ..DicomOptions::default() };
    assert_eq!(s.dataset, DatasetSpec::Dicom { path: "study".into(), options });
    let s = spec("path = \"study/DICOMDIR\"\nseries = \"1.2.840.99\"").expect("parses");
    let options = DicomOptions {
        series: Some(SeriesPick::Uid("1.2.840.99".into())),
        allow_irregular: false,
        ..DicomOptions::default()
    };
    assert_eq!(s.dataset, DatasetSpec::Dicom { path: "study/DICOMDIR".into(), options });
    // Without either key a DICOM folder is a plain path, loaded by volume::load.
    assert_eq!(spec("path = \"study\"").expect("parses").dataset, DatasetSpec::Path("study".into()));
}

#[test]
fn bad_dicom_keys_name_the_key_and_line() {
    let e = spec("path = \"study\"\nseries = 0").unwrap_err();
    assert!(e.contains("ct.toml:3: dataset.series: expected a series number from 1"), "{e}");
    let e = spec("path = \"study\"\nseries = \" \"").unwrap_err();
    assert!(e.contains("dataset.series: expected a Series Instance UID"), "{e}");
    let e = spec("phantom = { dims = [8, 8, 8] }\nallow_irregular = true").unwrap_err();
    assert!(e.contains("ct.toml:3: dataset.allow_irregular: expected a `path` to DICOM data beside it"), "{e}");
    let e = spec("path = \"study\"\nseries = [1]").unwrap_err();
    assert!(e.contains("series"), "{e}");
}
