//! The history store: plain JSON files in a folder that a CI artifact or a
//! git branch can carry. `loupe history add` splits a `loupe-bench/1`
//! result into one entry per dataset/scenario and files it under its key
//! (device identity, dataset, scenario), one file per commit, dated by the
//! commit's date from git. A key's `key.json` pins what every entry under
//! it must share (bench schema, scene hash, `--scene` file, passes, base),
//! so a series never joins unlike runs. Reads result files through
//! [`crate::bench::json`]; writes only inside the store, atomically.
//!
//! ```text
//! STORE/loupe-history.json                       {"schema": "loupe-history/1"}
//! STORE/series/DEVICE/DATASET/SCENARIO/key.json  SeriesKey
//! STORE/series/DEVICE/DATASET/SCENARIO/commits/COMMIT.json  Entry
//! ```
//! (each path part a readable slug plus a short hash of the full name.)

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::bench::json::{self, BenchFile, DeviceInfo, HostInfo, ScenarioResult, SceneFile, SchemaError};
use crate::bench::scene_info::{fnv1a64, FNV_OFFSET};
use crate::bench::stats::RatioStats;

/// The string stored under `schema` in the store's files.
pub const STORE_SCHEMA: &str = "loupe-history/1";
const MARKER: &str = "loupe-history.json";

/// What every entry of one series shares; `key.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesKey {
    pub schema: String,
    /// The result files' schema (`loupe-bench/1`).
    pub bench_schema: String,
    /// `DeviceInfo::identity`: name, driver and API version.
    pub device: String,
    pub dataset: String,
    pub scenario: String,
    pub base: Option<String>,
    pub scene_hash: String,
    pub scene_file: Option<SceneFile>,
    pub passes: Vec<String>,
}

impl SeriesKey {
    /// "device / dataset / scenario", as errors and pages name the key.
    pub fn label(&self) -> String {
        format!("{} / {} / {}", self.device, self.dataset, self.scenario)
    }
}

/// One commit of one series; `commits/COMMIT.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    pub schema: String,
    pub commit: String,
    /// The commit's committer date (git `%ct`, `%cI`).
    pub commit_unix_s: i64,
    pub commit_date: String,
    /// When the bench ran.
    pub created_unix_s: u64,
    /// The result file it came from, as given to `history add`.
    pub source: String,
    pub loupe_version: String,
    pub device_info: DeviceInfo,
    pub host: HostInfo,
    pub result: ScenarioResult,
    /// This scenario's ratio to its base per metric (empty for a base).
    pub ratios: BTreeMap<String, RatioStats>,
    /// Roofline / raycast of this scenario, where its group ran the roofline.
    pub efficiency: Option<RatioStats>,
}

/// One key and its entries, oldest commit first.
#[derive(Clone, Debug)]
pub struct Series {
    pub dir: PathBuf,
    pub key: SeriesKey,
    pub entries: Vec<Entry>,
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error(transparent)]
    Schema(#[from] SchemaError),
    #[error("{file}: {key}: {field} is {found} in the result but {stored} in the store; a series holds like runs only (a changed scene or schema needs a new scene file name or another store)")]
    Mismatch { file: String, key: String, field: String, stored: String, found: String },
    #[error("{file}: {key}: commit {commit} is already in the store with another result (--replace to replace it)")]
    Duplicate { file: String, key: String, commit: String },
    #[error("{file}: git_commit: expected the commit the bench ran at, found \"unknown\" (run loupe bench inside the git checkout)")]
    NoCommit { file: String },
    #[error("{file}: commit {commit}: cannot read its date from git in {repo}: {why} (fetch the history, e.g. fetch-depth 0, or give --date)")]
    Git { file: String, commit: String, repo: String, why: String },
    #[error("{file}: {why}")]
    Bad { file: String, why: String },
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
}

fn io(file: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io { file: file.display().to_string(), source }
}

/// A path part: lowercase letters, digits and '-' from `name`, then the
/// start of its hash, so that names that slug alike stay apart.
pub fn slug(name: &str) -> String {
    let mut s = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') && !s.is_empty() {
            s.push('-');
        }
    }
    let s: String = s.trim_end_matches('-').chars().take(40).collect();
    format!("{s}-{:08x}", fnv1a64(name.as_bytes(), FNV_OFFSET) as u32)
}

/// Where a key's files live inside the store.
pub fn series_dir(store: &Path, device: &str, dataset: &str, scenario: &str) -> PathBuf {
    store.join("series").join(slug(device)).join(slug(dataset)).join(slug(scenario))
}

/// The commit's date as (unix seconds, ISO 8601), from `git show` in `repo`.
pub fn commit_date(repo: &Path, commit: &str) -> Result<(i64, String), String> {
    let out = std::process::Command::new("git")
        .arg("-C")
        .arg(repo)
        .args(["show", "-s", "--format=%ct%n%cI", &format!("{commit}^{{commit}}"), "--"])
        .output()
        .map_err(|e| format!("cannot run git: {e}"))?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).trim().to_string());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    let unix = lines.next().and_then(|l| l.trim().parse::<i64>().ok());
    match (unix, lines.next()) {
        (Some(u), Some(iso)) => Ok((u, iso.trim().to_string())),
        _ => Err(format!("unexpected output {text:?}")),
    }
}

/// `--date`: the commit's date as unix seconds, for a commit the git
/// checkout does not hold (a shallow clone).
pub fn parse_date(s: &str) -> Result<(i64, String), String> {
    s.trim()
        .parse::<i64>()
        .map(|u| (u, format!("@{u}")))
        .map_err(|_| format!("expected the commit date as unix seconds, found {s:?}"))
}

/// The entries a result files, with their keys (nothing written).
pub fn entries_of(b: &BenchFile, source: &str, date: (i64, String)) -> Vec<(SeriesKey, Entry)> {
    let device = b.device.identity();
    let mut out = Vec::new();
    for g in &b.groups {
        for r in &g.results {
            let key = SeriesKey {
                schema: STORE_SCHEMA.into(),
                bench_schema: b.schema.clone(),
                device: device.clone(),
                dataset: g.dataset.clone(),
                scenario: r.scenario.clone(),
                base: r.base.clone(),
                scene_hash: r.scene_hash.clone(),
                scene_file: g.scene_file.clone(),
                passes: r.passes.clone(),
            };
            let ratios = r
                .base
                .as_ref()
                .and_then(|base| g.ratios.get(&format!("{}/{base}", r.scenario)))
                .cloned()
                .unwrap_or_default();
            let entry = Entry {
                schema: STORE_SCHEMA.into(),
                commit: b.git_commit.clone(),
                commit_unix_s: date.0,
                commit_date: date.1.clone(),
                created_unix_s: b.created_unix_s,
                source: source.into(),
                loupe_version: b.loupe_version.clone(),
                device_info: b.device.clone(),
                host: b.host.clone(),
                result: r.clone(),
                ratios,
                efficiency: g.efficiency.get(&r.scenario).cloned(),
            };
            out.push((key, entry));
        }
    }
    out
}

/// The first field where a result's key differs from the stored one.
fn key_mismatch(stored: &SeriesKey, new: &SeriesKey) -> Option<(&'static str, String, String)> {
    let show = |v: &dyn std::fmt::Debug| format!("{v:?}");
    let fields: [(&str, String, String); 5] = [
        ("schema", show(&stored.bench_schema), show(&new.bench_schema)),
        ("scene_hash", show(&stored.scene_hash), show(&new.scene_hash)),
        ("scene_file", show(&stored.scene_file), show(&new.scene_file)),
        ("passes", show(&stored.passes), show(&new.passes)),
        ("base", show(&stored.base), show(&new.base)),
    ];
    fields.into_iter().find(|(_, a, b)| a != b)
}

/// What `add` did per key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Filed {
    New,
    Replaced,
    Unchanged,
}

/// Files results (source name, result, commit date) into the store. Every
/// key of every result is checked, against the store and against the
/// results before it, before anything is written, so a refused result
/// leaves the store as it was.
pub fn add_all(
    store: &Path,
    results: &[(String, BenchFile, (i64, String))],
    replace: bool,
) -> Result<Vec<(SeriesKey, Filed)>, StoreError> {
    check_marker(store)?;
    // What the store will hold once the results before are filed.
    let mut keys: BTreeMap<PathBuf, SeriesKey> = BTreeMap::new();
    let mut planned: BTreeMap<PathBuf, (Entry, Filed, SeriesKey)> = BTreeMap::new();
    for (source, b, date) in results {
        if b.git_commit == "unknown" {
            return Err(StoreError::NoCommit { file: source.clone() });
        }
        for (key, entry) in entries_of(b, source, date.clone()) {
            let dir = series_dir(store, &key.device, &key.dataset, &key.scenario);
            let key_file = dir.join("key.json");
            let stored = match keys.get(&dir) {
                Some(k) => Some(k.clone()),
                None if key_file.exists() => Some(read_json::<SeriesKey>(&key_file)?),
                None => None,
            };
            if let Some((field, s, f)) = stored.as_ref().and_then(|st| key_mismatch(st, &key)) {
                return Err(StoreError::Mismatch {
                    file: source.clone(),
                    key: key.label(),
                    field: field.into(),
                    stored: s,
                    found: f,
                });
            }
            let entry_file = dir.join("commits").join(format!("{}.json", entry.commit));
            let old = match planned.get(&entry_file) {
                Some(p) => Some(p.0.clone()),
                None if entry_file.exists() => Some(read_json::<Entry>(&entry_file)?),
                None => None,
            };
            let filed = match old {
                None => Filed::New,
                Some(o) if o.result == entry.result && o.created_unix_s == entry.created_unix_s => Filed::Unchanged,
                Some(_) if replace => Filed::Replaced,
                Some(_) => {
                    return Err(StoreError::Duplicate { file: source.clone(), key: key.label(), commit: entry.commit })
                }
            };
            keys.insert(dir, key.clone());
            planned.insert(entry_file, (entry, filed, key));
        }
    }
    let marker = store.join(MARKER);
    if !marker.exists() {
        write_json(&marker, &serde_json::json!({ "schema": STORE_SCHEMA }))?;
    }
    let mut done = Vec::new();
    for (entry_file, (entry, filed, key)) in planned {
        if filed != Filed::Unchanged {
            let dir = entry_file.parent().and_then(Path::parent).expect("DIR/commits/COMMIT.json");
            write_json(&dir.join("key.json"), &key)?;
            write_json(&entry_file, &entry)?;
        }
        done.push((key, filed));
    }
    Ok(done)
}

/// A folder that exists must be a store (or empty) before it is written to.
fn check_marker(store: &Path) -> Result<(), StoreError> {
    let marker = store.join(MARKER);
    if marker.exists() {
        let v: serde_json::Value = read_json(&marker)?;
        if v.get("schema").and_then(|s| s.as_str()) != Some(STORE_SCHEMA) {
            return Err(StoreError::Bad {
                file: marker.display().to_string(),
                why: format!("schema: expected \"{STORE_SCHEMA}\", found {}", v.get("schema").unwrap_or(&v)),
            });
        }
    } else if store.is_dir() && std::fs::read_dir(store).map_err(io(store))?.next().is_some() {
        return Err(StoreError::Bad {
            file: store.display().to_string(),
            why: format!("not a history store (no {MARKER}) and not empty"),
        });
    }
    Ok(())
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, StoreError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text).map_err(|e| StoreError::Bad { file: path.display().to_string(), why: e.to_string() })
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), StoreError> {
    let text = serde_json::to_vec_pretty(value).expect("store files serialize");
    json::write_atomic(path, &text).map_err(io(path))
}

fn subdirs(dir: &Path) -> Result<Vec<PathBuf>, StoreError> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    v.sort();
    Ok(v)
}

/// Every series in the store, each oldest commit first (by commit date,
/// then by when the bench ran). Any file that does not parse is an error
/// naming it.
pub fn load(store: &Path) -> Result<Vec<Series>, StoreError> {
    let marker = store.join(MARKER);
    if !marker.is_file() {
        return Err(StoreError::Bad {
            file: store.display().to_string(),
            why: format!("expected a history store (a folder with {MARKER}; loupe history add makes one)"),
        });
    }
    check_marker(store)?;
    let mut out = Vec::new();
    let root = store.join("series");
    if !root.is_dir() {
        return Ok(out);
    }
    for device in subdirs(&root)? {
        for dataset in subdirs(&device)? {
            for dir in subdirs(&dataset)? {
                let key: SeriesKey = read_json(&dir.join("key.json"))?;
                let mut entries = Vec::new();
                let commits = dir.join("commits");
                let mut files: Vec<PathBuf> = std::fs::read_dir(&commits)
                    .map_err(io(&commits))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "json"))
                    .collect();
                files.sort();
                for f in files {
                    let e: Entry = read_json(&f)?;
                    if e.result.scene_hash != key.scene_hash || e.schema != STORE_SCHEMA {
                        return Err(StoreError::Bad {
                            file: f.display().to_string(),
                            why: format!("does not belong to {} (scene hash or schema differs)", key.label()),
                        });
                    }
                    entries.push(e);
                }
                entries.sort_by(|a, b| {
                    (a.commit_unix_s, a.created_unix_s, &a.commit).cmp(&(b.commit_unix_s, b.created_unix_s, &b.commit))
                });
                out.push(Series { dir, key, entries });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
#[path = "store_tests.rs"]
pub(crate) mod tests;
