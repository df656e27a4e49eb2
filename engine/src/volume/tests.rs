//! Loader, writer, phantom and summary tests. Files are written under the
//! system temp folder, one folder per test, removed when the test passes.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::{DMat4, DVec3, DVec4};

use super::*;

/// A per-test folder under the temp dir, removed on drop.
pub(crate) struct TempDir(pub(crate) PathBuf);

impl TempDir {
    pub(crate) fn new(test: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("loupe-volume-tests-{}", std::process::id())).join(test);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    pub(crate) fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, bytes).expect("write test file");
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Asserts the load failed with a message naming the file and holding every needle.
#[track_caller]
pub(crate) fn expect_err(path: &Path, result: Result<Volume, VolumeError>, needles: &[&str]) -> VolumeError {
    let err = match result {
        Ok(v) => panic!("{} loaded ({:?}) but should have failed", path.display(), v.dims),
        Err(e) => e,
    };
    let msg = err.to_string();
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(msg.contains(name.as_ref()), "message does not name the file {name}: {msg}");
    for n in needles {
        assert!(msg.contains(n), "message lacks `{n}`: {msg}");
    }
    err
}

/// An oblique affine: rotated about z by 30°, anisotropic spacing, off-origin.
pub(crate) fn oblique() -> DMat4 {
    let (s, c) = 30f64.to_radians().sin_cos();
    DMat4::from_cols(
        DVec4::new(c * 0.7, s * 0.7, 0.0, 0.0),
        DVec4::new(-s * 0.8, c * 0.8, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 1.9, 0.0),
        DVec4::new(-120.5, 33.25, 1000.0, 1.0),
    )
}

pub(crate) fn volume_with(voxels: Voxels, dims: [u32; 3]) -> Volume {
    Volume { dims, voxels, index_to_patient: oblique(), slope: 1.0, intercept: 0.0, source: String::new() }
}

pub(crate) fn all_types(dims: [u32; 3]) -> Vec<Volume> {
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    let mut out = vec![
        volume_with(Voxels::U8((0..n).map(|i| (i * 7 % 256) as u8).collect()), dims),
        volume_with(Voxels::I16((0..n).map(|i| (i as i32 * 37 - 1024) as i16).collect()), dims),
        volume_with(Voxels::U16((0..n).map(|i| (i * 613 % 65536) as u16).collect()), dims),
        volume_with(Voxels::F32((0..n).map(|i| (i as f32 * 0.37).sin() * 1e3).collect()), dims),
    ];
    out[1].slope = 0.5;
    out[1].intercept = -1024.0;
    out
}

#[track_caller]
pub(crate) fn assert_same(a: &Volume, b: &Volume) {
    assert_eq!(a.dims, b.dims);
    assert_eq!(a.voxels, b.voxels);
    let (x, y) = (a.index_to_patient.to_cols_array(), b.index_to_patient.to_cols_array());
    for (p, q) in x.iter().zip(&y) {
        assert!((p - q).abs() <= 1e-12 * (1.0 + p.abs()), "affine differs: {x:?} vs {y:?}");
    }
    assert_eq!(a.slope, b.slope);
    assert_eq!(a.intercept, b.intercept);
}

// ---------------------------------------------------------------- round trips

#[test]
fn raw_json_round_trips_every_type() {
    let t = TempDir::new("raw_json_round_trip");
    for (n, v) in all_types([5, 4, 3]).iter().enumerate() {
        let p = t.path(&format!("vol{n}.json"));
        save_raw_json(v, &p).unwrap();
        assert!(t.path(&format!("vol{n}.raw")).exists());
        let back = load(&p).unwrap();
        assert_same(v, &back);
        assert_eq!(back.source, p.display().to_string());
    }
}

#[test]
fn raw_json_reads_big_endian_and_defaults() {
    let t = TempDir::new("raw_json_big_endian");
    let vals: [u16; 6] = [1, 256, 513, 65535, 0, 42];
    let bytes: Vec<u8> = vals.iter().flat_map(|v| v.to_be_bytes()).collect();
    t.write("d.raw", &bytes);
    let p = t.write(
        "d.json",
        br#"{"data": "d.raw", "dims": [3, 2, 1], "type": "u16", "spacing": [0.5, 0.25, 2], "endian": "big"}"#,
    );
    let v = load(&p).unwrap();
    assert_eq!(v.voxels, Voxels::U16(vals.to_vec()));
    assert_eq!(v.spacing(), [0.5, 0.25, 2.0]);
    assert_eq!(v.origin(), DVec3::ZERO);
    assert_eq!((v.slope, v.intercept), (1.0, 0.0));
}

#[test]
fn nrrd_round_trips_raw_and_gzip() {
    let t = TempDir::new("nrrd_round_trip");
    for (n, v) in all_types([6, 5, 4]).iter().enumerate() {
        for enc in [NrrdEncoding::Raw, NrrdEncoding::Gzip] {
            let p = t.path(&format!("vol{n}-{enc:?}.nrrd"));
            save_nrrd(v, &p, enc).unwrap();
            let back = load(&p).unwrap();
            assert_same(v, &back);
        }
    }
}

#[test]
fn nrrd_detached_big_endian_ras_is_converted_to_lps() {
    let t = TempDir::new("nrrd_detached");
    let vals: [i16; 8] = [-1000, -1, 0, 1, 300, 3000, i16::MIN, i16::MAX];
    t.write("data.raw", &vals.iter().flat_map(|v| v.to_be_bytes()).collect::<Vec<u8>>());
    let p = t.write(
        "head.nhdr",
        b"NRRD0004\n# a comment\ntype: signed short\ndimension: 3\nspace: right-anterior-superior\n\
          sizes: 2 2 2\nspace directions: (-1,0,0) (0, -2, 0) (0,0,3)\nkinds: domain domain domain\n\
          endian: big\nencoding: raw\nspace origin: (10,20,30)\nmodality:=CT\ndata file: data.raw\n",
    );
    let v = load(&p).unwrap();
    assert_eq!(v.voxels, Voxels::I16(vals.to_vec()));
    let m = v.index_to_patient;
    assert_eq!(m.x_axis, DVec4::new(1.0, 0.0, 0.0, 0.0));
    assert_eq!(m.y_axis, DVec4::new(0.0, 2.0, 0.0, 0.0));
    assert_eq!(m.z_axis, DVec4::new(0.0, 0.0, 3.0, 0.0));
    assert_eq!(m.w_axis, DVec4::new(-10.0, -20.0, 30.0, 1.0));
}

#[test]
fn nrrd_spacings_fallback_and_byte_skip() {
    let t = TempDir::new("nrrd_spacings");
    let mut file =
        b"NRRD0001\ntype: uchar\ndimension: 3\nsizes: 2 1 2\nspacings: 0.5 1.5 2.5\nencoding: raw\nbyte skip: 3\n\n"
            .to_vec();
    file.extend_from_slice(&[9, 9, 9, 1, 2, 3, 4]);
    let p = t.write("s.nrrd", &file);
    let v = load(&p).unwrap();
    assert_eq!(v.voxels, Voxels::U8(vec![1, 2, 3, 4]));
    assert_eq!(v.spacing(), [0.5, 1.5, 2.5]);
}

/// A NIfTI-1 header as a test writes it by hand.
#[derive(Clone)]
struct Nifti {
    sizeof_hdr: i32,
    dim: [i16; 8],
    datatype: i16,
    bitpix: i16,
    pixdim: [f32; 8],
    vox_offset: f32,
    slope: f32,
    inter: f32,
    xyzt_units: u8,
    qform_code: i16,
    sform_code: i16,
    quat: [f32; 6],
    srow: [[f32; 4]; 3],
    magic: [u8; 4],
    big: bool,
}

impl Nifti {
    fn u8_volume(dims: [i16; 3]) -> Nifti {
        Nifti {
            sizeof_hdr: 348,
            dim: [3, dims[0], dims[1], dims[2], 1, 1, 1, 1],
            datatype: 2,
            bitpix: 8,
            pixdim: [1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            vox_offset: 352.0,
            slope: 0.0,
            inter: 0.0,
            xyzt_units: 2,
            qform_code: 0,
            sform_code: 0,
            quat: [0.0; 6],
            srow: [[0.0; 4]; 3],
            magic: *b"n+1\0",
            big: false,
        }
    }

    fn bytes(&self, data: &[u8]) -> Vec<u8> {
        let mut h = vec![0u8; 352];
        let big = self.big;
        let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
        let i16b = |x: i16| if big { x.to_be_bytes() } else { x.to_le_bytes() };
        let f32b = |x: f32| if big { x.to_be_bytes() } else { x.to_le_bytes() };
        put(&mut h, 0, &if big { self.sizeof_hdr.to_be_bytes() } else { self.sizeof_hdr.to_le_bytes() });
        for (n, d) in self.dim.iter().enumerate() {
            put(&mut h, 40 + 2 * n, &i16b(*d));
        }
        put(&mut h, 70, &i16b(self.datatype));
        put(&mut h, 72, &i16b(self.bitpix));
        for (n, p) in self.pixdim.iter().enumerate() {
            put(&mut h, 76 + 4 * n, &f32b(*p));
        }
        put(&mut h, 108, &f32b(self.vox_offset));
        put(&mut h, 112, &f32b(self.slope));
        put(&mut h, 116, &f32b(self.inter));
        h[123] = self.xyzt_units;
        put(&mut h, 252, &i16b(self.qform_code));
        put(&mut h, 254, &i16b(self.sform_code));
        for (n, q) in self.quat.iter().enumerate() {
            put(&mut h, 256 + 4 * n, &f32b(*q));
        }
        for (r, row) in self.srow.iter().enumerate() {
            for (c, x) in row.iter().enumerate() {
                put(&mut h, 280 + 16 * r + 4 * c, &f32b(*x));
            }
        }
        put(&mut h, 344, &self.magic);
        h.extend_from_slice(data);
        h
    }
}

pub(crate) fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

#[test]
fn nifti_sform_little_endian_nii() {
    let t = TempDir::new("nifti_sform");
    let mut n = Nifti::u8_volume([3, 2, 2]);
    n.sform_code = 2;
    n.qform_code = 1; // present but the sform wins
    n.quat = [0.0, 0.0, 1.0, 5.0, 5.0, 5.0];
    n.srow = [[2.0, 0.0, 0.0, -90.0], [0.0, 3.0, 0.0, -126.0], [0.0, 0.0, 4.0, -72.0]];
    n.slope = 2.0;
    n.inter = -5.0;
    let data: Vec<u8> = (0..12).collect();
    let p = t.write("t1.nii", &n.bytes(&data));
    let v = load(&p).unwrap();
    assert_eq!(v.dims, [3, 2, 2]);
    assert_eq!(v.voxels, Voxels::U8(data));
    let m = v.index_to_patient;
    // RAS to LPS: x and y negated.
    assert_eq!(m.x_axis, DVec4::new(-2.0, 0.0, 0.0, 0.0));
    assert_eq!(m.y_axis, DVec4::new(0.0, -3.0, 0.0, 0.0));
    assert_eq!(m.z_axis, DVec4::new(0.0, 0.0, 4.0, 0.0));
    assert_eq!(m.w_axis, DVec4::new(90.0, 126.0, -72.0, 1.0));
    assert_eq!((v.slope, v.intercept), (2.0, -5.0));
    assert_eq!(v.value(1, 0, 0), -3.0);
}

#[test]
fn nifti_qform_big_endian_nii_gz() {
    let t = TempDir::new("nifti_qform");
    let mut n = Nifti::u8_volume([2, 3, 2]);
    n.big = true;
    n.datatype = 4;
    n.bitpix = 16;
    n.qform_code = 1;
    // 90° about z: (b, c, d) = (0, 0, sin 45°); qfac -1 flips k.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    n.quat = [0.0, 0.0, h, 1.0, 2.0, 3.0];
    n.pixdim = [-1.0, 0.5, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0];
    n.xyzt_units = 2;
    let vals: Vec<i16> = (0..12).map(|i| i * 100 - 600).collect();
    let data: Vec<u8> = vals.iter().flat_map(|v| v.to_be_bytes()).collect();
    let p = t.write("ct.nii.gz", &gzip(&n.bytes(&data)));
    let v = load(&p).unwrap();
    assert_eq!(v.voxels, Voxels::I16(vals));
    let m = v.index_to_patient;
    let close = |a: DVec4, b: DVec4| (a - b).abs().max_element() < 1e-6;
    // RAS: i -> (0, 0.5, 0), j -> (-2, 0, 0), k -> (0, 0, -3), then LPS.
    assert!(close(m.x_axis, DVec4::new(0.0, -0.5, 0.0, 0.0)), "{m:?}");
    assert!(close(m.y_axis, DVec4::new(2.0, 0.0, 0.0, 0.0)), "{m:?}");
    assert!(close(m.z_axis, DVec4::new(0.0, 0.0, -3.0, 0.0)), "{m:?}");
    assert!(close(m.w_axis, DVec4::new(-1.0, -2.0, 3.0, 1.0)), "{m:?}");
}

#[test]
fn nifti_pixdim_only_with_metre_units_and_float64() {
    let t = TempDir::new("nifti_pixdim");
    let mut n = Nifti::u8_volume([2, 1, 1]);
    n.datatype = 64;
    n.bitpix = 64;
    n.pixdim = [1.0, 0.001, 0.002, 0.003, 0.0, 0.0, 0.0, 0.0];
    n.xyzt_units = 1; // metres
    let data: Vec<u8> = [1.5f64, -2.25].iter().flat_map(|v| v.to_le_bytes()).collect();
    let p = t.write("m.nii", &n.bytes(&data));
    let v = load(&p).unwrap();
    assert_eq!(v.voxels, Voxels::F32(vec![1.5, -2.25]));
    let s = v.spacing();
    assert!((s[0] - 1.0).abs() < 1e-6 && (s[1] - 2.0).abs() < 1e-6 && (s[2] - 3.0).abs() < 1e-6, "{s:?}");
}

/// A minimal `main.plist` for a (z, y, x) matrix.
fn plist(dtype: &str, shape_zyx: [i64; 3], spacing: [f64; 3]) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<!DOCTYPE plist PUBLIC "-//Apple Computer//DTD PLIST 1.0//EN" "http://www.apple.com/DTDs/PropertyList-1.0.dtd">
<plist version="1.0">
<dict>
	<key>masks</key>
	<dict>
		<key>0</key>
		<string>mask_0.plist</string>
	</dict>
	<key>matrix</key>
	<dict>
		<key>dtype</key>
		<string>{dtype}</string>
		<key>filename</key>
		<string>matrix.dat</string>
		<key>shape</key>
		<array>
			<integer>{}</integer>
			<integer>{}</integer>
			<integer>{}</integer>
		</array>
	</dict>
	<key>modality</key>
	<string>CT</string>
	<key>spacing</key>
	<array>
		<real>{}</real>
		<real>{}</real>
		<real>{}</real>
	</array>
	<key>window_level</key>
	<real>-18.0</real>
</dict>
</plist>
"#,
        shape_zyx[0], shape_zyx[1], shape_zyx[2], spacing[0], spacing[1], spacing[2]
    )
}

/// A gzipped tar with the given members, inside a folder as InVesalius writes them.
fn inv3(members: &[(&str, &[u8])]) -> Vec<u8> {
    let gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    let mut b = tar::Builder::new(gz);
    for (name, data) in members {
        let mut h = tar::Header::new_gnu();
        h.set_size(data.len() as u64);
        h.set_mode(0o644);
        h.set_cksum();
        b.append_data(&mut h, format!("tmpabc/{name}"), *data).unwrap();
    }
    b.into_inner().unwrap().finish().unwrap()
}

#[test]
fn inv3_reads_matrix_and_spacing() {
    let t = TempDir::new("inv3_read");
    let vals: Vec<i16> = (0..24).map(|i| i * 50 - 1024).collect();
    let data: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
    let pl = plist("int16", [2, 3, 4], [0.9570312, 0.9570312, 1.5]);
    let p = t.write("head.inv3", &inv3(&[("main.plist", pl.as_bytes()), ("matrix.dat", &data)]));
    let v = load(&p).unwrap();
    assert_eq!(v.dims, [4, 3, 2]);
    assert_eq!(v.voxels, Voxels::I16(vals.clone()));
    assert_eq!(v.spacing(), [0.9570312, 0.9570312, 1.5]);
    // Rows run anterior-ward: j maps to -y in LPS.
    assert_eq!(v.index_to_patient.y_axis, DVec4::new(0.0, -0.9570312, 0.0, 0.0));
    assert_eq!(v.origin(), DVec3::ZERO);

    // The matrix may come before the plist in the archive.
    let p2 = t.write("late.inv3", &inv3(&[("matrix.dat", &data), ("main.plist", pl.as_bytes())]));
    assert_eq!(load(&p2).unwrap().voxels, Voxels::I16(vals));
}

#[test]
fn inv3_drops_the_extra_leading_planes_of_a_padded_matrix() {
    let t = TempDir::new("inv3_padded");
    // Shape (z, y, x) = (2, 2, 3) stored as (3, 3, 4); inner voxel = 1000 * padded index.
    let (px, py, pz) = (4usize, 3usize, 3usize);
    let mut padded = vec![0u16; px * py * pz];
    for k in 1..pz {
        for j in 1..py {
            for i in 1..px {
                padded[i + px * (j + py * k)] = (i * 100 + j * 10 + k) as u16;
            }
        }
    }
    let data: Vec<u8> = padded.iter().flat_map(|v| v.to_le_bytes()).collect();
    let pl = plist("uint16", [2, 2, 3], [1.0, 1.0, 1.0]);
    let p = t.write("pad.inv3", &inv3(&[("main.plist", pl.as_bytes()), ("matrix.dat", &data)]));
    let v = load(&p).unwrap();
    assert_eq!(v.dims, [3, 2, 2]);
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..3 {
                assert_eq!(v.value(i, j, k), ((i + 1) * 100 + (j + 1) * 10 + k + 1) as f64);
            }
        }
    }
}

// ---------------------------------------------------------- malformed files

fn nrrd_header(lines: &str) -> Vec<u8> {
    format!("NRRD0004\n{lines}\n").into_bytes()
}

const GOOD_NRRD: &str = "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";

#[test]
fn raw_truncated_and_oversize() {
    let t = TempDir::new("raw_size");
    let header = br#"{"data": "v.raw", "dims": [4, 4, 4], "type": "i16", "spacing": [1, 1, 1]}"#;
    let p = t.write("v.json", header);
    t.write("v.raw", &[0u8; 127]);
    let e = expect_err(&t.path("v.raw"), load(&p), &["field `data`", "expected 128 bytes", "found 127"]);
    assert!(matches!(e, VolumeError::Truncated { .. }));
    t.write("v.raw", &[0u8; 130]);
    let e = expect_err(&t.path("v.raw"), load(&p), &["field `data`", "lies about its size", "128", "130"]);
    assert!(matches!(e, VolumeError::Oversize { .. }));
}

#[test]
fn nrrd_unknown_type() {
    let t = TempDir::new("nrrd_type");
    let p = t.write("h.nrrd", &nrrd_header("type: complex\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"));
    let e = expect_err(&p, load(&p), &["field `type`", "`complex`"]);
    assert!(matches!(e, VolumeError::UnsupportedType { .. }));
}

#[test]
fn nrrd_zero_size() {
    let t = TempDir::new("nrrd_zero");
    let p = t.write("head.nrrd", &nrrd_header("type: short\ndimension: 3\nsizes: 0 256 256\nencoding: raw\n"));
    let e = expect_err(&p, load(&p), &["head.nrrd: field `sizes`: expected 3 positive integers, found `0 256 256`"]);
    assert!(matches!(e, VolumeError::BadDims { .. }));
}

#[test]
fn nrrd_absurd_size() {
    let t = TempDir::new("nrrd_absurd");
    let p = t.write("big.nrrd", &nrrd_header("type: short\ndimension: 3\nsizes: 20000 4 4\nencoding: raw\n"));
    expect_err(&p, load(&p), &["field `sizes`", "at most 16384", "`20000 4 4`"]);
    let p = t.write("many.nrrd", &nrrd_header("type: short\ndimension: 3\nsizes: 16384 16384 16\nencoding: raw\n"));
    expect_err(&p, load(&p), &["field `sizes`", "2^31"]);
}

#[test]
fn nrrd_singular_and_non_finite_space_directions() {
    let t = TempDir::new("nrrd_singular");
    let p = t.write("s.nrrd", &nrrd_header(&format!("{GOOD_NRRD}space directions: (1,0,0) (2,0,0) (0,0,1)\n")));
    let e = expect_err(&p, load(&p), &["field `space directions`", "linearly independent"]);
    assert!(matches!(e, VolumeError::BadGeometry { .. }));
    let p = t.write("n.nrrd", &nrrd_header(&format!("{GOOD_NRRD}space directions: (1,0,0) (0,nan,0) (0,0,1)\n")));
    expect_err(&p, load(&p), &["field `space directions`", "finite"]);
    let p = t.write("z.nrrd", &nrrd_header(&format!("{GOOD_NRRD}spacings: 1 0 1\n")));
    expect_err(&p, load(&p), &["field `spacings`", "positive"]);
}

#[test]
fn nrrd_unknown_encoding() {
    let t = TempDir::new("nrrd_encoding");
    let p = t.write("e.nrrd", &nrrd_header("type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: lzw\n"));
    let e = expect_err(&p, load(&p), &["field `encoding`", "`lzw`", "raw"]);
    assert!(matches!(e, VolumeError::UnknownEncoding { .. }));
}

#[test]
fn nrrd_bad_gzip() {
    let t = TempDir::new("nrrd_gzip");
    let mut f = nrrd_header("type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: gzip\n");
    f.extend_from_slice(b"this is not gzip data at all");
    let p = t.write("g.nrrd", &f);
    let e = expect_err(&p, load(&p), &["field `encoding`", "decompression failed"]);
    assert!(matches!(e, VolumeError::Decompress { .. }));
}

#[test]
fn nrrd_gzip_holding_more_than_declared() {
    let t = TempDir::new("nrrd_gzip_more");
    let mut f = nrrd_header("type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: gzip\n");
    f.extend_from_slice(&gzip(&[7u8; 20]));
    let p = t.write("more.nrrd", &f);
    let e = expect_err(&p, load(&p), &["field `sizes`", "inflate past the 8 bytes", "cut there"]);
    assert!(matches!(e, VolumeError::Inflated { expected: 8, .. }));
}

#[test]
fn nrrd_missing_sizes() {
    let t = TempDir::new("nrrd_missing");
    let p = t.write("m.nrrd", &nrrd_header("type: uchar\ndimension: 3\nencoding: raw\n"));
    let e = expect_err(&p, load(&p), &["missing required field `sizes`"]);
    assert!(matches!(e, VolumeError::MissingField { .. }));
}

#[test]
fn nrrd_truncated_raw_data() {
    let t = TempDir::new("nrrd_truncated");
    let mut f = nrrd_header("type: ushort\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nendian: little\n");
    f.extend_from_slice(&[0u8; 15]);
    let p = t.write("t.nrrd", &f);
    expect_err(&p, load(&p), &["field `sizes`", "expected 16 bytes", "found 15"]);
}

#[test]
fn nrrd_bad_magic_and_malformed_line() {
    let t = TempDir::new("nrrd_magic");
    let p = t.write("x.nrrd", b"P5\n256 256\n");
    let e = expect_err(&p, load(&p), &["field `magic`", "NRRD0001"]);
    assert!(matches!(e, VolumeError::BadMagic { .. }));
    let p = t.write("l.nrrd", &nrrd_header("type: uchar\ndimension 3\n"));
    let e = expect_err(&p, load(&p), &["line 3", "`dimension 3`"]);
    assert!(matches!(e, VolumeError::MalformedLine { .. }));
}

#[test]
fn nifti_bad_sizeof_hdr() {
    let t = TempDir::new("nifti_sizeof");
    let mut n = Nifti::u8_volume([2, 2, 2]);
    n.sizeof_hdr = 349;
    let p = t.write("bad.nii", &n.bytes(&[0; 8]));
    let e = expect_err(&p, load(&p), &["field `sizeof_hdr`", "348", "349"]);
    assert!(matches!(e, VolumeError::BadMagic { .. }));
    n.sizeof_hdr = 540;
    let p = t.write("two.nii", &n.bytes(&[0; 8]));
    expect_err(&p, load(&p), &["field `sizeof_hdr`", "NIfTI-2"]);
}

#[test]
fn nifti_unknown_datatype_and_wrong_bitpix() {
    let t = TempDir::new("nifti_datatype");
    let mut n = Nifti::u8_volume([2, 2, 2]);
    n.datatype = 128; // RGB24
    n.bitpix = 24;
    let p = t.write("rgb.nii", &n.bytes(&[0; 24]));
    let e = expect_err(&p, load(&p), &["field `datatype`", "`128`"]);
    assert!(matches!(e, VolumeError::UnsupportedType { .. }));
    let mut n = Nifti::u8_volume([2, 2, 2]);
    n.bitpix = 16;
    let p = t.write("bitpix.nii", &n.bytes(&[0; 8]));
    expect_err(&p, load(&p), &["field `bitpix`", "8 for datatype 2"]);
}

#[test]
fn nifti_truncated_and_oversize() {
    let t = TempDir::new("nifti_truncated");
    let n = Nifti::u8_volume([4, 4, 4]);
    let p = t.write("short.nii", &n.bytes(&[0; 60]));
    let e = expect_err(&p, load(&p), &["field `dim`", "expected 64 bytes", "found 60"]);
    assert!(matches!(e, VolumeError::Truncated { .. }));
    let p = t.write("header.nii", &n.bytes(&[])[..200]);
    expect_err(&p, load(&p), &["field `header`", "expected 348 bytes", "found 200"]);
    let p = t.write("long.nii", &n.bytes(&[0; 70]));
    expect_err(&p, load(&p), &["field `dim`", "lies about its size"]);
    let p = t.write("long.nii.gz", &gzip(&n.bytes(&[0; 70])));
    expect_err(&p, load(&p), &["field `dim`", "inflate past the 64 bytes"]);
}

#[test]
fn nifti_zero_dim() {
    let t = TempDir::new("nifti_zero");
    let p = t.write("z.nii", &Nifti::u8_volume([4, 0, 4]).bytes(&[]));
    let e = expect_err(&p, load(&p), &["field `dim`", "3 positive integers"]);
    assert!(matches!(e, VolumeError::BadDims { .. }));
    let mut n = Nifti::u8_volume([2, 2, 2]);
    n.dim = [4, 2, 2, 2, 3, 1, 1, 1];
    let p = t.write("t.nii", &n.bytes(&[0; 24]));
    expect_err(&p, load(&p), &["field `dim`", "3D volume"]);
}

#[test]
fn nifti_nan_slope_and_zero_pixdim() {
    let t = TempDir::new("nifti_slope");
    let mut n = Nifti::u8_volume([2, 2, 2]);
    n.slope = f32::NAN;
    let p = t.write("nan.nii", &n.bytes(&[0; 8]));
    expect_err(&p, load(&p), &["field `scl_slope`", "finite", "NaN"]);
    let mut n = Nifti::u8_volume([2, 2, 2]);
    n.pixdim[2] = 0.0;
    let p = t.write("pix.nii", &n.bytes(&[0; 8]));
    let e = expect_err(&p, load(&p), &["field `pixdim`", "positive"]);
    assert!(matches!(e, VolumeError::BadGeometry { .. }));
    let mut n = Nifti::u8_volume([2, 2, 2]);
    n.sform_code = 1; // all-zero srow: singular
    let p = t.write("sform.nii", &n.bytes(&[0; 8]));
    expect_err(&p, load(&p), &["field `srow_x`", "non-zero spacing"]);
}

#[test]
fn nifti_gzip_garbage() {
    let t = TempDir::new("nifti_gz");
    let p = t.write("g.nii.gz", b"\x1f\x8b\x08\x00garbage garbage garbage");
    expect_err(&p, load(&p), &["field `gzip`", "decompression failed"]);
}

#[test]
fn json_unknown_key_and_missing_dims() {
    let t = TempDir::new("json_keys");
    let p = t.write("k.json", br#"{"data": "k.raw", "dims": [1,1,1], "type": "u8", "spacing": [1,1,1], "colour": 3}"#);
    let e = expect_err(&p, load(&p), &["unknown field `colour`"]);
    assert!(matches!(e, VolumeError::Json { .. }));
    let p = t.write("d.json", br#"{"data": "d.raw", "type": "u8", "spacing": [1,1,1]}"#);
    expect_err(&p, load(&p), &["missing field `dims`"]);
}

#[test]
fn json_bad_values_name_their_field() {
    let t = TempDir::new("json_values");
    let p = t.write("s.json", br#"{"data": "s.raw", "dims": [1,1,1], "type": "u8", "spacing": [1,0,1]}"#);
    expect_err(&p, load(&p), &["field `spacing`", "positive"]);
    let p = t.write("d.json", br#"{"data": "s.raw", "dims": [1,-2,1], "type": "u8", "spacing": [1,1,1]}"#);
    expect_err(&p, load(&p), &["field `dims`", "positive integers"]);
    let p = t.write("t.json", br#"{"data": "s.raw", "dims": [1,1,1], "type": "u64", "spacing": [1,1,1]}"#);
    expect_err(&p, load(&p), &["field `type`", "`u64`"]);
    let p = t.write(
        "r.json",
        br#"{"data": "s.raw", "dims": [1,1,1], "type": "u8", "spacing": [1,1,1], "directions": [[1,1,0],[0,0,0],[0,0,1]]}"#,
    );
    expect_err(&p, load(&p), &["field `directions`", "linearly independent"]);
}

#[test]
fn inv3_missing_matrix_and_truncated_matrix() {
    let t = TempDir::new("inv3_bad");
    let pl = plist("int16", [2, 3, 4], [1.0, 1.0, 1.5]);
    let p = t.write("nomatrix.inv3", &inv3(&[("main.plist", pl.as_bytes())]));
    let e = expect_err(&p, load(&p), &["missing required field `matrix.dat`"]);
    assert!(matches!(e, VolumeError::MissingField { .. }));

    let p = t.write("short.inv3", &inv3(&[("main.plist", pl.as_bytes()), ("matrix.dat", &[0u8; 40])]));
    let e = expect_err(&p, load(&p), &["field `matrix.dat`", "expected 48 bytes", "found 40"]);
    assert!(matches!(e, VolumeError::Truncated { .. }));

    let p = t.write("noplist.inv3", &inv3(&[("matrix.dat", &[0u8; 48])]));
    expect_err(&p, load(&p), &["missing required field `main.plist`"]);

    let bad = plist("complex128", [2, 3, 4], [1.0, 1.0, 1.5]);
    let p = t.write("dtype.inv3", &inv3(&[("main.plist", bad.as_bytes()), ("matrix.dat", &[0u8; 48])]));
    expect_err(&p, load(&p), &["field `matrix.dtype`", "`complex128`"]);

    let bad = plist("int16", [2, 0, 4], [1.0, 1.0, 1.5]);
    let p = t.write("shape.inv3", &inv3(&[("main.plist", bad.as_bytes()), ("matrix.dat", &[0u8; 48])]));
    expect_err(&p, load(&p), &["field `matrix.shape`", "positive integers"]);

    let p = t.write("notgz.inv3", b"plain text, not a gzipped tar");
    expect_err(&p, load(&p), &["field `archive`", "decompression failed"]);
}

#[test]
fn unknown_extension_and_missing_file() {
    let t = TempDir::new("dispatch");
    let p = t.write("scan.mnc", b"MINC\n");
    let e = expect_err(&p, load(&p), &["unknown volume format", ".nii.gz"]);
    assert!(matches!(e, VolumeError::UnknownFormat { .. }));
    let p = t.path("absent.nrrd");
    let e = expect_err(&p, load(&p), &[]);
    assert!(matches!(e, VolumeError::Io { .. }));
}

// ---------------------------------------------------------------- phantom

#[test]
fn phantom_centre_values() {
    // Odd dims put a voxel exactly at the centre: inside skull and brain only.
    let m = shepp_logan([65, 65, 65], [1.0, 1.0, 1.0]);
    assert!((m.value(32, 32, 32) - 0.2).abs() < 1e-9, "{}", m.value(32, 32, 32));
    let k = shepp_logan_with([65, 65, 65], [1.0, 1.0, 1.0], Contrast::KakSlaney);
    assert!((k.value(32, 32, 32) - 1.02).abs() < 1e-9, "{}", k.value(32, 32, 32));
    assert!(m.center().length() < 1e-12, "the volume is centred on the origin");
    // Corners are outside the skull.
    assert_eq!(m.value(0, 0, 0), 0.0);
    assert_eq!(m.value(64, 64, 64), 0.0);
}

#[test]
fn phantom_matches_its_definition_at_every_voxel() {
    let dims = [37u32, 41, 29];
    for contrast in [Contrast::Modified, Contrast::KakSlaney] {
        let v = shepp_logan_with(dims, [0.7, 1.1, 2.0], contrast);
        let norm = |i: u32, n: u32| (2.0 * i as f64 - (n as f64 - 1.0)) / n as f64;
        let mut differ = 0;
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let p = DVec3::new(norm(i, dims[0]), norm(j, dims[1]), norm(k, dims[2]));
                    let want = (density_at(contrast, p).max(0.0) * 1000.0).round() / 1000.0;
                    if (v.value(i, j, k) - want).abs() > 1e-9 {
                        // Only a voxel centre on an ellipsoid's surface may differ.
                        let on_surface = [DVec3::X, DVec3::Y, DVec3::Z].iter().any(|&axis| {
                            density_at(contrast, p - axis * 1e-9) != density_at(contrast, p + axis * 1e-9)
                        });
                        assert!(
                            on_surface,
                            "voxel ({i},{j},{k}) = {} but the phantom is {want} there",
                            v.value(i, j, k)
                        );
                        differ += 1;
                    }
                }
            }
        }
        assert!(differ < 10, "{differ} boundary voxels differ");
    }
}

#[test]
fn phantom_mid_slice_is_mirror_symmetric_in_x() {
    // At z = 0 only the skull, the brain and the x-centred ellipsoid e reach.
    let dims = [64u32, 80, 33];
    let v = shepp_logan(dims, [1.0, 1.0, 1.0]);
    let k = 16;
    let mut inside = 0;
    for j in 0..dims[1] {
        for i in 0..dims[0] {
            assert_eq!(v.value(i, j, k), v.value(dims[0] - 1 - i, j, k), "({i},{j},{k})");
            inside += (v.value(i, j, k) > 0.0) as u32;
        }
    }
    assert!(inside > 1000, "the slice cuts the head");
}

#[test]
fn phantom_scales_with_spacing() {
    let dims = [96u32, 80, 64];
    let a = shepp_logan(dims, [1.0, 1.0, 1.0]);
    let b = shepp_logan(dims, [0.5, 2.0, 3.0]);
    assert_eq!(a.voxels, b.voxels, "normalized coordinates do not depend on spacing");
    for (v, s) in [(&a, [1.0, 1.0, 1.0]), (&b, [0.5, 2.0, 3.0])] {
        assert!(v.center().length() < 1e-9);
        // The skull's width through the centre is 0.69 of the extent on x.
        let (j, k) = (dims[1] / 2, dims[2] / 2);
        let covered = (0..dims[0]).filter(|&i| v.value(i, j, k) > 0.0).count() as f64 * s[0];
        let want = 0.69 * dims[0] as f64 * s[0];
        assert!((covered - want).abs() <= 2.0 * s[0], "x width {covered} mm, expected {want} mm");
        let c = v.corners();
        let extent = c[7] - c[0];
        assert!((extent - DVec3::new(96.0 * s[0], 80.0 * s[1], 64.0 * s[2])).abs().max_element() < 1e-9);
    }
}

#[test]
fn phantom_modified_contrast_separates_ventricles() {
    // Ventricle centre (-0.22, 0, -0.25) lies in skull + brain + ventricle.
    let p = DVec3::new(-0.22, 0.0, -0.25);
    assert!((density_at(Contrast::Modified, p) - 0.0).abs() < 1e-12);
    assert!((density_at(Contrast::KakSlaney, p) - 1.0).abs() < 1e-12);
    assert_eq!(ellipsoids(Contrast::Modified).len(), 10);
}

// ---------------------------------------------------------------- summary

#[test]
fn summary_reports_exact_statistics() {
    let mut v = Volume::axis_aligned([10, 10, 1], [0.5, 0.5, 2.0], [1.0, 2.0, 3.0], Voxels::U8((0..100).collect()));
    v.source = "test".into();
    let s = summary(&v);
    for want in [
        "10 x 10 x 1",
        "u8",
        "0.5 x 0.5 x 2 mm",
        "(1, 2, 3)",
        "range:      [0, 99]",
        "mean:       49.500000",
        "1% 0  50% 49  99% 98",
    ] {
        assert!(s.contains(want), "summary lacks `{want}`:\n{s}");
    }
    let bins: Vec<&str> = s.lines().filter(|l| l.trim_start().starts_with('[')).collect();
    assert_eq!(bins.len(), 16, "{s}");
    let total: f64 =
        bins.iter().map(|l| l.split('%').next().unwrap().rsplit(' ').next().unwrap().parse::<f64>().unwrap()).sum();
    assert!((total - 100.0).abs() < 0.1, "bin percentages sum to {total}");
}

#[test]
fn summary_applies_rescale_and_skips_non_finite() {
    let mut v = Volume::axis_aligned([4, 1, 1], [1.0; 3], [0.0; 3], Voxels::I16(vec![-1000, 0, 1000, 2000]));
    v.slope = 2.0;
    v.intercept = -1.0;
    let s = summary(&v);
    assert!(s.contains("range:      [-2001, 3999]"), "{s}");
    assert!(s.contains("mean:       999.000000"), "{s}");
    let f = Volume::axis_aligned([4, 1, 1], [1.0; 3], [0.0; 3], Voxels::F32(vec![1.0, f32::NAN, 3.0, f32::INFINITY]));
    let s = summary(&f);
    assert!(s.contains("non-finite: 2"), "{s}");
    assert!(s.contains("mean:       2.000000"), "{s}");
}

// ------------------------------------------- fetched datasets (optional)

/// Runs only when `datasets-scripts/fetch` has been run (CI runs it first);
/// without the files it prints that it skipped and passes.
#[test]
fn fetched_datasets_load_when_present() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../datasets");
    let ct = root.join("head-ct.inv3");
    if ct.exists() {
        let v = load(&ct).unwrap();
        assert_eq!(v.dims, [256, 256, 108]);
        assert!(matches!(v.voxels, Voxels::I16(_)));
        let s = v.spacing();
        assert!((s[0] - 0.957).abs() < 1e-3 && (s[1] - 0.957).abs() < 1e-3 && (s[2] - 1.5).abs() < 1e-9);
        let (lo, hi) = v.value_range();
        assert!(lo <= -1000.0 && hi > 300.0, "HU range [{lo}, {hi}]");
        // Air around the head: the corner voxels.
        assert!(v.value(0, 0, 0) < -900.0, "corner {}", v.value(0, 0, 0));
    } else {
        eprintln!("skipped: {} not fetched", ct.display());
    }
    for name in ["mni152-t1.nii.gz", "mni152-gm.nii.gz", "mni152-wm.nii.gz"] {
        let p = root.join(name);
        if !p.exists() {
            eprintln!("skipped: {} not fetched", p.display());
            continue;
        }
        let v = load(&p).unwrap();
        assert_eq!(v.dims, [197, 233, 189], "{name}");
        assert_eq!(v.spacing(), [1.0, 1.0, 1.0], "{name}");
        let (lo, hi) = v.value_range();
        assert!(lo >= 0.0 && hi > lo, "{name}: [{lo}, {hi}]");
    }
}

// ------------------------------------------------------- robustness sweep

/// Every prefix and every single-byte corruption of the header of a valid
/// file either loads or fails with an error; none panics. Prefixes of files
/// whose end the reader must reach are errors.
#[test]
fn truncated_and_corrupted_files_never_panic() {
    let t = TempDir::new("sweep");
    let v = volume_with(Voxels::I16((0..60).map(|i| i * 11 - 300).collect()), [5, 4, 3]);
    save_nrrd(&v, &t.path("a.nrrd"), NrrdEncoding::Raw).unwrap();
    save_nrrd(&v, &t.path("g.nrrd"), NrrdEncoding::Gzip).unwrap();
    save_raw_json(&v, &t.path("j.json")).unwrap();
    let mut n = Nifti::u8_volume([5, 4, 3]);
    n.sform_code = 1;
    n.srow = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]];
    let nii = n.bytes(&[3u8; 60]);
    t.write("n.nii", &nii);
    t.write("n.nii.gz", &gzip(&nii));
    let pl = plist("int16", [3, 4, 5], [1.0, 1.0, 1.0]);
    t.write("i.inv3", &inv3(&[("main.plist", pl.as_bytes()), ("matrix.dat", &[0u8; 120])]));

    for (name, must_reach_end) in
        [("a.nrrd", true), ("g.nrrd", true), ("n.nii", true), ("n.nii.gz", true), ("j.raw", true), ("i.inv3", false)]
    {
        let good = std::fs::read(t.path(name)).unwrap();
        let target = if name == "j.raw" { t.path("j.json") } else { t.path(name) };
        assert!(load(&target).is_ok(), "{name} loads intact");
        for len in 0..good.len() {
            std::fs::write(t.path(name), &good[..len]).unwrap();
            let r = load(&target);
            if must_reach_end {
                assert!(r.is_err(), "{name} cut to {len} of {} bytes loaded", good.len());
            }
        }
        let header_len = good.len().min(400);
        for at in 0..header_len {
            let mut bad = good.clone();
            bad[at] ^= 0xA5;
            std::fs::write(t.path(name), &bad).unwrap();
            let _ = load(&target);
        }
        std::fs::write(t.path(name), &good).unwrap();
    }
}

#[test]
fn inv3_matrix_before_main_plist_is_read_only_once_its_size_is_known() {
    let t = TempDir::new("inv3_order");
    let pl = plist("int16", [2, 3, 4], [1.0, 1.0, 1.5]);
    let m: Vec<u8> = (0..48).collect();
    let p = t.write("late.inv3", &inv3(&[("matrix.dat", &m), ("main.plist", pl.as_bytes())]));
    let v = load(&p).unwrap();
    assert_eq!(v.voxels, Voxels::I16(m.chunks(2).map(|c| i16::from_le_bytes([c[0], c[1]])).collect()));
    // A first member bigger than main.plist declares is refused from its tar
    // header, never read into memory.
    let p = t.write("bomb.inv3", &inv3(&[("matrix.dat", &vec![0u8; 1 << 20]), ("main.plist", pl.as_bytes())]));
    expect_err(&p, load(&p), &["field `matrix.dat`", "48 bytes", "1048576"]);
}

#[test]
fn data_file_fields_stay_in_the_header_folder_unless_allowed() {
    let t = TempDir::new("confined");
    std::fs::create_dir_all(t.path("inner")).unwrap();
    t.write("x.raw", &[1u8; 8]);
    let nhdr = t.write(
        "inner/up.nhdr",
        &nrrd_header("type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\ndata file: ../x.raw\n"),
    );
    let json =
        t.write("inner/up.json", br#"{"data": "../x.raw", "dims": [2, 2, 2], "type": "u8", "spacing": [1, 1, 1]}"#);
    let abs = t.path("x.raw").display().to_string();
    let abs_json = t.write(
        "inner/abs.json",
        format!(r#"{{"data": "{abs}", "dims": [2, 2, 2], "type": "u8", "spacing": [1, 1, 1]}}"#).as_bytes(),
    );
    let allow = LoadOptions::allowing_outside_data(true);
    for (p, field) in [(&nhdr, "data file"), (&json, "data"), (&abs_json, "data")] {
        let e = expect_err(p, load(p), &[&format!("field `{field}`"), "outside the header's folder"]);
        assert!(matches!(e, VolumeError::OutsideFolder { .. }));
        assert_eq!(load_with(p, &allow).unwrap().voxels, Voxels::U8(vec![1; 8]));
    }
}
