//! Valid files of every format, generated in code: the seeds the mutations
//! start from. Small volumes (a few hundred voxels) of several types and
//! geometries, through Loupe's own writers where it has one, and built by
//! hand where it has none (NIfTI, `.inv3`), so every path of a loader
//! (attached and detached headers, raw and compressed data, slice lists)
//! has a seed.

use std::io::Write;
use std::path::Path;

use glam::{DMat4, DVec4};

use super::Sample;
use crate::volume::{self, Volume, Voxels};

/// Volumes of each voxel type, with an oblique affine and a rescale.
fn volumes() -> Vec<Volume> {
    let (s, c) = 25f64.to_radians().sin_cos();
    let m = DMat4::from_cols(
        DVec4::new(c * 0.8, s * 0.8, 0.0, 0.0),
        DVec4::new(-s * 0.9, c * 0.9, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 2.0, 0.0),
        DVec4::new(-50.0, 20.0, 10.0, 1.0),
    );
    let dims = [6, 5, 4];
    let n = 120;
    let with = |voxels| Volume { dims, voxels, index_to_patient: m, slope: 1.0, intercept: 0.0, source: String::new() };
    let mut out = vec![
        with(Voxels::U8((0..n).map(|i| (i * 7 % 256) as u8).collect())),
        with(Voxels::I16((0..n).map(|i| (i as i16) * 31 - 1000).collect())),
        with(Voxels::U16((0..n).map(|i| (i * 509 % 65536) as u16).collect())),
        with(Voxels::F32((0..n).map(|i| (i as f32 * 0.3).sin() * 100.0).collect())),
    ];
    out[1].slope = 0.5;
    out[1].intercept = -1024.0;
    out
}

/// The files a writer left in `dir`, the header (`main`) first.
fn collect(dir: &Path, main: &str) -> Sample {
    let mut files = vec![(main.to_string(), std::fs::read(dir.join(main)).expect("corpus file written"))];
    let mut others: Vec<_> = std::fs::read_dir(dir)
        .expect("corpus folder")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != main && !n.starts_with('.'))
        .collect();
    others.sort();
    for n in others {
        let bytes = std::fs::read(dir.join(&n)).expect("corpus file written");
        files.push((n, bytes));
    }
    Sample { files }
}

/// Runs a writer in a fresh folder under `scratch` and keeps what it wrote.
pub(super) fn written(scratch: &Path, main: &str, write: impl FnOnce(&Path)) -> Sample {
    let dir = scratch.join(format!("corpus-{main}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("corpus folder");
    write(&dir.join(main));
    let s = collect(&dir, main);
    let _ = std::fs::remove_dir_all(&dir);
    s
}

pub fn raw_json(scratch: &Path) -> Vec<Sample> {
    volumes()
        .iter()
        .map(|v| written(scratch, "v.json", |p| volume::save_raw_json(v, p).expect("raw+json writes")))
        .collect()
}

pub fn nrrd(scratch: &Path) -> Vec<Sample> {
    let mut out = Vec::new();
    for v in volumes() {
        for enc in [volume::NrrdEncoding::Raw, volume::NrrdEncoding::Gzip] {
            out.push(written(scratch, "v.nrrd", |p| volume::save_nrrd(&v, p, enc).expect("nrrd writes")));
        }
    }
    // A detached header, big-endian, RAS, with a byte skip.
    let header = "NRRD0005\ntype: short\ndimension: 3\nsizes: 4 3 2\nspace: right-anterior-superior\n\
                  space directions: (1,0,0) (0,1.5,0) (0,0,2)\nspace origin: (1,2,3)\nendian: big\nencoding: raw\n\
                  byte skip: 2\ndata file: v.raw\n";
    let mut data = vec![9u8, 9];
    data.extend((0..24i16).flat_map(|i| (i * 100 - 900).to_be_bytes()));
    out.push(Sample { files: vec![("v.nhdr".into(), header.as_bytes().to_vec()), ("v.raw".into(), data)] });
    out
}

pub fn metaimage(scratch: &Path) -> Vec<Sample> {
    let mut out = Vec::new();
    for v in volumes() {
        for (name, compress) in [("v.mha", false), ("v.mha", true), ("v.mhd", false), ("v.mhd", true)] {
            out.push(written(scratch, name, |p| volume::save_metaimage(&v, p, compress).expect("metaimage writes")));
        }
    }
    // A slice list, big-endian, with a header size on each file and an orientation code.
    let header = "ObjectType = Image\nNDims = 3\nDimSize = 3 2 2\nElementType = MET_USHORT\n\
                  BinaryDataByteOrderMSB = True\nElementSpacing = 0.5 0.5 3\nPosition = 1 2 3\n\
                  AnatomicalOrientation = LPS\nHeaderSize = 1\nElementDataFile = LIST\ns0.raw\ns1.raw\n";
    let slice =
        |k: u16| -> Vec<u8> { std::iter::once(0).chain((0..6u16).flat_map(|i| (i + 6 * k).to_be_bytes())).collect() };
    out.push(Sample {
        files: vec![
            ("v.mhd".into(), header.as_bytes().to_vec()),
            ("s0.raw".into(), slice(0)),
            ("s1.raw".into(), slice(1)),
        ],
    });
    out
}

/// A NIfTI-1 header (`n+1`) for a u8 or i16 volume, with an sform or a qform.
fn nifti(dims: [i16; 3], i16_data: bool, sform: bool, big: bool) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
    let i2 = |x: i16| if big { x.to_be_bytes() } else { x.to_le_bytes() };
    let f4 = |x: f32| if big { x.to_be_bytes() } else { x.to_le_bytes() };
    put(&mut h, 0, &if big { 348i32.to_be_bytes() } else { 348i32.to_le_bytes() });
    for (i, d) in [3, dims[0], dims[1], dims[2], 1, 1, 1, 1].into_iter().enumerate() {
        put(&mut h, 40 + 2 * i, &i2(d));
    }
    put(&mut h, 70, &i2(if i16_data { 4 } else { 2 }));
    put(&mut h, 72, &i2(if i16_data { 16 } else { 8 }));
    for (i, p) in [-1.0, 0.9, 0.8, 2.5, 1.0].into_iter().enumerate() {
        put(&mut h, 76 + 4 * i, &f4(p));
    }
    put(&mut h, 108, &f4(352.0));
    put(&mut h, 112, &f4(if i16_data { 1.0 } else { 0.0 }));
    put(&mut h, 116, &f4(if i16_data { -1024.0 } else { 0.0 }));
    h[123] = 2;
    if sform {
        put(&mut h, 254, &i2(1));
        for (i, x) in [0.9f32, 0.1, 0.0, -40.0, -0.1, 0.8, 0.0, 30.0, 0.0, 0.0, 2.5, 5.0].into_iter().enumerate() {
            put(&mut h, 280 + 4 * i, &f4(x));
        }
    } else {
        put(&mut h, 252, &i2(1));
        for (i, x) in [0.0f32, 0.0, 0.3826834, 10.0, -20.0, 30.0].into_iter().enumerate() {
            put(&mut h, 256 + 4 * i, &f4(x));
        }
    }
    put(&mut h, 344, b"n+1\0");
    let n = dims.iter().map(|&d| d as usize).product::<usize>();
    for i in 0..n {
        if i16_data {
            h.extend_from_slice(&i2(i as i16 * 17 - 500));
        } else {
            h.push((i * 3) as u8);
        }
    }
    h
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).and_then(|_| e.flush()).expect("gzip in memory");
    e.finish().expect("gzip in memory")
}

pub fn nifti_samples(_scratch: &Path) -> Vec<Sample> {
    let mut out = Vec::new();
    for (i16_data, sform, big) in [(false, true, false), (true, false, true), (true, true, false)] {
        let bytes = nifti([5, 4, 3], i16_data, sform, big);
        out.push(Sample { files: vec![("v.nii".into(), bytes.clone())] });
        out.push(Sample { files: vec![("v.nii.gz".into(), gzip(&bytes))] });
    }
    out
}

/// An InVesalius project: main.plist and the matrix, in either order.
pub fn inv3(_scratch: &Path) -> Vec<Sample> {
    let plist = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<plist version=\"1.0\">\n<dict>\n\
                 <key>matrix</key><dict><key>dtype</key><string>int16</string>\
                 <key>filename</key><string>matrix.dat</string>\
                 <key>shape</key><array><integer>3</integer><integer>4</integer><integer>5</integer></array></dict>\n\
                 <key>spacing</key><array><real>0.5</real><real>0.5</real><real>1.25</real></array>\n\
                 </dict>\n</plist>\n";
    let matrix: Vec<u8> = (0..60i16).flat_map(|i| (i * 50 - 1000).to_le_bytes()).collect();
    let archive = |members: &[(&str, &[u8])]| {
        let mut b = tar::Builder::new(Vec::new());
        for (name, data) in members {
            let mut h = tar::Header::new_gnu();
            h.set_size(data.len() as u64);
            h.set_mode(0o644);
            h.set_cksum();
            b.append_data(&mut h, format!("tmpfuzz/{name}"), *data).expect("tar in memory");
        }
        gzip(&b.into_inner().expect("tar in memory"))
    };
    vec![
        Sample {
            files: vec![("v.inv3".into(), archive(&[("main.plist", plist.as_bytes()), ("matrix.dat", &matrix)]))],
        },
        Sample {
            files: vec![("v.inv3".into(), archive(&[("matrix.dat", &matrix), ("main.plist", plist.as_bytes())]))],
        },
    ]
}

/// Scene files with every table, and the `.vp` and colour map they name.
pub fn scene(_scratch: &Path) -> Vec<Sample> {
    let vp = "1\n1\n0.42\n0.44\n0.46\n38.5\n8 -17 0 13 0 103 1 235 1\n4 -17 1 235 1\n8 -17 1 0 0 235 0 0 1\n";
    let map = r#"[{"Name": "Blue", "ColorSpace": "RGB", "RGBPoints": [0, 0, 0, 1, 1, 0, 0.5, 1]}]"#;
    let scenes = [
        "[image]\nwidth = 64\nheight = 48\n[dataset]\nphantom = { dims = [16, 16, 16], spacing = [1, 1, 2] }\n\
         [transfer]\npreset = \"CT-Bone\"\nshift = 5\n[camera]\nview = \"anterior\"\ndistance = 300\n\
         [quality]\nstep = 0.5\nert = 0.95\nshading = { ambient = 0.2, diffuse = 0.7 }\nproxy = \"box\"\n",
        "[dataset]\npath = \"head.nrrd\"\nname = \"ct\"\n[[datasets]]\nname = \"mr\"\npath = \"mr.nii.gz\"\n\
         registration = [[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n\
         [transfer]\nslicer_vp = \"t.vp\"\n[[region]]\nname = \"lens\"\ndataset = \"mr\"\n\
         transfer = { color_map = \"m.json\", color_map_range = [0, 200], opacity = [[0, 0], [100, 0.5]] }\n\
         lens = { shape = \"sphere\", radius = 20, center = [0, 0, 0] }\n\
         [[selection]]\nname = \"cut\"\nmode = \"erase\"\nvertices = 5000\n",
    ];
    scenes
        .iter()
        .map(|s| Sample {
            files: vec![
                ("s.toml".into(), s.as_bytes().to_vec()),
                ("t.vp".into(), vp.as_bytes().to_vec()),
                ("m.json".into(), map.as_bytes().to_vec()),
            ],
        })
        .collect()
}

pub fn strokes(_scratch: &Path) -> Vec<Sample> {
    let text = "[[stroke]]\nmode = \"erase\"\nselection = 1\ninside_test = \"depth\"\n\
                lens = { shape = \"sphere\", radius = 25 }\n\
                poses = [\n  { t = 0.0, center = [-30, -85, 25] },\n  { t = 0.2, center = [-15, -85, 30] },\n]\n\n\
                [[stroke]]\nmode = \"select\"\nselection = 0\nlens = { shape = \"box\", size = [10, 20, 30] }\n\
                poses = [{ t = 0.0, center = [-20, -85, -30] }]\n";
    vec![Sample { files: vec![("s.toml".into(), text.as_bytes().to_vec())] }]
}
