//! `loupe history add|site|check`: frame-timing regression runs across
//! machines and commits. Results of `loupe bench` (one per CI job of a
//! matrix over scene files and runners) are filed in a store of plain JSON
//! files ([`store`]), rendered as a static site ([`site`], plots from
//! [`plot`]), and checked for steps over the whole series
//! ([`changepoint`]), not only against the previous commit.
//!
//! Exit status of every subcommand: 2 on bad input (unreadable or
//! mismatched results, a folder that is not a store); `check` exits 1 when
//! the latest commit of some series regressed beyond the threshold, 0
//! otherwise. Reads and writes only the store, the site folder and the
//! result files named; runs `git show` for commit dates.

pub mod changepoint;
pub mod plot;
pub mod site;
pub mod store;

use std::path::PathBuf;

use crate::bench::compare::{compare_results, parse_threshold, Verdict};
use crate::bench::json::{self, GPU_FRAME};
use crate::bench::stats::seed_for;
use changepoint::{Point, Settings, Step};
use store::{Series, StoreError};

#[derive(clap::Subcommand, Debug)]
pub enum HistoryCommand {
    /// File bench results (loupe-bench/1) into a store, by device, dataset, scenario and commit.
    Add(AddArgs),
    /// Write the store as static HTML pages with SVG plots (opens from the file system).
    Site(SiteArgs),
    /// Exit 1 when the latest commit of a series regressed beyond the threshold, 0 otherwise.
    Check(CheckArgs),
}

#[derive(clap::Args, Debug)]
pub struct AddArgs {
    /// Result files of `loupe bench --json`.
    #[arg(required = true, value_name = "RESULT.json")]
    pub results: Vec<PathBuf>,
    /// The store folder (made if missing).
    #[arg(long, value_name = "DIR")]
    pub store: PathBuf,
    /// The git checkout whose history dates the commits.
    #[arg(long, value_name = "DIR", default_value = ".")]
    pub git: PathBuf,
    /// The commit's date as unix seconds, where the checkout lacks the commit.
    #[arg(long, value_name = "UNIX_S", value_parser = store::parse_date)]
    pub date: Option<(i64, String)>,
    /// Replace an entry already filed for the same commit and key.
    #[arg(long)]
    pub replace: bool,
}

/// How a series is judged, shared by `site` and `check`.
#[derive(clap::Args, Debug, Clone)]
pub struct JudgeArgs {
    /// The smallest step that counts, and `compare`'s threshold: "5%" or 0.05.
    #[arg(long, default_value = "5%", value_parser = parse_threshold)]
    pub threshold: f64,
    /// The step statistic's critical value (larger: fewer false alarms, later detection).
    #[arg(long, default_value_t = changepoint::DEFAULT_Z)]
    pub z: f64,
    /// A step older than this many commits no longer fails `check`.
    #[arg(long, default_value_t = 20)]
    pub window: usize,
    /// The metric the steps are found in.
    #[arg(long, default_value = GPU_FRAME)]
    pub metric: String,
}

#[derive(clap::Args, Debug)]
pub struct SiteArgs {
    #[arg(long, value_name = "DIR")]
    pub store: PathBuf,
    /// The site folder (index.html and one page per series).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    #[command(flatten)]
    pub judge: JudgeArgs,
}

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    #[arg(long, value_name = "DIR")]
    pub store: PathBuf,
    #[command(flatten)]
    pub judge: JudgeArgs,
}

/// A series judged: its points, steps and where `compare` would have failed.
#[derive(Clone, Debug)]
pub struct Judged<'a> {
    pub series: &'a Series,
    /// Per entry, the metric's median and frames (None where it lacks the metric).
    pub points: Vec<Option<Point>>,
    /// Steps, indices into `entries`.
    pub steps: Vec<Step>,
    /// Per entry, the metrics `compare` against the previous commit finds
    /// slower (empty unless asked for: it costs a bootstrap per metric).
    pub compare_slower: Vec<Vec<String>>,
    /// The step that makes the latest commit a regression.
    pub regression: Option<Step>,
}

/// Judges a series; with `pairwise`, also what `compare` says of each commit.
pub fn judge<'a>(series: &'a Series, j: &JudgeArgs, pairwise: bool) -> Judged<'a> {
    let e = &series.entries;
    let points: Vec<Option<Point>> = e
        .iter()
        .map(|en| {
            let s = en.result.metrics.get(&j.metric).filter(|s| s.n > 0)?;
            let frames = en.result.series(&j.metric).into_iter().filter(|x| x.is_finite()).collect();
            Some(Point { median: s.median, frames })
        })
        .collect();
    // Steps only over commits that have the metric; indices mapped back.
    let have: Vec<usize> = (0..e.len()).filter(|&i| points[i].is_some()).collect();
    let dense: Vec<Point> = have.iter().filter_map(|&i| points[i].clone()).collect();
    let settings = Settings { threshold: j.threshold, z: j.z };
    let mut steps = changepoint::steps(&dense, settings, seed_for(&series.key.label()));
    let regression = changepoint::latest_regression(&steps, dense.len(), j.window).cloned();
    let regression = regression.map(|s| Step { at: have[s.at], ..s });
    for s in &mut steps {
        s.at = have[s.at];
    }
    let k = &series.key;
    let compare_slower = (0..e.len())
        .map(|i| {
            if i == 0 || !pairwise {
                return Vec::new();
            }
            compare_results(&k.dataset, &k.scenario, &e[i - 1].result, &e[i].result, j.threshold)
                .into_iter()
                .filter(|r| r.verdict == Verdict::Slower)
                .map(|r| r.metric)
                .collect()
        })
        .collect();
    Judged { series, points, steps, compare_slower, regression }
}

fn add(a: &AddArgs) -> Result<i32, StoreError> {
    // Every file is read and dated before any is filed.
    let mut loaded = Vec::new();
    for p in &a.results {
        let name = p.display().to_string();
        let b = json::load(p)?;
        let date = match &a.date {
            Some(d) => d.clone(),
            None if b.git_commit == "unknown" => return Err(StoreError::NoCommit { file: name }),
            None => store::commit_date(&a.git, &b.git_commit).map_err(|why| StoreError::Git {
                file: name.clone(),
                commit: b.git_commit.clone(),
                repo: a.git.display().to_string(),
                why,
            })?,
        };
        loaded.push((name, b, date));
    }
    for (key, filed) in store::add_all(&a.store, &loaded, a.replace)? {
        let what = match filed {
            store::Filed::New => "filed",
            store::Filed::Replaced => "replaced",
            store::Filed::Unchanged => "already filed",
        };
        println!("{what}: {}", key.label());
    }
    Ok(0)
}

fn check(a: &CheckArgs) -> Result<i32, StoreError> {
    let all = store::load(&a.store)?;
    if all.is_empty() {
        return Err(StoreError::Bad { file: a.store.display().to_string(), why: "the store holds no series".into() });
    }
    let mut regressed = Vec::new();
    for s in &all {
        let j = judge(s, &a.judge, false);
        let latest = s.entries.last().map_or("none".into(), |e| e.commit.chars().take(12).collect::<String>());
        match &j.regression {
            Some(st) => {
                println!(
                    "REGRESSED {}: {} {:.3} → {:.3} ms (×{:.3}, 95% CI [{:.3}, {:.3}]) since {} ({} commits ago), latest {latest}",
                    s.key.label(),
                    a.judge.metric,
                    st.before,
                    st.after,
                    st.ratio,
                    st.ci.0,
                    st.ci.1,
                    s.entries[st.at].commit.chars().take(12).collect::<String>(),
                    s.entries.len() - st.at,
                );
                regressed.push(s.key.label());
            }
            None => println!("ok {}: {} commits, latest {latest}", s.key.label(), s.entries.len()),
        }
    }
    if regressed.is_empty() {
        println!("no series regressed beyond {:.1} % at its latest commit", a.judge.threshold * 100.0);
        Ok(0)
    } else {
        println!("{} series regressed beyond {:.1} %", regressed.len(), a.judge.threshold * 100.0);
        Ok(1)
    }
}

fn dispatch(c: &HistoryCommand) -> Result<i32, Box<dyn std::error::Error>> {
    Ok(match c {
        HistoryCommand::Add(a) => add(a)?,
        HistoryCommand::Site(a) => site::run(a)?,
        HistoryCommand::Check(a) => check(a)?,
    })
}

/// `loupe history …`; returns the exit status.
pub fn run(c: &HistoryCommand) -> i32 {
    match dispatch(c) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("loupe history: {e}");
            2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::history::store::tests::{small_store, temp_dir};

    fn judge_args() -> JudgeArgs {
        JudgeArgs { threshold: 0.05, z: changepoint::DEFAULT_Z, window: 20, metric: GPU_FRAME.into() }
    }

    fn check_status(store: &std::path::Path, window: usize) -> i32 {
        run(&HistoryCommand::Check(CheckArgs { store: store.into(), judge: JudgeArgs { window, ..judge_args() } }))
    }

    #[test]
    fn check_exits_1_on_a_regressed_latest_commit_0_on_a_steady_series_2_on_bad_input() {
        let dir = temp_dir("history-check");
        small_store(&dir.join("slow"), 1.15);
        assert_eq!(check_status(&dir.join("slow"), 20), 1);
        // The same step, older than the window, is no longer the latest commit's.
        assert_eq!(check_status(&dir.join("slow"), 3), 0);
        small_store(&dir.join("steady"), 1.0);
        assert_eq!(check_status(&dir.join("steady"), 20), 0);
        small_store(&dir.join("faster"), 0.8);
        assert_eq!(check_status(&dir.join("faster"), 20), 0);
        assert_eq!(check_status(&dir.join("missing"), 20), 2);
        let add = |results: Vec<PathBuf>| {
            run(&HistoryCommand::Add(AddArgs {
                results,
                store: dir.join("slow"),
                git: ".".into(),
                date: None,
                replace: false,
            }))
        };
        assert_eq!(add(vec![dir.join("missing.json")]), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
