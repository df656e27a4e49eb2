//! The same-image test: every scene in `tools/scenes/` rendered small by the
//! `loupe render` binary must match, pixel for pixel, the image committed for
//! it in `tools/tests/golden/`. A refactoring that changes what any scene
//! shows fails here.
//!
//! The images were made on lavapipe; its name and version are in
//! `tools/tests/golden/DEVICE`. On that device the match must be exact; on any
//! other (another Mesa, LLVM or vector width, or a real GPU, whose rounding
//! differs) the test says so and allows one 8-bit level per channel, on a
//! thousandth of the pixels at most.
//!
//! Regenerate the images only on purpose, when a change is meant to alter a
//! picture: `LOUPE_BLESS=1 cargo test -p loupe-tools --test golden`.

use std::path::{Path, PathBuf};
use std::process::Command;

const SIZE: u32 = 64;

/// Scenes rendered a second time after a stroke file (scene, strokes), so the
/// brush and the edited selection's passes are covered too.
const EDITED: &[(&str, &str)] = &[("phantom-edit", "phantom-edit"), ("phantom-dissertation-edit", "typical")];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Decodes an 8-bit RGB PNG into (width, height, bytes).
fn read_rgb(path: &Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut dec = png::Decoder::new(std::io::BufReader::new(file)).read_info().unwrap();
    let mut buf = vec![0; dec.output_buffer_size()];
    let info = dec.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}: expected RGB", path.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Renders `scene` at SIZE×SIZE into `out`, after `strokes` if given, and
/// returns the device line the binary printed ("device: ...").
fn render(scene: &Path, strokes: Option<&Path>, out: &Path) -> String {
    let size = SIZE.to_string();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_loupe"));
    cmd.args(["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .args(["--width", &size, "--height", &size, "--frames", "1"]);
    if let Some(s) = strokes {
        cmd.args(["--strokes", s.to_str().unwrap()]);
    }
    let o = cmd.env("LOUPE_VALIDATION", "1").output().expect("running the loupe binary");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "loupe render {} failed:\n{stdout}{stderr}", scene.display());
    assert!(!stderr.contains("Validation"), "{}: validation messages:\n{stderr}", scene.display());
    stdout.lines().find_map(|l| l.strip_prefix("device: ")).map(str::trim).unwrap_or("unknown").to_string()
}

#[test]
fn every_scene_renders_as_committed() {
    let bless = std::env::var_os("LOUPE_BLESS").is_some();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(root().join("tools/scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(!scenes.is_empty());
    let out_dir = std::env::temp_dir().join(format!("loupe-golden-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).unwrap();
    let device_file = golden_dir().join("DEVICE");
    let mut failures = Vec::new();
    let mut device = String::new();
    let mut cases: Vec<(String, PathBuf, Option<PathBuf>)> =
        scenes.iter().map(|s| (s.file_stem().unwrap().to_str().unwrap().to_string(), s.clone(), None)).collect();
    for (scene, strokes) in EDITED {
        let path = root().join(format!("tools/scenes/{scene}.toml"));
        cases.push((format!("{scene}+{strokes}"), path, Some(root().join(format!("tools/strokes/{strokes}.toml")))));
    }
    for (stem, scene, strokes) in &cases {
        let out = out_dir.join(format!("{stem}.png"));
        device = render(scene, strokes.as_deref(), &out);
        let golden = golden_dir().join(format!("{stem}.png"));
        if bless {
            std::fs::create_dir_all(golden_dir()).unwrap();
            std::fs::copy(&out, &golden).unwrap();
            continue;
        }
        let expected_device = std::fs::read_to_string(&device_file).unwrap_or_default();
        let exact = expected_device.trim() == device;
        let (w, h, got) = read_rgb(&out);
        let (gw, gh, want) = read_rgb(&golden);
        assert_eq!((w, h), (gw, gh), "{stem}: image size");
        let mut differing = 0usize;
        let mut worst = 0u8;
        for (a, b) in got.chunks_exact(3).zip(want.chunks_exact(3)) {
            let d = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
            worst = worst.max(d);
            differing += usize::from(d > 0);
        }
        let pixels = (w * h) as usize;
        let ok = if exact { differing == 0 } else { worst <= 1 && differing * 1000 <= pixels };
        println!("{stem}: {differing} of {pixels} pixels differ, by {worst} levels at most");
        if !ok {
            failures.push(format!("{stem}: {differing} pixels differ (worst {worst} levels); see {}", out.display()));
        }
    }
    if bless {
        std::fs::write(&device_file, format!("{device}\n")).unwrap();
        return;
    }
    let expected_device = std::fs::read_to_string(&device_file).unwrap_or_default();
    if expected_device.trim() != device {
        println!(
            "note: images made on {:?}, this device is {device:?}: compared within one level",
            expected_device.trim()
        );
    }
    assert!(failures.is_empty(), "scenes render differently from their committed images:\n{}", failures.join("\n"));
    let _ = std::fs::remove_dir_all(&out_dir);
}
