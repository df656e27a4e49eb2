//! Measurement: `loupe bench` (named scenarios, per-pass GPU times, JSON
//! schema `loupe-bench/1`, Chrome traces), `loupe compare` (two runs, each
//! a file or a pooled folder of blocks, or a folder of runs over time) and
//! `loupe sweep` (quality knobs against the f64 reference, with a Pareto
//! plot).
//!
//! Claims about speed are ratios measured in one run: a variant scenario
//! and its base take turns frame by frame (A B A B …), so the machine's
//! drift cancels in the per-pair ratio.
//!
//! Layout: [`run`] is `loupe bench`, [`sweep`] `loupe sweep` (with its
//! brush knob), [`compare`], [`history`] and [`pool`] `loupe compare`; all three
//! measuring commands go through one loop, [`measure::run_rounds`].
//! [`scenarios`] is the scenario table, [`workloads`] what each builds,
//! [`datasets`] the scenes they start from. [`image_metrics`] judges an
//! image against a reference, [`stats`] the samples; [`json`],
//! [`scene_info`] and `sweep::schema` are the result files, [`report`]
//! the text, Markdown and CSV writers, [`plot`] and [`trace`] the
//! pictures. This module holds what the commands share: argument parsers
//! and the device, host and commit a result records.

pub mod compare;
pub mod datasets;
pub mod history;
pub mod image_metrics;
pub mod json;
pub mod measure;
pub mod plot;
pub mod pool;
pub mod report;
pub mod run;
pub mod scenarios;
pub mod scene_info;
pub mod stats;
pub mod sweep;
pub mod trace;
pub mod workloads;

use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{bail, Result};
use indicatif::ProgressStyle;
use loupe_engine::gpu::Context;
use loupe_engine::scene::{HULL_VERTEX_LIMITS, IMAGE_SIZE_LIMITS, PHANTOM_SIDE_MAX, PHANTOM_VOXELS_MAX, STEP_LIMITS};

pub use compare::CompareArgs;
pub use run::{bench, BenchArgs};
pub use sweep::SweepArgs;

use datasets::DatasetOptions;
use json::{DeviceInfo, HostInfo};

/// "WxH" → (w, h), each within the scene file's image size limits.
pub fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    let parts: Vec<&str> = s.split(['x', 'X', '×']).collect();
    let bad =
        || format!("expected WIDTHxHEIGHT with sides {}..={}, found {s:?}", IMAGE_SIZE_LIMITS.0, IMAGE_SIZE_LIMITS.1);
    let [w, h] = parts.as_slice() else { return Err(bad()) };
    let (w, h) = (w.trim().parse::<u32>().map_err(|_| bad())?, h.trim().parse::<u32>().map_err(|_| bad())?);
    let ok = |v: u32| (IMAGE_SIZE_LIMITS.0..=IMAGE_SIZE_LIMITS.1).contains(&v);
    if ok(w) && ok(h) {
        Ok((w, h))
    } else {
        Err(bad())
    }
}

/// "XxYxZ" → dims, each side 1..=PHANTOM_SIDE_MAX and at most PHANTOM_VOXELS_MAX in all.
pub fn parse_dims(s: &str) -> std::result::Result<[u32; 3], String> {
    let bad = || {
        format!("expected XxYxZ voxels, each 1..={PHANTOM_SIDE_MAX}, at most {PHANTOM_VOXELS_MAX} in all, found {s:?}")
    };
    let v: Vec<u32> = s
        .split(['x', 'X', '×'])
        .map(|p| p.trim().parse::<u32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad())?;
    let [x, y, z] = v.as_slice() else { return Err(bad()) };
    let d = [*x, *y, *z];
    let total: u64 = d.iter().map(|&a| a as u64).product();
    if d.iter().all(|&a| (1..=PHANTOM_SIDE_MAX).contains(&a)) && total <= PHANTOM_VOXELS_MAX {
        Ok(d)
    } else {
        Err(bad())
    }
}

/// Checks the numeric overrides shared by `bench` and `sweep`.
fn dataset_options(
    size: Option<(u32, u32)>,
    phantom_dims: Option<[u32; 3]>,
    step: Option<f64>,
    hull_vertices: Option<u32>,
    jitter: Option<bool>,
) -> Result<DatasetOptions> {
    if let Some(s) = step {
        if !(s.is_finite() && (STEP_LIMITS.0..=STEP_LIMITS.1).contains(&s)) {
            bail!("--step: expected a number of voxels in {}..={}, found {s}", STEP_LIMITS.0, STEP_LIMITS.1);
        }
    }
    if let Some(v) = hull_vertices {
        if !(HULL_VERTEX_LIMITS.0..=HULL_VERTEX_LIMITS.1).contains(&v) {
            bail!("--hull-vertices: expected {}..={}, found {v}", HULL_VERTEX_LIMITS.0, HULL_VERTEX_LIMITS.1);
        }
    }
    Ok(DatasetOptions { phantom_dims, size, step_voxels: step, hull_vertices, jitter, ert_threshold: None, skip: None })
}

pub fn device_info(ctx: &Context) -> DeviceInfo {
    let c = &ctx.caps;
    DeviceInfo {
        name: c.device_name.clone(),
        driver_name: c.driver_name.clone(),
        driver_info: c.driver_info.clone(),
        driver_version: c.driver_version,
        api_version: format!("{}.{}.{}", c.api_version.0, c.api_version.1, c.api_version.2),
        vendor_id: c.vendor_id,
        device_id: c.device_id,
        is_cpu: c.is_cpu,
        timestamp_period_ns: c.timestamp_period_ns,
        timestamps: c.timestamps,
    }
}

pub fn host_info() -> HostInfo {
    HostInfo {
        os: std::env::consts::OS.into(),
        arch: std::env::consts::ARCH.into(),
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
}

/// `git rev-parse HEAD` of the source this binary was built from, else of
/// the current folder; "unknown" without git.
pub fn git_commit() -> String {
    let here = std::env::current_dir().unwrap_or_default();
    for dir in [PathBuf::from(env!("CARGO_MANIFEST_DIR")), here] {
        let out = std::process::Command::new("git").args(["rev-parse", "HEAD"]).current_dir(&dir).output();
        if let Ok(o) = out {
            let s = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if o.status.success() && !s.is_empty() {
                return s;
            }
        }
    }
    "unknown".into()
}

pub fn now_unix_s() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs())
}

fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template("{msg:>28} [{bar:32}] {pos}/{len} {elapsed}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_dims_parse_with_limits() {
        assert_eq!(parse_size("512x256"), Ok((512, 256)));
        assert_eq!(parse_size("32×32"), Ok((32, 32)));
        assert!(parse_size("0x5").unwrap_err().contains("expected WIDTHxHEIGHT"));
        assert!(parse_size("12").is_err() && parse_size("1x2x3").is_err());
        assert_eq!(parse_dims("512x512x345"), Ok([512, 512, 345]));
        assert!(parse_dims("4097x1x1").is_err() && parse_dims("8x8").is_err());
        assert!(parse_dims("4096x4096x4096").is_err());
    }
}
