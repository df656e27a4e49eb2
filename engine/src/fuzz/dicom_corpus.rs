//! Valid DICOM for the fuzzer, written by [`crate::volume::dicom::synth`]
//! (the tests' writer): small series in each transfer syntax dicom-rs
//! writes and Loupe reads, a 12-bit signed series, RLE, an Enhanced
//! multi-frame file and a DICOMDIR, so every step of the loader (header
//! scan, grouping, geometry, decoding, rescale) has a seed. Each sample's
//! files are one folder's content: the loader opens the first and takes in
//! the rest.

use std::path::Path;

use dicom_core::VR;
use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;

use super::corpus::written;
use super::Sample;
use crate::volume::dicom::synth::{self, Slice};

const IMPLICIT_LE: &str = "1.2.840.10008.1.2";
const EXPLICIT_BE: &str = "1.2.840.10008.1.2.2";
const DEFLATED: &str = "1.2.840.10008.1.2.1.99";

/// A series of `n` 4 x 3 slices (files S0, S1, …) in `syntax`, each
/// slice's object made by `make` (which may change the slice first).
fn series(scratch: &Path, n: i64, syntax: &str, make: impl Fn(&mut Slice) -> InMemDicomObject) -> Sample {
    written(scratch, "S0", |first| {
        let dir = first.parent().expect("a corpus folder");
        for k in 0..n {
            let obj = make(&mut Slice::new("1.2.826.0.1.7", k, 4, 3));
            synth::save_as(obj, &dir.join(format!("S{k}")), syntax);
        }
    })
}

fn plain(s: &mut Slice) -> InMemDicomObject {
    s.object()
}

pub fn dicom(scratch: &Path) -> Vec<Sample> {
    let mut out = vec![
        series(scratch, 3, synth::EXPLICIT_LE, plain),
        series(scratch, 2, IMPLICIT_LE, plain),
        series(scratch, 2, EXPLICIT_BE, plain),
        series(scratch, 2, DEFLATED, plain),
        // 12-bit signed CT with stray high bits, a rescale and a window.
        series(scratch, 2, synth::EXPLICIT_LE, |s| {
            s.bits_stored = 12;
            s.signed = true;
            s.intercept = -1024.0;
            s.samples.iter_mut().enumerate().for_each(|(i, v)| *v = (i as u16 * 341) & 0x0fff | 0x5000);
            let mut o = s.object();
            synth::text(&mut o, tags::WINDOW_CENTER, VR::DS, "40");
            synth::text(&mut o, tags::WINDOW_WIDTH, VR::DS, "400");
            o
        }),
        // RLE Lossless, MONOCHROME1.
        series(scratch, 2, synth::RLE_LOSSLESS, |s| {
            let mut o = s.object();
            synth::encapsulated(&mut o, synth::rle_fragment(&s.samples));
            synth::text(&mut o, tags::PHOTOMETRIC_INTERPRETATION, VR::CS, "MONOCHROME1");
            o
        }),
    ];
    out.push(written(scratch, "E.dcm", |p| synth::save(synth::enhanced(3), p)));
    // A DICOMDIR naming the two slices beside it.
    let mut dir = series(scratch, 2, synth::EXPLICIT_LE, plain);
    let records = ["S0", "S1"]
        .iter()
        .map(|id| {
            let mut r = InMemDicomObject::new_empty();
            synth::text(&mut r, tags::DIRECTORY_RECORD_TYPE, VR::CS, "IMAGE");
            synth::text(&mut r, tags::REFERENCED_FILE_ID, VR::CS, id);
            r
        })
        .collect();
    let index = written(scratch, "DICOMDIR", |p| {
        let mut d = InMemDicomObject::new_empty();
        synth::seq(&mut d, tags::DIRECTORY_RECORD_SEQUENCE, records);
        synth::save(d, p)
    });
    dir.files.insert(0, index.files[0].clone());
    out.push(dir);
    out
}
