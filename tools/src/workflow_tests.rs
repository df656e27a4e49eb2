//! The CI files of the regression matrix (.github/workflows/bench.yml and
//! .gitlab-ci.yml) parse as YAML, and every command their scripts run is
//! one that exists: `loupe` command lines parse with this binary's own
//! clap tree, `ci/` and `datasets-scripts/` scripts are executable files of
//! the repository, and the matrix names scene files that exist.

use std::collections::BTreeSet;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use clap::Parser;
use yaml_rust2::{Yaml, YamlLoader};

use super::Cli;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the workspace").to_path_buf()
}

fn load(rel: &str) -> Yaml {
    let path = root().join(rel);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut docs = YamlLoader::load_from_str(&text).unwrap_or_else(|e| panic!("{rel}: not YAML: {e}"));
    assert_eq!(docs.len(), 1, "{rel}: one YAML document");
    docs.remove(0)
}

fn strings(y: &Yaml, out: &mut Vec<String>) {
    match y {
        Yaml::String(s) => out.push(s.clone()),
        Yaml::Array(a) => a.iter().for_each(|v| strings(v, out)),
        _ => {}
    }
}

/// GitHub: every job's steps' `run`.
fn github_scripts(doc: &Yaml) -> Vec<String> {
    let jobs = doc["jobs"].as_hash().expect("bench.yml: jobs");
    let mut out = Vec::new();
    for job in jobs.values() {
        for step in job["steps"].as_vec().expect("bench.yml: every job has steps") {
            strings(&step["run"], &mut out);
        }
    }
    out
}

/// GitLab: every job's script, before_script and after_script (nested
/// lists flattened, as GitLab does).
fn gitlab_scripts(doc: &Yaml) -> Vec<String> {
    let mut out = Vec::new();
    for (name, job) in doc.as_hash().expect(".gitlab-ci.yml: a mapping") {
        if name.as_str().is_some_and(|n| n.starts_with('.')) || job.as_hash().is_none() {
            continue;
        }
        for k in ["before_script", "script", "after_script"] {
            strings(&job[k], &mut out);
        }
    }
    out
}

/// The simple commands of a script: lines joined at `\`, `${{ … }}` and
/// `$VAR` words replaced by a placeholder, cut at shell operators.
fn commands(script: &str) -> Vec<Vec<String>> {
    let mut text = script.replace("\\\n", " ");
    while let Some(a) = text.find("${{") {
        let b = text[a..].find("}}").map_or(text.len(), |b| a + b + 2);
        text.replace_range(a..b, "X");
    }
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split(" #").next().unwrap_or("");
        for part in line.split(['&', '|', ';']) {
            let words: Vec<String> = part
                .split_whitespace()
                .map(|w| w.trim_matches(|c| c == '"' || c == '\''))
                .map(|w| if w.contains('$') { "X".to_string() } else { w.to_string() })
                .collect();
            if !words.is_empty() {
                out.push(words);
            }
        }
    }
    out
}

fn is_loupe(word: &str) -> bool {
    word == "loupe" || word.ends_with("/loupe")
}

/// Checks every command of the file's scripts; returns the `loupe`
/// subcommand paths and the scripts it runs.
fn check_commands(rel: &str, scripts: &[String]) -> (BTreeSet<String>, BTreeSet<String>) {
    let (mut loupe, mut scripts_run) = (BTreeSet::new(), BTreeSet::new());
    for cmd in scripts.iter().flat_map(|s| commands(s)) {
        let Some(start) =
            cmd.iter().position(|w| is_loupe(w) || w.starts_with("ci/") || w.starts_with("datasets-scripts/"))
        else {
            continue;
        };
        let cmd = &cmd[start..];
        if is_loupe(&cmd[0]) {
            let args = std::iter::once("loupe".to_string()).chain(cmd[1..].iter().cloned());
            if let Err(e) = Cli::try_parse_from(args) {
                panic!("{rel}: `{}` is not a loupe command line: {e}", cmd.join(" "));
            }
            let path: Vec<&str> = cmd[1..].iter().take_while(|w| !w.starts_with('-')).map(String::as_str).collect();
            let depth = if path.first() == Some(&"history") { 2 } else { 1 };
            loupe.insert(path[..depth.min(path.len())].join(" "));
        } else {
            let file = root().join(&cmd[0]);
            let mode = std::fs::metadata(&file).map(|m| m.permissions().mode()).unwrap_or(0);
            assert!(mode & 0o111 != 0, "{rel}: runs {}, which is not an executable file of the repository", cmd[0]);
            scripts_run.insert(cmd[0].clone());
        }
    }
    (loupe, scripts_run)
}

fn scene_files_exist(rel: &str, scenes: &[String]) {
    assert!(scenes.len() >= 2, "{rel}: a matrix over scene files, found {scenes:?}");
    for s in scenes {
        assert!(s.starts_with("tools/scenes/") && root().join(s).is_file(), "{rel}: scene file {s} does not exist");
    }
}

fn expect_pipeline(rel: &str, loupe: &BTreeSet<String>, scripts: &BTreeSet<String>) {
    for sub in ["bench", "history add", "history site", "history check"] {
        assert!(loupe.contains(sub), "{rel}: expected a `loupe {sub}` step, found {loupe:?}");
    }
    assert!(scripts.contains("ci/setup"), "{rel}: expected ci/setup, found {scripts:?}");
}

#[test]
fn github_workflow_parses_and_runs_only_commands_that_exist() {
    let rel = ".github/workflows/bench.yml";
    let doc = load(rel);
    let (loupe, scripts) = check_commands(rel, &github_scripts(&doc));
    expect_pipeline(rel, &loupe, &scripts);
    let matrix = &doc["jobs"]["bench"]["strategy"]["matrix"];
    let mut scenes = Vec::new();
    strings(&matrix["scene"], &mut scenes);
    scene_files_exist(rel, &scenes);
    let runners = matrix["runner"].as_vec().expect("bench.yml: matrix.runner");
    assert!(runners.len() >= 2, "lavapipe and GPU runners");
    for r in runners {
        assert!(r["labels"].as_vec().is_some_and(|l| !l.is_empty()) && r["device"].as_str().is_some(), "{r:?}");
    }
    assert_eq!(doc["jobs"]["bench"]["env"]["LOUPE_DEVICE"].as_str(), Some("${{ matrix.runner.device }}"));
    assert_eq!(doc["jobs"]["history"]["needs"].as_str(), Some("bench"));
}

#[test]
fn gitlab_ci_parses_and_runs_only_commands_that_exist() {
    let rel = ".gitlab-ci.yml";
    let doc = load(rel);
    let (loupe, scripts) = check_commands(rel, &gitlab_scripts(&doc));
    expect_pipeline(rel, &loupe, &scripts);
    let matrix = doc["bench"]["parallel"]["matrix"].as_vec().expect(".gitlab-ci.yml: bench.parallel.matrix");
    assert!(matrix.len() >= 2, "lavapipe and GPU runners");
    for m in matrix {
        let mut scenes = Vec::new();
        strings(&m["SCENE"], &mut scenes);
        scene_files_exist(rel, &scenes);
        assert!(m["RUNNER"].as_str().is_some() && m["LOUPE_DEVICE"].as_str().is_some(), "{m:?}");
    }
    assert_eq!(doc["history"]["needs"][0]["job"].as_str(), Some("bench"));
}

#[test]
fn the_command_check_catches_what_does_not_exist() {
    let bad = ["target/release/loupe history prune --store s".to_string()];
    assert!(std::panic::catch_unwind(|| check_commands("t", &bad)).is_err());
    let bad = ["ci/no-such-script".to_string()];
    assert!(std::panic::catch_unwind(|| check_commands("t", &bad)).is_err());
    let ok = ["mkdir -p out && target/release/loupe bench --scene ${{ matrix.scene }} --json $X.json".to_string()];
    assert_eq!(check_commands("t", &ok).0.into_iter().collect::<Vec<_>>(), ["bench"]);
}
