//! The one measuring loop of `loupe bench`, `loupe sweep` and the brush
//! knob: rounds of frames, each round one frame of every member in order
//! (a group's scenarios take turns, so the machine's drift cancels in
//! their per-round ratios), the first `warmup` rounds rendered and not
//! recorded, the timed ones stopping at the frame count or after the round
//! that crosses the time budget. What a frame is (a render, a brush stroke
//! and a render, …) and what is kept of it are the caller's; this module
//! touches no GPU object itself.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::{bail, Result};
use indicatif::ProgressBar;
use loupe_engine::gpu::PassTime;

use super::json::{CPU_FRAME, GPU_FRAME};
use super::stats::{summarize, Summary};

/// Frames per scenario when neither `--frames` nor `--time` is given.
pub const DEFAULT_FRAMES: u32 = 30;
/// The most frames a time budget may run to.
pub const FRAMES_CAP: u32 = 100_000;

/// How long the timed part of a run goes on.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    pub frames: u32,
    pub warmup: u32,
    pub time_s: Option<f64>,
}

impl Budget {
    pub fn new(frames: Option<u32>, warmup: u32, time_s: Option<f64>) -> Result<Budget> {
        if let Some(t) = time_s {
            if !(t.is_finite() && t > 0.0) {
                bail!("--time: expected a positive number of seconds, found {t}");
            }
        }
        let frames = match (frames, time_s) {
            (Some(0), _) => bail!("--frames: expected at least 1"),
            (Some(f), _) => f,
            (None, Some(_)) => FRAMES_CAP,
            (None, None) => DEFAULT_FRAMES,
        };
        Ok(Budget { frames, warmup, time_s })
    }

    /// `warmup` untimed and `frames` timed frames, no time budget.
    pub fn frames(frames: u32, warmup: u32) -> Budget {
        Budget { frames, warmup, time_s: None }
    }
}

/// Where a timed frame sits in the run.
#[derive(Clone, Copy, Debug)]
pub struct Timed {
    /// Timed round (0 = the first after the warm-up).
    pub index: usize,
    /// When the frame was started, ms since `epoch`.
    pub start_ms: f64,
}

/// Runs the rounds: in each, `frame(member, round)` for every member in
/// order, the bar advanced after each frame, and in timed rounds
/// `record(member, timed, frame)`. Returns the timed rounds run, or the
/// index of the member whose frame failed and its error (the loop stops at
/// the first failure; cleaning up is the caller's).
pub fn run_rounds<M, F, E>(
    members: &mut [M],
    budget: Budget,
    epoch: Instant,
    bar: &ProgressBar,
    mut frame: impl FnMut(&mut M, u64) -> Result<F, E>,
    mut record: impl FnMut(&mut M, Timed, F),
) -> Result<usize, (usize, E)> {
    let rounds_max = budget.warmup as u64 + budget.frames as u64;
    let mut timed_start: Option<Instant> = None;
    let mut timed_rounds = 0usize;
    for round in 0..rounds_max {
        let timed = round >= budget.warmup as u64;
        if timed && timed_start.is_none() {
            timed_start = Some(Instant::now());
        }
        for (i, m) in members.iter_mut().enumerate() {
            let start_ms = epoch.elapsed().as_secs_f64() * 1e3;
            let f = frame(m, round).map_err(|e| (i, e))?;
            bar.inc(1);
            if timed {
                record(m, Timed { index: timed_rounds, start_ms }, f);
            }
        }
        if timed {
            timed_rounds += 1;
            let over = match (budget.time_s, timed_start) {
                (Some(t), Some(s)) => s.elapsed().as_secs_f64() >= t,
                _ => false,
            };
            if over {
                break;
            }
        }
    }
    Ok(timed_rounds)
}

/// Per-metric values over the timed frames of one setting (the sweep's
/// and the brush knob's record; `loupe bench` keeps whole frames).
#[derive(Clone, Debug, Default)]
pub struct Series(BTreeMap<String, Vec<f64>>);

impl Series {
    /// One frame: each pass's GPU time, their sum as `gpu_frame` (when the
    /// device has timestamps), the CPU time as `cpu_frame`.
    pub fn push(&mut self, times: &[PassTime], cpu_ms: f64) {
        for t in times {
            self.0.entry(t.pass.to_string()).or_default().push(t.ms);
        }
        if !times.is_empty() {
            self.0.entry(GPU_FRAME.into()).or_default().push(times.iter().map(|t| t.ms).sum());
        }
        self.0.entry(CPU_FRAME.into()).or_default().push(cpu_ms);
    }

    pub fn summaries(&self) -> BTreeMap<String, Summary> {
        self.0.iter().map(|(k, v)| (k.clone(), summarize(v))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets() {
        assert_eq!(Budget::new(None, 3, None).unwrap().frames, DEFAULT_FRAMES);
        assert_eq!(Budget::new(None, 3, Some(2.0)).unwrap().frames, FRAMES_CAP);
        assert_eq!(Budget::new(Some(5), 0, Some(2.0)).unwrap().frames, 5);
        assert!(Budget::new(Some(0), 0, None).is_err());
        assert!(Budget::new(None, 0, Some(-1.0)).is_err());
    }

    #[test]
    fn rounds_interleave_members_and_skip_the_warmup() {
        let mut members = vec![('a', Vec::new()), ('b', Vec::new())];
        let mut order = Vec::new();
        let bar = ProgressBar::hidden();
        let rounds = run_rounds(
            &mut members,
            Budget::frames(2, 1),
            Instant::now(),
            &bar,
            |m, round| -> Result<u64, ()> {
                order.push((m.0, round));
                Ok(round)
            },
            |m, t, round| m.1.push((t.index, round)),
        );
        assert_eq!(rounds, Ok(2));
        assert_eq!(order, [('a', 0), ('b', 0), ('a', 1), ('b', 1), ('a', 2), ('b', 2)]);
        assert_eq!(members[0].1, [(0, 1), (1, 2)]);
        assert_eq!(members[1].1, [(0, 1), (1, 2)]);
        assert_eq!(bar.position(), 6);
        // The first failure stops the loop and names its member.
        let failed = run_rounds(
            &mut members,
            Budget::frames(3, 0),
            Instant::now(),
            &bar,
            |m, round| if m.0 == 'b' && round == 1 { Err("broken") } else { Ok(()) },
            |_, _, ()| {},
        );
        assert_eq!(failed, Err((1, "broken")));
    }

    #[test]
    fn series_sum_the_passes_when_there_are_any() {
        let mut s = Series::default();
        s.push(&[PassTime { pass: "prepass", ms: 1.0 }, PassTime { pass: "raycast", ms: 2.5 }], 9.0);
        s.push(&[], 8.0);
        let m = s.summaries();
        assert_eq!(m[GPU_FRAME].n, 1);
        assert_eq!(m[GPU_FRAME].median, 3.5);
        assert_eq!(m[CPU_FRAME].n, 2);
        assert_eq!(m["raycast"].median, 2.5);
    }
}
