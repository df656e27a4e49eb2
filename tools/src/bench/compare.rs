//! `loupe compare`: two benchmark results metric by metric, with a verdict
//! per metric and an exit status a CI job can gate on, or (`--history`)
//! every result in a folder plotted over time (see [`super::history`]).
//!
//! Per metric the ratio is median(new) / median(base), with a 95 %
//! percentile-bootstrap interval (each run's frames resampled on its own)
//! and the Mann–Whitney p-value beside it. A metric is **slower** when the
//! interval lies wholly above 1 (the change is real) and the ratio exceeds
//! 1 + threshold (it matters); **faster** symmetrically; **same** otherwise.
//! Exit status: 1 when any metric is slower, 0 otherwise, 2 on bad input
//! (unreadable files, other schemas, different scenes, `--scene` files or
//! devices without `--force`, nothing in common). BASE or NEW may be a folder of results
//! of one build (ci/bench's blocks), whose frames are pooled first.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::history;
use super::json::{self, BenchFile, ScenarioResult};
use super::plot;
use super::pool::{self, LoadError, PoolError};
use super::report;
use super::stats::{bootstrap_ratio_ci, mann_whitney, median, seed_for, CONFIDENCE, RESAMPLES};

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// The base result (schema loupe-bench/1), or a folder of results of one build, pooled.
    pub base: Option<PathBuf>,
    /// The new result, or a folder of results of one build, pooled.
    pub new: Option<PathBuf>,
    /// A change smaller than this is "same": "3%" or a fraction "0.03".
    #[arg(long, default_value = "5%", value_parser = parse_threshold)]
    pub threshold: f64,
    /// Also write the table as Markdown to FILE ("-" for standard output).
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
    /// Compare even when the scenes or the devices differ.
    #[arg(long)]
    pub force: bool,
    /// Plot every result in DIR over time (PNG) instead of comparing two.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["base", "new"])]
    pub history: Option<PathBuf>,
    /// The history plot's file [default: DIR/history.png].
    #[arg(short, long, value_name = "FILE", requires = "history")]
    pub output: Option<PathBuf>,
    /// The metric the history plots.
    #[arg(long, default_value = json::GPU_FRAME, requires = "history")]
    pub metric: String,
}

/// "3%" → 0.03; "0.03" → 0.03; in [0, 10).
pub fn parse_threshold(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let v = match t.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().map(|x| x / 100.0),
        None => t.parse::<f64>(),
    };
    match v {
        Ok(x) if x.is_finite() && (0.0..10.0).contains(&x) => Ok(x),
        _ => Err(format!("expected a percentage like \"3%\" or a fraction like 0.03, found {s:?}")),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Faster,
    Slower,
    Same,
}

impl Verdict {
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Faster => "faster",
            Verdict::Slower => "slower",
            Verdict::Same => "same",
        }
    }
}

/// The verdict for a time ratio new/base with its interval.
pub fn verdict(ratio: f64, ci: (f64, f64), threshold: f64) -> Verdict {
    if ci.0 > 1.0 && ratio > 1.0 + threshold {
        Verdict::Slower
    } else if ci.1 < 1.0 && ratio < 1.0 - threshold {
        Verdict::Faster
    } else {
        Verdict::Same
    }
}

/// One metric of one scenario in both runs.
#[derive(Clone, Debug)]
pub struct Row {
    pub dataset: String,
    pub scenario: String,
    pub metric: String,
    pub base_median: f64,
    pub new_median: f64,
    pub ratio: f64,
    pub ci: (f64, f64),
    pub p: f64,
    pub verdict: Verdict,
}

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error(transparent)]
    Schema(#[from] json::SchemaError),
    #[error(transparent)]
    Pool(#[from] PoolError),
    #[error(
        "the runs are on different devices: base {base}, new {new} (timings do not compare; --force to compare anyway)"
    )]
    Device { base: String, new: String },
    #[error(transparent)]
    Scene(Box<SceneMismatch>),
    #[error(
        "{base_file} and {new_file} ran on different scene files (base: {base}; new: {new}); results of different scene files do not compare (--force to compare anyway)"
    )]
    SceneFiles { base_file: String, new_file: String, base: String, new: String },
    #[error("{base_file} and {new_file} have no scenario on the same dataset in common (base: {base}; new: {new})")]
    Disjoint { base_file: String, new_file: String, base: String, new: String },
    #[error("{dir}: {why}")]
    History { dir: String, why: String },
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
    #[error("{file}: {source}")]
    Write {
        file: String,
        #[source]
        source: std::io::Error,
    },
}

/// The same dataset and scenario with different scenes in the two runs.
#[derive(Debug, thiserror::Error)]
#[error(
    "{dataset}/{scenario}: the scenes differ (scene_hash {base_hash} in {base_file}, {new_hash} in {new_file}; {diff}); --force to compare anyway"
)]
pub struct SceneMismatch {
    pub dataset: String,
    pub scenario: String,
    pub base_file: String,
    pub new_file: String,
    pub base_hash: String,
    pub new_hash: String,
    pub diff: String,
}

fn results(b: &BenchFile) -> BTreeMap<(String, String), &ScenarioResult> {
    b.groups.iter().flat_map(|g| g.results.iter().map(move |r| ((g.dataset.clone(), r.scenario.clone()), r))).collect()
}

/// Both runs' `--scene` files must be the same files with the same
/// contents, where both ran on scene files.
fn scene_files_agree(base: &BenchFile, new: &BenchFile, names: (&str, &str)) -> Result<(), CompareError> {
    let files = |b: &BenchFile| -> BTreeMap<String, String> {
        b.groups.iter().filter_map(|g| g.scene_file.as_ref()).map(|f| (f.path.clone(), f.hash.clone())).collect()
    };
    let (fb, fnw) = (files(base), files(new));
    let same_paths_differ = fb.iter().any(|(p, h)| fnw.get(p).is_some_and(|n| n != h));
    if same_paths_differ || (!fb.is_empty() && !fnw.is_empty() && fb != fnw) {
        let list =
            |m: &BTreeMap<String, String>| m.iter().map(|(p, h)| format!("{p} {h}")).collect::<Vec<_>>().join(", ");
        return Err(CompareError::SceneFiles {
            base_file: names.0.into(),
            new_file: names.1.into(),
            base: list(&fb),
            new: list(&fnw),
        });
    }
    Ok(())
}

/// Up to three paths where two JSON values differ, "path: a vs b".
pub fn json_diff(a: &Value, b: &Value) -> String {
    fn walk(a: &Value, b: &Value, path: String, out: &mut Vec<String>) {
        if out.len() >= 3 || a == b {
            return;
        }
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                    walk(x.get(k).unwrap_or(&Value::Null), y.get(k).unwrap_or(&Value::Null), p, out);
                }
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() && x.len() > 16 => {
                for (i, (u, v)) in x.iter().zip(y).enumerate() {
                    walk(u, v, format!("{path}[{i}]"), out);
                }
            }
            _ => {
                let short = |v: &Value| {
                    let s = v.to_string();
                    if s.len() > 60 {
                        format!("{}…", &s[..s.char_indices().nth(57).map_or(s.len(), |c| c.0)])
                    } else {
                        s
                    }
                };
                out.push(format!("{path}: {} vs {}", short(a), short(b)));
            }
        }
    }
    let mut out = Vec::new();
    walk(a, b, String::new(), &mut out);
    if out.is_empty() {
        "the scenario parameters differ".into()
    } else {
        out.join("; ")
    }
}

/// Rows for every metric of every (dataset, scenario) in both runs.
pub fn compare_runs(
    base: &BenchFile,
    new: &BenchFile,
    names: (&str, &str),
    threshold: f64,
    force: bool,
) -> Result<Vec<Row>, CompareError> {
    if !force && base.device.identity() != new.device.identity() {
        return Err(CompareError::Device { base: base.device.identity(), new: new.device.identity() });
    }
    if !force {
        scene_files_agree(base, new, names)?;
    }
    let (rb, rn) = (results(base), results(new));
    let keys: Vec<&(String, String)> = rb.keys().filter(|k| rn.contains_key(*k)).collect();
    if keys.is_empty() {
        let list = |m: &BTreeMap<(String, String), &ScenarioResult>| {
            m.keys().map(|(d, s)| format!("{d}/{s}")).collect::<Vec<_>>().join(", ")
        };
        return Err(CompareError::Disjoint {
            base_file: names.0.into(),
            new_file: names.1.into(),
            base: list(&rb),
            new: list(&rn),
        });
    }
    let mut rows = Vec::new();
    for key in keys {
        let (b, n) = (rb[key], rn[key]);
        if !force && b.scene_hash != n.scene_hash {
            let to = |r: &ScenarioResult| serde_json::json!({ "scene": r.scene, "params": r.params });
            return Err(CompareError::Scene(Box::new(SceneMismatch {
                dataset: key.0.clone(),
                scenario: key.1.clone(),
                base_file: names.0.into(),
                new_file: names.1.into(),
                base_hash: b.scene_hash.clone(),
                new_hash: n.scene_hash.clone(),
                diff: json_diff(&to(b), &to(n)),
            })));
        }
        rows.extend(compare_results(&key.0, &key.1, b, n, threshold));
    }
    Ok(rows)
}

/// Rows for every metric that both results of one dataset/scenario have:
/// median(new) / median(base), its bootstrap interval, the Mann–Whitney p
/// and the verdict (the scenes are the caller's to check).
pub fn compare_results(
    dataset: &str,
    scenario: &str,
    b: &ScenarioResult,
    n: &ScenarioResult,
    threshold: f64,
) -> Vec<Row> {
    let mut rows = Vec::new();
    for metric in json::metric_names(&b.passes) {
        if !n.metrics.contains_key(&metric) || !b.metrics.contains_key(&metric) {
            continue;
        }
        let (xb, xn) = (b.series(&metric), n.series(&metric));
        let (mb, mn) = (median(&xb), median(&xn));
        if !(mb > 0.0 && mn.is_finite()) {
            continue;
        }
        let seed = seed_for(&format!("{dataset}/{scenario}:{metric}"));
        let ci = bootstrap_ratio_ci(&xb, &xn, RESAMPLES, CONFIDENCE, seed);
        let ratio = mn / mb;
        rows.push(Row {
            dataset: dataset.into(),
            scenario: scenario.into(),
            metric,
            base_median: mb,
            new_median: mn,
            ratio,
            ci,
            p: mann_whitney(&xn, &xb).p,
            verdict: verdict(ratio, ci, threshold),
        });
    }
    rows
}

fn two_runs(args: &CompareArgs, base: &Path, new: &Path) -> Result<i32, CompareError> {
    let (bn, nn) = (base.display().to_string(), new.display().to_string());
    let b = load_run(base)?;
    let n = load_run(new)?;
    let rows = compare_runs(&b, &n, (&bn, &nn), args.threshold, args.force)?;
    println!(
        "base {bn} (commit {}), new {nn} (commit {}), threshold {:.1} %",
        short_commit(&b.git_commit),
        short_commit(&n.git_commit),
        args.threshold * 100.0
    );
    print!("{}", report::text_table(&rows));
    if let Some(md) = &args.markdown {
        let text = report::markdown_table(&rows, args.threshold);
        if md.as_os_str() == "-" {
            print!("{text}");
        } else {
            json::write_atomic(md, text.as_bytes())
                .map_err(|source| CompareError::Write { file: md.display().to_string(), source })?;
        }
    }
    let slower: Vec<String> = rows
        .iter()
        .filter(|r| r.verdict == Verdict::Slower)
        .map(|r| format!("{}/{} {}", r.dataset, r.scenario, r.metric))
        .collect();
    if slower.is_empty() {
        println!("no metric is slower beyond {:.1} %", args.threshold * 100.0);
        Ok(0)
    } else {
        println!("slower beyond {:.1} %: {}", args.threshold * 100.0, slower.join(", "));
        Ok(1)
    }
}

/// A result file, or a folder of them pooled.
fn load_run(path: &Path) -> Result<BenchFile, CompareError> {
    if path.is_dir() {
        pool::load_dir(path).map_err(|e| match e {
            LoadError::Schema(e) => CompareError::Schema(e),
            LoadError::Pool(e) => CompareError::Pool(e),
        })
    } else {
        Ok(json::load(path)?)
    }
}

fn short_commit(c: &str) -> &str {
    &c[..c.len().min(10)]
}

fn dispatch(args: &CompareArgs) -> Result<i32, CompareError> {
    match (&args.history, &args.base, &args.new) {
        (Some(dir), None, None) => history::history(args, dir),
        (None, Some(b), Some(n)) => two_runs(args, b, n),
        _ => Err(CompareError::Usage(
            "expected two results (loupe compare BASE.json NEW.json, each a file or a folder of one build's results) or --history DIR".into(),
        )),
    }
}

/// `loupe compare`; returns the exit status.
pub fn run(args: &CompareArgs) -> i32 {
    match dispatch(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("loupe compare: {e}");
            2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::json::tests_support::{noisy, synthetic, write};
    use crate::bench::stats::Rng;

    fn args(base: PathBuf, new: PathBuf) -> CompareArgs {
        CompareArgs {
            base: Some(base),
            new: Some(new),
            threshold: 0.05,
            markdown: None,
            force: false,
            history: None,
            output: None,
            metric: json::GPU_FRAME.into(),
        }
    }

    #[test]
    fn thresholds_and_verdicts() {
        assert_eq!(parse_threshold("3%"), Ok(0.03));
        assert_eq!(parse_threshold("0.03"), Ok(0.03));
        assert!(parse_threshold("-1%").is_err() && parse_threshold("x").is_err());
        assert_eq!(verdict(1.10, (1.08, 1.12), 0.05), Verdict::Slower);
        assert_eq!(verdict(1.10, (0.98, 1.2), 0.05), Verdict::Same);
        assert_eq!(verdict(1.03, (1.02, 1.04), 0.05), Verdict::Same);
        assert_eq!(verdict(0.90, (0.88, 0.92), 0.05), Verdict::Faster);
    }

    /// The three cases on synthetic files, through the same entry
    /// point as the command line.
    #[test]
    fn slowdown_exits_1_identical_exits_0_mismatch_exits_2() {
        let dir = std::env::temp_dir().join(format!("loupe-compare-unit-{}", std::process::id()));
        let mut rng = Rng::new(11);
        let base = synthetic(&[("plain", noisy(&mut rng, 30, 20.0))]);
        let same = synthetic(&[("plain", noisy(&mut rng, 30, 20.0))]);
        let slow = synthetic(&[("plain", noisy(&mut rng, 30, 22.0))]);
        let (pb, ps, pl) =
            (write(&dir, "base.json", &base), write(&dir, "same.json", &same), write(&dir, "slow.json", &slow));
        assert_eq!(run(&args(pb.clone(), ps)), 0);
        assert_eq!(run(&args(pb.clone(), pl.clone())), 1);
        let rows = compare_runs(&base, &slow, ("b", "n"), 0.05, false).unwrap();
        let r = rows.iter().find(|r| r.metric == "raycast").unwrap();
        assert!(r.ci.0 < 1.1 && 1.1 < r.ci.1 && r.p < 1e-6, "{r:?}");
        // A different scene is refused, naming the field that differs.
        let mut other = slow.clone();
        let res = &mut other.groups[0].results[0];
        res.scene.quality.step_voxels = 0.25;
        res.scene_hash = res.scene.hash(&res.params);
        let po = write(&dir, "other.json", &other);
        assert_eq!(run(&args(pb.clone(), po.clone())), 2);
        let e = compare_runs(&base, &other, ("b", "n"), 0.05, false).unwrap_err().to_string();
        assert!(e.contains("scenes differ") && e.contains("scene.quality.step_voxels: 0.5 vs 0.25"), "{e}");
        assert_eq!(run(&CompareArgs { force: true, ..args(pb.clone(), po) }), 1);
        let mut dev = same.clone();
        dev.device.name = "another GPU".into();
        let e = compare_runs(&base, &dev, ("b", "n"), 0.05, false).unwrap_err().to_string();
        assert!(e.contains("different devices"), "{e}");
        assert_eq!(run(&args(pb, dir.join("missing.json"))), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
