//! The benchmark result file, schema `loupe-bench/1` (README.md (Benchmark results)
//! documents every field): typed with serde so that the writer and every
//! reader (`loupe compare`, the history plot, the tests) share one
//! definition, plus the checks a file must pass before it is compared. The
//! scene's description and hash are [`super::scene_info`].

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

pub use super::scene_info::SceneInfo;
use super::stats::{paired_ratio, seed_for, summarize, RatioStats, Summary};

/// The string stored under `schema`.
pub const SCHEMA: &str = "loupe-bench/1";

/// Metric of the sum of a frame's GPU passes.
pub const GPU_FRAME: &str = "gpu_frame";
/// Metric of the CPU wall-clock time of a frame (record to readback).
pub const CPU_FRAME: &str = "cpu_frame";

/// The whole result of one `loupe bench` run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchFile {
    pub schema: String,
    /// Seconds since the Unix epoch when the run started.
    pub created_unix_s: u64,
    pub loupe_version: String,
    /// `git rev-parse HEAD` where the run started, or "unknown".
    pub git_commit: String,
    pub device: DeviceInfo,
    pub host: HostInfo,
    pub settings: Settings,
    pub groups: Vec<Group>,
    /// Requested scenarios that do not exist yet, with what they need.
    pub skipped: Vec<Skipped>,
    /// Validation-layer messages of the run (empty unless LOUPE_VALIDATION=1 found some).
    pub validation_messages: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceInfo {
    pub name: String,
    pub driver_name: String,
    pub driver_info: String,
    pub driver_version: u32,
    /// Vulkan API version of the device, "major.minor.patch".
    pub api_version: String,
    pub vendor_id: u32,
    pub device_id: u32,
    pub is_cpu: bool,
    pub timestamp_period_ns: f64,
    pub timestamps: bool,
}

impl DeviceInfo {
    /// What has to match for two runs' times to be comparable.
    pub fn identity(&self) -> String {
        format!(
            "{} ({} {}, driver {}, Vulkan {})",
            self.name, self.driver_name, self.driver_info, self.driver_version, self.api_version
        )
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostInfo {
    pub os: String,
    pub arch: String,
    pub cpus: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Timed frames per scenario (the cap when a time budget is given).
    pub frames: Option<u32>,
    pub warmup: u32,
    pub time_budget_s: Option<f64>,
    /// `--size` override, or null for each dataset's own size.
    pub size: Option<[u32; 2]>,
    pub builtin: Option<String>,
    pub scenarios: Vec<String>,
    pub datasets: Vec<String>,
    /// The `--scene` files, as given; absent when none was.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scene_files: Vec<String>,
    /// How the members of a group take turns: "alternating" (timed round k
    /// runs them as listed when k is even, reversed when odd: A B, B A, …);
    /// "interleaved" in older files (every round as listed).
    pub order: String,
    pub overrides: BTreeMap<String, serde_json::Value>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Skipped {
    pub scenario: String,
    pub needs: String,
}

/// A base scenario and its variants on one dataset, run interleaved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    /// The built-in dataset's name, or the scene file's path for `--scene`.
    pub dataset: String,
    /// The `--scene` file the group ran on; absent for built-in datasets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene_file: Option<SceneFile>,
    /// Run order inside a round.
    pub members: Vec<String>,
    /// Timed rounds; every member has this many frames.
    pub rounds: usize,
    pub results: Vec<ScenarioResult>,
    /// "variant/base" → metric → ratio per round.
    pub ratios: BTreeMap<String, BTreeMap<String, RatioStats>>,
    /// The raycast's efficiency: scenario → roofline / scenario raycast-pass
    /// GPU time per round, where the group ran the roofline of that scenario
    /// (a copy of `ratios["roofline/<scenario>"].raycast`). Absent in files
    /// from before the roofline existed.
    #[serde(default)]
    pub efficiency: BTreeMap<String, RatioStats>,
}

/// A `--scene` file: its path relative to the working folder (as given
/// when it lies outside it) and the FNV-1a 64 hash of its bytes, so that
/// `loupe compare` refuses results of different scene files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub path: String,
    pub hash: String,
}

/// Every variant's ratio to its base, per metric both have, paired by
/// round (the seeds depend on the names only, so a file reproduces them).
pub fn ratios_of(dataset: &str, results: &[ScenarioResult]) -> BTreeMap<String, BTreeMap<String, RatioStats>> {
    let mut ratios = BTreeMap::new();
    for v in results {
        let Some(base) = v.base.as_ref().and_then(|b| results.iter().find(|r| &r.scenario == b)) else { continue };
        let name = format!("{}/{}", v.scenario, base.scenario);
        let per_metric: BTreeMap<_, _> = metric_names(&v.passes)
            .into_iter()
            .filter(|m| base.metrics.contains_key(m))
            .filter_map(|m| {
                paired_ratio(&v.series(&m), &base.series(&m), seed_for(&format!("{dataset}:{name}:{m}")))
                    .map(|s| (m, s))
            })
            .collect();
        if !per_metric.is_empty() {
            ratios.insert(name, per_metric);
        }
    }
    ratios
}

impl Group {
    /// The efficiency entries the group's ratios imply.
    pub fn implied_efficiency(&self) -> BTreeMap<String, RatioStats> {
        use super::scenarios::{EFFICIENCY_METRIC, ROOFLINE};
        self.results
            .iter()
            .filter(|r| r.scenario == ROOFLINE)
            .filter_map(|r| {
                let base = r.base.as_ref()?;
                let stats = self.ratios.get(&format!("{ROOFLINE}/{base}"))?.get(EFFICIENCY_METRIC)?;
                Some((base.clone(), stats.clone()))
            })
            .collect()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioResult {
    pub scenario: String,
    pub base: Option<String>,
    pub scene: SceneInfo,
    /// FNV-1a 64 of the scene's content (paths left out), "fnv1a64:…".
    pub scene_hash: String,
    /// Scenario-specific parameters beyond the scene.
    pub params: BTreeMap<String, serde_json::Value>,
    /// Building the proxy and uploading, in ms.
    pub setup_ms: f64,
    /// GPU passes in recording order.
    pub passes: Vec<String>,
    pub frames: Vec<FrameRecord>,
    /// Per metric (each pass, gpu_frame, cpu_frame), in ms.
    pub metrics: BTreeMap<String, Summary>,
    /// Pixels with a NaN or Inf channel over all frames (must be 0).
    pub nonfinite_pixels: u64,
}

impl ScenarioResult {
    /// A metric's value in every frame (NaN where a frame lacks it).
    pub fn series(&self, metric: &str) -> Vec<f64> {
        self.frames.iter().map(|f| f.metric(metric).unwrap_or(f64::NAN)).collect()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRecord {
    /// Round number (0 = first timed round).
    pub index: usize,
    /// When the frame was started, ms since the run started.
    pub start_ms: f64,
    pub cpu_ms: f64,
    /// GPU time of each pass, ms.
    pub gpu_ms: BTreeMap<String, f64>,
    pub nonfinite: u64,
    /// Whether the frame ran the brush pass, in every frame of a scenario
    /// with a brush (edit-N, held-N, stroke-N, brush-SIZE) and absent in
    /// the others' (and in files written before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brush_ran: Option<bool>,
    /// Its place in the round's order (0 = ran first; see
    /// `measure::round_order`). Absent in files from before the order
    /// alternated, when every round ran the members as listed.
    #[serde(default)]
    pub slot: Option<usize>,
}

impl FrameRecord {
    pub fn metric(&self, name: &str) -> Option<f64> {
        match name {
            GPU_FRAME => (!self.gpu_ms.is_empty()).then(|| self.gpu_ms.values().sum()),
            CPU_FRAME => Some(self.cpu_ms),
            pass => self.gpu_ms.get(pass).copied(),
        }
    }
}

/// Metric names of a result, passes first in recording order.
pub fn metric_names(passes: &[String]) -> Vec<String> {
    let mut names = passes.to_vec();
    if !passes.is_empty() {
        names.push(GPU_FRAME.into());
    }
    names.push(CPU_FRAME.into());
    names
}

/// Summaries of every metric over the frames.
pub fn summarize_frames(passes: &[String], frames: &[FrameRecord]) -> BTreeMap<String, Summary> {
    metric_names(passes)
        .into_iter()
        .map(|m| {
            let v: Vec<f64> = frames.iter().filter_map(|f| f.metric(&m)).collect();
            (m, summarize(&v))
        })
        .collect()
}

/// Why a file is not a valid `loupe-bench/1` result.
#[derive(Debug, thiserror::Error)]
pub enum SchemaError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: not JSON: {source}")]
    Json {
        file: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{file}: schema: expected \"{SCHEMA}\", found {found}")]
    Schema { file: String, found: String },
    #[error("{file}: does not follow {SCHEMA}: {source}")]
    Shape {
        file: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{file}: {field}: expected {expected}, found {found}")]
    Invalid { file: String, field: String, expected: String, found: String },
}

/// Reads and checks a result file.
pub fn load(path: &Path) -> Result<BenchFile, SchemaError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SchemaError::Read { file: file.clone(), source })?;
    parse(&text, &file)
}

/// Checks result text: the schema string, the shape (unknown fields are
/// refused), and that the stored summaries and ratios agree with the frames.
pub fn parse(text: &str, file: &str) -> Result<BenchFile, SchemaError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|source| SchemaError::Json { file: file.into(), source })?;
    match value.get("schema") {
        Some(serde_json::Value::String(s)) if s == SCHEMA => {}
        other => {
            return Err(SchemaError::Schema {
                file: file.into(),
                found: other.map_or("no schema field".into(), |v| v.to_string()),
            })
        }
    }
    let bench: BenchFile =
        serde_json::from_value(value).map_err(|source| SchemaError::Shape { file: file.into(), source })?;
    check(&bench, file)?;
    Ok(bench)
}

fn check(b: &BenchFile, file: &str) -> Result<(), SchemaError> {
    let invalid = |field: String, expected: &str, found: String| SchemaError::Invalid {
        file: file.into(),
        field,
        expected: expected.into(),
        found,
    };
    for (g, group) in b.groups.iter().enumerate() {
        let names: Vec<&str> = group.results.iter().map(|r| r.scenario.as_str()).collect();
        if names != group.members.iter().map(String::as_str).collect::<Vec<_>>() {
            return Err(invalid(
                format!("groups[{g}].results"),
                &format!("one result per member, in order {:?}", group.members),
                format!("{names:?}"),
            ));
        }
        for (r, res) in group.results.iter().enumerate() {
            let at = |f: &str| format!("groups[{g}].results[{r}].{f}");
            if res.frames.len() != group.rounds {
                return Err(invalid(
                    at("frames"),
                    &format!("{} frames (rounds)", group.rounds),
                    res.frames.len().to_string(),
                ));
            }
            if let Some(base) = &res.base {
                if !group.members.contains(base) {
                    return Err(invalid(at("base"), "a member of the same group", base.clone()));
                }
            }
            let expected = summarize_frames(&res.passes, &res.frames);
            for (m, s) in &expected {
                match res.metrics.get(m) {
                    Some(stored) if close(stored, s) => {}
                    Some(stored) => {
                        return Err(invalid(
                            at(&format!("metrics.{m}")),
                            &format!("the summary of its frames {s:?}"),
                            format!("{stored:?}"),
                        ))
                    }
                    None => return Err(invalid(at("metrics"), &format!("an entry for {m}"), "none".into())),
                }
            }
            let with_brush = res.frames.iter().filter(|f| f.brush_ran.is_some()).count();
            if with_brush != 0 && with_brush != res.frames.len() {
                return Err(invalid(
                    at("frames[].brush_ran"),
                    "in every frame or in none",
                    format!("in {with_brush} of {}", res.frames.len()),
                ));
            }
            let nonfinite: u64 = res.frames.iter().map(|f| f.nonfinite).sum();
            if nonfinite != res.nonfinite_pixels {
                return Err(invalid(
                    at("nonfinite_pixels"),
                    &format!("the frames' sum {nonfinite}"),
                    res.nonfinite_pixels.to_string(),
                ));
            }
            if res.scene_hash != res.scene.hash(&res.params) {
                return Err(invalid(at("scene_hash"), &res.scene.hash(&res.params), res.scene_hash.clone()));
            }
        }
        for (name, per_metric) in &group.ratios {
            let ok = name.split_once('/').is_some_and(|(v, b)| names.contains(&v) && names.contains(&b));
            if !ok {
                return Err(invalid(
                    format!("groups[{g}].ratios"),
                    "names \"variant/base\" of two members",
                    name.clone(),
                ));
            }
            for (m, r) in per_metric {
                let field = format!("groups[{g}].ratios[\"{name}\"].{m}");
                if r.per_pair.len() > group.rounds || r.per_pair.is_empty() {
                    return Err(invalid(
                        field,
                        &format!("1..={} per-pair ratios", group.rounds),
                        r.per_pair.len().to_string(),
                    ));
                }
                if !(r.ci95[0] <= r.median && r.median <= r.ci95[1]) {
                    return Err(invalid(
                        field,
                        "ci95[0] <= median <= ci95[1]",
                        format!("{:?} around {}", r.ci95, r.median),
                    ));
                }
            }
        }
        let implied = group.implied_efficiency();
        if group.efficiency != implied {
            return Err(invalid(
                format!("groups[{g}].efficiency"),
                "for each scenario whose roofline ran, its ratios[\"roofline/<scenario>\"].raycast",
                format!("entries for {:?}, implied {:?}", group.efficiency.keys(), implied.keys()),
            ));
        }
    }
    Ok(())
}

fn close(a: &Summary, b: &Summary) -> bool {
    let eq = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1.0);
    a.n == b.n
        && eq(a.median, b.median)
        && eq(a.p5, b.p5)
        && eq(a.p95, b.p95)
        && eq(a.min, b.min)
        && eq(a.max, b.max)
        && eq(a.mean, b.mean)
}

/// Writes `text` atomically (see `loupe_engine::files`), making its folder
/// first.
pub fn write_atomic(path: &Path, text: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)?;
        }
    }
    loupe_engine::files::write_atomic(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_metrics() {
        let f = FrameRecord {
            index: 0,
            start_ms: 0.0,
            cpu_ms: 9.0,
            gpu_ms: [("prepass".to_string(), 1.0), ("raycast".to_string(), 5.0)].into_iter().collect(),
            nonfinite: 0,
            brush_ran: None,
            slot: Some(0),
        };
        assert_eq!(f.metric(GPU_FRAME), Some(6.0));
        assert_eq!(f.metric(CPU_FRAME), Some(9.0));
        assert_eq!(f.metric("raycast"), Some(5.0));
        assert_eq!(f.metric("edit"), None);
        let passes = vec!["prepass".to_string(), "raycast".to_string()];
        assert_eq!(metric_names(&passes), ["prepass", "raycast", GPU_FRAME, CPU_FRAME]);
    }

    #[test]
    fn parse_refuses_other_schemas_and_shapes() {
        let e = parse(r#"{"schema": "loupe-bench/0"}"#, "x.json").unwrap_err();
        assert!(e.to_string().contains("x.json: schema: expected \"loupe-bench/1\""), "{e}");
        let e = parse(r#"{"schema": "loupe-bench/1", "groups": 3}"#, "y.json").unwrap_err();
        assert!(matches!(e, SchemaError::Shape { .. }), "{e}");
        assert!(matches!(parse("nope", "z.json").unwrap_err(), SchemaError::Json { .. }));
    }

    #[test]
    fn brush_ran_is_in_every_frame_or_in_none() {
        let mut b = super::tests_support::synthetic(&[("edit-8k", vec![1.0, 1.1, 1.2])]);
        let text = |b: &BenchFile| serde_json::to_string(b).unwrap();
        assert!(!text(&b).contains("brush_ran"), "absent where no brush runs");
        parse(&text(&b), "a.json").unwrap();
        b.groups[0].results[0].frames[1].brush_ran = Some(true);
        let e = parse(&text(&b), "b.json").unwrap_err().to_string();
        assert!(
            e.contains(
                "b.json: groups[0].results[0].frames[].brush_ran: expected in every frame or in none, found in 1 of 3"
            ),
            "{e}"
        );
        for f in &mut b.groups[0].results[0].frames {
            f.brush_ran = Some(false);
        }
        let back = parse(&text(&b), "c.json").unwrap();
        assert!(back.groups[0].results[0].frames.iter().all(|f| f.brush_ran == Some(false)));
    }
}

/// Synthetic result files for the unit tests of the readers.
#[cfg(test)]
pub(crate) mod tests_support {
    use super::*;
    use crate::bench::stats::{paired_ratio, seed_for, Rng};
    use loupe_engine::scene::{default_demo_scene, Proxy};
    use std::path::PathBuf;

    /// Samples around `median`, 2 % log-normal noise.
    pub fn noisy(rng: &mut Rng, n: usize, median: f64) -> Vec<f64> {
        (0..n).map(|_| median * (0.02 * rng.normal()).exp()).collect()
    }

    /// Writes `b` as `dir/name` (making `dir`).
    pub fn write(dir: &Path, name: &str, b: &BenchFile) -> PathBuf {
        let p = dir.join(name);
        write_atomic(&p, &serde_json::to_vec_pretty(b).unwrap()).unwrap();
        p
    }

    pub fn scene_info(proxy: Proxy) -> SceneInfo {
        let mut scene = default_demo_scene();
        scene.volume = loupe_engine::volume::shepp_logan([8, 8, 8], [1.0; 3]);
        scene.proxy = proxy;
        SceneInfo::of(&scene, 8, 12)
    }

    /// A file with one group on "phantom" whose members have these raycast
    /// times per frame (prepass 0.5 ms, readback 0.1 ms); the second member,
    /// if any, is a variant of the first.
    pub fn synthetic(members: &[(&str, Vec<f64>)]) -> BenchFile {
        let passes: Vec<String> = ["prepass", "raycast", "readback"].map(String::from).to_vec();
        let rounds = members.first().map_or(0, |m| m.1.len());
        let results: Vec<ScenarioResult> = members
            .iter()
            .enumerate()
            .map(|(k, (name, raycast))| {
                let frames: Vec<FrameRecord> = raycast
                    .iter()
                    .enumerate()
                    .map(|(i, &r)| (i, r, if i % 2 == 0 { k } else { members.len() - 1 - k }))
                    .map(|(i, r, slot)| FrameRecord {
                        index: i,
                        start_ms: (i * members.len() + slot) as f64 * 20.0,
                        cpu_ms: r + 2.0,
                        gpu_ms: [("prepass", 0.5), ("raycast", r), ("readback", 0.1)]
                            .map(|(p, t)| (p.to_string(), t))
                            .into_iter()
                            .collect(),
                        nonfinite: 0,
                        brush_ran: None,
                        slot: Some(slot),
                    })
                    .collect();
                let scene = scene_info(if k == 0 { Proxy::Hull { vertices: 100 } } else { Proxy::Box });
                let params = BTreeMap::new();
                ScenarioResult {
                    scenario: name.to_string(),
                    base: (k > 0).then(|| members[0].0.to_string()),
                    scene_hash: scene.hash(&params),
                    scene,
                    params,
                    setup_ms: 1.0,
                    metrics: summarize_frames(&passes, &frames),
                    passes: passes.clone(),
                    frames,
                    nonfinite_pixels: 0,
                }
            })
            .collect();
        let mut ratios = BTreeMap::new();
        for r in results.iter().skip(1) {
            let name = format!("{}/{}", r.scenario, results[0].scenario);
            let per_metric = metric_names(&passes)
                .into_iter()
                .filter_map(|m| paired_ratio(&r.series(&m), &results[0].series(&m), seed_for(&m)).map(|s| (m, s)))
                .collect();
            ratios.insert(name, per_metric);
        }
        BenchFile {
            schema: SCHEMA.into(),
            created_unix_s: 1_700_000_000,
            loupe_version: "0.1.0".into(),
            git_commit: "0123456789abcdef0123456789abcdef01234567".into(),
            device: DeviceInfo {
                name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
                driver_name: "llvmpipe".into(),
                driver_info: "Mesa 22.3.6".into(),
                driver_version: 1,
                api_version: "1.3.230".into(),
                vendor_id: 0x10005,
                device_id: 0,
                is_cpu: true,
                timestamp_period_ns: 1.0,
                timestamps: true,
            },
            host: HostInfo { os: "linux".into(), arch: "x86_64".into(), cpus: 2 },
            settings: Settings {
                frames: Some(rounds as u32),
                warmup: 1,
                time_budget_s: None,
                size: None,
                builtin: None,
                scenarios: members.iter().map(|m| m.0.to_string()).collect(),
                datasets: vec!["phantom".into()],
                scene_files: Vec::new(),
                order: "alternating".into(),
                overrides: BTreeMap::new(),
            },
            groups: vec![Group {
                scene_file: None,
                dataset: "phantom".into(),
                members: members.iter().map(|m| m.0.to_string()).collect(),
                rounds,
                efficiency: BTreeMap::new(),
                results,
                ratios,
            }],
            skipped: Vec::new(),
            validation_messages: Vec::new(),
        }
    }

    /// With a roofline variant, the efficiency that its ratio implies.
    pub fn with_efficiency(mut b: BenchFile) -> BenchFile {
        for g in &mut b.groups {
            g.efficiency = g.implied_efficiency();
        }
        b
    }

    pub fn tiny_file() -> BenchFile {
        synthetic(&[("plain", vec![10.0, 11.0, 10.5]), ("plain-box", vec![14.0, 15.0, 14.5])])
    }

    #[test]
    fn synthetic_files_pass_their_own_checks_and_round_trip() {
        let b = tiny_file();
        let text = serde_json::to_string_pretty(&b).unwrap();
        let back = parse(&text, "tiny.json").unwrap();
        assert_eq!(back, b);
        // A stored summary that disagrees with the frames is refused, by name.
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["groups"][0]["results"][0]["metrics"]["raycast"]["median"] = 99.0.into();
        let e = parse(&v.to_string(), "tiny.json").unwrap_err();
        assert!(e.to_string().contains("groups[0].results[0].metrics.raycast"), "{e}");
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["groups"][0]["results"][1]["scene"]["quality"]["step_voxels"] = 0.25.into();
        let e = parse(&v.to_string(), "tiny.json").unwrap_err();
        assert!(e.to_string().contains("scene_hash"), "{e}");
    }

    #[test]
    fn efficiency_is_the_roofline_raycast_ratio_and_is_checked() {
        let b = with_efficiency(synthetic(&[("plain", vec![10.0, 12.0, 20.0]), ("roofline", vec![4.0, 6.0, 8.0])]));
        let e = &b.groups[0].efficiency["plain"];
        assert_eq!(e.per_pair, [0.4, 0.5, 0.4]);
        assert!((e.median - 0.4).abs() < 1e-12 && e.ci95[0] <= e.median && e.median <= e.ci95[1]);
        let text = serde_json::to_string(&b).unwrap();
        assert_eq!(parse(&text, "r.json").unwrap(), b);
        // A stated efficiency that the ratios do not back is refused.
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["groups"][0]["efficiency"]["plain-box"] = v["groups"][0]["efficiency"]["plain"].clone();
        let err = parse(&v.to_string(), "r.json").unwrap_err().to_string();
        assert!(err.contains("groups[0].efficiency") && err.contains("plain-box"), "{err}");
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["groups"][0]["efficiency"] = serde_json::json!({});
        assert!(parse(&v.to_string(), "r.json").is_err());
        // Files from before the roofline (no efficiency field) still load.
        let mut v: serde_json::Value = serde_json::to_value(tiny_file()).unwrap();
        v["groups"][0].as_object_mut().unwrap().remove("efficiency");
        assert!(parse(&v.to_string(), "old.json").is_ok());
    }
}
