//! The study's statistics: the paired two-tailed t-test (Experiment I) and
//! the one-way repeated-measures ANOVA with pairwise paired t-tests
//! (Experiment II), with effect sizes (Cohen's d_z, partial η²). The
//! distributions are statrs's. Plain maths.

use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Sample standard deviation (n − 1).
pub fn sd(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0).max(1.0)).sqrt()
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TTest {
    pub t: f64,
    pub df: f64,
    /// Two-tailed.
    pub p: f64,
    pub mean_diff: f64,
    /// Cohen's d_z: the mean difference over the differences' standard deviation.
    pub dz: f64,
}

/// Paired two-tailed t-test of `a` against `b` (same subjects, same order).
pub fn paired_t(a: &[f64], b: &[f64]) -> Option<TTest> {
    if a.len() != b.len() || a.len() < 2 {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let (m, s) = (mean(&d), sd(&d));
    let df = d.len() as f64 - 1.0;
    if s <= 0.0 || !s.is_finite() {
        return None;
    }
    let t = m / (s / (d.len() as f64).sqrt());
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    Some(TTest { t, df, p: (2.0 * dist.sf(t.abs())).min(1.0), mean_diff: m, dz: m / s })
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anova {
    pub f: f64,
    pub df1: f64,
    pub df2: f64,
    pub p: f64,
    /// Partial η²: SS_conditions / (SS_conditions + SS_error).
    pub eta2_partial: f64,
}

/// One-way repeated-measures ANOVA: `rows[subject][condition]`.
pub fn rm_anova(rows: &[Vec<f64>]) -> Option<Anova> {
    let n = rows.len();
    let k = rows.first()?.len();
    if n < 2 || k < 2 || rows.iter().any(|r| r.len() != k) {
        return None;
    }
    let all: Vec<f64> = rows.iter().flatten().copied().collect();
    let g = mean(&all);
    let col = |j: usize| mean(&rows.iter().map(|r| r[j]).collect::<Vec<_>>());
    let ss_cond = n as f64 * (0..k).map(|j| (col(j) - g).powi(2)).sum::<f64>();
    let ss_subj = k as f64 * rows.iter().map(|r| (mean(r) - g).powi(2)).sum::<f64>();
    let ss_total = all.iter().map(|x| (x - g).powi(2)).sum::<f64>();
    let ss_err = ss_total - ss_cond - ss_subj;
    let (df1, df2) = ((k - 1) as f64, ((k - 1) * (n - 1)) as f64);
    if ss_err <= 0.0 {
        return None;
    }
    let f = (ss_cond / df1) / (ss_err / df2);
    let p = FisherSnedecor::new(df1, df2).ok()?.sf(f);
    Some(Anova { f, df1, df2, p, eta2_partial: ss_cond / (ss_cond + ss_err) })
}

/// Box-plot numbers as the dissertation's figures draw them: quartiles
/// (linear interpolation), whiskers to the furthest points within 1.5 IQR
/// of the box, the points beyond as outliers, and the mean.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxStats {
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub low: f64,
    pub high: f64,
    pub mean: f64,
    pub outliers: Vec<f64>,
}

pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() as f64 - 1.0) * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (h - lo as f64)
}

pub fn box_stats(v: &[f64]) -> Option<BoxStats> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let (q1, median, q3) = (quantile(&s, 0.25), quantile(&s, 0.5), quantile(&s, 0.75));
    let iqr = q3 - q1;
    let inside = |x: &&f64| **x >= q1 - 1.5 * iqr && **x <= q3 + 1.5 * iqr;
    let low = s.iter().find(inside).copied().unwrap_or(q1);
    let high = s.iter().rev().find(inside).copied().unwrap_or(q3);
    let outliers = s.iter().filter(|x| !inside(x)).copied().collect();
    Some(BoxStats { q1, median, q3, low, high, mean: mean(v), outliers })
}
