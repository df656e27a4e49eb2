//! The study's pure parts: error measures against hand-computed cases, the
//! statistics against scipy, the randomization's reproducibility and
//! balance, and the study file's refusals (file, line, key).

use std::path::Path;

use glam::{DQuat, DVec3};
use loupe_engine::scene::Camera;

use super::file::{parse_study, Experiment, Interface};
use super::measure::{lens_error, object_rotation, rotation_error, slice_error, target_rotation};
use super::protocol::{interface_order, schedule, Target};
use super::stats::{box_stats, paired_t, rm_anova};

#[test]
fn quaternion_error_of_known_rotations() {
    // 90° about z: q = (0, 0, sin 45°, cos 45°); ‖q − 1‖² = ½ + (1 − √½)² = 2 − √2.
    let q = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
    let want = (2.0 - 2f64.sqrt()).sqrt();
    assert!((rotation_error(q, DQuat::IDENTITY) - want).abs() < 1e-12);
    assert!((want - 2.0 * (std::f64::consts::PI / 8.0).sin()).abs() < 1e-12, "2 sin(θ/4)");
    // −q is the same rotation: no error.
    assert!(rotation_error(q, -q).abs() < 1e-12);
    // The 45°/45° target: x first, then y.
    let t = target_rotation(45.0, 45.0);
    let (s, c) = (22.5f64.to_radians().sin(), 22.5f64.to_radians().cos());
    // (c + s j)(c + s i) = c² + cs i + cs j − s² k.
    let hand = DQuat::from_xyzw(c * s, c * s, -s * s, c * c);
    assert!(rotation_error(t, hand) < 1e-12, "{t:?}");
    // Left unrotated: ‖t − 1‖ = sqrt(2 (1 − c²)).
    assert!((rotation_error(t, DQuat::IDENTITY) - (2.0 * (1.0 - c * c)).sqrt()).abs() < 1e-12);
}

#[test]
fn the_camera_shows_the_rotation_it_was_turned_by() {
    let base = Camera::looking_at(DVec3::new(10.0, 20.0, 30.0), DVec3::NEG_Z, DVec3::Y, 300.0, 30.0);
    let r = target_rotation(-45.0, 45.0);
    let inv = r.inverse();
    let turned = Camera { eye: base.target + inv * (base.eye - base.target), up: inv * base.up, ..base };
    assert!(rotation_error(r, object_rotation(&base, &turned)) < 1e-12);
    assert!(rotation_error(DQuat::IDENTITY, object_rotation(&base, &base)) < 1e-12);
}

#[test]
fn centring_errors_of_known_offsets() {
    assert_eq!(slice_error(30.0, 33.5), 3.5);
    // A camera 100 mm from the target, 90° field: the half height at the target is 100 mm,
    // so 10 mm up on a 200-pixel-high view is 10 pixels.
    let cam = Camera::looking_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 100.0, 90.0);
    let e = lens_error(&cam, DVec3::new(5.0, 10.0, 0.0), DVec3::ZERO, 200, 200);
    assert!((e - 10.0).abs() < 1e-9, "{e}");
    // Sideways offsets do not count: the measure is the screen's y.
    assert!(lens_error(&cam, DVec3::new(40.0, 0.0, 0.0), DVec3::ZERO, 200, 200).abs() < 1e-9);
}

// The reference values were computed with scipy 1.x in a throwaway venv:
//   import numpy as np; from scipy import stats
//   a = np.array(A); b = np.array(B); r = stats.ttest_rel(a, b); print(repr(r.statistic), repr(r.pvalue))
//   x = np.array(X); n, k = x.shape; g = x.mean()
//   ssc = n*((x.mean(0)-g)**2).sum(); sss = k*((x.mean(1)-g)**2).sum(); sse = ((x-g)**2).sum()-ssc-sss
//   F = (ssc/(k-1))/(sse/((k-1)*(n-1))); print(repr(F), repr(stats.f.sf(F, k-1, (k-1)*(n-1))))
//   for i, j in [(0, 1), (0, 2), (1, 2)]: r = stats.ttest_rel(x[:, i], x[:, j]); print(r.statistic, r.pvalue)
#[allow(clippy::approx_constant)] // 0.318 is a datum, not 1/π.
const A: [f64; 15] =
    [0.212, 0.305, 0.188, 0.251, 0.402, 0.277, 0.199, 0.318, 0.265, 0.230, 0.344, 0.210, 0.289, 0.301, 0.257];
const B: [f64; 15] =
    [0.298, 0.352, 0.240, 0.270, 0.455, 0.390, 0.215, 0.377, 0.301, 0.319, 0.362, 0.288, 0.297, 0.410, 0.268];
const X: [[f64; 3]; 8] = [
    [12.1, 10.4, 8.9],
    [14.3, 12.2, 9.8],
    [11.0, 11.9, 8.1],
    [13.5, 10.1, 10.2],
    [15.2, 13.8, 9.9],
    [10.9, 9.7, 9.5],
    [12.8, 12.5, 8.7],
    [13.1, 10.9, 11.0],
];

#[test]
fn paired_t_test_matches_scipy() {
    let t = paired_t(&A, &B).unwrap();
    assert!((t.t - -5.774365477127589).abs() < 1e-9, "{}", t.t);
    assert!((t.p - 4.8142921147860125e-05).abs() < 1e-9, "{}", t.p);
    assert_eq!(t.df, 14.0);
    assert!(paired_t(&A, &A).is_none(), "no variance: no test");
}

#[test]
fn repeated_measures_anova_matches_scipy() {
    let rows: Vec<Vec<f64>> = X.iter().map(|r| r.to_vec()).collect();
    let r = rm_anova(&rows).unwrap();
    assert!((r.f - 20.849396267837523).abs() < 1e-9, "{}", r.f);
    assert!((r.p - 6.338343719604155e-05).abs() < 1e-9, "{}", r.p);
    assert_eq!((r.df1, r.df2), (2.0, 14.0));
    let col = |j: usize| X.iter().map(|r| r[j]).collect::<Vec<_>>();
    let want = [
        (0, 1, 3.110266202204415, 0.01707484317757365),
        (0, 2, 7.464217240078977, 0.0001415082488188446),
        (1, 2, 3.0359091542118217, 0.01895593635650984),
    ];
    for (i, j, t, p) in want {
        let got = paired_t(&col(i), &col(j)).unwrap();
        assert!((got.t - t).abs() < 1e-9 && (got.p - p).abs() < 1e-9, "{i}-{j}: {got:?}");
    }
}

#[test]
fn box_numbers_as_the_dissertation_draws_them() {
    let b = box_stats(&[1.0, 2.0, 3.0, 4.0, 100.0]).unwrap();
    assert_eq!((b.q1, b.median, b.q3), (2.0, 3.0, 4.0));
    assert_eq!((b.low, b.high), (1.0, 4.0));
    assert_eq!(b.outliers, vec![100.0]);
    assert_eq!(b.mean, 22.0);
}

const STUDY: &str = r#"
[study]
seed = 7
participants = ["P01", "P02", "P03", "P04", "P05", "P06", "P07", "P08", "P09", "P10", "P11", "P12"]

[rotation]
dataset = "bunny.nrrd"
training_dataset = "elephant.nrrd"

[localization]
training_trials = 1
"#;

#[test]
fn orders_are_reproducible_and_counterbalanced() {
    let study = parse_study(STUDY, Path::new("s.toml")).unwrap();
    let again = parse_study(STUDY, Path::new("s.toml")).unwrap();
    for id in &study.participants {
        assert_eq!(schedule(&study, id), schedule(&again, id), "{id}: the same seed, the same trials");
    }
    let other = parse_study(&STUDY.replace("seed = 7", "seed = 8"), Path::new("s.toml")).unwrap();
    assert_ne!(schedule(&study, "P01"), schedule(&other, "P01"), "another seed, other orders");
    // Every position of every interface equally often, in each repetition.
    for e in &study.experiments {
        for rep in 0..e.repetitions {
            let mut count = std::collections::HashMap::new();
            for p in 0..12 {
                for (pos, i) in interface_order(&study, e, p, rep).into_iter().enumerate() {
                    *count.entry((pos, i)).or_insert(0) += 1;
                }
            }
            let n = e.interfaces.len();
            assert_eq!(count.len(), n * n);
            assert!(count.values().all(|&c| c == 12 / n), "{:?} rep {rep}: {count:?}", e.experiment);
        }
    }
    // The dissertation's numbers of trials: 9 pairs twice per rotation interface, 5 locations twice.
    let s = schedule(&study, "P03").unwrap();
    let count =
        |e: Experiment, i: Interface| s.iter().filter(|t| !t.training && t.experiment == e && t.interface == i).count();
    assert_eq!(count(Experiment::Rotation, Interface::K2hr), 18);
    assert_eq!(count(Experiment::Localization, Interface::Ml), 10);
    let pairs: std::collections::HashSet<String> =
        s.iter().filter(|t| !t.training && t.interface == Interface::Tmr).map(|t| t.target.label()).collect();
    assert_eq!(pairs.len(), 9, "all nine pairs");
    assert!(s.iter().filter(|t| t.training).all(|t| t.block == 0));
    assert!(matches!(s[0].target, Target::Rotation { .. }));
    assert!(s.iter().enumerate().all(|(k, t)| t.index as usize == k));
    assert!(schedule(&study, "P99").is_none());
}

#[test]
fn malformed_study_files_are_refused_with_file_line_and_key() {
    let bad = |text: &str| parse_study(text, Path::new("dir/s.toml")).unwrap_err().to_string();
    let e = bad(&STUDY.replace("seed = 7", "seed = 7\ncolour = 3"));
    assert!(e.starts_with("dir/s.toml:4: colour: expected"), "{e}");
    let e = bad(&STUDY.replace("training_trials = 1", "training_trials = 99"));
    assert!(e.starts_with("dir/s.toml:11: localization.training_trials: expected a whole number from 0 to 20"), "{e}");
    let e = bad(&STUDY.replace("[localization]", "[localization]\ninterfaces = [\"MS\", \"TMR\"]"));
    assert!(e.starts_with("dir/s.toml:11: localization.interfaces: expected each of \"MS\", \"KS\", \"ML\""), "{e}");
    let e = bad(&STUDY.replace("\"P02\"", "\"Jane Doe\""));
    assert!(e.contains(":4: study.participants: expected an id of 1 to 32 letters"), "{e}");
    let e = bad(&STUDY.replace("\"P02\"", "\"P01\""));
    assert!(e.contains(":4: study.participants: expected an id not listed before"), "{e}");
    let e = bad(&STUDY.replace("seed = 7\n", ""));
    assert!(e.starts_with("dir/s.toml:2: study.seed: expected"), "{e}");
    let e = bad(&STUDY.replace("dataset = \"bunny.nrrd\"\n", ""));
    assert!(e.contains("rotation.dataset: expected the volume file"), "{e}");
    let e = bad(
        "[study]\nseed = 1\nparticipants = [\"A\"]\n[rotation]\ndataset = \"a\"\ntraining_dataset = \"b\"\nside = 64\n",
    );
    assert!(e.starts_with("dir/s.toml:7: rotation.side: expected no `side` in [rotation]"), "{e}");
    let e = bad(&format!("{STUDY}\n[[question]]\ntext = \"Q\"\nanswers = [\"only\"]\n"));
    assert!(e.contains("question[0].answers: expected 2 to 7 answers, found 1"), "{e}");
    let s = parse_study(STUDY, Path::new("dir/s.toml")).unwrap();
    assert_eq!(s.experiments[0].dataset.as_deref(), Some(Path::new("dir/bunny.nrrd")), "relative to the file");
}

#[test]
fn a_row_torn_by_a_crash_is_cut_and_its_trial_done_again() {
    use super::log::{TrialLog, HEADER};
    let dir = std::env::temp_dir().join(format!("loupe-study-torn-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let study = parse_study(STUDY, Path::new("s.toml")).unwrap();
    let s = schedule(&study, "P01").unwrap();
    let mut log = TrialLog::open(&dir, "P01").unwrap();
    log.append(super::log::Row::of("P01", &s[0], 0.25, "quaternion", 1.5, "mouse")).unwrap();
    let whole = std::fs::read_to_string(&log.path).unwrap();
    // A crash inside the second row's write leaves part of it.
    std::fs::write(&log.path, format!("{whole}P01,rotation,TM")).unwrap();
    let again = TrialLog::open(&dir, "P01").unwrap();
    assert_eq!(again.rows.len(), 1);
    assert_eq!(std::fs::read_to_string(&again.path).unwrap(), whole);
    assert!(whole.starts_with(HEADER));
    again.check(&s, "P01").unwrap();
    assert!(again.check(&s[1..], "P01").is_err(), "a log from another schedule is refused");
    std::fs::remove_dir_all(&dir).unwrap();
}
