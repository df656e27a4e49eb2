//! Series written here: value decoding (bits stored and sign, padding,
//! MONOCHROME1, per-slice rescale), geometry (sorting, Pixel Spacing order,
//! resampling), series choice, multi-frame, DICOMDIR and identity.

use dicom_core::VR;
use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;
use glam::DVec3;

use super::write::{self, enhanced, save, seq, series, temp_dir, text, u16v, Slice};
use crate::volume::dicom::{describe, list_series, load_dicom, load_dicom_with, open_series, DicomOptions, SeriesPick};
use crate::volume::Voxels;

#[test]
fn slices_sort_along_the_normal_whatever_the_file_order() {
    let dir = temp_dir("sort");
    // Written with positions descending in z and instance numbers shuffled.
    series(&dir, "1.2.3", 5, |k, s| {
        s.position[2] = 10.0 - 2.0 * k as f64;
        s.instance = (k * 3) % 5;
    });
    let v = load_dicom(&dir).expect("loads");
    assert_eq!(v.dims, [3, 4, 5]);
    // Slice 0 is the lowest z (file S4), its first sample 400.
    assert_eq!(v.origin(), DVec3::new(-10.0, -20.0, 2.0));
    assert_eq!(v.index_to_patient.z_axis.truncate(), DVec3::new(0.0, 0.0, 2.0));
    assert_eq!(v.value(0, 0, 0), 400.0);
    assert_eq!(v.value(0, 0, 4), 0.0);
}

#[test]
fn pixel_spacing_is_rows_then_columns() {
    let dir = temp_dir("spacing");
    series(&dir, "1.2.3", 2, |_, s| s.spacing = [2.0, 0.25]);
    let v = load_dicom(&dir).expect("loads");
    // i steps along a row (between columns, the second value), j between rows.
    assert_eq!(v.spacing()[0], 0.25);
    assert_eq!(v.spacing()[1], 2.0);
    assert_eq!(v.spacing()[2], 2.0);
}

#[test]
fn twelve_bit_signed_values_sign_extend_and_drop_stray_high_bits() {
    let dir = temp_dir("12bit");
    let want = [-2048i16, -1, 0, 1, 2047, -1000];
    series(&dir, "1.2.3", 2, |_, s| {
        s.bits_stored = 12;
        s.signed = true;
        for (n, w) in want.iter().enumerate() {
            // Bits 12..15 hold garbage (overlay bits in old scanners).
            s.samples[n] = (*w as u16 & 0x0fff) | 0xa000;
        }
    });
    let v = load_dicom(&dir).expect("loads");
    assert!(matches!(v.voxels, Voxels::I16(_)));
    for (n, w) in want.iter().enumerate() {
        assert_eq!(v.value(n as u32 % 3, n as u32 / 3, 0), *w as f64, "sample {n}");
    }
}

#[test]
fn padding_becomes_the_lowest_real_value_and_monochrome1_inverts() {
    let dir = temp_dir("padding");
    series(&dir, "1.2.3", 2, |_, s| {
        s.bits_stored = 12;
        s.samples = vec![4095, 10, 20, 30, 4095, 50, 60, 70, 80, 90, 100, 110];
    });
    for p in std::fs::read_dir(&dir).unwrap() {
        let p = p.unwrap().path();
        let mut obj = dicom_object::open_file(&p).unwrap().into_inner();
        u16v(&mut obj, tags::PIXEL_PADDING_VALUE, 4095);
        save(obj, &p);
    }
    let d = open_series(&dir, &DicomOptions::default()).expect("loads");
    assert_eq!(d.padded, 4);
    assert_eq!(d.volume.value(0, 0, 0), 10.0, "padding takes the lowest real value");
    assert_eq!(d.volume.value(1, 1, 1), 10.0);
    assert_eq!(d.volume.value(2, 1, 1), 50.0);

    let dir = temp_dir("mono1");
    series(&dir, "1.2.3", 2, |_, s| s.bits_stored = 8);
    for p in std::fs::read_dir(&dir).unwrap() {
        let p = p.unwrap().path();
        let mut obj = dicom_object::open_file(&p).unwrap().into_inner();
        text(&mut obj, tags::PHOTOMETRIC_INTERPRETATION, VR::CS, "MONOCHROME1");
        save(obj, &p);
    }
    let v = load_dicom(&dir).expect("loads");
    // Stored 0..255: shown inverted, 255 - v (sample 1 of slice 0 is 1).
    assert_eq!(v.value(1, 0, 0), 254.0);
}

#[test]
fn per_slice_rescales_meet_on_one_scale_exactly() {
    let dir = temp_dir("rescale");
    series(&dir, "1.2.3", 3, |k, s| {
        s.slope = [1.0, 2.0, 1.0][k as usize];
        s.intercept = [-1024.0, -1024.0, -1000.0][k as usize];
        s.bits_stored = 12;
    });
    let v = load_dicom(&dir).expect("loads");
    assert_eq!((v.slope, v.intercept), (1.0, -1024.0));
    let s0 = Slice::new("x", 0, 4, 3).samples;
    let s1 = Slice::new("x", 1, 4, 3).samples;
    let s2 = Slice::new("x", 2, 4, 3).samples;
    assert_eq!(v.value(2, 1, 0), s0[5] as f64 - 1024.0);
    assert_eq!(v.value(2, 1, 1), 2.0 * s1[5] as f64 - 1024.0);
    assert_eq!(v.value(2, 1, 2), s2[5] as f64 - 1000.0);
}

#[test]
fn a_missing_slice_resamples_only_when_allowed() {
    let dir = temp_dir("irregular");
    series(&dir, "1.2.3", 5, |k, s| {
        s.position[2] = [0.0, 2.0, 6.0, 8.0, 10.0][k as usize];
        s.samples = vec![(10 * k) as u16; 12];
    });
    let e = load_dicom(&dir).unwrap_err().to_string();
    assert!(e.contains("(-10, -20, 2)") && e.contains("(-10, -20, 6)") && e.contains("allow_irregular"), "{e}");
    let opts = DicomOptions { allow_irregular: true, ..DicomOptions::default() };
    let d = open_series(&dir, &opts).expect("resamples");
    assert_eq!(d.volume.dims[2], 6);
    assert!(d.notes.iter().any(|n| n.contains("resampled")), "{:?}", d.notes);
    // z = 4 lies half-way between the slices at 2 (value 10) and 6 (20).
    assert_eq!(d.volume.value(0, 0, 2), 15.0);
    assert_eq!(d.volume.value(0, 0, 5), 40.0);
}

#[test]
fn several_series_are_listed_and_picked_by_number_or_uid() {
    let dir = temp_dir("several");
    std::fs::create_dir_all(dir.join("a")).unwrap();
    std::fs::create_dir_all(dir.join("b")).unwrap();
    series(&dir.join("a"), "1.2.9", 3, |_, s| s.samples = vec![9; 12]);
    let b = series(&dir.join("b"), "1.2.4", 2, |_, s| s.samples = vec![4; 12]);
    let list = list_series(&dir).expect("lists");
    assert_eq!(list.len(), 2);
    let err = load_dicom(&dir).unwrap_err().to_string();
    assert!(err.contains("series") && err.contains("1.2.9") && err.contains("1.2.4"), "{err}");
    let listing = describe(&dir, &DicomOptions::default(), false).expect("lists");
    assert!(listing.contains("2 DICOM series"), "{listing}");
    for (pick, value, slices) in [
        (SeriesPick::Uid("1.2.9".into()), 9.0, 3),
        (SeriesPick::Uid("1.2.4".into()), 4.0, 2),
        (SeriesPick::Number(list.iter().position(|s| s.uid == "1.2.4").unwrap() + 1), 4.0, 2),
    ] {
        let v = load_dicom_with(&dir, &DicomOptions { series: Some(pick), ..Default::default() }).expect("picked");
        assert_eq!((v.value(0, 0, 0), v.dims[2]), (value, slices));
    }
    let e = load_dicom_with(&dir, &DicomOptions { series: Some(SeriesPick::Number(3)), ..Default::default() });
    assert!(e.unwrap_err().to_string().contains("1..=2"));
    // One file named opens its own series.
    std::fs::rename(&b[0], dir.join("a").join("B0")).unwrap();
    let v = load_dicom(&dir.join("a").join("B0")).expect("its series");
    assert_eq!((v.value(0, 0, 0), v.dims[2]), (4.0, 1));
}

#[test]
fn a_localizer_is_left_out_and_counted() {
    let dir = temp_dir("localizer");
    series(&dir, "1.2.3", 3, |_, _| {});
    let mut scout = Slice::new("1.2.3", 7, 3, 4);
    scout.orientation = [0.0, 1.0, 0.0, 0.0, 0.0, -1.0];
    let mut obj = scout.object();
    text(&mut obj, tags::IMAGE_TYPE, VR::CS, "ORIGINAL\\PRIMARY\\LOCALIZER");
    save(obj, &dir.join("SCOUT"));
    let d = open_series(&dir, &DicomOptions::default()).expect("loads");
    assert_eq!((d.volume.dims, d.left_out), ([3, 4, 3], 1));
}

#[test]
fn enhanced_frames_take_their_functional_groups() {
    let dir = temp_dir("enhanced");
    save(enhanced(3), &dir.join("E.dcm"));
    let v = load_dicom(&dir.join("E.dcm")).expect("loads");
    assert_eq!(v.dims, [2, 2, 3]);
    assert_eq!(v.spacing(), [0.5, 0.5, 3.0]);
    // Frame 2 is at z = 0 (slice 0), with intercept -200; frame 0 at z = 6.
    assert_eq!(v.value(0, 0, 0), 8.0 - 200.0);
    assert_eq!(v.value(1, 0, 2), 1.0);
    assert_eq!(v.value(0, 0, 1), 4.0 - 100.0);
}

#[test]
fn a_dicomdir_opens_the_files_it_references() {
    let dir = temp_dir("dicomdir");
    std::fs::create_dir_all(dir.join("IMG")).unwrap();
    series(&dir.join("IMG"), "1.2.3", 3, |_, _| {});
    let records = (0..3)
        .map(|k| {
            let mut r = InMemDicomObject::new_empty();
            text(&mut r, tags::DIRECTORY_RECORD_TYPE, VR::CS, "IMAGE");
            text(&mut r, tags::REFERENCED_FILE_ID, VR::CS, &format!("IMG\\S{k}"));
            r
        })
        .collect();
    let mut d = InMemDicomObject::new_empty();
    seq(&mut d, tags::DIRECTORY_RECORD_SEQUENCE, records);
    text(&mut d, tags::SOP_INSTANCE_UID, VR::UI, "2.25.99");
    write::save(d, &dir.join("DICOMDIR"));
    // A stray file beside it is not part of what the DICOMDIR names.
    series(&dir, "1.2.8", 1, |_, _| {});
    let v = load_dicom(&dir.join("DICOMDIR")).expect("loads");
    assert_eq!(v.dims, [3, 4, 3]);
}

#[test]
fn identity_is_shown_only_on_request() {
    let dir = temp_dir("identity");
    series(&dir, "1.2.3", 2, |_, _| {});
    let hidden = describe(&dir, &DicomOptions::default(), false).expect("describes");
    assert!(!hidden.contains("SECRET"), "{hidden}");
    let shown = describe(&dir, &DicomOptions::default(), true).expect("describes");
    assert!(shown.contains("SECRET^NAME"), "{shown}");
}
