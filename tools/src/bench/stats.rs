//! Statistics of benchmark samples: summaries (median, p5, p95, min), a
//! small seeded PRNG, percentile-bootstrap confidence intervals for the
//! median of paired ratios and for a ratio of medians, the Mann–Whitney
//! U test, and the Pareto front of (time, error) points. Plain f64 maths,
//! deterministic for a given seed.

use loupe_engine::reference::{percentile, percentile_of_sorted};
use loupe_engine::rng::SplitMix64;
use serde::{Deserialize, Serialize};

/// Bootstrap resamples behind every confidence interval.
pub const RESAMPLES: usize = 2000;
/// The confidence level of every interval.
pub const CONFIDENCE: f64 = 0.95;

/// The engine's SplitMix64, so a seed gives the same intervals on every
/// platform and crate version, with the index map resampling uses.
#[derive(Clone, Debug)]
pub struct Rng(SplitMix64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64::new(seed))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    #[cfg(test)]
    pub fn next_f64(&mut self) -> f64 {
        self.0.uniform()
    }

    /// Uniform in 0..n (n > 0), by the multiply-shift map (bias below 2⁻³²
    /// for the sample counts used here).
    pub fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }

    /// Standard normal, by Box–Muller.
    #[cfg(test)]
    pub fn normal(&mut self) -> f64 {
        let u = 1.0 - self.next_f64();
        let v = self.next_f64();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A seed derived from a name, so each metric's interval is reproducible
/// and independent of the others.
pub fn seed_for(name: &str) -> u64 {
    super::scene_info::fnv1a64(name.as_bytes(), super::scene_info::FNV_OFFSET)
}

/// The summary of one metric over a run's frames.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    pub n: usize,
    pub median: f64,
    pub p5: f64,
    pub p95: f64,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
}

/// Summary of the finite values; all zero (n = 0) when there are none.
pub fn summarize(values: &[f64]) -> Summary {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Summary { n: 0, median: 0.0, p5: 0.0, p95: 0.0, min: 0.0, max: 0.0, mean: 0.0 };
    }
    v.sort_unstable_by(f64::total_cmp);
    Summary {
        n: v.len(),
        median: percentile_of_sorted(&v, 50.0),
        p5: percentile_of_sorted(&v, 5.0),
        p95: percentile_of_sorted(&v, 95.0),
        min: v[0],
        max: v[v.len() - 1],
        mean: v.iter().sum::<f64>() / v.len() as f64,
    }
}

pub fn median(values: &[f64]) -> f64 {
    percentile(values, 50.0)
}

/// Median of `buf`, reordering it.
fn median_in_place(buf: &mut [f64]) -> f64 {
    buf.sort_unstable_by(f64::total_cmp);
    percentile_of_sorted(buf, 50.0)
}

/// The (lo, hi) percentiles of bootstrap statistics for a two-sided
/// interval at `level`.
fn percentile_interval(mut stats: Vec<f64>, level: f64) -> (f64, f64) {
    stats.sort_unstable_by(f64::total_cmp);
    let tail = (1.0 - level.clamp(0.0, 1.0)) * 50.0;
    (percentile_of_sorted(&stats, tail), percentile_of_sorted(&stats, 100.0 - tail))
}

/// Percentile-bootstrap interval of the median of `values` (finite values
/// only). A single value gives a zero-width interval; none gives (0, 0).
pub fn bootstrap_median_ci(values: &[f64], resamples: usize, level: f64, seed: u64) -> (f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 2 {
        let m = v.first().copied().unwrap_or(0.0);
        return (m, m);
    }
    let mut rng = Rng::new(seed);
    let mut buf = vec![0.0; v.len()];
    let stats = (0..resamples.max(1))
        .map(|_| {
            for b in buf.iter_mut() {
                *b = v[rng.below(v.len())];
            }
            median_in_place(&mut buf)
        })
        .collect();
    percentile_interval(stats, level)
}

/// Percentile-bootstrap interval of median(new) / median(base), resampling
/// each side on its own (the runs are independent, frames are not paired).
pub fn bootstrap_ratio_ci(base: &[f64], new: &[f64], resamples: usize, level: f64, seed: u64) -> (f64, f64) {
    let b: Vec<f64> = base.iter().copied().filter(|x| x.is_finite()).collect();
    let n: Vec<f64> = new.iter().copied().filter(|x| x.is_finite()).collect();
    if b.is_empty() || n.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = Rng::new(seed);
    let (mut bb, mut nb) = (vec![0.0; b.len()], vec![0.0; n.len()]);
    let stats = (0..resamples.max(1))
        .map(|_| {
            for x in bb.iter_mut() {
                *x = b[rng.below(b.len())];
            }
            for x in nb.iter_mut() {
                *x = n[rng.below(n.len())];
            }
            median_in_place(&mut nb) / median_in_place(&mut bb)
        })
        .filter(|r| r.is_finite())
        .collect::<Vec<f64>>();
    if stats.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    percentile_interval(stats, level)
}

/// The ratio of a variant to its base, frame pair by frame pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RatioStats {
    /// variant / base for each round where both were timed and base > 0.
    pub per_pair: Vec<f64>,
    pub median: f64,
    /// 95 % percentile-bootstrap interval of the median.
    pub ci95: [f64; 2],
}

/// `None` when no pair has a positive, finite base and a finite variant.
pub fn paired_ratio(variant: &[f64], base: &[f64], seed: u64) -> Option<RatioStats> {
    let per_pair: Vec<f64> = variant
        .iter()
        .zip(base)
        .filter(|(v, b)| v.is_finite() && b.is_finite() && **b > 0.0)
        .map(|(v, b)| v / b)
        .collect();
    if per_pair.is_empty() {
        return None;
    }
    let (lo, hi) = bootstrap_median_ci(&per_pair, RESAMPLES, CONFIDENCE, seed);
    Some(RatioStats { median: median(&per_pair), ci95: [lo, hi], per_pair })
}

/// Result of a two-sided Mann–Whitney U test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MannWhitney {
    /// U of the first sample: pairs (a, b) with a > b, ties counting ½.
    pub u: f64,
    /// Normal approximation with tie and continuity corrections.
    pub z: f64,
    pub p: f64,
}

/// Two-sided Mann–Whitney U test of `a` against `b` (finite values only),
/// by the normal approximation; p = 1 when either side is empty or every
/// value is tied.
pub fn mann_whitney(a: &[f64], b: &[f64]) -> MannWhitney {
    let mut all: Vec<(f64, bool)> = a
        .iter()
        .filter(|x| x.is_finite())
        .map(|&x| (x, true))
        .chain(b.iter().filter(|x| x.is_finite()).map(|&x| (x, false)))
        .collect();
    let n1 = all.iter().filter(|x| x.1).count() as f64;
    let n2 = all.len() as f64 - n1;
    if n1 == 0.0 || n2 == 0.0 {
        return MannWhitney { u: 0.0, z: 0.0, p: 1.0 };
    }
    all.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
    let (mut rank_sum_a, mut tie_term) = (0.0, 0.0);
    let mut i = 0;
    while i < all.len() {
        let mut j = i;
        while j + 1 < all.len() && all[j + 1].0 == all[i].0 {
            j += 1;
        }
        // Ranks i+1 ..= j+1 share their mean.
        let rank = (i + j) as f64 / 2.0 + 1.0;
        let t = (j - i + 1) as f64;
        tie_term += t * t * t - t;
        rank_sum_a += rank * all[i..=j].iter().filter(|x| x.1).count() as f64;
        i = j + 1;
    }
    let u = rank_sum_a - n1 * (n1 + 1.0) / 2.0;
    let n = n1 + n2;
    let mu = n1 * n2 / 2.0;
    let var = n1 * n2 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)));
    if var <= 0.0 {
        return MannWhitney { u, z: 0.0, p: 1.0 };
    }
    let d = u - mu;
    let z = (d.abs() - 0.5).max(0.0) / var.sqrt() * d.signum();
    let p = (2.0 * (1.0 - normal_cdf(z.abs()))).clamp(0.0, 1.0);
    MannWhitney { u, z, p }
}

/// Φ(x) through erf (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
pub fn normal_cdf(x: f64) -> f64 {
    let t = x / std::f64::consts::SQRT_2;
    let s = t.signum();
    let t = t.abs();
    let k = 1.0 / (1.0 + 0.327_591_1 * t);
    let poly =
        k * (0.254_829_592 + k * (-0.284_496_736 + k * (1.421_413_741 + k * (-1.453_152_027 + k * 1.061_405_429))));
    let erf = 1.0 - poly * (-t * t).exp();
    0.5 * (1.0 + s * erf)
}

/// Indices of the settings no other setting beats on both time and error.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            t.is_finite() && e.is_finite() && !points.iter().any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_of_known_values() {
        let v: Vec<f64> = (1..=21).map(f64::from).collect();
        let s = summarize(&v);
        assert_eq!((s.n, s.median, s.min, s.max, s.mean), (21, 11.0, 1.0, 21.0, 11.0));
        assert!((s.p5 - 2.0).abs() < 1e-12 && (s.p95 - 20.0).abs() < 1e-12, "{s:?}");
        let e = summarize(&[f64::NAN]);
        assert_eq!(e.n, 0);
        assert_eq!(summarize(&[3.0, f64::INFINITY]).n, 1);
    }

    #[test]
    fn rng_is_seeded_and_uniform() {
        let a: Vec<u64> = {
            let mut r = Rng::new(7);
            (0..5).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = Rng::new(7);
            (0..5).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        let mut r = Rng::new(1);
        let mut counts = [0usize; 10];
        for _ in 0..100_000 {
            counts[r.below(10)] += 1;
        }
        assert!(counts.iter().all(|&c| (9_400..10_600).contains(&c)), "{counts:?}");
        let n: Vec<f64> = (0..50_000).map(|_| r.normal()).collect();
        let mean = n.iter().sum::<f64>() / n.len() as f64;
        let var = n.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n.len() as f64;
        assert!(mean.abs() < 0.02 && (var - 1.0).abs() < 0.03, "{mean} {var}");
    }

    #[test]
    fn normal_cdf_matches_tables() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((normal_cdf(1.959_964) - 0.975).abs() < 1e-6);
        assert!((normal_cdf(-1.0) - 0.158_655_25).abs() < 1e-6);
    }

    #[test]
    fn mann_whitney_on_separated_and_identical_samples() {
        let a: Vec<f64> = (1..=10).map(f64::from).collect();
        let b: Vec<f64> = (11..=20).map(f64::from).collect();
        let t = mann_whitney(&a, &b);
        // U = 0; z = (50 - 0.5) / sqrt(10·10·21/12) = 3.7418; p = 2(1 - Φ(z)).
        assert_eq!(t.u, 0.0);
        assert!((t.z + 3.7418).abs() < 1e-3, "{t:?}");
        assert!((t.p - 1.826e-4).abs() < 2e-6, "{t:?}");
        assert_eq!(mann_whitney(&b, &a).u, 100.0);
        let same = mann_whitney(&a, &a);
        assert_eq!(same.u, 50.0);
        assert!(same.p > 0.99, "{same:?}");
        assert_eq!(mann_whitney(&[1.0; 5], &[1.0; 5]).p, 1.0);
        assert_eq!(mann_whitney(&[], &a).p, 1.0);
    }

    /// The seeded coverage experiment: across many synthetic runs with a
    /// known true ratio, the 95 % interval must contain it about 95 % of the
    /// time (percentile bootstrap of a median is a little liberal at n = 30;
    /// 200 trials give a binomial spread of ±1.5 %).
    #[test]
    fn bootstrap_intervals_cover_the_true_ratio_at_their_nominal_rate() {
        let true_ratio = 1.1;
        let trials = 200;
        let mut rng = Rng::new(2024);
        let (mut paired_hits, mut unpaired_hits) = (0, 0);
        for trial in 0..trials {
            // Machine drift shared by both frames of a pair, plus per-frame
            // noise; log-normal, so the median ratio is exactly `true_ratio`.
            let n = 30;
            let mut base = Vec::new();
            let mut variant = Vec::new();
            for i in 0..n {
                let drift = 10.0 * (1.0 + 0.2 * (i as f64 / n as f64));
                base.push(drift * (0.05 * rng.normal()).exp());
                variant.push(drift * true_ratio * (0.05 * rng.normal()).exp());
            }
            let r = paired_ratio(&variant, &base, trial).expect("positive bases");
            if r.ci95[0] <= true_ratio && true_ratio <= r.ci95[1] {
                paired_hits += 1;
            }
            let b: Vec<f64> = (0..n).map(|_| 10.0 * (0.05 * rng.normal()).exp()).collect();
            let v: Vec<f64> = (0..n).map(|_| 10.0 * true_ratio * (0.05 * rng.normal()).exp()).collect();
            let (lo, hi) = bootstrap_ratio_ci(&b, &v, 1000, CONFIDENCE, trial ^ 0xABCD);
            if lo <= true_ratio && true_ratio <= hi {
                unpaired_hits += 1;
            }
        }
        let paired = paired_hits as f64 / trials as f64;
        let unpaired = unpaired_hits as f64 / trials as f64;
        assert!((0.89..=0.99).contains(&paired), "paired coverage {paired}");
        assert!((0.89..=0.99).contains(&unpaired), "unpaired coverage {unpaired}");
    }

    #[test]
    fn paired_ratio_skips_untimed_pairs_and_interval_brackets_median() {
        let r = paired_ratio(&[2.0, 3.0, 4.0, 5.0], &[1.0, 0.0, 2.0, f64::NAN], 1).unwrap();
        assert_eq!(r.per_pair, vec![2.0, 2.0]);
        assert_eq!((r.median, r.ci95), (2.0, [2.0, 2.0]));
        assert!(paired_ratio(&[1.0], &[0.0], 1).is_none());
        let v: Vec<f64> = (0..40).map(|i| 1.0 + (i % 7) as f64 * 0.01).collect();
        let b = vec![1.0; 40];
        let r = paired_ratio(&v, &b, 3).unwrap();
        assert!(r.ci95[0] <= r.median && r.median <= r.ci95[1], "{r:?}");
        assert!(r.ci95[1] - r.ci95[0] < 0.05, "{r:?}");
    }

    #[test]
    fn pareto_front_keeps_the_non_dominated() {
        let pts = [(1.0, 0.5), (2.0, 0.1), (2.5, 0.2), (3.0, 0.05), (1.0, 0.6), (f64::NAN, 0.0)];
        assert_eq!(pareto_front(&pts), [true, true, false, true, false, false]);
    }
}
