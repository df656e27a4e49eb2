//! `loupe kiosk --bench-report` under Xvfb with lavapipe: the report's
//! phases (settle until the view is at full quality, move, rest until it
//! is back at full quality) and its per-frame records are there and agree
//! with each other. Speed is not asserted: only what the report says
//! about the frames it recorded.

use std::path::Path;
use std::process::Command;

mod support;
use support::{repo, Xvfb};

fn bench(x: &Xvfb, dir: &Path, extra: &[&str]) -> serde_json::Value {
    let report = dir.join("bench.json");
    let out = Command::new(env!("CARGO_BIN_EXE_loupe"))
        .env("DISPLAY", &x.display)
        .env("LOUPE_VALIDATION", "1")
        .arg("kiosk")
        .arg(repo().join("tools/scenes/phantom-lens.toml"))
        .args(["--size", "96x72", "--bench-adaptive-only", "--bench-moving-frames", "6", "--frames", "400"])
        .arg("--log")
        .arg(dir.join("kiosk.log"))
        .arg("--state")
        .arg(dir.join("kiosk.state"))
        .arg("--bench-report")
        .arg(&report)
        .args(extra)
        .output()
        .expect("the loupe binary");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "kiosk {extra:?}: {stderr}");
    assert!(!stderr.contains("validation:"), "validation messages: {stderr}");
    serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap()
}

fn check(v: &serde_json::Value, what: &str) {
    assert_eq!(v["schema"], "loupe-kiosk-bench/2", "{what}");
    // Settled: the motion met a picture at full quality.
    assert_eq!(v["settle"]["complete_when_motion_began"], true, "{what}: {}", v["settle"]);
    let frames = v["frames"].as_array().expect("frames");
    let settle = v["settle"]["frames"].as_u64().unwrap() as usize;
    assert!(settle >= 1 && frames[settle - 1]["complete"] == true, "{what}: the last settling frame is complete");
    assert!(frames[..settle].iter().all(|f| f["phase"] == "settle"), "{what}");
    assert_eq!(v["moving_frames"], 6, "{what}");
    let moving: Vec<&serde_json::Value> = frames.iter().filter(|f| f["phase"] == "moving").collect();
    assert_eq!(moving.len(), 6, "{what}");
    // Back at full quality after the rest, and the last frame says so.
    let rest = &v["rest"];
    let back = rest["back_to_full_quality_ms"].as_f64().expect("back to full quality");
    assert!(back >= 0.0, "{what}: {rest}");
    let last = frames.last().unwrap();
    assert!(last["phase"] == "rest" && last["complete"] == true && last["hud_full"] == true, "{what}: {last}");
    assert_eq!(rest["frames"].as_u64().unwrap() as usize, frames.len() - settle - 6, "{what}");
    // The summary counts what the frames say.
    let changing: Vec<&&serde_json::Value> =
        moving.iter().filter(|f| f["change_px"].as_u64().unwrap() > 0 && f["ms"].as_f64().unwrap() > 0.0).collect();
    let outside = &v["adaptive_changing_outside_at_full_quality"];
    assert_eq!(outside["of"].as_u64().unwrap() as usize, changing.len(), "{what}: {outside}");
    let full = changing.iter().filter(|f| f["outside_full"] == true).count();
    assert_eq!(outside["frames"].as_u64().unwrap() as usize, full, "{what}");
    for f in frames {
        let coarse = f["coarse_outside_px"].as_u64().unwrap();
        assert_eq!(f["outside_full"] == true, coarse == 0, "{what}: {f}");
        assert!(f["change_px"].as_u64().unwrap() >= f["raycast_px"].as_u64().unwrap() || f["whole"] == true, "{f}");
        if f["complete"] == true {
            assert_eq!(coarse, 0, "{what}: a complete view has nothing coarse: {f}");
        }
        for key in ["ms", "cpu_ms", "gpu_call_ms"] {
            assert!(f[key].as_f64().is_some_and(|x| x >= 0.0), "{what}: {key} in {f}");
        }
    }
    // Frames whose fence signalled carry their passes, summed.
    let timed: Vec<&serde_json::Value> = frames.iter().filter(|f| f["passes"].is_object()).collect();
    assert!(timed.len() + 2 >= frames.len(), "{what}: all but the last frames in flight are timed");
    for f in timed {
        let sum: f64 = f["passes"].as_object().unwrap().values().map(|p| p.as_f64().unwrap()).sum();
        assert!((sum - f["gpu_ms"].as_f64().unwrap()).abs() < 1e-6, "{what}: {f}");
    }
    let used: u64 = v["levels"].as_array().unwrap().iter().map(|l| l["frames"].as_u64().unwrap()).sum();
    assert_eq!(used as usize, changing.len(), "{what}: a level per changing frame");
}

#[test]
fn the_bench_report_settles_moves_rests_and_records_every_frame() {
    let dir = std::env::temp_dir().join(format!("loupe-kiosk-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let x = Xvfb::start(96, 72);
    // The scripted lens: only its footprint changes, and it moves every frame.
    let lens = bench(&x, &dir, &["--input", "mouse"]);
    check(&lens, "scripted lens");
    assert_eq!(lens["script"], "lens");
    let moving = lens["frames"].as_array().unwrap().iter().filter(|f| f["phase"] == "moving");
    assert!(moving.clone().all(|f| f["whole"] == false), "a lens move is never the whole view");
    // The scripted turn: every moving frame is the whole view.
    let turn = bench(&x, &dir, &["--input", "mouse", "--bench-rotate"]);
    check(&turn, "scripted turn");
    assert_eq!(turn["script"], "rotate");
    let moving = turn["frames"].as_array().unwrap().iter().filter(|f| f["phase"] == "moving");
    assert!(moving.skip(1).all(|f| f["whole"] == true), "a turn redraws the whole view");
    let _ = std::fs::remove_dir_all(&dir);
}
