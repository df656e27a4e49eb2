//! Pooling result files of one build into one result: `ci/bench` runs the
//! base and the new binary in alternating blocks (base new new base …), so
//! each side's frames come in several files; `loupe compare` given a folder
//! pools that folder's files before it compares.
//!
//! Only like with like is pooled: one device, one commit, and per dataset
//! and scenario one scene hash and one list of passes, per dataset one
//! `--scene` file (path and hash). Groups with the same
//! dataset and members are joined round after round (their variant/base
//! ratios stay paired within a round); other groups are kept as they are.

use std::path::Path;

use super::json::{self, BenchFile, Group, SchemaError};

/// Why files do not pool.
#[derive(Debug, thiserror::Error)]
#[error("{dir}: cannot pool the results: {why}")]
pub struct PoolError {
    pub dir: String,
    pub why: String,
}

#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(transparent)]
    Schema(#[from] SchemaError),
    #[error(transparent)]
    Pool(#[from] PoolError),
}

/// Every `.json` file in `dir`, in name order, pooled.
pub fn load_dir(dir: &Path) -> Result<BenchFile, LoadError> {
    let name = dir.display().to_string();
    let err = |why: String| PoolError { dir: name.clone(), why };
    let entries = std::fs::read_dir(dir).map_err(|e| err(format!("cannot read the folder: {e}")))?;
    let mut paths: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(err("expected .json result files (schema loupe-bench/1), found none".into()).into());
    }
    let files = paths.iter().map(|p| json::load(p)).collect::<Result<Vec<_>, _>>()?;
    Ok(pool(files, &name)?)
}

/// One result holding every file's frames, its summaries, ratios and
/// efficiencies computed again over the pooled frames.
pub fn pool(files: Vec<BenchFile>, dir: &str) -> Result<BenchFile, PoolError> {
    let err = |why: String| PoolError { dir: dir.into(), why };
    let mut files = files.into_iter();
    let mut out = files.next().ok_or_else(|| err("no files".into()))?;
    for f in files {
        if f.device.identity() != out.device.identity() {
            return Err(err(format!("devices differ: {} and {}", out.device.identity(), f.device.identity())));
        }
        if f.git_commit != out.git_commit {
            return Err(err(format!("commits differ: {} and {}", out.git_commit, f.git_commit)));
        }
        out.created_unix_s = out.created_unix_s.min(f.created_unix_s);
        out.validation_messages.extend(f.validation_messages);
        for s in f.skipped {
            if !out.skipped.contains(&s) {
                out.skipped.push(s);
            }
        }
        for s in f.settings.scenarios {
            if !out.settings.scenarios.contains(&s) {
                out.settings.scenarios.push(s);
            }
        }
        for p in f.settings.scene_files {
            if !out.settings.scene_files.contains(&p) {
                out.settings.scene_files.push(p);
            }
        }
        for g in f.groups {
            if let Some(o) = out.groups.iter().find(|o| o.dataset == g.dataset && o.scene_file != g.scene_file) {
                let hash = |x: &Group| x.scene_file.as_ref().map_or("none".to_string(), |f| f.hash.clone());
                return Err(err(format!(
                    "{}: the scene file differs between files ({} vs {})",
                    g.dataset,
                    hash(o),
                    hash(&g)
                )));
            }
            for r in &g.results {
                let same = out.groups.iter().filter(|o| o.dataset == g.dataset).flat_map(|o| &o.results);
                if let Some(o) = same.into_iter().find(|o| o.scenario == r.scenario) {
                    if o.scene_hash != r.scene_hash || o.passes != r.passes {
                        return Err(err(format!(
                            "{}/{}: the scenes or passes differ between files ({} vs {})",
                            g.dataset, r.scenario, o.scene_hash, r.scene_hash
                        )));
                    }
                }
            }
            match out.groups.iter_mut().find(|o| o.dataset == g.dataset && o.members == g.members) {
                Some(o) => append(o, g),
                None => out.groups.push(g),
            }
        }
    }
    out.settings.frames = None;
    for g in &mut out.groups {
        for r in &mut g.results {
            r.metrics = json::summarize_frames(&r.passes, &r.frames);
            r.nonfinite_pixels = r.frames.iter().map(|f| f.nonfinite).sum();
        }
        g.ratios = json::ratios_of(&g.dataset, &g.results);
        g.efficiency = g.implied_efficiency();
    }
    Ok(out)
}

/// `g`'s rounds after `into`'s; members match, so results line up.
fn append(into: &mut Group, g: Group) {
    let offset = into.rounds;
    for (o, r) in into.results.iter_mut().zip(g.results) {
        o.frames.extend(r.frames.into_iter().map(|mut f| {
            f.index += offset;
            f
        }));
        o.setup_ms = o.setup_ms.max(r.setup_ms);
    }
    into.rounds += g.rounds;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::json::tests_support::{synthetic, with_efficiency};

    #[test]
    fn pooling_joins_rounds_and_recomputes_everything() {
        let a = with_efficiency(synthetic(&[("plain", vec![10.0, 12.0]), ("roofline", vec![5.0, 6.0])]));
        let b = with_efficiency(synthetic(&[("plain", vec![20.0]), ("roofline", vec![16.0])]));
        let p = pool(vec![a.clone(), b], "d").unwrap();
        let g = &p.groups[0];
        assert_eq!(g.rounds, 3);
        let plain = &g.results[0];
        assert_eq!(plain.frames.iter().map(|f| f.index).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!(plain.metrics["raycast"].n, 3);
        assert_eq!(plain.metrics["raycast"].median, 12.0);
        assert_eq!(g.efficiency["plain"].per_pair, [0.5, 0.5, 0.8]);
        assert_eq!(g.efficiency["plain"].median, 0.5);
        // The pooled file passes the reader's own checks.
        let text = serde_json::to_string(&p).unwrap();
        assert_eq!(json::parse(&text, "pooled").unwrap(), p);

        // Another commit, or another scene under the same name, is refused.
        let mut c = a.clone();
        c.git_commit = "f".repeat(40);
        assert!(pool(vec![a.clone(), c], "d").unwrap_err().to_string().contains("commits differ"));
        let mut c = a.clone();
        c.groups[0].results[0].scene_hash = "fnv1a64:0".into();
        let e = pool(vec![a.clone(), c], "d").unwrap_err().to_string();
        assert!(e.contains("d: cannot pool") && e.contains("phantom/plain"), "{e}");
        // So is another --scene file's contents under the same path.
        let scene_file = |hash: &str| Some(json::SceneFile { path: "s.toml".into(), hash: hash.into() });
        let (mut c, mut d) = (a.clone(), a.clone());
        c.groups[0].scene_file = scene_file("fnv1a64:1");
        d.groups[0].scene_file = scene_file("fnv1a64:2");
        assert!(pool(vec![c.clone(), c.clone()], "d").is_ok());
        let e = pool(vec![c, d], "d").unwrap_err().to_string();
        assert!(e.contains("scene file differs") && e.contains("fnv1a64:2"), "{e}");
        // Groups of other members are kept beside each other.
        let other = synthetic(&[("plain", vec![9.0])]);
        let p = pool(vec![a, other], "d").unwrap();
        assert_eq!(p.groups.len(), 2);
    }
}
