//! Bad DICOM, each refused with a message naming the file and the field.

use dicom_core::{DataElement, PrimitiveValue, VR};
use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;

use super::write::{encapsulated, save, save_as, seq, series, temp_dir, text, u16v, Slice};
use crate::volume::dicom::{load_dicom, load_dicom_with, DicomOptions};
use crate::volume::LoadOptions;

/// A two-slice series whose second file is changed by `edit` (written
/// with `syntax`); loading must fail naming that file (or the folder, for
/// what only the series shows) and `field`.
fn refused(name: &str, field: &str, edit: impl Fn(&mut InMemDicomObject), syntax: &str) -> String {
    let dir = temp_dir(&format!("bad-{name}"));
    series(&dir, "1.2.3", 1, |_, _| {});
    let mut obj = Slice::new("1.2.3", 1, 4, 3).object();
    edit(&mut obj);
    let bad = dir.join("BAD");
    save_as(obj, &bad, syntax);
    let e = load_dicom(&dir).expect_err(name).to_string();
    let named = e.contains(&bad.display().to_string()) || e.starts_with(&dir.display().to_string());
    assert!(named && e.contains(field), "{name}: {e}");
    e
}

const LE: &str = super::write::EXPLICIT_LE;

/// An edit that removes one attribute.
fn without(tag: dicom_core::Tag) -> impl Fn(&mut InMemDicomObject) {
    move |o| {
        o.remove_element(tag);
    }
}

#[test]
fn bad_pixel_formats_are_refused_naming_the_field() {
    refused("bits-stored", "BitsStored", |o| u16v(o, tags::BITS_STORED, 17), LE);
    refused("bits-allocated", "BitsAllocated", |o| u16v(o, tags::BITS_ALLOCATED, 12), LE);
    refused("high-bit", "HighBit", |o| u16v(o, tags::HIGH_BIT, 3), LE);
    refused("pixel-representation", "PixelRepresentation", |o| u16v(o, tags::PIXEL_REPRESENTATION, 2), LE);
    refused("samples", "SamplesPerPixel", |o| u16v(o, tags::SAMPLES_PER_PIXEL, 3), LE);
    refused(
        "photometric",
        "PhotometricInterpretation",
        |o| text(o, tags::PHOTOMETRIC_INTERPRETATION, VR::CS, "RGB"),
        LE,
    );
    refused("rows", "Rows", |o| u16v(o, tags::ROWS, 0), LE);
    refused(
        "padding",
        "PixelPaddingValue",
        |o| {
            u16v(o, tags::BITS_STORED, 12);
            u16v(o, tags::HIGH_BIT, 11);
            u16v(o, tags::PIXEL_PADDING_VALUE, 5000);
        },
        LE,
    );
    refused(
        "modality-lut",
        "ModalityLUTSequence",
        |o| seq(o, tags::MODALITY_LUT_SEQUENCE, vec![InMemDicomObject::new_empty()]),
        LE,
    );
    let e = refused(
        "pixel-data",
        "PixelData",
        |o| {
            o.put(DataElement::new(tags::PIXEL_DATA, VR::OW, PrimitiveValue::U16(vec![1u16; 5].into())));
        },
        LE,
    );
    assert!(e.contains("24"), "the expected size is named: {e}");
}

#[test]
fn bad_geometry_is_refused_naming_the_field() {
    let o6 = |v: &'static str| move |o: &mut InMemDicomObject| text(o, tags::IMAGE_ORIENTATION_PATIENT, VR::DS, v);
    refused("orientation-unit", "ImageOrientationPatient", o6("2\\0\\0\\0\\1\\0"), LE);
    refused("orientation-orthogonal", "ImageOrientationPatient", o6("1\\0\\0\\0.7071\\0.7071\\0"), LE);
    refused("orientation-count", "ImageOrientationPatient", o6("1\\0\\0\\0\\1"), LE);
    refused("position-text", "ImagePositionPatient", |o| text(o, tags::IMAGE_POSITION_PATIENT, VR::DS, "a\\b\\c"), LE);
    refused("spacing", "PixelSpacing", |o| text(o, tags::PIXEL_SPACING, VR::DS, "0.5\\-1"), LE);
    refused("no-position", "ImagePositionPatient", without(tags::IMAGE_POSITION_PATIENT), LE);
    refused(
        "same-position",
        "ImagePositionPatient",
        |o| text(o, tags::IMAGE_POSITION_PATIENT, VR::DS, "-10\\-20\\0"),
        LE,
    );
    refused("other-spacing", "PixelSpacing", |o| text(o, tags::PIXEL_SPACING, VR::DS, "0.5\\0.6"), LE);
}

#[test]
fn bad_values_and_syntaxes_are_refused_naming_the_field() {
    refused("slope", "RescaleSlope", |o| text(o, tags::RESCALE_SLOPE, VR::DS, "0"), LE);
    refused("slopes-disagree", "RescaleSlope", |o| text(o, tags::RESCALE_SLOPE, VR::DS, "1.5"), LE);
    refused("no-series", "SeriesInstanceUID", without(tags::SERIES_INSTANCE_UID), LE);
    let e = refused(
        "jpeg-baseline",
        "TransferSyntaxUID",
        |o| encapsulated(o, vec![0xff, 0xd8, 0xff, 0xd9]),
        "1.2.840.10008.1.2.4.50",
    );
    assert!(e.contains("1.2.840.10008.1.2.4.50") && e.contains("Baseline"), "the syntax is named: {e}");
    refused("rle-garbage", "PixelData", |o| encapsulated(o, vec![1, 2, 3, 4]), "1.2.840.10008.1.2.5");
    refused(
        "frames",
        "PerFrameFunctionalGroupsSequence",
        |o| {
            text(o, tags::NUMBER_OF_FRAMES, VR::IS, "3");
            seq(o, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE, vec![InMemDicomObject::new_empty()]);
        },
        LE,
    );
}

/// Writes a DICOMDIR in `dir` with one record naming `id`.
fn dicomdir_naming(dir: &std::path::Path, id: &str) -> std::path::PathBuf {
    let mut r = InMemDicomObject::new_empty();
    text(&mut r, tags::REFERENCED_FILE_ID, VR::CS, id);
    let mut d = InMemDicomObject::new_empty();
    seq(&mut d, tags::DIRECTORY_RECORD_SEQUENCE, vec![r]);
    save(d, &dir.join("DICOMDIR"));
    dir.join("DICOMDIR")
}

#[test]
fn dicomdir_references_stay_in_its_folder() {
    for (name, id) in [("parent", "..\\OUT"), ("absolute", "/etc/passwd"), ("missing", "IMG\\NONE")] {
        let dir = temp_dir(&format!("dicomdir-{name}"));
        std::fs::create_dir_all(dir.join("IMG")).unwrap();
        let e = load_dicom(&dicomdir_naming(&dir, id)).unwrap_err().to_string();
        assert!(e.contains("DICOMDIR") && e.contains("ReferencedFileID"), "{name}: {e}");
    }
    // Confinement is LoadOptions::data_path's lexical rule, as for every
    // format: a link inside the folder is the folder owner's choice.
    let dir = temp_dir("dicomdir-link");
    let outside = temp_dir("dicomdir-outside");
    series(&outside, "1.2.3", 1, |_, _| {});
    std::os::unix::fs::symlink(outside.join("S0"), dir.join("LINK")).unwrap();
    assert_eq!(load_dicom(&dicomdir_naming(&dir, "LINK")).expect("a link inside").dims, [3, 4, 1]);
}

#[test]
fn allow_outside_data_lets_a_dicomdir_reference_reach_out() {
    let root = temp_dir("dicomdir-reach");
    std::fs::create_dir_all(root.join("media")).unwrap();
    std::fs::create_dir_all(root.join("elsewhere")).unwrap();
    series(&root.join("elsewhere"), "1.2.3", 2, |_, _| {});
    let dicomdir = dicomdir_naming(&root.join("media"), "..\\elsewhere\\S1");
    let e = load_dicom(&dicomdir).unwrap_err().to_string();
    assert!(e.contains("ReferencedFileID") && e.contains("--allow-outside-data"), "{e}");
    let allowed = DicomOptions { load: LoadOptions::allowing_outside_data(true), ..DicomOptions::default() };
    assert_eq!(load_dicom_with(&dicomdir, &allowed).expect("allowed").dims, [3, 4, 1]);
    // The same through the dispatching loader the command line uses.
    assert!(crate::volume::load_with(&dicomdir, &LoadOptions::allowing_outside_data(true)).is_ok());
    assert!(crate::volume::load(&dicomdir).is_err());
}

#[test]
fn a_file_that_is_not_dicom_is_refused_by_name() {
    let dir = temp_dir("not-dicom");
    let p = dir.join("x.dcm");
    std::fs::write(&p, b"not a DICOM file at all").unwrap();
    let e = load_dicom(&p).unwrap_err().to_string();
    assert!(e.contains("x.dcm") && e.contains("header"), "{e}");
    let e = load_dicom(&dir).unwrap_err().to_string();
    assert!(e.contains("no DICOM images"), "{e}");
}

#[test]
fn a_group_fffe_tag_declaring_gigabytes_is_refused_before_dicom_rs() {
    // dicom-rs reads any (FFFE,xxxx) as tag and 32-bit length, no VR: the
    // bytes read as VR and reserved by a walker that takes it for an
    // element (FE FF DD E0) are a length of 3.7 GB to dicom-rs.
    let dir = temp_dir("fffe-length");
    let good = dir.join("GOOD");
    save(Slice::new("1.2.3", 1, 4, 3).object(), &good);
    let mut bytes = std::fs::read(&good).unwrap();
    let at = 132 + bytes[132..].windows(4).position(|w| w == [0x08, 0x00, 0x16, 0x00]).expect("SOP Class UID");
    bytes.splice(at..at, [0xfe, 0xff, 0x0d, 0x00, 0xfe, 0xff, 0xdd, 0xe0, 0, 0, 0, 0]);
    let bad = dir.join("BAD.dcm");
    std::fs::write(&bad, &bytes).unwrap();
    std::fs::remove_file(&good).unwrap();
    let e = load_dicom(&bad).unwrap_err().to_string();
    assert!(e.contains("BAD.dcm") && e.contains("(FFFE,000D)") && e.contains("only items and delimiters"), "{e}");
}

#[test]
fn a_numeric_value_of_no_whole_number_of_values_is_refused_before_dicom_rs() {
    // Rows (0028,0010), US, declared 3 bytes long: dicom-rs reads one
    // 2-byte value and the next header a byte early (fuzz seed 4110, case
    // 72712, where it then reserved gigabytes).
    let dir = temp_dir("odd-us");
    let good = dir.join("GOOD");
    save(Slice::new("1.2.3", 1, 4, 3).object(), &good);
    let mut bytes = std::fs::read(&good).unwrap();
    let rows = [0x28, 0x00, 0x10, 0x00, b'U', b'S', 0x02, 0x00];
    let at = 132 + bytes[132..].windows(8).position(|w| w == rows).expect("Rows");
    bytes[at + 6] = 3;
    bytes.insert(at + 10, 0);
    let bad = dir.join("BAD.dcm");
    std::fs::write(&bad, &bytes).unwrap();
    std::fs::remove_file(&good).unwrap();
    let e = load_dicom(&bad).unwrap_err().to_string();
    assert!(e.contains("BAD.dcm") && e.contains("(0028,0010)") && e.contains("no whole number of 2-byte US"), "{e}");
}
