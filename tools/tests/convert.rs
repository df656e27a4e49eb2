//! `loupe convert` and `--allow-outside-data`, end to end: the binary
//! converts between every format it writes with the geometry kept, and
//! refuses a header whose data file lies outside its folder unless the flag
//! is given. No GPU.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::{DMat4, DVec4};
use loupe_engine::volume::{self, Volume, Voxels};

fn loupe(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_loupe")).args(args).output().expect("running the loupe binary");
    println!(
        "$ loupe {}\n{}{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-convert-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn convert_keeps_voxels_and_geometry_through_every_written_format() {
    let d = tmp("chain");
    let (sn, cs) = 20f64.to_radians().sin_cos();
    let m = DMat4::from_cols(
        DVec4::new(cs * 0.6, sn * 0.6, 0.0, 0.0),
        DVec4::new(-sn * 0.9, cs * 0.9, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 2.5, 0.0),
        DVec4::new(-100.25, 40.5, -12.0, 1.0),
    );
    let voxels = Voxels::I16((0..7 * 5 * 3).map(|i| (i * 41 - 1500) as i16).collect());
    let v = Volume { dims: [7, 5, 3], voxels, index_to_patient: m, slope: 1.0, intercept: 0.0, source: String::new() };
    let start = d.join("start.nrrd");
    volume::save(&v, &start, false).unwrap();
    let chain = ["a.mha", "b.mhd", "c.nrrd", "d.json", "e.mha"];
    let mut from = start;
    for (i, name) in chain.iter().enumerate() {
        let to = d.join(name);
        let compress = i % 2 == 1 && !name.ends_with(".json");
        let mut args = vec!["convert", s(&from), s(&to)];
        if compress {
            args.push("--compress");
        }
        let out = loupe(&args);
        assert!(out.status.success(), "convert to {name} failed");
        let back = volume::load(&to).unwrap();
        assert_eq!(back.voxels, v.voxels, "{name}");
        let (a, b) = (v.index_to_patient.to_cols_array(), back.index_to_patient.to_cols_array());
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9), "{name}: {a:?} vs {b:?}");
        from = to;
    }
    let out = loupe(&["convert", s(&from), s(&d.join("x.png"))]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("a name ending in .mha, .mhd, .nrrd or .json"));
}

#[test]
fn data_files_outside_the_header_folder_need_the_flag() {
    let d = tmp("outside");
    std::fs::create_dir_all(d.join("inner")).unwrap();
    std::fs::write(d.join("x.raw"), [5u8; 8]).unwrap();
    let mhd = d.join("inner/up.mhd");
    std::fs::write(
        &mhd,
        "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = ../x.raw\n",
    )
    .unwrap();
    let out = loupe(&["info", s(&mhd)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("up.mhd") && err.contains("`ElementDataFile`") && err.contains("--allow-outside-data"));
    let out = loupe(&["info", s(&mhd), "--allow-outside-data"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("2 x 2 x 2"));
    let copy = d.join("copy.mha");
    assert!(!loupe(&["convert", s(&mhd), s(&copy)]).status.success());
    assert!(loupe(&["convert", s(&mhd), s(&copy), "--allow-outside-data"]).status.success());
    assert_eq!(volume::load(&copy).unwrap().voxels, Voxels::U8(vec![5; 8]));
}
