//! End-to-end tests of `loupe bench`, `loupe compare`, `loupe history` and
//! `loupe sweep` (and, without a GPU, of `loupe convert` and
//! `--allow-outside-data`):
//! the binary is run on tiny scenes (a 32³ phantom, 32×32 pixels, a few
//! frames) with the validation layer on, and its files are checked against
//! the schema documented in README.md (Benchmark results). Results and structure
//! only; no timing is asserted.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::{json, Value};

fn loupe(args: &[&str]) -> Output {
    loupe_in(Path::new("."), args)
}

/// `loupe` run in the folder `dir`.
fn loupe_in(dir: &Path, args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_loupe"))
        .args(args)
        .current_dir(dir)
        .env("LOUPE_VALIDATION", "1")
        .output()
        .expect("running the loupe binary");
    println!(
        "$ loupe {}\n{}{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// numpy's default (linear) percentile, written independently of the tool.
fn percentile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let r = p / 100.0 * (v.len() - 1) as f64;
    let lo = r.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (v[hi] - v[lo]) * (r - lo as f64)
}

fn summary(v: &[f64]) -> Value {
    json!({
        "n": v.len(),
        "median": percentile(v, 50.0),
        "p5": percentile(v, 5.0),
        "p95": percentile(v, 95.0),
        "min": v.iter().copied().fold(f64::INFINITY, f64::min),
        "max": v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        "mean": v.iter().sum::<f64>() / v.len() as f64,
    })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// The documented keys, with their JSON types, at each level of the file.
fn check_schema(v: &Value) {
    let has = |obj: &Value, keys: &[(&str, &str)], at: &str| {
        for (k, ty) in keys {
            let x = obj.get(*k).unwrap_or_else(|| panic!("{at}: missing {k}"));
            let ok = match *ty {
                "string" => x.is_string(),
                "number" => x.is_number(),
                "bool" => x.is_boolean(),
                "array" => x.is_array(),
                "object" => x.is_object(),
                "string?" => x.is_string() || x.is_null(),
                "number?" => x.is_number() || x.is_null(),
                "array?" => x.is_array() || x.is_null(),
                _ => unreachable!("type {ty}"),
            };
            assert!(ok, "{at}.{k}: expected {ty}, found {x}");
        }
    };
    assert_eq!(v["schema"], "loupe-bench/1");
    has(
        v,
        &[
            ("schema", "string"),
            ("created_unix_s", "number"),
            ("loupe_version", "string"),
            ("git_commit", "string"),
            ("device", "object"),
            ("host", "object"),
            ("settings", "object"),
            ("groups", "array"),
            ("skipped", "array"),
            ("validation_messages", "array"),
        ],
        "file",
    );
    has(
        &v["device"],
        &[
            ("name", "string"),
            ("driver_name", "string"),
            ("driver_info", "string"),
            ("driver_version", "number"),
            ("api_version", "string"),
            ("vendor_id", "number"),
            ("device_id", "number"),
            ("is_cpu", "bool"),
            ("timestamp_period_ns", "number"),
            ("timestamps", "bool"),
        ],
        "device",
    );
    assert!(v["device"]["api_version"].as_str().unwrap().split('.').count() == 3);
    let commit = v["git_commit"].as_str().unwrap();
    assert!(commit == "unknown" || (commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit())), "{commit}");
    has(&v["host"], &[("os", "string"), ("arch", "string"), ("cpus", "number")], "host");
    has(
        &v["settings"],
        &[
            ("frames", "number?"),
            ("warmup", "number"),
            ("time_budget_s", "number?"),
            ("size", "array?"),
            ("builtin", "string?"),
            ("scenarios", "array"),
            ("datasets", "array"),
            ("order", "string"),
            ("overrides", "object"),
        ],
        "settings",
    );
    assert_eq!(v["settings"]["order"], "alternating");
    for (g, group) in v["groups"].as_array().unwrap().iter().enumerate() {
        let at = format!("groups[{g}]");
        has(
            group,
            &[
                ("dataset", "string"),
                ("members", "array"),
                ("rounds", "number"),
                ("results", "array"),
                ("ratios", "object"),
                ("efficiency", "object"),
            ],
            &at,
        );
        // Present on --scene groups only: the file's path and its bytes' hash.
        if let Some(f) = group.get("scene_file") {
            has(f, &[("path", "string"), ("hash", "string")], &format!("{at}.scene_file"));
            assert_eq!(group["dataset"], f["path"], "{at}: a scene file's group is named by its path");
            assert!(v["settings"]["scene_files"].is_array(), "{at}: settings.scene_files missing");
        }
        let rounds = group["rounds"].as_u64().unwrap() as usize;
        for (r, res) in group["results"].as_array().unwrap().iter().enumerate() {
            let at = format!("{at}.results[{r}]");
            has(
                res,
                &[
                    ("scenario", "string"),
                    ("base", "string?"),
                    ("scene", "object"),
                    ("scene_hash", "string"),
                    ("params", "object"),
                    ("setup_ms", "number"),
                    ("passes", "array"),
                    ("frames", "array"),
                    ("metrics", "object"),
                    ("nonfinite_pixels", "number"),
                ],
                &at,
            );
            assert!(res["scene_hash"].as_str().unwrap().starts_with("fnv1a64:"));
            let sc = &res["scene"];
            has(
                sc,
                &[
                    ("source", "string"),
                    ("width", "number"),
                    ("height", "number"),
                    ("volume", "object"),
                    ("transfer", "object"),
                    ("camera", "object"),
                    ("quality", "object"),
                    ("proxy", "object"),
                ],
                &format!("{at}.scene"),
            );
            has(
                &sc["volume"],
                &[
                    ("source", "string"),
                    ("dims", "array"),
                    ("spacing_mm", "array"),
                    ("index_to_patient", "array"),
                    ("voxel_type", "string"),
                    ("slope", "number"),
                    ("intercept", "number"),
                    ("voxel_hash", "string"),
                ],
                &format!("{at}.scene.volume"),
            );
            has(&sc["transfer"], &[("color", "array"), ("opacity", "array")], "transfer");
            has(
                &sc["camera"],
                &[("eye", "array"), ("target", "array"), ("up", "array"), ("projection", "object"), ("near", "number")],
                "camera",
            );
            has(
                &sc["quality"],
                &[
                    ("step_voxels", "number"),
                    ("ert_threshold", "number"),
                    ("jitter", "bool"),
                    ("shading", "array?"),
                    ("mode", "string"),
                    ("opacity_unit_mm", "number"),
                ],
                "quality",
            );
            has(
                &sc["proxy"],
                &[("kind", "string"), ("vertex_target", "number?"), ("vertices", "number"), ("triangles", "number")],
                "proxy",
            );
            let passes: Vec<&str> = res["passes"].as_array().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
            let frames = res["frames"].as_array().unwrap();
            assert_eq!(frames.len(), rounds, "{at}: one frame per round");
            for (i, f) in frames.iter().enumerate() {
                has(
                    f,
                    &[
                        ("index", "number"),
                        ("start_ms", "number"),
                        ("cpu_ms", "number"),
                        ("gpu_ms", "object"),
                        ("nonfinite", "number"),
                        ("slot", "number"),
                    ],
                    &at,
                );
                assert_eq!(f["index"], i);
                // In every frame of a scenario with a brush, in none of the others'.
                match f.get("brush_ran") {
                    Some(b) => assert!(b.is_boolean(), "{at}.frames[{i}].brush_ran: expected bool, found {b}"),
                    None => assert!(!passes.contains(&"edit"), "{at}.frames[{i}]: missing brush_ran"),
                }
                assert_eq!(f.get("brush_ran").is_some(), frames[0].get("brush_ran").is_some(), "{at}.frames[{i}]");
                // Timed round i runs the members as listed when i is even, reversed when odd.
                let members = group["results"].as_array().unwrap().len();
                let slot = if i % 2 == 0 { r } else { members - 1 - r };
                assert_eq!(f["slot"], slot, "{at}.frames[{i}].slot");
                for p in &passes {
                    assert!(f["gpu_ms"][p].as_f64().unwrap() >= 0.0, "{at}.frames[{i}].gpu_ms.{p}");
                }
            }
            // Every metric's summary is that of its frames.
            let series = |m: &str| -> Vec<f64> {
                frames
                    .iter()
                    .map(|f| match m {
                        "gpu_frame" => passes.iter().map(|p| f["gpu_ms"][p].as_f64().unwrap()).sum(),
                        "cpu_frame" => f["cpu_ms"].as_f64().unwrap(),
                        p => f["gpu_ms"][p].as_f64().unwrap(),
                    })
                    .collect()
            };
            let mut metrics: Vec<&str> = passes.clone();
            metrics.extend(["gpu_frame", "cpu_frame"]);
            for m in metrics {
                let want = summary(&series(m));
                let got = &res["metrics"][m];
                for k in ["median", "p5", "p95", "min", "max", "mean"] {
                    assert!(
                        close(got[k].as_f64().unwrap(), want[k].as_f64().unwrap()),
                        "{at}.metrics.{m}.{k}: {got} vs {want}"
                    );
                }
                assert_eq!(got["n"], want["n"]);
            }
        }
        for (name, per) in group["ratios"].as_object().unwrap() {
            let (variant, base) = name.split_once('/').expect("variant/base");
            let members: Vec<&str> = group["members"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
            assert!(members.contains(&variant) && members.contains(&base), "{name}");
            for (m, r) in per.as_object().unwrap() {
                let pairs: Vec<f64> = r["per_pair"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                assert_eq!(pairs.len(), rounds, "{name}.{m}");
                assert!(close(r["median"].as_f64().unwrap(), percentile(&pairs, 50.0)), "{name}.{m}");
                let ci = r["ci95"].as_array().unwrap();
                let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
                assert!(lo <= r["median"].as_f64().unwrap() && r["median"].as_f64().unwrap() <= hi, "{name}.{m}: {r}");
            }
        }
        // The efficiency is the roofline's raycast ratio to its base's.
        for (base, e) in group["efficiency"].as_object().unwrap() {
            assert_eq!(e, &group["ratios"][format!("roofline/{base}")]["raycast"], "{at}.efficiency.{base}");
        }
    }
}

fn tiny_bench(dir: &Path, name: &str, dims: &str, extra: &[&str]) -> (Output, PathBuf) {
    let json = dir.join(format!("{name}.json"));
    let mut args = vec!["bench", "--phantom-dims", dims, "--size", "32x32", "--frames", "3", "--warmup", "1"];
    args.extend_from_slice(extra);
    args.extend(["--json", s(&json)]);
    (loupe(&args), json)
}

#[test]
fn bench_writes_a_result_that_follows_the_schema_and_a_trace() {
    let dir = tmp("bench");
    let trace = dir.join("trace.json");
    let (out, json) = tiny_bench(
        &dir,
        "a",
        "32x32x32",
        &["--scenario", "plain-box", "--hull-vertices", "2000", "--trace", s(&trace)],
    );
    assert!(out.status.success());
    let v = read_json(&json);
    check_schema(&v);
    assert_eq!(v["validation_messages"], json!([]));
    let g = &v["groups"][0];
    // The variant alone brought its base, and they ran interleaved.
    assert_eq!(g["members"], json!(["plain", "plain-box"]));
    assert_eq!(g["rounds"], 3);
    let (plain, boxed) = (&g["results"][0], &g["results"][1]);
    assert_eq!(plain["passes"], json!(["prepass", "raycast", "readback"]));
    assert_eq!(plain["scene"]["proxy"]["kind"], "hull");
    assert_eq!(boxed["scene"]["proxy"]["kind"], "box");
    assert_eq!(boxed["scene"]["proxy"]["vertices"], 8);
    assert_eq!(boxed["base"], "plain");
    assert_ne!(plain["scene_hash"], boxed["scene_hash"]);
    assert_eq!(plain["scene"]["volume"]["voxel_hash"], boxed["scene"]["volume"]["voxel_hash"]);
    assert_eq!(plain["scene"]["volume"]["dims"], json!([32, 32, 32]));
    for r in [plain, boxed] {
        assert_eq!(r["nonfinite_pixels"], 0);
    }
    let starts = |r: &Value| -> Vec<f64> {
        r["frames"].as_array().unwrap().iter().map(|f| f["start_ms"].as_f64().unwrap()).collect()
    };
    let (a, b) = (starts(plain), starts(boxed));
    assert!(
        a[0] < b[0] && b[0] < b[1] && b[1] < a[1] && a[1] < a[2] && a[2] < b[2],
        "A B, B A, A B order: {a:?} {b:?}"
    );
    assert!(g["ratios"]["plain-box/plain"]["raycast"].is_object());
    let t = read_json(&trace);
    let events = t["traceEvents"].as_array().unwrap();
    assert_eq!(events.iter().filter(|e| e["ph"] == "X" && e["cat"] == "gpu").count(), 2 * 3 * 3);
    assert!(events.iter().all(|e| e["ts"].is_number() && e["pid"].is_number() && e["tid"].is_number()));
    let _ = std::fs::remove_dir_all(&dir);
}

/// edit-N times the brush at work: its pass runs in every timed frame, as
/// in stroke-N (the brush moving); held-N, the brush held as a user holds
/// it, runs it in none.
#[test]
fn the_brush_runs_in_every_frame_of_edit_and_stroke_and_in_none_of_held() {
    let dir = tmp("brush-ran");
    let (out, json) = tiny_bench(
        &dir,
        "e",
        "32x32x32",
        &["--scenario", "edit-8k", "--scenario", "stroke-8k", "--scenario", "held-8k"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = read_json(&json);
    check_schema(&v);
    assert_eq!(v["validation_messages"], json!([]));
    let g = &v["groups"][0];
    assert_eq!(g["members"], json!(["plain-8k", "edit-8k", "stroke-8k", "held-8k"]));
    let ran =
        |r: &Value| -> Vec<Value> { r["frames"].as_array().unwrap().iter().map(|f| f["brush_ran"].clone()).collect() };
    let results = g["results"].as_array().unwrap();
    assert!(results[0]["frames"][0].get("brush_ran").is_none(), "plain-8k has no brush");
    for (r, expected) in results[1..].iter().zip([true, true, false]) {
        assert_eq!(r["passes"][0], "edit", "{}", r["scenario"]);
        assert_eq!(ran(r), vec![json!(expected); 3], "{}", r["scenario"]);
    }
    assert_eq!(results[1]["params"]["brush_pass_every_frame"], true);
    assert!(results[3]["params"].get("brush_pass_every_frame").is_none());
    if v["device"]["timestamps"] == true {
        for (r, busy) in results[1..].iter().zip([true, true, false]) {
            let edit = r["metrics"]["edit"]["min"].as_f64().unwrap();
            assert_eq!(edit > 0.0, busy, "{}: edit pass min {edit} ms", r["scenario"]);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_scenarios_are_named_and_every_listed_one_exists() {
    let out = loupe(&["bench", "--scenario", "rooflines", "--phantom-dims", "8x8x8"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown or not yet available scenario") && err.contains("no scenario of that name"), "{err}");
    assert!(err.contains("available: plain, plain-box, lens") && err.contains("roofline"), "{err}");
    let help = loupe(&["bench", "--help"]);
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(!text.contains("Not yet available") && text.contains("roofline") && text.contains("edit-30k"), "{text}");
}

#[test]
fn roofline_marches_the_raycasts_samples_and_states_the_efficiency() {
    let dir = tmp("roofline");
    let (out, json) = tiny_bench(&dir, "r", "32x32x32", &["--scenario", "roofline"]);
    assert!(out.status.success());
    let v = read_json(&json);
    check_schema(&v);
    assert_eq!(v["validation_messages"], json!([]));
    let g = &v["groups"][0];
    assert_eq!(g["members"], json!(["plain", "roofline", "plain-box"]));
    let r = &g["results"][1];
    assert_eq!(r["base"], "plain");
    // Early termination included, the roofline took exactly the samples
    // the segmented raycast takes for these rays.
    let (raycast, roofline) = (&r["params"]["raycast_samples"], &r["params"]["roofline_samples"]);
    assert!(raycast.as_u64().unwrap() > 1000, "{raycast}");
    assert_eq!(raycast, roofline);
    let e = &g["efficiency"]["plain"];
    assert_eq!(e["per_pair"].as_array().unwrap().len(), 3);
    assert!(e["median"].as_f64().unwrap() > 0.0, "{e}");
    assert_eq!(g["efficiency"].as_object().unwrap().len(), 1, "only plain has its roofline in the run");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("efficiency (roofline / raycast)") && text.contains("Msamples/s"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn builtin_dissertation_runs_every_scenario_with_the_efficiency() {
    let dir = tmp("builtin");
    let json = dir.join("d.json");
    let out = loupe(&[
        "bench",
        "--builtin",
        "dissertation",
        "--dataset",
        "phantom",
        "--phantom-dims",
        "16x16x16",
        "--size",
        "16x16",
        "--frames",
        "2",
        "--warmup",
        "0",
        "--json",
        s(&json),
    ]);
    assert!(out.status.success());
    let v = read_json(&json);
    check_schema(&v);
    assert_eq!(v["skipped"], json!([]), "every dissertation scenario exists");
    // The edit scenarios run in groups of their own, with plain at their
    // proxy's vertex count as the base.
    let members: Vec<Value> =
        v["groups"].as_array().unwrap().iter().flat_map(|g| g["members"].as_array().unwrap().clone()).collect();
    for name in [
        "plain-95k",
        "plain",
        "plain-box",
        "lens",
        "regions-3",
        "regions-8",
        "branching-1",
        "mask-8",
        "edit-95k",
        "brush-small",
        "roofline",
    ] {
        assert!(members.contains(&json!(name)), "{name} not run: {members:?}");
    }
    assert!(v["groups"][0]["efficiency"]["plain"]["median"].is_number());
    assert_eq!(v["settings"]["builtin"], "dissertation");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A valid one-scenario result built on a real file's header and scene,
/// with `raycast` times per frame and summaries recomputed here.
fn synthetic(template: &Value, raycast: &[f64]) -> Value {
    let mut v = template.clone();
    let mut res = template["groups"][0]["results"][0].clone();
    let frames: Vec<Value> = raycast
        .iter()
        .enumerate()
        .map(|(i, &r)| {
            json!({"index": i, "start_ms": i as f64 * 10.0, "cpu_ms": r + 2.0,
            "gpu_ms": {"prepass": 0.5, "raycast": r, "readback": 0.1}, "nonfinite": 0})
        })
        .collect();
    let col = |f: &dyn Fn(f64) -> f64| raycast.iter().map(|&r| f(r)).collect::<Vec<f64>>();
    res["passes"] = json!(["prepass", "raycast", "readback"]);
    res["frames"] = json!(frames);
    res["metrics"] = json!({
        "prepass": summary(&col(&|_| 0.5)),
        "raycast": summary(raycast),
        "readback": summary(&col(&|_| 0.1)),
        "gpu_frame": summary(&col(&|r| 0.5 + r + 0.1)),
        "cpu_frame": summary(&col(&|r| r + 2.0)),
    });
    res["nonfinite_pixels"] = json!(0);
    let scenario = res["scenario"].clone();
    v["groups"] = json!([{"dataset": "phantom", "members": [scenario], "rounds": raycast.len(), "results": [res],
        "ratios": {}, "efficiency": {}}]);
    v
}

/// A tiny scene with two lens regions and one selection.
const TWO_REGIONS_ONE_SELECTION: &str = r#"
[image]
width = 32
height = 32

[dataset]
phantom = { dims = [32, 32, 32], spacing = [4.0, 4.0, 4.0] }

[transfer]
color = [[0.0, 0.0, 0.0, 0.0], [1.0, 0.95, 0.92, 0.85]]
opacity = [[0.0, 0.0], [0.12, 0.0], [0.13, 0.01], [1.0, 0.5]]

[camera]
view = "anterior"
distance = 300

[[selection]]
name = "marked"
mode = "select"
vertices = 2000

[selection.transfer]
color = [[0.0, 0.0, 0.0, 0.0], [1.0, 0.3, 0.8, 0.4]]
opacity = [[0.0, 0.0], [0.12, 0.0], [0.13, 0.05], [1.0, 0.6]]

[[region]]
name = "near"
lens = { shape = "sphere", radius = 20 }

[region.transfer]
color = [[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.5, 0.2]]
opacity = [[0.0, 0.0], [0.12, 0.0], [0.13, 0.1], [1.0, 0.9]]

[[region]]
name = "far"
lens = { shape = "sphere", radius = 15, center = [30, 0, 0] }

[region.transfer]
color = [[0.0, 0.0, 0.0, 0.0], [1.0, 0.2, 0.5, 1.0]]
opacity = [[0.0, 0.0], [0.12, 0.0], [0.13, 0.1], [1.0, 0.9]]
"#;

/// Every timing of a result file times `factor` (its summaries too, so it
/// still validates).
fn slowed(v: &Value, factor: f64) -> Value {
    let mut v = v.clone();
    let scale = |x: &mut Value| *x = json!(x.as_f64().unwrap() * factor);
    for g in v["groups"].as_array_mut().unwrap() {
        for r in g["results"].as_array_mut().unwrap() {
            for f in r["frames"].as_array_mut().unwrap() {
                scale(&mut f["cpu_ms"]);
                f["gpu_ms"].as_object_mut().unwrap().values_mut().for_each(scale);
            }
            for m in r["metrics"].as_object_mut().unwrap().values_mut() {
                for k in ["median", "p5", "p95", "min", "max", "mean"] {
                    scale(&mut m[k]);
                }
            }
        }
    }
    v
}

#[test]
fn bench_scene_derives_every_scenario_and_compare_refuses_another_scene_file() {
    let dir = tmp("scene");
    std::fs::write(dir.join("scene.toml"), TWO_REGIONS_ONE_SELECTION).unwrap();
    std::fs::write(dir.join("other.toml"), TWO_REGIONS_ONE_SELECTION.replace("radius = 15", "radius = 10")).unwrap();
    let bench = |scene: &str, json: &str, extra: &[&str]| {
        let mut args = vec!["bench", "--scene", scene, "--frames", "2", "--warmup", "1", "--json", json];
        args.extend_from_slice(extra);
        let out = loupe_in(&dir, &args);
        assert!(out.status.success());
        read_json(&dir.join(json))
    };
    let a = bench("scene.toml", "a.json", &[]);
    check_schema(&a);
    assert_eq!(a["validation_messages"], json!([]));
    assert_eq!(a["settings"]["scene_files"], json!(["scene.toml"]));
    let mut ran: Vec<&str> = Vec::new();
    for g in a["groups"].as_array().unwrap() {
        assert_eq!(g["dataset"], "scene.toml");
        assert_eq!(g["scene_file"]["path"], "scene.toml");
        assert!(g["scene_file"]["hash"].as_str().unwrap().starts_with("fnv1a64:"), "{}", g["scene_file"]);
        ran.extend(g["members"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()));
    }
    ran.sort_unstable();
    let mut expected = [
        "plain",
        "plain-box",
        "lens",
        "regions-3",
        "branching",
        "mask",
        "plain-2k",
        "edit-2k",
        "stroke-2k",
        "held-2k",
        "roofline",
    ];
    expected.sort_unstable();
    assert_eq!(ran, expected);
    let result = |v: &Value, name: &str| -> Value {
        let all = v["groups"].as_array().unwrap().iter().flat_map(|g| g["results"].as_array().unwrap().clone());
        all.into_iter().find(|r| r["scenario"] == name).unwrap()
    };
    // The scene's own lenses, its regions as written, none of them in plain.
    assert_eq!(result(&a, "lens")["params"]["regions_of_scene"], 2);
    assert_eq!(result(&a, "regions-3")["params"]["regions_of_scene"], 2);
    assert_eq!(result(&a, "plain")["scene"]["volume"]["dims"], json!([32, 32, 32]));
    for name in ["edit-2k", "stroke-2k"] {
        let frames = result(&a, name)["frames"].as_array().unwrap().clone();
        assert!(frames.iter().all(|f| f["brush_ran"] == true), "{name}: {frames:?}");
    }

    let b = bench("scene.toml", "b.json", &[]);
    assert_eq!(b["groups"][0]["scene_file"], a["groups"][0]["scene_file"]);
    let code = |x: &str, y: &str, extra: &[&str]| {
        let mut args = vec!["compare", x, y];
        args.extend_from_slice(extra);
        let o = loupe_in(&dir, &args);
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    // Two runs of the same scene file are compared, not refused; their
    // 2-frame timings may differ by any factor on a loaded machine (a
    // sub-millisecond readback has measured 10x), so only a run against an
    // exact copy of itself must pass the gate.
    let (status, err) = code("a.json", "b.json", &[]);
    assert!(matches!(status, Some(0) | Some(1)), "a second run of the same scene file was refused: {err}");
    std::fs::copy(dir.join("a.json"), dir.join("a-copy.json")).unwrap();
    assert_eq!(code("a.json", "a-copy.json", &[]).0, Some(0));
    std::fs::write(dir.join("slow.json"), serde_json::to_string_pretty(&slowed(&a, 10.0)).unwrap()).unwrap();
    assert_eq!(code("a.json", "slow.json", &[]).0, Some(1), "ten times slower must fail the gate");
    bench("other.toml", "other.json", &["--scenario", "plain"]);
    let (status, err) = code("a.json", "other.json", &[]);
    assert_eq!(status, Some(2));
    assert!(
        err.contains("a.json")
            && err.contains("other.json")
            && err.contains("scene.toml")
            && err.contains("other.toml"),
        "{err}"
    );
    assert!(err.contains("different scene files"), "{err}");
    // The same path with other contents is another scene file too.
    let mut edited = a.clone();
    for g in edited["groups"].as_array_mut().unwrap() {
        g["scene_file"]["hash"] = json!("fnv1a64:0000000000000000");
    }
    std::fs::write(dir.join("edited.json"), serde_json::to_string_pretty(&edited).unwrap()).unwrap();
    let (status, err) = code("a.json", "edited.json", &[]);
    assert_eq!(status, Some(2));
    assert!(err.contains("fnv1a64:0000000000000000") && err.contains("--force"), "{err}");
}

/// Log-normal frame times around `median` (2 % spread), from a fixed seed.
fn frames(seed: u64, n: usize, median: f64) -> Vec<f64> {
    let mut x = seed;
    let mut uniform = move || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let z = (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
            median * (0.02 * z).exp()
        })
        .collect()
}

#[test]
fn compare_exit_status_gates_on_slowdowns_and_refuses_bad_input() {
    let dir = tmp("compare");
    let (out, real) = tiny_bench(&dir, "real", "32x32x32", &["--scenario", "plain"]);
    assert!(out.status.success());
    let template = read_json(&real);
    let write = |name: &str, v: &Value| {
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_string_pretty(v).unwrap()).unwrap();
        p
    };
    let base = write("base.json", &synthetic(&template, &frames(1, 30, 20.0)));
    let same = write("same.json", &synthetic(&template, &frames(2, 30, 20.0)));
    let slow = write("slow.json", &synthetic(&template, &frames(3, 30, 22.0)));
    let md = dir.join("table.md");

    let o = loupe(&["compare", s(&base), s(&same)]);
    assert_eq!(o.status.code(), Some(0));
    let o = loupe(&["compare", s(&base), s(&slow), "--markdown", s(&md)]);
    assert_eq!(o.status.code(), Some(1), "a 10 % slowdown must fail the gate");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("slower") && text.contains("raycast"), "{text}");
    let table = std::fs::read_to_string(&md).unwrap();
    assert!(table.contains("| phantom | plain | raycast |") && table.contains("**slower**"), "{table}");
    // A threshold beyond the slowdown lets it pass.
    assert_eq!(loupe(&["compare", s(&base), s(&slow), "--threshold", "15%"]).status.code(), Some(0));

    // A different scene (another phantom size) is refused with exit 2 and says why.
    let (out, other) = tiny_bench(&dir, "other", "16x16x16", &["--scenario", "plain"]);
    assert!(out.status.success());
    let o = loupe(&["compare", s(&real), s(&other)]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("scenes differ") && err.contains("volume.dims") && err.contains("--force"), "{err}");
    assert_ne!(loupe(&["compare", s(&real), s(&other), "--force"]).status.code(), Some(2));

    // Not a result file; a missing file.
    let junk = write("junk.json", &json!({"schema": "something-else"}));
    let o = loupe(&["compare", s(&base), s(&junk)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("junk.json: schema: expected \"loupe-bench/1\""));
    assert_eq!(loupe(&["compare", s(&base), s(&dir.join("none.json"))]).status.code(), Some(2));

    // The history plot of the folder (junk is skipped with a message).
    let png = dir.join("history.png");
    let o = loupe(&["compare", "--history", s(&dir), "-o", s(&png)]);
    assert_eq!(o.status.code(), Some(0));
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `loupe history`: a real result filed and dated from this checkout's
/// git history; a synthetic series of commits on its scene (`--date`) whose
/// last three are 12 % slower fails `check` (exit 1) until the step is
/// older than `--window`; another scene under the same key is refused
/// (exit 2) naming it; the site is written.
#[test]
fn history_files_results_by_commit_renders_a_site_and_checks_the_latest_commit() {
    let dir = tmp("history");
    let (out, real) = tiny_bench(&dir, "real", "32x32x32", &["--scenario", "plain"]);
    assert!(out.status.success());
    let repo = env!("CARGO_MANIFEST_DIR");
    let dated = dir.join("dated");
    let add = |file: &Path, store: &Path, extra: &[&str]| {
        let mut args = vec!["history", "add", s(file), "--store", s(store), "--git", repo];
        args.extend_from_slice(extra);
        loupe(&args)
    };
    let o = add(&real, &dated, &[]);
    if read_json(&real)["git_commit"] == "unknown" {
        // Outside a git checkout nothing dates the result: refused, saying so.
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains("git_commit"));
        return;
    }
    assert_eq!(o.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("filed: ")
            && String::from_utf8_lossy(&o.stdout).contains("/ phantom / plain")
    );
    assert!(String::from_utf8_lossy(&add(&real, &dated, &[]).stdout).contains("already filed"));

    let store = dir.join("store");
    let template = read_json(&real);
    for i in 0..8u64 {
        let mut v = synthetic(&template, &frames(40 + i, 20, if i >= 5 { 22.4 } else { 20.0 }));
        v["git_commit"] = json!(format!("{i:040x}"));
        let p = dir.join(format!("c{i}.json"));
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
        let date = (1_700_000_000 + i * 600).to_string();
        assert_eq!(add(&p, &store, &["--date", &date]).status.code(), Some(0));
    }
    let o = loupe(&["history", "check", "--store", s(&store)]);
    assert_eq!(o.status.code(), Some(1), "the latest commits regressed");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("REGRESSED") && text.contains(&format!("since {}", &format!("{:040x}", 5)[..12])), "{text}");
    assert_eq!(loupe(&["history", "check", "--store", s(&store), "--window", "2"]).status.code(), Some(0));
    assert_eq!(loupe(&["history", "check", "--store", s(&dir.join("none"))]).status.code(), Some(2));

    let (out, other) = tiny_bench(&dir, "other", "16x16x16", &["--scenario", "plain"]);
    assert!(out.status.success());
    let o = add(&other, &dated, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("other.json: ") && err.contains("/ phantom / plain: scene_hash is"), "{err}");

    let site = dir.join("site");
    assert_eq!(loupe(&["history", "site", "--store", s(&store), "-o", s(&site)]).status.code(), Some(0));
    let index = std::fs::read_to_string(site.join("index.html")).unwrap();
    assert!(index.contains("Latest commit regressed") && index.contains("class=\"slower\""), "{index}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The base and every setting were timed in each of the `rounds` rounds,
/// and each setting's ratio to the base is paired by round.
fn check_sweep_rounds(v: &Value, rounds: u64) {
    assert_eq!((v["rounds"].as_u64(), v["order"].as_str()), (Some(rounds), Some("alternating")));
    assert_eq!((v["base"]["knob"].as_str(), &v["base"]["ratio"]), (Some("base"), &json!({})));
    assert_eq!(v["base"]["times"]["cpu_frame"]["n"], rounds);
    for x in v["settings"].as_array().unwrap() {
        assert_eq!(x["times"]["cpu_frame"]["n"], rounds, "{}", x["value"]);
        let ratio = x["ratio"].as_object().unwrap();
        assert!(ratio.contains_key("gpu_frame") && ratio.contains_key("cpu_frame"), "{}", x["value"]);
        for (m, r) in ratio {
            assert_eq!(r["per_pair"].as_array().unwrap().len() as u64, rounds, "{m}");
            let pairs: Vec<f64> = r["per_pair"].as_array().unwrap().iter().map(|p| p.as_f64().unwrap()).collect();
            let median = r["median"].as_f64().unwrap();
            assert!(close(median, percentile(&pairs, 50.0)), "{m}: {r}");
            let (lo, hi) = (r["ci95"][0].as_f64().unwrap(), r["ci95"][1].as_f64().unwrap());
            assert!(lo <= median && median <= hi, "{m}: {r}");
        }
    }
}

#[test]
fn sweep_error_falls_as_the_step_shrinks() {
    let dir = tmp("sweep");
    let out = loupe(&[
        "sweep",
        "--phantom-dims",
        "32x32x32",
        "--size",
        "32x32",
        "--steps",
        "2,1,0.5,0.25",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--out",
        s(&dir),
    ]);
    assert!(out.status.success());
    let v = read_json(&dir.join("sweep.json"));
    assert_eq!(v["schema"], "loupe-sweep/2");
    check_sweep_rounds(&v, 2);
    assert_eq!(v["reference"]["step_voxels"], 0.05);
    let settings = v["settings"].as_array().unwrap();
    assert_eq!(settings.len(), 4);
    let rmse: Vec<f64> = settings.iter().map(|x| x["error"]["rmse"].as_f64().unwrap()).collect();
    let ssim: Vec<f64> = settings.iter().map(|x| x["error"]["ssim"].as_f64().unwrap()).collect();
    println!("rmse by step 2, 1, 0.5, 0.25: {rmse:?}; ssim {ssim:?}");
    assert!(rmse.windows(2).all(|w| w[1] < w[0]), "error must fall as the step shrinks: {rmse:?}");
    assert!(ssim[3] > ssim[0] && ssim.iter().all(|&x| x <= 1.0), "{ssim:?}");
    for x in settings {
        assert_eq!(x["error"]["nonfinite"], 0);
        assert!(x["times"]["raycast"]["median"].as_f64().unwrap() >= 0.0);
    }
    assert!(settings.iter().any(|x| x["pareto"] == true));
    // Step 0.5 is the base's: timed again in frames of its own (checked
    // above), rendering the base's image.
    let again = settings.iter().find(|x| x["value"] == "0.5").unwrap();
    assert_eq!(again["step_voxels"], v["base"]["step_voxels"]);
    let (a, b) = (again["error"]["rmse"].as_f64().unwrap(), v["base"]["error"]["rmse"].as_f64().unwrap());
    assert!((a - b).abs() <= 1e-6 * b, "the base's image twice: {a} {b}");
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 6);
    assert!(csv.starts_with("knob,value,step_voxels"));
    assert!(csv.lines().next().unwrap().ends_with(",frame_ratio,frame_ratio_ci95_lo,frame_ratio_ci95_hi"));
    assert!(csv.lines().nth(1).unwrap().starts_with("base,"), "{csv}");
    assert!(std::fs::metadata(dir.join("pareto.png")).unwrap().len() > 1000);
    let bad = loupe(&["sweep", "--steps", "0", "--out", s(&dir)]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--steps"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_brush_knob_measures_both_inside_tests_against_the_exact_brush() {
    let dir = tmp("sweep-brush");
    let out = loupe(&[
        "sweep",
        "--phantom-dims",
        "32x32x32",
        "--size",
        "32x32",
        "--brush",
        "depth,analytic",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--out",
        s(&dir),
    ]);
    assert!(out.status.success());
    let v = read_json(&dir.join("sweep.json"));
    check_sweep_rounds(&v, 2);
    let settings = v["settings"].as_array().unwrap();
    assert_eq!(settings.len(), 2);
    let (depth, analytic) = (&settings[0]["brush"], &settings[1]["brush"]);
    assert_eq!((depth["inside_test"].as_str(), analytic["inside_test"].as_str()), (Some("depth"), Some("analytic")));
    for (x, b) in settings.iter().zip([depth, analytic]) {
        assert_eq!(b["strokes"], 3);
        assert!(b["reference_moved_vertices"].as_u64().unwrap() > 10, "the strokes erase something: {b}");
        assert!(x["times"]["edit"]["n"] == 2 && x["times"]["edit"]["median"].as_f64().unwrap() >= 0.0);
        assert_eq!(x["error"]["nonfinite"], 0);
    }
    // The analytic test is the exact brush up to f32 rounding; the depth
    // image (one pixel's accuracy at 32×32) misplaces the boundary.
    assert_eq!(analytic["misclassified_vertices"], 0, "{analytic}");
    assert!(analytic["position_max_mm"].as_f64().unwrap() < 0.05, "{analytic}");
    assert!(depth["position_rmse_mm"].as_f64().unwrap() > 10.0 * analytic["position_rmse_mm"].as_f64().unwrap());
    assert!(settings[1]["error"]["rmse"].as_f64().unwrap() < settings[0]["error"]["rmse"].as_f64().unwrap());
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains(",inside_test,edit_ms,misclassified_vertices,position_rmse_mm,"));
    assert!(csv.lines().nth(3).unwrap().contains(",analytic,"), "{csv}");
    assert!(std::fs::metadata(dir.join("brush.png")).unwrap().len() > 1000);
    assert!(!dir.join("pareto.png").exists(), "no rendering setting, no rendering plot");
    let bad = loupe(&["sweep", "--brush", "exact", "--out", s(&dir)]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("depth or analytic"));
    let _ = std::fs::remove_dir_all(&dir);
}

fn ci_bench(args: &[&str], loupe_bin: bool) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../ci/bench");
    let mut cmd = Command::new("bash");
    cmd.arg(&script).args(args);
    if loupe_bin {
        cmd.env("LOUPE_BIN", env!("CARGO_BIN_EXE_loupe"));
    }
    let out = cmd.output().expect("running ci/bench");
    println!(
        "$ ci/bench {}\n{}{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn ci_bench_plans_interleaved_blocks_and_gates_on_pooled_blocks() {
    // The plan: both builds, blocks alternating base/new, then compare.
    let o = ci_bench(&["HEAD", "--dry-run", "--rounds", "3", "--scenario", "plain"], false);
    assert!(o.status.success());
    let plan = String::from_utf8_lossy(&o.stdout);
    assert!(plan.contains("scenarios plain; 3 blocks of 10 frames"), "{plan}");
    for line in ["block 0: base new", "block 1: new base", "block 2: base new", "loupe compare out/ci-bench/base"] {
        assert!(plan.contains(line), "{line} not in {plan}");
    }
    assert!(plan.contains("git worktree add --detach"), "{plan}");
    assert_eq!(ci_bench(&["no-such-commit", "--dry-run"], false).status.code(), Some(2));
    // Scene files go to both builds' loupe bench.
    let o = ci_bench(&["HEAD", "--dry-run", "--scene", "tools/scenes/phantom-lens.toml"], false);
    assert!(o.status.success());
    let plan = String::from_utf8_lossy(&o.stdout);
    assert!(plan.contains("each side: loupe bench --scene tools/scenes/phantom-lens.toml --frames 10"), "{plan}");
    assert!(plan.contains("scenarios every one derived from the scene files"), "{plan}");
    assert_eq!(ci_bench(&["HEAD", "--dry-run", "--scene", "no-such.toml"], false).status.code(), Some(2));

    // The compare stage on real blocks: two per side, pooled per side.
    let dir = tmp("ci-bench");
    for side in ["base", "new"] {
        let d = dir.join(side);
        std::fs::create_dir_all(&d).unwrap();
        for k in 0..2 {
            let (out, _) = tiny_bench(&d, &format!("block-{k}"), "32x32x32", &["--scenario", "plain"]);
            assert!(out.status.success());
        }
    }
    // Same code on both sides: far within a generous threshold, whatever the machine does.
    let o = ci_bench(&["--compare-only", s(&dir), "--threshold", "900%"], true);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("compare exit status 0"), "{text}");
    let table = std::fs::read_to_string(dir.join("compare.md")).unwrap();
    assert!(table.contains("| phantom | plain | raycast |") && table.contains("| phantom | plain-box |"), "{table}");

    // A new side twice as slow fails the gate; a changed scene is refused.
    let template = read_json(&dir.join("base/block-0.json"));
    let slow = dir.join("slow");
    std::fs::create_dir_all(slow.join("base")).unwrap();
    std::fs::create_dir_all(slow.join("new")).unwrap();
    let write = |p: PathBuf, v: &Value| std::fs::write(p, serde_json::to_string(v).unwrap()).unwrap();
    write(slow.join("base/a.json"), &synthetic(&template, &frames(4, 20, 10.0)));
    write(slow.join("new/a.json"), &synthetic(&template, &frames(5, 10, 20.0)));
    write(slow.join("new/b.json"), &synthetic(&template, &frames(6, 10, 20.0)));
    let o = ci_bench(&["--compare-only", s(&slow)], true);
    assert_eq!(o.status.code(), Some(1), "a 2× slowdown must fail the gate");
    let (_, other) = tiny_bench(&slow, "other", "16x16x16", &["--scenario", "plain"]);
    std::fs::rename(&other, slow.join("new/c.json")).unwrap();
    let o = ci_bench(&["--compare-only", s(&slow)], true);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot pool"), "blocks of one side with other scenes");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------- convert (no GPU)

#[test]
fn convert_keeps_voxels_and_geometry_through_every_written_format() {
    let d = tmp("chain");
    let (sn, cs) = 20f64.to_radians().sin_cos();
    let m = glam::DMat4::from_cols(
        glam::DVec4::new(cs * 0.6, sn * 0.6, 0.0, 0.0),
        glam::DVec4::new(-sn * 0.9, cs * 0.9, 0.0, 0.0),
        glam::DVec4::new(0.0, 0.0, 2.5, 0.0),
        glam::DVec4::new(-100.25, 40.5, -12.0, 1.0),
    );
    let voxels = loupe_engine::volume::Voxels::I16((0..7 * 5 * 3).map(|i| (i * 41 - 1500) as i16).collect());
    let v = loupe_engine::volume::Volume {
        dims: [7, 5, 3],
        voxels,
        index_to_patient: m,
        slope: 1.0,
        intercept: 0.0,
        source: String::new(),
    };
    let start = d.join("start.nrrd");
    loupe_engine::volume::save(&v, &start, false).unwrap();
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
        let back = loupe_engine::volume::load(&to).unwrap();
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
    assert_eq!(loupe_engine::volume::load(&copy).unwrap().voxels, loupe_engine::volume::Voxels::U8(vec![5; 8]));
}
