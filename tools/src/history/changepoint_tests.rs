use super::*;
use crate::bench::stats::Rng;

const COMMITS: usize = 40;
const FRAMES: usize = 20;
/// Run-to-run variation of a commit's level (the machine), and the spread
/// of frames within one run, both log-normal.
const COMMIT_NOISE: f64 = 0.015;
const FRAME_NOISE: f64 = 0.03;

fn settings() -> Settings {
    Settings { threshold: 0.05, z: DEFAULT_Z }
}

/// A synthetic series: level 20 ms times `factor(i)` at commit i.
fn series(rng: &mut Rng, factor: impl Fn(usize) -> f64) -> Vec<Point> {
    (0..COMMITS)
        .map(|i| {
            let level = 20.0 * factor(i) * (COMMIT_NOISE * rng.normal()).exp();
            let frames: Vec<f64> = (0..FRAMES).map(|_| level * (FRAME_NOISE * rng.normal()).exp()).collect();
            Point { median: median(&frames), frames }
        })
        .collect()
}

fn confirmed(steps: &[Step]) -> Vec<&Step> {
    steps.iter().filter(|s| s.verdict != Verdict::Same).collect()
}

#[test]
fn a_planted_8_percent_step_is_found_where_it_is() {
    let mut rng = Rng::new(8);
    let trials = 100;
    let mut found = 0;
    for seed in 0..trials {
        let pts = series(&mut rng, |i| if i >= 25 { 1.08 } else { 1.0 });
        let st = steps(&pts, settings(), seed);
        let c = confirmed(&st);
        if c.len() == 1 && c[0].verdict == Verdict::Slower && c[0].at.abs_diff(25) <= 1 {
            found += 1;
            assert!((c[0].ratio - 1.08).abs() < 0.03, "{:?}", c[0]);
            assert!((c[0].after / c[0].before - 1.08).abs() < 0.03, "{:?}", c[0]);
            assert!(latest_regression(&st, pts.len(), 20).is_some());
            assert!(latest_regression(&st, pts.len(), 10).is_none(), "15 commits old, outside a window of 10");
        }
    }
    let rate = found as f64 / trials as f64;
    println!("planted 8 % step at commit 25 of {COMMITS}: found at 25±1 in {found}/{trials} seeds ({rate:.3})");
    assert!(rate >= 0.95, "detection rate {rate}");
}

#[test]
fn noise_alone_stays_quiet_and_its_false_alarm_rate_is_low() {
    let mut rng = Rng::new(1);
    let trials = 1000;
    let (mut any_step, mut check_alarm) = (0, 0);
    for seed in 0..trials {
        let pts = series(&mut rng, |_| 1.0);
        let st = steps(&pts, settings(), seed);
        if !confirmed(&st).is_empty() {
            any_step += 1;
        }
        if latest_regression(&st, pts.len(), 20).is_some() {
            check_alarm += 1;
        }
    }
    let (a, c) = (any_step as f64 / trials as f64, check_alarm as f64 / trials as f64);
    println!(
        "false-alarm rate over {trials} noise-only series of {COMMITS} commits ({:.1} % commit noise, {:.0} % frame noise, threshold 5 %, z {DEFAULT_Z}): any step {any_step}/{trials} ({a:.3}), history check exits 1 in {check_alarm}/{trials} ({c:.3})",
        COMMIT_NOISE * 100.0,
        FRAME_NOISE * 100.0
    );
    assert!(a <= 0.01, "false-alarm rate {a}");
    assert!(c <= a);
}

#[test]
fn a_slow_drift_over_many_small_commits_is_caught() {
    // 0.5 % per commit over the last 20 commits: no single commit moves
    // beyond the threshold, the series moves 10 %.
    let mut rng = Rng::new(3);
    let trials = 50;
    let mut caught = 0;
    for seed in 0..trials {
        let pts = series(&mut rng, |i| 1.0 + 0.005 * i.saturating_sub(19) as f64);
        let st = steps(&pts, settings(), seed);
        if latest_regression(&st, pts.len(), 20).is_some() {
            caught += 1;
        }
    }
    println!("drift of 0.5 % a commit over 20 commits: caught in {caught}/{trials} seeds");
    assert!(caught >= 45, "caught {caught}/{trials}");
}

#[test]
fn an_improvement_is_a_faster_step_and_no_regression() {
    let mut rng = Rng::new(5);
    let pts = series(&mut rng, |i| if i >= 30 { 0.85 } else { 1.0 });
    let st = steps(&pts, settings(), 1);
    let c = confirmed(&st);
    assert_eq!(c.len(), 1, "{st:?}");
    assert_eq!((c[0].at, c[0].verdict), (30, Verdict::Faster));
    assert!(latest_regression(&st, pts.len(), 20).is_none());
    // A regression that was fixed again is no regression of the latest commit.
    let pts = series(&mut rng, |i| if (20..30).contains(&i) { 1.12 } else { 1.0 });
    let st = steps(&pts, settings(), 2);
    assert_eq!(
        confirmed(&st).iter().map(|s| (s.at, s.verdict)).collect::<Vec<_>>(),
        [(20, Verdict::Slower), (30, Verdict::Faster)]
    );
    assert!(latest_regression(&st, pts.len(), 20).is_none());
}

#[test]
fn short_or_invalid_series_have_no_steps() {
    assert!(change_points(&[1.0, 2.0], settings()).is_empty());
    assert!(change_points(&[1.0, f64::NAN, 2.0, 2.0], settings()).is_empty());
    assert!(change_points(&[1.0, 0.0, 2.0, 2.0], settings()).is_empty());
    // Identical values: the floored noise scale keeps it finite and quiet.
    assert!(change_points(&[5.0; 10], settings()).is_empty());
    let exact: Vec<f64> = (0..10).map(|i| if i < 5 { 5.0 } else { 6.0 }).collect();
    assert_eq!(change_points(&exact, settings()).iter().map(|c| c.0).collect::<Vec<_>>(), [5]);
}
