//! `loupe compare --history DIR`: every `loupe-bench/1` result in a
//! folder, oldest first, one line per dataset/scenario and scene with its
//! p5–p95 band, plotted run after run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::compare::{CompareArgs, CompareError};
use super::json::{self, BenchFile};
use super::plot::{self, HistoryPoint, Series};

/// Reads every `loupe-bench/1` file in `dir` (others are reported and
/// skipped), oldest first.
pub fn load_history(dir: &Path) -> Result<Vec<(PathBuf, BenchFile)>, CompareError> {
    let err = |why: String| CompareError::History { dir: dir.display().to_string(), why };
    let entries = std::fs::read_dir(dir).map_err(|e| err(format!("cannot read the folder: {e}")))?;
    let mut runs = Vec::new();
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    for p in paths {
        match json::load(&p) {
            Ok(b) => runs.push((p, b)),
            Err(e) => eprintln!("loupe compare: skipping {e}"),
        }
    }
    if runs.is_empty() {
        return Err(err("expected .json files of schema loupe-bench/1, found none".into()));
    }
    runs.sort_by(|a, b| a.1.created_unix_s.cmp(&b.1.created_unix_s).then_with(|| a.0.cmp(&b.0)));
    Ok(runs)
}

/// One series per dataset/scenario and scene: (run index, median, p5,
/// p95). A name whose scene changed between runs gets one series per
/// scene, labelled with the start of its hash, so unlike runs are not joined.
pub fn history_series(runs: &[(PathBuf, BenchFile)], metric: &str) -> Vec<Series> {
    let mut by_key: BTreeMap<(String, String), Vec<HistoryPoint>> = BTreeMap::new();
    for (i, (_, b)) in runs.iter().enumerate() {
        for g in &b.groups {
            for r in &g.results {
                if let Some(s) = r.metrics.get(metric).filter(|s| s.n > 0) {
                    let key = (format!("{}/{}", g.dataset, r.scenario), r.scene_hash.clone());
                    by_key.entry(key).or_default().push((i, s.median, s.p5, s.p95));
                }
            }
        }
    }
    let scenes = |name: &str| by_key.keys().filter(|k| k.0 == name).count();
    by_key
        .iter()
        .map(|((name, hash), points)| {
            let name = if scenes(name) > 1 {
                format!("{name} [{}]", hash.trim_start_matches("fnv1a64:").chars().take(6).collect::<String>())
            } else {
                name.clone()
            };
            Series { name, points: points.clone() }
        })
        .collect()
}

/// A run's label on the history plot: its commit, or its file's name.
fn run_label(path: &Path, b: &BenchFile) -> String {
    if b.git_commit != "unknown" {
        b.git_commit.chars().take(7).collect()
    } else {
        path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned())
    }
}

pub fn history(args: &CompareArgs, dir: &Path) -> Result<i32, CompareError> {
    let runs = load_history(dir)?;
    let series = history_series(&runs, &args.metric);
    let labels: Vec<String> = runs.iter().map(|(p, b)| run_label(p, b)).collect();
    println!("{} runs in {}; {} (median ms, by run):", runs.len(), dir.display(), args.metric);
    for s in &series {
        let v: Vec<String> = s.points.iter().map(|p| format!("{}:{:.3}", labels[p.0], p.1)).collect();
        println!("  {:<28} {}", s.name, v.join("  "));
    }
    let out = args.output.clone().unwrap_or_else(|| dir.join("history.png"));
    let device = runs.last().map(|r| r.1.device.name.clone()).unwrap_or_default();
    plot::history_png(
        &out,
        &format!("{} per run — {device}", args.metric),
        &labels,
        &series,
        &format!("{} (ms)", args.metric),
    )?;
    println!("wrote {}", out.display());
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::json::tests_support::{noisy, synthetic, write};
    use crate::bench::stats::Rng;

    #[test]
    fn history_orders_runs_by_time() {
        let dir = std::env::temp_dir().join(format!("loupe-history-unit-{}", std::process::id()));
        let mut rng = Rng::new(9);
        for (i, m) in [12.0, 10.0, 11.0].iter().enumerate() {
            let mut b = synthetic(&[("plain", noisy(&mut rng, 5, *m))]);
            b.created_unix_s = 1000 - i as u64;
            write(&dir, &format!("run{i}.json"), &b);
        }
        std::fs::write(dir.join("notes.json"), "{}").unwrap();
        let mut changed = synthetic(&[("plain", noisy(&mut rng, 5, 30.0))]);
        changed.created_unix_s = 2000;
        let r = &mut changed.groups[0].results[0];
        r.scene.width = 64;
        r.scene_hash = r.scene.hash(&r.params);
        write(&dir, "run3.json", &changed);
        let runs = load_history(&dir).unwrap();
        assert_eq!(runs.len(), 4);
        assert!(runs[0].0.ends_with("run2.json") && runs[3].0.ends_with("run3.json"));
        let mut s = history_series(&runs, "raycast");
        assert_eq!(s.len(), 2, "one series per scene");
        s.sort_by_key(|x| x.points.len());
        assert!(s[0].name.starts_with("phantom/plain ["), "{}", s[0].name);
        assert_eq!(s[0].points.iter().map(|p| p.0).collect::<Vec<_>>(), [3]);
        assert_eq!(s[1].points.iter().map(|p| p.0).collect::<Vec<_>>(), [0, 1, 2]);
        assert!((s[1].points[0].1 - 11.0).abs() < 1.0);
        assert_eq!(run_label(&runs[0].0, &runs[0].1), "0123456");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
