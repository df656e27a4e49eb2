//! The one measuring loop of `loupe bench`, `loupe sweep` and the brush
//! knob: rounds of frames, each round one frame of every member in the
//! alternating order of [`round_order`] (a group's scenarios take turns, so
//! the machine's drift cancels in their per-round ratios, and none always
//! runs first), the first `warmup` rounds rendered and not recorded, the timed ones stopping at the frame count or after the round
//! that crosses the time budget. What a frame is (a render, a brush stroke
//! and a render, …) and what is kept of it are the caller's; this module
//! touches no GPU object itself.

use std::collections::{BTreeMap, BTreeSet};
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
    /// Its place in the round's order (0 = ran first).
    pub slot: usize,
}

/// The order of the members in round `round`, counting the warm-up rounds
/// from 0: timed round k (`round - warmup`) runs them as listed when k is
/// even and reversed when k is odd, and the warm-up rounds continue the
/// alternation backwards (the last one reversed). Every member's mean place
/// is then the same over any two consecutive rounds, and of any two
/// members each runs first in half the rounds, so a cost that depends on
/// the place in the round (a cache the previous member warmed) does not
/// bias a ratio.
pub fn round_order(round: u64, warmup: u32, members: usize) -> Vec<usize> {
    let listed = (round + warmup as u64).is_multiple_of(2);
    if listed {
        (0..members).collect()
    } else {
        (0..members).rev().collect()
    }
}

/// Runs the rounds: in each, `frame(member, round)` for every member in
/// the round's [`round_order`], the bar advanced after each frame, and in timed rounds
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
        for (slot, i) in round_order(round, budget.warmup, members.len()).into_iter().enumerate() {
            let m = &mut members[i];
            let start_ms = epoch.elapsed().as_secs_f64() * 1e3;
            let f = frame(m, round).map_err(|e| (i, e))?;
            bar.inc(1);
            if timed {
                record(m, Timed { index: timed_rounds, start_ms, slot }, f);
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

/// Per-metric values over the timed frames of one setting, one entry per
/// timed round (the sweep's and the brush knob's record; `loupe bench`
/// keeps whole frames).
#[derive(Clone, Debug, Default)]
pub struct Series(Vec<BTreeMap<String, f64>>);

impl Series {
    /// One frame: each pass's GPU time, their sum as `gpu_frame` (when the
    /// device has timestamps), the CPU time as `cpu_frame`.
    pub fn push(&mut self, times: &[PassTime], cpu_ms: f64) {
        let mut frame: BTreeMap<String, f64> = times.iter().map(|t| (t.pass.to_string(), t.ms)).collect();
        if !times.is_empty() {
            frame.insert(GPU_FRAME.into(), times.iter().map(|t| t.ms).sum());
        }
        frame.insert(CPU_FRAME.into(), cpu_ms);
        self.0.push(frame);
    }

    /// Every metric some frame has.
    pub fn metrics(&self) -> BTreeSet<&str> {
        self.0.iter().flat_map(|f| f.keys().map(String::as_str)).collect()
    }

    /// A metric's value in every frame, NaN where a frame lacks it (so two
    /// series pair up round by round).
    pub fn values(&self, metric: &str) -> Vec<f64> {
        self.0.iter().map(|f| f.get(metric).copied().unwrap_or(f64::NAN)).collect()
    }

    pub fn summaries(&self) -> BTreeMap<String, Summary> {
        self.metrics().into_iter().map(|m| (m.to_string(), summarize(&self.values(m)))).collect()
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
    fn the_order_alternates_from_the_first_timed_round() {
        assert_eq!(round_order(0, 0, 3), [0, 1, 2]);
        assert_eq!(round_order(1, 0, 3), [2, 1, 0]);
        assert_eq!(round_order(2, 0, 3), [0, 1, 2]);
        // Two warm-up rounds: reversed, listed, then timed round 0 listed.
        assert_eq!(round_order(0, 2, 2), [0, 1]);
        assert_eq!(round_order(1, 2, 2), [1, 0]);
        assert_eq!(round_order(2, 2, 2), [0, 1]);
        assert_eq!(round_order(3, 2, 2), [1, 0]);
        assert_eq!(round_order(7, 1, 1), [0]);
        assert!(round_order(0, 0, 0).is_empty());
        // Three members, one warm-up round, three timed: every (round, member).
        let mut members = vec!['a', 'b', 'c'];
        let mut order = Vec::new();
        let rounds = run_rounds(
            &mut members,
            Budget::frames(3, 1),
            Instant::now(),
            &ProgressBar::hidden(),
            |m, round| -> Result<(), ()> {
                order.push((round, *m));
                Ok(())
            },
            |_, _, ()| {},
        );
        assert_eq!(rounds, Ok(3));
        let want: Vec<(u64, char)> = [(0, "cba"), (1, "abc"), (2, "cba"), (3, "abc")]
            .iter()
            .flat_map(|&(r, s)| s.chars().map(move |c| (r, c)))
            .collect();
        assert_eq!(order, want);
    }

    #[test]
    fn rounds_alternate_members_and_skip_the_warmup() {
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
            |m, t, round| m.1.push((t.index, t.slot, round)),
        );
        assert_eq!(rounds, Ok(2));
        // The warm-up round reversed, then timed round 0 as listed, 1 reversed.
        assert_eq!(order, [('b', 0), ('a', 0), ('a', 1), ('b', 1), ('b', 2), ('a', 2)]);
        assert_eq!(members[0].1, [(0, 0, 1), (1, 1, 2)]);
        assert_eq!(members[1].1, [(0, 1, 1), (1, 0, 2)]);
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
        assert_eq!(s.values(GPU_FRAME)[0], 3.5);
        assert!(s.values(GPU_FRAME)[1].is_nan());
        let m = s.summaries();
        assert_eq!(m[GPU_FRAME].n, 1);
        assert_eq!(m[GPU_FRAME].median, 3.5);
        assert_eq!(m[CPU_FRAME].n, 2);
        assert_eq!(m["raycast"].median, 2.5);
    }
}
