//! `loupe study` end to end, with simulated participants: a whole study
//! headless, killed inside a trial and resumed (no trial lost or done
//! twice, the same log as a run never stopped), and a small study of both
//! experiments in the study window under Xvfb (lavapipe, validation on),
//! then `loupe study analyse` and its report's tables and plots.
//!
//! The volumes come from datasets-scripts/fetch-study (datasets/study, or
//! `LOUPE_STUDY_DATA`).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn data() -> PathBuf {
    let d = std::env::var_os("LOUPE_STUDY_DATA").map(PathBuf::from).unwrap_or_else(|| repo().join("datasets/study"));
    assert!(d.join("bunny.nrrd").is_file(), "{}: no bunny.nrrd; run datasets-scripts/fetch", d.display());
    d
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-study-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The dissertation's study file with its datasets in `data()`.
fn study_file(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("study.toml");
    let abs = data().canonicalize().unwrap();
    std::fs::write(&path, text.replace("../../datasets/study", &abs.display().to_string())).unwrap();
    path
}

fn loupe(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_loupe"));
    c.args(args).env("LOUPE_VALIDATION", "1");
    c
}

fn ok(c: &mut Command) -> String {
    let out = c.output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{c:?}: {text}");
    text
}

#[test]
fn a_study_killed_inside_a_trial_resumes_without_losing_or_repeating_one() {
    let dir = scratch("resume");
    let text = std::fs::read_to_string(repo().join("tools/study/dissertation.toml")).unwrap();
    let study = study_file(&dir, &text);
    let s = study.to_str().unwrap();
    let (whole, cut) = (dir.join("whole"), dir.join("cut"));
    ok(loupe(&["study", "run", s, "--participant", "P04", "--logs"]).arg(&whole).args([
        "--simulate",
        "9",
        "--headless",
    ]));
    // Stopped inside trial 23, then killed (SIGKILL: nothing gets to clean up).
    let mut child = loupe(&["study", "run", s, "--participant", "P04", "--logs"])
        .arg(&cut)
        .args(["--simulate", "9", "--headless", "--pause-in-trial", "23"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !cut.join(".paused").exists() {
        assert!(t.elapsed() < Duration::from_secs(60), "the run did not reach trial 23");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before trial 23");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let rows = |d: &Path| std::fs::read_to_string(d.join("P04.csv")).unwrap();
    assert_eq!(rows(&cut).lines().count(), 1 + 23, "the header and trials 0 to 22");
    let out = ok(loupe(&["study", "run", s, "--participant", "P04", "--logs"]).arg(&cut).args([
        "--simulate",
        "9",
        "--headless",
    ]));
    assert!(out.contains("(55 this run)"), "{out}");
    assert_eq!(rows(&cut), rows(&whole), "resumed, the log is the one of a run never stopped");
    let trials: Vec<String> = rows(&cut).lines().skip(1).map(|l| l.split(',').nth(4).unwrap().to_string()).collect();
    assert_eq!(trials, (0..78).map(|i| i.to_string()).collect::<Vec<_>>(), "each trial once, in order");
    // A log written under another study file is refused, not appended to.
    let other = study_file(&dir, &text.replace("seed = 2013", "seed = 2014"));
    let out = loupe(&["study", "run", other.to_str().unwrap(), "--participant", "P04", "--logs"])
        .arg(&cut)
        .args(["--simulate", "9", "--headless"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("a log belongs to one study file"));
}

const SMALL: &str = r#"
[study]
seed = 5
participants = ["S1", "S2"]

[rotation]
angles_deg = [-45, 45]
repetitions = 1
training_trials = 1
max_trials = 2
dataset = "../../datasets/study/bunny.nrrd"
training_dataset = "../../datasets/study/elephant.nrrd"

[localization]
repetitions = 1
training_trials = 0
max_trials = 1
side = 32

[[question]]
text = "How easy was the Magic Lens?"

# Hurried participants: short trials.
[simulation]
reaction_s = 0.15
care = 0.1
"#;

/// An Xvfb server on a display it picks itself, killed when dropped.
struct Xvfb(std::process::Child, String);

impl Xvfb {
    fn start() -> Xvfb {
        use std::io::Read;
        let (mut r, w) = std::io::pipe().unwrap();
        let child = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "640x400x24", "-nolisten", "tcp"])
            .stdout(w)
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb (Debian: xvfb)");
        let mut number = String::new();
        let mut b = [0u8; 1];
        while r.read(&mut b).unwrap() == 1 && b[0] != b'\n' {
            number.push(b[0] as char);
        }
        Xvfb(child, format!(":{}", number.trim()))
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = Command::new("kill").arg(self.0.id().to_string()).status();
        let _ = self.0.wait();
    }
}

#[test]
fn a_simulated_study_of_both_experiments_runs_in_the_window_and_is_analysed() {
    let dir = scratch("xvfb");
    let study = study_file(&dir, SMALL);
    let logs = dir.join("logs");
    let x = Xvfb::start();
    for (id, seed) in [("S1", "1"), ("S2", "2")] {
        let out = ok(loupe(&["study", "run", study.to_str().unwrap(), "--participant", id, "--logs"])
            .arg(&logs)
            .args(["--simulate", seed, "--size", "320x200"])
            .env("DISPLAY", &x.1));
        assert!(out.contains("trials logged"), "{out}");
        assert!(!out.contains("validation:"), "{out}");
        let csv = std::fs::read_to_string(logs.join(format!("{id}.csv"))).unwrap();
        // 1 training + 2 trials for each of 2 rotation interfaces, 1 trial for each of 3 localization ones.
        assert_eq!(csv.lines().count(), 1 + 6 + 3, "{csv}");
        assert!(csv.lines().skip(1).all(|l| l.ends_with(&format!("simulated:{seed}"))));
        let answers = std::fs::read_to_string(logs.join(format!("{id}-questionnaire.csv"))).unwrap();
        assert_eq!(answers.lines().count(), 2, "{answers}");
    }
    let report_dir = dir.join("report");
    ok(loupe(&["study", "analyse"]).arg(&logs).arg("-o").arg(&report_dir));
    let md = std::fs::read_to_string(report_dir.join("report.md")).unwrap();
    for want in [
        "## Experiment I: rotation",
        "## Experiment II: target localization",
        "Paired two-tailed t-tests, error",
        "Paired two-tailed t-tests, time",
        "| K2HR − TMR |",
        "Repeated-measures ANOVA, error",
        "Repeated-measures ANOVA, time",
        "| MS − KS |",
        "| KS − ML |",
        "## Questionnaire",
        "## Beside the dissertation",
        "| S2 |",
    ] {
        assert!(md.contains(want), "the report has no {want:?}:\n{md}");
    }
    for plot in ["rotation-error.png", "rotation-time.png", "localization-error.png", "localization-time.png"] {
        let bytes = std::fs::read(report_dir.join(plot)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 5000, "{plot}");
        assert!(md.contains(&format!("]({plot})")), "{plot} in the report");
    }
    assert!(std::fs::read_to_string(report_dir.join("means.csv")).unwrap().lines().count() == 1 + 2 * 5);
}
