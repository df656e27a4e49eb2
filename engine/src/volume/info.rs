//! A human-readable summary of a volume (what `loupe info` prints): grid,
//! geometry, rescale, value statistics and a text histogram.
//!
//! Percentiles are exact for the integer types (a count per raw value). For
//! f32 they come from a 4096-bin histogram over the value range, so they are
//! good to 1/4096 of the range. Non-finite f32 samples are counted and left
//! out of every statistic.

use std::fmt::Write;

use glam::DVec3;

use super::model::{Volume, Voxels};

const FINE_BINS: usize = 4096;
const TEXT_BINS: usize = 16;
const BAR_WIDTH: usize = 40;

/// Counts of raw values: exact for the integer types, binned for f32.
struct Counts {
    /// Raw value of bin 0 and the raw width of one bin.
    base: f64,
    width: f64,
    bins: Vec<u64>,
    /// One bin per raw value (integer types) rather than a range of them.
    exact: bool,
    total: u64,
    non_finite: u64,
    sum: f64,
}

impl Counts {
    fn of(v: &Voxels) -> Counts {
        let mut c = match v {
            Voxels::U8(_) => Counts::empty(0.0, 1.0, 256),
            Voxels::I16(_) => Counts::empty(i16::MIN as f64, 1.0, 65536),
            Voxels::U16(_) => Counts::empty(0.0, 1.0, 65536),
            Voxels::F32(d) => {
                let (lo, hi) = d
                    .iter()
                    .filter(|x| x.is_finite())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x as f64), hi.max(x as f64)));
                let width = if hi > lo { (hi - lo) / FINE_BINS as f64 } else { 1.0 };
                // One value only: a single exact bin holds it.
                Counts { exact: hi <= lo, ..Counts::empty(if lo.is_finite() { lo } else { 0.0 }, width, FINE_BINS) }
            }
        };
        match v {
            Voxels::U8(d) => d.iter().for_each(|&x| c.bins[x as usize] += 1),
            Voxels::I16(d) => d.iter().for_each(|&x| c.bins[(x as i32 - i16::MIN as i32) as usize] += 1),
            Voxels::U16(d) => d.iter().for_each(|&x| c.bins[x as usize] += 1),
            Voxels::F32(d) => {
                for &x in d {
                    if !x.is_finite() {
                        c.non_finite += 1;
                        continue;
                    }
                    let b = (((x as f64 - c.base) / c.width) as usize).min(FINE_BINS - 1);
                    c.bins[b] += 1;
                    c.sum += x as f64;
                }
            }
        }
        c.total = c.bins.iter().sum();
        if c.exact {
            c.sum = c.bins.iter().enumerate().map(|(i, &n)| n as f64 * (c.base + i as f64)).sum();
        }
        c
    }

    fn empty(base: f64, width: f64, n: usize) -> Counts {
        Counts { base, width, bins: vec![0; n], exact: true, total: 0, non_finite: 0, sum: 0.0 }
    }

    /// The raw value a bin stands for: its value, or its centre when binned.
    fn raw_value(&self, bin: usize) -> f64 {
        self.base + (bin as f64 + if self.exact { 0.0 } else { 0.5 }) * self.width
    }

    /// Raw value below which `q` of the samples lie (nearest rank).
    fn percentile(&self, q: f64) -> f64 {
        let rank = ((q * self.total as f64).ceil() as u64).clamp(1, self.total.max(1));
        let mut seen = 0;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return self.raw_value(i);
            }
        }
        self.base
    }
}

pub fn summary(v: &Volume) -> String {
    let mut s = String::new();
    let sp = v.spacing();
    // Adding 0 turns -0 into 0, so a flipped axis does not print "-0.0000".
    let o = v.origin() + DVec3::ZERO;
    let d = v.directions();
    let d = glam::DMat3::from_cols(d.x_axis + DVec3::ZERO, d.y_axis + DVec3::ZERO, d.z_axis + DVec3::ZERO);
    let _ = writeln!(s, "source:     {}", if v.source.is_empty() { "(unnamed)" } else { &v.source });
    let _ = writeln!(
        s,
        "dims:       {} x {} x {} ({} voxels, {}, {:.1} MiB)",
        v.dims[0],
        v.dims[1],
        v.dims[2],
        v.voxel_count(),
        v.voxels.type_name(),
        (v.voxel_count() * v.voxels.bytes_per_voxel()) as f64 / (1024.0 * 1024.0)
    );
    let _ = writeln!(s, "spacing:    {} x {} x {} mm", sp[0], sp[1], sp[2]);
    let _ = writeln!(s, "origin:     ({}, {}, {}) mm (LPS)", o.x, o.y, o.z);
    let _ = writeln!(
        s,
        "directions: i ({:.4}, {:.4}, {:.4})  j ({:.4}, {:.4}, {:.4})  k ({:.4}, {:.4}, {:.4})",
        d.x_axis.x, d.x_axis.y, d.x_axis.z, d.y_axis.x, d.y_axis.y, d.y_axis.z, d.z_axis.x, d.z_axis.y, d.z_axis.z
    );
    let _ = writeln!(s, "rescale:    value = raw * {} + {}", v.slope, v.intercept);

    let c = Counts::of(&v.voxels);
    if c.total == 0 {
        let _ = writeln!(s, "values:     none (no finite samples)");
        return s;
    }
    let phys = |raw: f64| raw * v.slope + v.intercept;
    let (lo, hi) = v.value_range();
    let _ = writeln!(s, "range:      [{}, {}]", lo, hi);
    let _ = writeln!(s, "mean:       {:.6}", phys(c.sum / c.total as f64));
    if c.non_finite > 0 {
        let _ = writeln!(s, "non-finite: {} samples (left out)", c.non_finite);
    }
    let _ = writeln!(
        s,
        "percentiles: 1% {}  50% {}  99% {}",
        fmt_value(phys(c.percentile(0.01))),
        fmt_value(phys(c.percentile(0.50))),
        fmt_value(phys(c.percentile(0.99)))
    );

    // The 16 text bins span the physical range; fine bins are folded into them.
    let mut text_bins = [0u64; TEXT_BINS];
    let span = hi - lo;
    for (i, &n) in c.bins.iter().enumerate() {
        if n == 0 {
            continue;
        }
        let value = phys(c.raw_value(i));
        let t = if span > 0.0 { ((value - lo) / span * TEXT_BINS as f64) as usize } else { 0 };
        text_bins[t.min(TEXT_BINS - 1)] += n;
    }
    let peak = text_bins.iter().copied().max().unwrap_or(1).max(1);
    let _ = writeln!(s, "histogram ({} bins over the range):", TEXT_BINS);
    for (t, &n) in text_bins.iter().enumerate() {
        let a = lo + span * t as f64 / TEXT_BINS as f64;
        let b = lo + span * (t + 1) as f64 / TEXT_BINS as f64;
        let bar = (n as f64 / peak as f64 * BAR_WIDTH as f64).round() as usize;
        let bar = if n > 0 { bar.max(1) } else { 0 };
        let _ = writeln!(
            s,
            "  [{:>10}, {:>10}{} {:>6.2}% {}",
            fmt_value(a),
            fmt_value(b),
            if t + 1 == TEXT_BINS { "]" } else { ")" },
            100.0 * n as f64 / c.total as f64,
            "#".repeat(bar)
        );
    }
    s
}

/// Short, readable numbers: integers as integers, others to 4 significant digits.
fn fmt_value(x: f64) -> String {
    if x == x.round() && x.abs() < 1e9 {
        format!("{}", x as i64)
    } else if x.abs() >= 1e-3 && x.abs() < 1e6 {
        format!("{:.4}", x).trim_end_matches('0').to_string()
    } else {
        format!("{:.3e}", x)
    }
}
