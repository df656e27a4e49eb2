//! Step detection over a series of commits: where a metric's level moved,
//! by how much, and whether the move is real, so that a slow drift over
//! many small commits is caught as well as one bad commit. Pure maths on
//! per-commit medians and frames; no files.
//!
//! 1. On the logs of the per-commit medians, binary segmentation with the
//!    CUSUM-type statistic |mean(left) − mean(right)| / (σ √(1/nₗ + 1/nᵣ)),
//!    splitting while it exceeds `z`. σ is the commit-to-commit noise,
//!    estimated robustly from the first differences (1.4826 · MAD / √2), so
//!    a step or a drift does not inflate it and the machine's run-to-run
//!    variation (which frames within one run do not show) sets the scale.
//! 2. Steps smaller than the threshold are merged away, smallest first
//!    (the minimum effect size).
//! 3. Each remaining step is confirmed on the frames the bench recorded:
//!    the frames of the two segments it separates are pooled (evenly
//!    thinned to [`POOLED_FRAMES`] a side) and judged by `loupe compare`'s
//!    own rule (bootstrap interval of the ratio of medians wholly beyond 1,
//!    and the ratio beyond the threshold). Whole segments, not only the
//!    commits next to the step, so that a drift's step is judged by the
//!    levels it separates.

use crate::bench::compare::{verdict, Verdict};
use crate::bench::stats::{bootstrap_ratio_ci, median, CONFIDENCE};

/// The critical value of the segmentation statistic. Under noise alone the
/// largest of the n − 1 statistics of a series stays below it in nearly
/// every series (the measured false-alarm rate is in the tests' output).
pub const DEFAULT_Z: f64 = 4.0;
/// Frames pooled at most on each side of a step to confirm it.
pub const POOLED_FRAMES: usize = 300;
/// Resamples of a step's bootstrap interval.
const RESAMPLES: usize = 1000;

/// How steps are found and judged.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// The minimum effect: a step smaller than this fraction is none.
    pub threshold: f64,
    pub z: f64,
}

/// One commit of a series: its median and the frames behind it.
#[derive(Clone, Debug)]
pub struct Point {
    pub median: f64,
    pub frames: Vec<f64>,
}

/// A level change before commit `at` (the first commit at the new level).
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub at: usize,
    /// The segments' levels (geometric means of their medians), ms.
    pub before: f64,
    pub after: f64,
    /// The statistic of the split when it was found.
    pub z: f64,
    /// median(frames after) / median(frames before), pooled near the step.
    pub ratio: f64,
    pub ci: (f64, f64),
    pub verdict: Verdict,
}

/// Commit-to-commit noise of `y`: 1.4826 · MAD of the first differences / √2
/// (floored, so a series of identical values has a scale).
fn noise(y: &[f64]) -> f64 {
    let d: Vec<f64> = y.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return 1e-4;
    }
    let m = median(&d);
    let mad = median(&d.iter().map(|x| (x - m).abs()).collect::<Vec<_>>());
    (1.4826 * mad / std::f64::consts::SQRT_2).max(1e-4)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The best split of y[a..b] and its statistic.
fn best_split(y: &[f64], a: usize, b: usize, sigma: f64) -> Option<(usize, f64)> {
    (a + 1..b)
        .map(|k| {
            let (l, r) = (&y[a..k], &y[k..b]);
            let se = sigma * (1.0 / l.len() as f64 + 1.0 / r.len() as f64).sqrt();
            (k, (mean(l) - mean(r)).abs() / se)
        })
        .max_by(|p, q| p.1.total_cmp(&q.1))
}

fn segment(y: &[f64], a: usize, b: usize, sigma: f64, z: f64, out: &mut Vec<(usize, f64)>) {
    if let Some((k, t)) = best_split(y, a, b, sigma).filter(|s| s.1 > z) {
        out.push((k, t));
        segment(y, a, k, sigma, z, out);
        segment(y, k, b, sigma, z, out);
    }
}

/// The change points of `medians` (indices of the first commit of each new
/// level, with their statistics), after merging steps below the threshold.
pub fn change_points(medians: &[f64], s: Settings) -> Vec<(usize, f64)> {
    if medians.len() < 3 || medians.iter().any(|m| !(m.is_finite() && *m > 0.0)) {
        return Vec::new();
    }
    let y: Vec<f64> = medians.iter().map(|m| m.ln()).collect();
    let mut cps = Vec::new();
    segment(&y, 0, y.len(), noise(&y), s.z, &mut cps);
    cps.sort_by_key(|c| c.0);
    loop {
        let levels = levels(&y, &cps);
        let smallest = (0..cps.len())
            .map(|i| (i, ((levels[i + 1] - levels[i]).exp() - 1.0).abs()))
            .min_by(|p, q| p.1.total_cmp(&q.1));
        match smallest {
            Some((i, effect)) if effect < s.threshold => {
                cps.remove(i);
            }
            _ => return cps,
        }
    }
}

/// Mean log level of each segment between the change points.
fn levels(y: &[f64], cps: &[(usize, f64)]) -> Vec<f64> {
    let mut bounds = vec![0];
    bounds.extend(cps.iter().map(|c| c.0));
    bounds.push(y.len());
    bounds.windows(2).map(|w| mean(&y[w[0]..w[1]])).collect()
}

/// The steps of a series, confirmed on frames; `seed` makes the intervals
/// reproducible.
pub fn steps(points: &[Point], s: Settings, seed: u64) -> Vec<Step> {
    let medians: Vec<f64> = points.iter().map(|p| p.median).collect();
    let cps = change_points(&medians, s);
    if cps.is_empty() {
        return Vec::new();
    }
    let y: Vec<f64> = medians.iter().map(|m| m.ln()).collect();
    let lv = levels(&y, &cps);
    let mut bounds = vec![0];
    bounds.extend(cps.iter().map(|c| c.0));
    bounds.push(points.len());
    cps.iter()
        .enumerate()
        .map(|(i, &(at, z))| {
            let pool = |r: std::ops::Range<usize>| -> Vec<f64> {
                let all: Vec<f64> = points[r].iter().flat_map(|p| p.frames.iter().copied()).collect();
                let stride = all.len().div_ceil(POOLED_FRAMES).max(1);
                all.into_iter().step_by(stride).collect()
            };
            let (before, after) = (pool(bounds[i]..at), pool(at..bounds[i + 2]));
            let ratio = median(&after) / median(&before);
            let ci = bootstrap_ratio_ci(&before, &after, RESAMPLES, CONFIDENCE, seed ^ at as u64);
            let v = if ratio.is_finite() { verdict(ratio, ci, s.threshold) } else { Verdict::Same };
            Step { at, before: lv[i].exp(), after: lv[i + 1].exp(), z, ratio, ci, verdict: v }
        })
        .collect()
}

/// The step that makes the latest commit a regression: the series' last
/// confirmed step, when it is slower and at most `window` commits old.
pub fn latest_regression(steps: &[Step], len: usize, window: usize) -> Option<&Step> {
    steps
        .iter()
        .rev()
        .find(|s| s.verdict != Verdict::Same)
        .filter(|s| s.verdict == Verdict::Slower && len - s.at <= window)
}

#[cfg(test)]
#[path = "changepoint_tests.rs"]
mod tests;
