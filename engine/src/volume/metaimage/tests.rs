//! MetaImage: round trips through the writer, every element type, `.mhd`
//! data layouts (one file, LOCAL, LIST, pattern, HeaderSize), geometry keys
//! and malformed headers, each refused naming the file and the field.

use std::io::Write;

use glam::{DMat3, DVec3};

use crate::volume::tests::{all_types, assert_same, expect_err, gzip, volume_with, TempDir};
use crate::volume::*;

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

/// A `.mha`: `keys` (one `Key = Value` a line), then `ElementDataFile = LOCAL` and `data`.
fn mha(keys: &str, data: &[u8]) -> Vec<u8> {
    let mut f = format!("ObjectType = Image\nNDims = 3\n{keys}ElementDataFile = LOCAL\n").into_bytes();
    f.extend_from_slice(data);
    f
}

#[test]
fn writer_round_trips_every_type_in_every_layout() {
    let t = TempDir::new("metaimage_round_trip");
    for (n, v) in all_types([5, 4, 3]).iter().enumerate() {
        for name in ["v.mha", "v.mhd"] {
            for compress in [false, true] {
                let p = t.path(&format!("{n}-{compress}-{name}"));
                save_metaimage(v, &p, compress).unwrap();
                let back = load(&p).unwrap();
                if v.slope == 1.0 && v.intercept == 0.0 {
                    assert_same(v, &back);
                } else {
                    // No rescale in MetaImage: the physical values are stored.
                    let want: Vec<f32> =
                        (0..v.voxel_count()).map(|i| (v.voxels.raw(i) * 0.5 - 1024.0) as f32).collect();
                    assert_eq!(back.voxels, Voxels::F32(want));
                    let expected = Volume { voxels: back.voxels.clone(), slope: 1.0, intercept: 0.0, ..v.clone() };
                    assert_same(&expected, &back);
                }
            }
        }
    }
    let text = std::fs::read_to_string(t.path("0-false-v.mhd")).unwrap();
    assert!(text.contains("ElementDataFile = 0-false-v.raw\n") && text.contains("ElementType = MET_UCHAR"), "{text}");
    assert!(std::fs::read_to_string(t.path("0-true-v.mhd")).unwrap().contains("CompressedData = True"));
    assert!(t.path("0-true-v.zraw").exists());
}

#[test]
fn every_element_type_reads_in_both_byte_orders() {
    let t = TempDir::new("metaimage_types");
    let vals = [-3.0f64, 0.0, 7.0, 100.0];
    type Enc = fn(f64, bool) -> Vec<u8>;
    let cases: [(&str, Enc, &str); 10] = [
        ("MET_UCHAR", |x, _| vec![x.abs() as u8], "u8"),
        ("MET_CHAR", |x, _| vec![x as i8 as u8], "i16"),
        (
            "MET_SHORT",
            |x, b| if b { (x as i16).to_be_bytes().to_vec() } else { (x as i16).to_le_bytes().to_vec() },
            "i16",
        ),
        (
            "MET_USHORT",
            |x, b| if b { (x.abs() as u16).to_be_bytes().to_vec() } else { (x.abs() as u16).to_le_bytes().to_vec() },
            "u16",
        ),
        (
            "MET_INT",
            |x, b| if b { (x as i32).to_be_bytes().to_vec() } else { (x as i32).to_le_bytes().to_vec() },
            "f32",
        ),
        (
            "MET_UINT",
            |x, b| if b { (x.abs() as u32).to_be_bytes().to_vec() } else { (x.abs() as u32).to_le_bytes().to_vec() },
            "f32",
        ),
        (
            "MET_LONG",
            |x, b| if b { (x as i32).to_be_bytes().to_vec() } else { (x as i32).to_le_bytes().to_vec() },
            "f32",
        ),
        (
            "MET_ULONG",
            |x, b| if b { (x.abs() as u32).to_be_bytes().to_vec() } else { (x.abs() as u32).to_le_bytes().to_vec() },
            "f32",
        ),
        (
            "MET_FLOAT",
            |x, b| if b { (x as f32).to_be_bytes().to_vec() } else { (x as f32).to_le_bytes().to_vec() },
            "f32",
        ),
        ("MET_DOUBLE", |x, b| if b { x.to_be_bytes().to_vec() } else { x.to_le_bytes().to_vec() }, "f32"),
    ];
    for (ty, enc, loupe_type) in cases {
        let unsigned = ty.starts_with("MET_U");
        for big in [false, true] {
            let data: Vec<u8> = vals.iter().flat_map(|&x| enc(x, big)).collect();
            let keys = format!(
                "DimSize = 2 2 1\nElementType = {ty}\nBinaryDataByteOrderMSB = {}\n",
                if big { "True" } else { "False" }
            );
            let p = t.write(&format!("{ty}-{big}.mha"), &mha(&keys, &data));
            let v = load(&p).unwrap_or_else(|e| panic!("{ty}: {e}"));
            assert_eq!(v.voxels.type_name(), loupe_type, "{ty}");
            let got: Vec<f64> = (0..4).map(|i| v.voxels.raw(i)).collect();
            let want: Vec<f64> = vals.iter().map(|x| if unsigned { x.abs() } else { *x }).collect();
            assert_eq!(got, want, "{ty} big={big}");
        }
    }
}

#[test]
fn mhd_reads_one_file_a_list_of_slices_a_pattern_and_header_sizes() {
    let t = TempDir::new("metaimage_mhd");
    let v = volume_with(Voxels::I16((0..60).map(|i| i * 13 - 200).collect()), [5, 4, 3]);
    let bytes = crate::volume::common::encode_le(&v.voxels);
    let slice = 5 * 4 * 2;
    for k in 0..3 {
        t.write(&format!("s{k}.raw"), &bytes[k * slice..(k + 1) * slice]);
        t.write(&format!("slice{:03}.raw", k + 1), &bytes[k * slice..(k + 1) * slice]);
    }
    let geometry = {
        let d = v.directions();
        let (o, s) = (v.origin(), v.spacing());
        format!(
            "TransformMatrix = {} {} {} {} {} {} {} {} {}\nOffset = {} {} {}\nElementSpacing = {} {} {}\n",
            d.x_axis.x,
            d.x_axis.y,
            d.x_axis.z,
            d.y_axis.x,
            d.y_axis.y,
            d.y_axis.z,
            d.z_axis.x,
            d.z_axis.y,
            d.z_axis.z,
            o.x,
            o.y,
            o.z,
            s[0],
            s[1],
            s[2]
        )
    };
    let head = format!("ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\nElementType = MET_SHORT\n{geometry}");
    for (name, tail) in [
        ("list.mhd", "ElementDataFile = LIST\ns0.raw\ns1.raw\ns2.raw\n".to_string()),
        ("list2d.mhd", "ElementDataFile = LIST 2D\ns0.raw s1.raw\ns2.raw".to_string()),
        ("pattern.mhd", "ElementDataFile = slice%03d.raw 1 3 1\n".to_string()),
    ] {
        let p = t.write(name, format!("{head}{tail}").as_bytes());
        let back = load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_same(&v, &back);
    }

    // One file with 7 bytes before the data, then the data at a file's end.
    let mut skipped = b"PREFIX!".to_vec();
    skipped.extend_from_slice(&bytes);
    t.write("skip.raw", &skipped);
    let p = t.write("skip.mhd", format!("{head}HeaderSize = 7\nElementDataFile = skip.raw\n").as_bytes());
    assert_same(&v, &load(&p).unwrap());
    let p = t.write("end.mhd", format!("{head}HeaderSize = -1\nElementDataFile = skip.raw\n").as_bytes());
    assert_same(&v, &load(&p).unwrap());
    // A compressed slice list, and gzip framing, which MetaIO's inflate also takes.
    for k in 0..3 {
        t.write(&format!("z{k}.zraw"), &zlib(&bytes[k * slice..(k + 1) * slice]));
    }
    let p = t.write(
        "zlist.mhd",
        format!("{head}CompressedData = True\nElementDataFile = LIST\nz0.zraw\nz1.zraw\nz2.zraw\n").as_bytes(),
    );
    assert_same(&v, &load(&p).unwrap());
    t.write("g.zraw", &gzip(&bytes));
    let p = t.write("g.mhd", format!("{head}CompressedData = True\nElementDataFile = g.zraw\n").as_bytes());
    assert_same(&v, &load(&p).unwrap());
}

#[test]
fn geometry_synonyms_and_anatomical_orientation() {
    let t = TempDir::new("metaimage_geometry");
    let data = [0u8; 8];
    let p = t.write("pos.mha", &mha("DimSize = 2 2 2\nElementType = MET_UCHAR\nPosition = 1 2 3\nElementSize = 0.5 0.5 2\nOrientation = 0 1 0 -1 0 0 0 0 1\n", &data));
    let v = load(&p).unwrap();
    assert_eq!(v.origin(), DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(v.spacing(), [0.5, 0.5, 2.0]);
    assert_eq!(v.directions(), DMat3::from_cols(DVec3::Y, -DVec3::X, DVec3::Z));

    // Without a matrix the orientation code gives the directions: LPS is
    // "RAI"; "LPS" flips every axis.
    let p = t.write("ao.mha", &mha("DimSize = 2 2 2\nElementType = MET_UCHAR\nAnatomicalOrientation = LPS\n", &data));
    assert_eq!(load(&p).unwrap().directions(), DMat3::from_cols(-DVec3::X, -DVec3::Y, -DVec3::Z));
    // With one, the matrix wins, as in ITK.
    let p = t.write("both.mha", &mha("DimSize = 2 2 2\nElementType = MET_UCHAR\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nAnatomicalOrientation = LPS\n", &data));
    assert_eq!(load(&p).unwrap().directions(), DMat3::IDENTITY);

    // NDims = 2: one slice.
    let p = t.write(
        "two.mha",
        b"ObjectType = Image\nNDims = 2\nDimSize = 3 2\nElementSpacing = 0.5 0.25\nOffset = 1 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n\x01\x02\x03\x04\x05\x06",
    );
    let v = load(&p).unwrap();
    assert_eq!((v.dims, v.spacing(), v.origin()), ([3, 2, 1], [0.5, 0.25, 1.0], DVec3::new(1.0, 1.0, 0.0)));
}

#[test]
fn malformed_headers_are_refused_naming_file_and_field() {
    let t = TempDir::new("metaimage_bad");
    let ok = "DimSize = 2 2 2\nElementType = MET_UCHAR\n";
    let data = [1u8; 8];
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        ("nodims.mha", mha("ElementType = MET_UCHAR\n", &data), vec!["missing required field `DimSize`"]),
        (
            "twodims.mha",
            mha("DimSize = 2 2\nElementType = MET_UCHAR\n", &data),
            vec!["field `DimSize`", "3 positive integers"],
        ),
        ("zerodim.mha", mha("DimSize = 2 0 2\nElementType = MET_UCHAR\n", &data), vec!["field `DimSize`", "positive"]),
        (
            "type.mha",
            mha("DimSize = 2 2 2\nElementType = MET_LONG_LONG\n", &data),
            vec!["field `ElementType`", "MET_LONG_LONG"],
        ),
        ("notype.mha", mha("DimSize = 2 2 2\n", &data), vec!["missing required field `ElementType`"]),
        (
            "channels.mha",
            mha(&format!("{ok}ElementNumberOfChannels = 3\n"), &data),
            vec!["field `ElementNumberOfChannels`", "`3`"],
        ),
        (
            "spacing.mha",
            mha(&format!("{ok}ElementSpacing = 1 0 1\n"), &data),
            vec!["field `ElementSpacing`", "positive"],
        ),
        (
            "spacingtext.mha",
            mha(&format!("{ok}ElementSpacing = 1 x 1\n"), &data),
            vec!["field `ElementSpacing`", "finite numbers"],
        ),
        (
            "singular.mha",
            mha(&format!("{ok}TransformMatrix = 1 0 0 1 0 0 0 0 1\n"), &data),
            vec!["field `TransformMatrix`", "linearly independent"],
        ),
        (
            "matrix8.mha",
            mha(&format!("{ok}TransformMatrix = 1 0 0 0 1 0 0 0\n"), &data),
            vec!["field `TransformMatrix`", "9 finite numbers"],
        ),
        (
            "ao.mha",
            mha(&format!("{ok}AnatomicalOrientation = RRI\n"), &data),
            vec!["field `AnatomicalOrientation`", "`RRI`"],
        ),
        (
            "msb.mha",
            mha(&format!("{ok}BinaryDataByteOrderMSB = maybe\n"), &data),
            vec!["field `BinaryDataByteOrderMSB`", "True or False"],
        ),
        ("ascii.mha", mha(&format!("{ok}BinaryData = False\n"), &data), vec!["field `BinaryData`", "ASCII"]),
        (
            "headersize.mha",
            mha(&format!("{ok}HeaderSize = -2\n"), &data),
            vec!["field `HeaderSize`", "an integer >= -1"],
        ),
        ("short.mha", mha(ok, &data[..5]), vec!["field `DimSize`", "expected 8 bytes, found 5"]),
        ("long.mha", mha(ok, &[0u8; 9]), vec!["field `DimSize`", "lies about its size"]),
        (
            "inflates.mha",
            mha(&format!("{ok}CompressedData = True\n"), &zlib(&[0u8; 4000])),
            vec!["field `DimSize`", "inflate past the 8 bytes"],
        ),
        (
            "badzlib.mha",
            mha(&format!("{ok}CompressedData = True\n"), b"not zlib at all"),
            vec!["field `CompressedData`", "decompression failed"],
        ),
        (
            "csize.mha",
            mha(&format!("{ok}CompressedData = True\nCompressedDataSize = 3\n"), &zlib(&data)),
            vec!["field `CompressedDataSize`", "declares 3 bytes"],
        ),
        (
            "object.mha",
            b"ObjectType = Tube\nNDims = 3\nElementDataFile = LOCAL\n".to_vec(),
            vec!["field `ObjectType`", "`Tube`"],
        ),
        (
            "ndims.mha",
            b"ObjectType = Image\nNDims = 4\nElementDataFile = LOCAL\n".to_vec(),
            vec!["field `NDims`", "`4`"],
        ),
        ("magic.mha", b"\x89PNG\r\n".to_vec(), vec!["field `ObjectType`", "MetaImage header"]),
        ("line.mha", b"ObjectType = Image\nNDims 3\n".to_vec(), vec!["line 2", "`Key = Value`"]),
        (
            "nodata.mha",
            b"ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\n".to_vec(),
            vec!["missing required field `ElementDataFile`"],
        ),
        (
            "absolute.mhd",
            format!("ObjectType = Image\nNDims = 3\n{ok}ElementDataFile = /etc/hostname\n").into_bytes(),
            vec!["field `ElementDataFile`", "outside the header's folder"],
        ),
        (
            "climbs.mhd",
            format!("ObjectType = Image\nNDims = 3\n{ok}ElementDataFile = ../x.raw\n").into_bytes(),
            vec!["field `ElementDataFile`", "`../x.raw`"],
        ),
        (
            "count.mhd",
            format!("ObjectType = Image\nNDims = 3\n{ok}ElementDataFile = LIST\na.raw\nb.raw\nc.raw\n").into_bytes(),
            vec!["field `ElementDataFile`", "one per slice (2)", "3 file names"],
        ),
        (
            "list3d.mhd",
            format!("ObjectType = Image\nNDims = 3\n{ok}ElementDataFile = LIST 3D\na.raw\n").into_bytes(),
            vec!["field `ElementDataFile`", "LIST 2D"],
        ),
        (
            "pattern.mhd",
            format!("ObjectType = Image\nNDims = 3\n{ok}ElementDataFile = s%d.raw 5 1 1\n").into_bytes(),
            vec!["field `ElementDataFile`", "min max step"],
        ),
        (
            "end.mha",
            mha(&format!("{ok}CompressedData = True\nHeaderSize = -1\n"), &data),
            vec!["field `HeaderSize`", "-1 needs raw data"],
        ),
    ];
    assert!(cases.len() >= 10);
    for (name, bytes, needles) in &cases {
        let p = t.write(name, bytes);
        expect_err(&p, load(&p), needles);
    }
    // A climbing name loads when the caller allows it.
    let inner = t.path("inner");
    std::fs::create_dir_all(&inner).unwrap();
    t.write("x.raw", &data);
    let p =
        t.write("inner/up.mhd", format!("ObjectType = Image\nNDims = 3\n{ok}ElementDataFile = ../x.raw\n").as_bytes());
    expect_err(&p, load(&p), &["outside the header's folder", "--allow-outside-data"]);
    let v = load_with(&p, &LoadOptions::allowing_outside_data(true)).unwrap();
    assert_eq!(v.voxels, Voxels::U8(data.to_vec()));
}

#[test]
fn declared_sizes_over_the_callers_limit_are_refused_before_reading() {
    let t = TempDir::new("metaimage_limit");
    let p = t.write(
        "big.mha",
        &mha("DimSize = 1000 1000 1000\nElementType = MET_FLOAT\nCompressedData = True\n", &zlib(&[0u8; 64])),
    );
    let limited = LoadOptions { max_voxel_bytes: Some(1 << 20), ..LoadOptions::default() };
    expect_err(&p, load_with(&p, &limited), &["field `DimSize`", "this load's limit"]);
    // Without the limit, 64 compressed bytes cannot inflate to 4 GB: refused unread.
    expect_err(&p, load(&p), &["field `CompressedData`", "can inflate to the 4000000000 bytes"]);
}

/// The header SimpleITK 2.5.8 (ITK 5.4) writes for a 5×4×3 int16 image with
/// spacing (0.7, 0.8, 1.9), origin (-120.5, 33.25, 1000) and a 30° rotation
/// about z; ITK maps index (1, 0, 0) to (-119.89378221735089, 33.6, 1000)
/// and (0, 1, 0) to (-120.9, 33.942820323027554, 1000).
const ITK_HEADER: &str = "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n\
CompressedData = False\nTransformMatrix = 0.86602540378443871 0.49999999999999994 0 -0.49999999999999994 \
0.86602540378443871 0 0 0 1\nOffset = -120.5 33.25 1000\nCenterOfRotation = 0 0 0\nAnatomicalOrientation = RAI\n\
ElementSpacing = 0.69999999999999996 0.80000000000000004 1.8999999999999999\nDimSize = 5 4 3\n\
ElementType = MET_SHORT\nElementDataFile = itk.raw\n";

#[test]
fn itks_own_header_maps_indices_where_itk_does() {
    let t = TempDir::new("metaimage_itk");
    let vals: Vec<i16> = (0..60).map(|i| i * 7 - 100).collect();
    t.write("itk.raw", &vals.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>());
    let p = t.write("itk.mhd", ITK_HEADER.as_bytes());
    let v = load(&p).unwrap();
    assert_eq!(v.voxels, Voxels::I16(vals));
    let near = |a: DVec3, b: DVec3| (a - b).length() < 1e-9;
    let at = |i: f64, j: f64, k: f64| v.index_to_patient.transform_point3(DVec3::new(i, j, k));
    assert!(near(at(1.0, 0.0, 0.0), DVec3::new(-119.89378221735089, 33.6, 1000.0)), "{}", at(1.0, 0.0, 0.0));
    assert!(near(at(0.0, 1.0, 0.0), DVec3::new(-120.9, 33.942820323027554, 1000.0)), "{}", at(0.0, 1.0, 0.0));
    // Written back, the header keeps ITK's geometry and orientation code.
    let back = t.path("back.mhd");
    save_metaimage(&v, &back, false).unwrap();
    let text = std::fs::read_to_string(&back).unwrap();
    assert!(text.contains("AnatomicalOrientation = RAI\n") && text.contains("Offset = -120.5 33.25 1000\n"), "{text}");
    assert_same(&v, &load(&back).unwrap());
}
