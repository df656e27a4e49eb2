//! DICOM files written with dicom-object, for the tests and the fuzzer's
//! corpus: one CT slice (or an Enhanced multi-frame object) carrying every
//! attribute the loader reads, each of which a caller may change or remove
//! before the file is written, in any transfer syntax dicom-rs writes, and
//! an RLE Lossless encoder for the encapsulated case. Writes only the files
//! it is told to; no GPU code.

use std::path::{Path, PathBuf};

use dicom_core::value::{DataSetSequence, PixelFragmentSequence};
use dicom_core::{DataElement, Length, PrimitiveValue, Tag, VR};
use dicom_dictionary_std::tags;
use dicom_object::{FileMetaTableBuilder, InMemDicomObject};

pub const EXPLICIT_LE: &str = "1.2.840.10008.1.2.1";

pub fn text(obj: &mut InMemDicomObject, tag: Tag, vr: VR, value: &str) {
    obj.put(DataElement::new(tag, vr, PrimitiveValue::from(value)));
}

pub fn u16v(obj: &mut InMemDicomObject, tag: Tag, value: u16) {
    obj.put(DataElement::new(tag, VR::US, PrimitiveValue::from(value)));
}

pub fn seq(obj: &mut InMemDicomObject, tag: Tag, items: Vec<InMemDicomObject>) {
    obj.put(DataElement::new(tag, VR::SQ, DataSetSequence::new(items, Length::UNDEFINED)));
}

/// One slice: `cols` x `rows` 16-bit samples.
#[derive(Clone)]
pub struct Slice {
    pub series: String,
    pub instance: i64,
    pub rows: u16,
    pub cols: u16,
    pub position: [f64; 3],
    pub orientation: [f64; 6],
    pub spacing: [f64; 2],
    pub bits_stored: u16,
    pub signed: bool,
    pub slope: f64,
    pub intercept: f64,
    pub samples: Vec<u16>,
}

impl Slice {
    pub fn new(series: &str, k: i64, rows: u16, cols: u16) -> Slice {
        let n = rows as usize * cols as usize;
        Slice {
            series: series.into(),
            instance: k + 1,
            rows,
            cols,
            position: [-10.0, -20.0, 2.0 * k as f64],
            orientation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            spacing: [0.5, 0.5],
            bits_stored: 16,
            signed: false,
            slope: 1.0,
            intercept: 0.0,
            samples: (0..n).map(|i| (i as u16).wrapping_add(100 * k as u16)).collect(),
        }
    }

    fn ds(v: &[f64]) -> String {
        v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join("\\")
    }

    /// The data set, before any test's change.
    pub fn object(&self) -> InMemDicomObject {
        let mut o = InMemDicomObject::new_empty();
        text(&mut o, tags::SOP_CLASS_UID, VR::UI, "1.2.840.10008.5.1.4.1.1.2");
        text(&mut o, tags::SOP_INSTANCE_UID, VR::UI, &format!("2.25.{}{}", self.series.len(), self.instance));
        text(&mut o, tags::SERIES_INSTANCE_UID, VR::UI, &self.series);
        text(&mut o, tags::MODALITY, VR::CS, "CT");
        text(&mut o, tags::SERIES_DESCRIPTION, VR::LO, &format!("series {}", self.series));
        text(&mut o, tags::PATIENT_NAME, VR::PN, "SECRET^NAME");
        text(&mut o, tags::INSTANCE_NUMBER, VR::IS, &self.instance.to_string());
        text(&mut o, tags::IMAGE_POSITION_PATIENT, VR::DS, &Self::ds(&self.position));
        text(&mut o, tags::IMAGE_ORIENTATION_PATIENT, VR::DS, &Self::ds(&self.orientation));
        text(&mut o, tags::PIXEL_SPACING, VR::DS, &Self::ds(&self.spacing));
        text(&mut o, tags::SLICE_THICKNESS, VR::DS, "5");
        text(&mut o, tags::RESCALE_SLOPE, VR::DS, &self.slope.to_string());
        text(&mut o, tags::RESCALE_INTERCEPT, VR::DS, &self.intercept.to_string());
        u16v(&mut o, tags::SAMPLES_PER_PIXEL, 1);
        text(&mut o, tags::PHOTOMETRIC_INTERPRETATION, VR::CS, "MONOCHROME2");
        u16v(&mut o, tags::ROWS, self.rows);
        u16v(&mut o, tags::COLUMNS, self.cols);
        u16v(&mut o, tags::BITS_ALLOCATED, 16);
        u16v(&mut o, tags::BITS_STORED, self.bits_stored);
        u16v(&mut o, tags::HIGH_BIT, self.bits_stored - 1);
        u16v(&mut o, tags::PIXEL_REPRESENTATION, self.signed as u16);
        o.put(DataElement::new(tags::PIXEL_DATA, VR::OW, PrimitiveValue::U16(self.samples.clone().into())));
        o
    }
}

/// Writes `obj` as a DICOM file with the given transfer syntax.
pub fn save_as(obj: InMemDicomObject, path: &Path, syntax: &str) {
    let sop = obj.get(tags::SOP_INSTANCE_UID).and_then(|e| e.to_str().ok()).map(|s| s.to_string());
    let meta = FileMetaTableBuilder::new()
        .media_storage_sop_class_uid("1.2.840.10008.5.1.4.1.1.2")
        .media_storage_sop_instance_uid(sop.unwrap_or_else(|| "2.25.1".into()))
        .transfer_syntax(syntax)
        .implementation_class_uid("2.25.4711");
    obj.with_meta(meta).expect("meta").write_to_file(path).expect("write");
}

pub fn save(obj: InMemDicomObject, path: &Path) {
    save_as(obj, path, EXPLICIT_LE);
}

/// Writes slices `0..n` of a series into `dir` (files S<k>), each changed by `edit`.
pub fn series(dir: &Path, uid: &str, n: i64, edit: impl Fn(i64, &mut Slice)) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            let mut s = Slice::new(uid, k, 4, 3);
            edit(k, &mut s);
            let p = dir.join(format!("S{k}"));
            save(s.object(), &p);
            p
        })
        .collect()
}

/// An encapsulated (compressed) Pixel Data with one fragment.
pub fn encapsulated(obj: &mut InMemDicomObject, fragment: Vec<u8>) {
    let seq: PixelFragmentSequence<Vec<u8>> = PixelFragmentSequence::new(vec![], vec![fragment]);
    obj.put(DataElement::new(tags::PIXEL_DATA, VR::OB, seq));
}

pub fn item(f: impl FnOnce(&mut InMemDicomObject)) -> InMemDicomObject {
    let mut i = InMemDicomObject::new_empty();
    f(&mut i);
    i
}

/// An Enhanced CT object: `n` frames whose Per-Frame Functional Groups
/// give positions in reverse order and a rescale per frame.
pub fn enhanced(n: usize) -> InMemDicomObject {
    let mut s = Slice::new("1.2.77", 0, 2, 2);
    s.samples = (0..4 * n as u16).collect();
    let mut o = s.object();
    for t in [tags::IMAGE_POSITION_PATIENT, tags::IMAGE_ORIENTATION_PATIENT, tags::PIXEL_SPACING] {
        o.remove_element(t);
    }
    text(&mut o, tags::NUMBER_OF_FRAMES, VR::IS, &n.to_string());
    let shared = item(|i| {
        seq(
            i,
            tags::PLANE_ORIENTATION_SEQUENCE,
            vec![item(|o| text(o, tags::IMAGE_ORIENTATION_PATIENT, VR::DS, "1\\0\\0\\0\\1\\0"))],
        );
        seq(i, tags::PIXEL_MEASURES_SEQUENCE, vec![item(|o| text(o, tags::PIXEL_SPACING, VR::DS, "0.5\\0.5"))]);
    });
    seq(&mut o, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE, vec![shared]);
    let per: Vec<InMemDicomObject> = (0..n)
        .map(|f| {
            item(|i| {
                let z = 3.0 * (n - 1 - f) as f64;
                seq(
                    i,
                    tags::PLANE_POSITION_SEQUENCE,
                    vec![item(|o| text(o, tags::IMAGE_POSITION_PATIENT, VR::DS, &format!("0\\0\\{z}")))],
                );
                seq(
                    i,
                    tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE,
                    vec![item(|o| {
                        text(o, tags::RESCALE_SLOPE, VR::DS, "1");
                        text(o, tags::RESCALE_INTERCEPT, VR::DS, &format!("{}", -100 * f as i64));
                    })],
                );
            })
        })
        .collect();
    seq(&mut o, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE, per);
    o
}

pub const RLE_LOSSLESS: &str = "1.2.840.10008.1.2.5";

/// 16-bit samples as one RLE Lossless fragment (PS3.5 G): two segments,
/// high bytes then low bytes, each PackBits-coded (runs of equal bytes
/// replicated, the rest as literals) and padded to an even length.
pub fn rle_fragment(samples: &[u16]) -> Vec<u8> {
    let segments: Vec<Vec<u8>> = [8u32, 0]
        .iter()
        .map(|&shift| packbits(&samples.iter().map(|s| (s >> shift) as u8).collect::<Vec<_>>()))
        .collect();
    let mut out = Vec::with_capacity(64 + segments.iter().map(Vec::len).sum::<usize>());
    out.extend_from_slice(&(segments.len() as u32).to_le_bytes());
    let mut offset = 64u32;
    for s in &segments {
        out.extend_from_slice(&offset.to_le_bytes());
        offset += s.len() as u32;
    }
    out.resize(64, 0);
    segments.iter().for_each(|s| out.extend_from_slice(s));
    out
}

fn packbits(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let run = bytes[i..].iter().take(128).take_while(|&&b| b == bytes[i]).count();
        if run >= 3 {
            out.push((1 - run as i32) as u8);
            out.push(bytes[i]);
            i += run;
        } else {
            // Literals up to the next run of three, at most 128.
            let start = i;
            while i < bytes.len() && i - start < 128 && !bytes[i..].starts_with(&[bytes[i]; 3]) {
                i += 1;
            }
            out.push((i - start - 1) as u8);
            out.extend_from_slice(&bytes[start..i]);
        }
    }
    if out.len() % 2 == 1 {
        out.push(0x80);
    }
    out
}
