//! The kiosk benchmark (`--bench-report`): its phases and its record.
//! The view first settles (input held until every pixel is at full
//! quality: the picture a surgeon meets), then the input moves it (the
//! measured frames), then, after `--bench-moving-frames`, the input holds
//! again until the view is back at full quality (timed from the last
//! moving frame's present). Every frame is recorded: its phase, present
//! to present, what it drew and at which level, whether every pixel
//! outside the change was at full quality, its pose latency and, once its
//! fence signalled, its GPU passes (pre-pass, refinement, the change's
//! raycast, its upscale, the conversion to the display image, the
//! composition). Plain numbers in, JSON out.

use std::time::Instant;

use loupe_engine::gpu::present::HostTimes;
use loupe_engine::gpu::PassTime;
use loupe_engine::kiosk::Level;
use loupe_engine::render::ViewWork;

use super::session::Session;

/// Frames per block when the benchmark alternates the adaptive and the
/// fixed full-quality case.
pub const BENCH_BLOCK: u64 = 20;

/// The longest the benchmark waits for the view to settle or to come back
/// to full quality, in seconds.
const PHASE_LIMIT_S: f64 = 300.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Settle,
    Moving,
    Rest,
}

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Phase::Settle => "settle",
            Phase::Moving => "moving",
            Phase::Rest => "rest",
        }
    }
}

/// One presented frame, as the benchmark saw it.
#[derive(Clone, Debug)]
pub struct FrameRecord {
    pub phase: Phase,
    /// A fixed full-quality block's frame (no controller).
    pub fixed: bool,
    /// Present to present (the first frame: 0).
    pub ms: f64,
    /// The level its change was drawn at (None: nothing changed).
    pub level: Option<Level>,
    /// Pixels of the change's footprint outside the part drawn at the
    /// level, drawn at full quality (the moving lens's trail).
    pub trail_px: u64,
    pub work: ViewWork,
    /// The heads-up line said full quality.
    pub hud_full: bool,
    pub pose_to_present_ms: Option<f64>,
    /// CPU time before the GPU call (input, controls, overlay), and the
    /// GPU call itself (fence wait, record, submit, present).
    pub cpu_ms: f64,
    pub gpu_call_ms: f64,
    /// The GPU call's parts on the host.
    pub host: HostTimes,
    /// Filled in when its fence signalled.
    pub passes: Option<Vec<PassTime>>,
}

/// The benchmark's state and record.
pub struct Bench {
    pub phase: Phase,
    started: Instant,
    /// When the input started moving the view, and the last moving frame's present.
    motion_start: Option<Instant>,
    last_moving: Option<Instant>,
    settle: Option<(u64, f64, bool)>,
    moving_frames: u64,
    /// From the last moving frame's present to the present of the frame
    /// that left every pixel at full quality; None: not reached.
    back_to_full_ms: Option<f64>,
    rest_frames: u64,
    pub frames: Vec<FrameRecord>,
    /// Every "view at full quality" of the run (ms after its last change).
    pub back_to_full_log: Vec<f64>,
}

impl Bench {
    pub fn new() -> Bench {
        Bench {
            phase: Phase::Settle,
            started: Instant::now(),
            motion_start: None,
            last_moving: None,
            settle: None,
            moving_frames: 0,
            back_to_full_ms: None,
            rest_frames: 0,
            frames: Vec::new(),
            back_to_full_log: Vec::new(),
        }
    }

    /// Whether the input is held this frame (settling or at rest).
    pub fn holds_input(&self) -> bool {
        self.phase != Phase::Moving
    }

    /// Seconds of motion so far, for the scripted lens (0 while settling,
    /// frozen at the last moving frame once at rest).
    pub fn motion_s(&self, now: Instant) -> f64 {
        match (self.motion_start, self.phase) {
            (Some(s), Phase::Moving) => (now - s).as_secs_f64(),
            (Some(s), Phase::Rest) => (self.last_moving.unwrap_or(now) - s).as_secs_f64(),
            _ => 0.0,
        }
    }

    /// Moving frames so far: the fixed blocks alternate on them.
    pub fn moving_frames(&self) -> u64 {
        self.moving_frames
    }

    /// Records a presented frame and moves between the phases; returns
    /// whether the benchmark is over (back at full quality after its
    /// moving frames, or a phase ran past its limit).
    pub fn presented(&mut self, record: FrameRecord, now: Instant, moving_limit: Option<u64>) -> bool {
        let (complete, idle) = (record.work.complete, record.work.idle);
        self.frames.push(record);
        match self.phase {
            // Until nothing is left to draw (the view and its backdrop
            // complete), as a kiosk at rest for a while is.
            Phase::Settle => {
                let s = (now - self.started).as_secs_f64();
                if idle || s > PHASE_LIMIT_S {
                    self.settle = Some((self.frames.len() as u64, s * 1e3, complete));
                    self.phase = Phase::Moving;
                    self.motion_start = Some(now);
                }
                false
            }
            Phase::Moving => {
                self.moving_frames += 1;
                self.last_moving = Some(now);
                if moving_limit.is_some_and(|n| self.moving_frames >= n) {
                    self.phase = Phase::Rest;
                }
                false
            }
            Phase::Rest => {
                self.rest_frames += 1;
                let since = (now - self.last_moving.unwrap_or(now)).as_secs_f64();
                if complete {
                    self.back_to_full_ms = Some(since * 1e3);
                }
                complete || since > PHASE_LIMIT_S
            }
        }
    }

    /// A finished frame's GPU passes, by the id its frame was given (its
    /// index in `frames`).
    pub fn finished(&mut self, id: u64, passes: &[PassTime]) {
        if let Some(f) = self.frames.get_mut(id as usize) {
            f.passes = Some(passes.to_vec());
        }
    }

    /// The report (`levels`: the controller's; `script`: what moved the view).
    pub fn report(&self, levels: &[Level], script: &str) -> serde_json::Value {
        let moving: Vec<&FrameRecord> = self.frames.iter().filter(|f| f.phase == Phase::Moving && f.ms > 0.0).collect();
        let adaptive: Vec<&FrameRecord> = moving.iter().copied().filter(|f| !f.fixed).collect();
        let fixed: Vec<&FrameRecord> = moving.iter().copied().filter(|f| f.fixed).collect();
        let ms = |v: &[&FrameRecord]| v.iter().map(|f| f.ms).collect::<Vec<f64>>();
        // Frames that drew a change: the view moved.
        let changing: Vec<&FrameRecord> = adaptive.iter().copied().filter(|f| f.work.level_px > 0).collect();
        let outside_full: Vec<&FrameRecord> =
            changing.iter().copied().filter(|f| f.work.coarse_outside_px == 0).collect();
        let mut used = vec![0u64; levels.len()];
        for f in &changing {
            if let Some(l) = f.level {
                used[l.index.min(levels.len() - 1)] += 1;
            }
        }
        let latency = |v: &[&FrameRecord]| {
            let l: Vec<f64> = v.iter().filter_map(|f| f.pose_to_present_ms).collect();
            serde_json::json!({"poses": l.len(), "p50": percentile(&l, 50.0), "p90": percentile(&l, 90.0),
                "max": l.iter().copied().fold(0.0, f64::max)})
        };
        let gpu = |keep: &dyn Fn(&FrameRecord) -> bool| {
            let v: Vec<(ViewWork, &[PassTime])> = (self.frames.iter())
                .filter(|f| f.phase == Phase::Moving && keep(f))
                .filter_map(|f| f.passes.as_deref().map(|p| (f.work, p)))
                .collect();
            passes(&v)
        };
        let cpu = |v: &[&FrameRecord]| {
            let c: Vec<f64> = v.iter().map(|f| f.cpu_ms).collect();
            let g: Vec<f64> = v.iter().map(|f| f.gpu_call_ms).collect();
            serde_json::json!({"before_gpu_call": spread(&c), "gpu_call": spread(&g)})
        };
        let rest: Vec<&FrameRecord> = self.frames.iter().filter(|f| f.phase == Phase::Rest).collect();
        serde_json::json!({
            "profile": if cfg!(debug_assertions) { "debug" } else { "release" },
            "block_frames": BENCH_BLOCK,
            "settle": self.settle.map(|(frames, ms, complete)| serde_json::json!({
                "frames": frames, "ms": ms, "complete_when_motion_began": complete})),
            "moving_frames": self.moving_frames,
            "adaptive": stats(&ms(&adaptive)),
            // The frames that drew a change (the lens moved, the view turned).
            "adaptive_changing": stats(&ms(&changing)),
            "adaptive_changing_outside_at_full_quality": {
                "frames": outside_full.len(), "of": changing.len(), "times": stats(&ms(&outside_full))},
            // What moved the view: the scripted lens, the scripted turn, or the input alone.
            "script": script,
            "fixed_full_quality": stats(&ms(&fixed)),
            "levels": levels.iter().zip(&used).map(|(l, n)| serde_json::json!({"index": l.index, "scale": l.scale,
                "step_factor": l.step_factor, "frames": n})).collect::<Vec<_>>(),
            "pose_to_present_ms": {"adaptive": latency(&adaptive), "fixed_full_quality": latency(&fixed)},
            "cpu_ms": {"adaptive_changing": cpu(&changing)},
            "gpu_passes": {
                "adaptive_changing": gpu(&|f| !f.fixed && f.work.level_px > 0),
                "adaptive_at_rest": gpu(&|f| !f.fixed && f.work.level_px == 0),
                "fixed_full_quality": gpu(&|f| f.fixed),
            },
            "rest": {"frames": self.rest_frames, "back_to_full_quality_ms": self.back_to_full_ms,
                "refined_px": rest.iter().map(|f| f.work.full_px).sum::<u64>(),
                "times": stats(&ms(&rest))},
            "back_to_full_quality_ms": self.back_to_full_log,
            "frames": self.frames.iter().enumerate().map(|(i, f)| frame_json(i, f)).collect::<Vec<_>>(),
        })
    }
}

fn frame_json(i: usize, f: &FrameRecord) -> serde_json::Value {
    let w = &f.work;
    let passes = f.passes.as_ref().map(|p| {
        let mut m = serde_json::Map::new();
        for t in p {
            let e = m.entry(t.pass).or_insert(serde_json::json!(0.0));
            *e = serde_json::json!(e.as_f64().unwrap_or(0.0) + t.ms);
        }
        serde_json::Value::Object(m)
    });
    serde_json::json!({
        "i": i, "phase": f.phase.name(), "fixed": f.fixed, "ms": f.ms,
        "level": f.level.map(|l| l.index), "whole": w.whole, "change_px": w.level_px,
        "raycast_px": w.level_render_px, "full_px": w.full_px, "trail_px": f.trail_px,
        "copied_px": w.copied_px, "backdrop_px": w.backdrop_px, "idle": w.idle, "layers_reused": w.layers_reused,
        "outside_full": w.coarse_outside_px == 0, "coarse_outside_px": w.coarse_outside_px,
        "complete": w.complete, "hud_full": f.hud_full, "pose_to_present_ms": f.pose_to_present_ms,
        "cpu_ms": f.cpu_ms, "gpu_call_ms": f.gpu_call_ms,
        "host_ms": {"fence_wait": f.host.fence_wait_ms, "acquire": f.host.acquire_ms, "record": f.host.record_ms,
            "submit": f.host.submit_ms, "present": f.host.present_ms},
        "gpu_ms": f.passes.as_ref().map(|p| p.iter().map(|t| t.ms).sum::<f64>()), "passes": passes,
    })
}

fn percentile(v: &[f64], p: f64) -> f64 {
    Session::percentile(v, p)
}

fn stats(v: &[f64]) -> serde_json::Value {
    serde_json::json!({"frames": v.len(), "p50_ms": percentile(v, 50.0), "p90_ms": percentile(v, 90.0),
        "p95_ms": percentile(v, 95.0), "p99_ms": percentile(v, 99.0), "max_ms": v.iter().copied().fold(0.0, f64::max)})
}

fn spread(v: &[f64]) -> serde_json::Value {
    serde_json::json!({"frames": v.len(), "p50_ms": percentile(v, 50.0), "p95_ms": percentile(v, 95.0),
        "max_ms": v.iter().copied().fold(0.0, f64::max)})
}

/// Per pass and in total, over the frames given.
pub fn passes(frames: &[(ViewWork, &[PassTime])]) -> serde_json::Value {
    let names = ["prepass", "refine", "backdrop", "copy", "raycast", "upscale", "convert", "compose"];
    let sum = |p: &[PassTime], names: &[&str]| p.iter().filter(|t| names.contains(&t.pass)).map(|t| t.ms).sum::<f64>();
    let mut out = serde_json::Map::new();
    for name in names {
        let v: Vec<f64> = frames.iter().map(|(_, p)| sum(p, &[name])).collect();
        out.insert(name.into(), spread(&v));
    }
    let total: Vec<f64> = frames.iter().map(|(_, p)| p.iter().map(|t| t.ms).sum()).collect();
    out.insert("gpu_total".into(), spread(&total));
    let fixed: Vec<f64> = frames.iter().map(|(_, p)| sum(p, &["compose", "convert", "upscale"])).collect();
    out.insert("fixed_compose_convert_upscale".into(), spread(&fixed));
    let px = |f: fn(&ViewWork) -> u64| {
        let v: Vec<f64> = frames.iter().map(|(w, _)| f(w) as f64).collect();
        serde_json::json!({"p50": percentile(&v, 50.0), "p95": percentile(&v, 95.0)})
    };
    out.insert("whole_frames".into(), frames.iter().filter(|(w, _)| w.whole).count().into());
    out.insert("change_px".into(), px(|w| w.level_px));
    out.insert("raycast_px".into(), px(|w| w.level_render_px));
    out.insert("refined_px".into(), px(|w| w.full_px));
    out.insert("copied_px".into(), px(|w| w.copied_px));
    serde_json::Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(phase: Phase, ms: f64, work: ViewWork) -> FrameRecord {
        FrameRecord {
            phase,
            fixed: false,
            ms,
            level: None,
            trail_px: 0,
            work,
            hud_full: work.complete,
            pose_to_present_ms: None,
            cpu_ms: 0.0,
            gpu_call_ms: 0.0,
            host: HostTimes::default(),
            passes: None,
        }
    }

    #[test]
    fn passes_are_summed_per_frame_and_split_by_name() {
        let t = |pass, ms| PassTime { pass, ms };
        let work = ViewWork { level_px: 10, ..Default::default() };
        let a = vec![t("prepass", 1.0), t("raycast", 10.0), t("prepass", 2.0), t("compose", 3.0)];
        let v = passes(&[(work, &a)]);
        assert_eq!(v["prepass"]["p50_ms"], 3.0);
        assert_eq!(v["gpu_total"]["p50_ms"], 16.0);
        assert_eq!(v["fixed_compose_convert_upscale"]["p95_ms"], 3.0);
        assert_eq!(v["raycast"]["frames"], 1);
        assert_eq!(percentile(&[], 50.0), 0.0);
    }

    #[test]
    fn phases_settle_move_and_rest_until_full_quality() {
        let mut b = Bench::new();
        let t0 = Instant::now();
        let coarse = ViewWork { level_px: 100, coarse_outside_px: 5, ..Default::default() };
        let full = ViewWork { complete: true, idle: true, ..Default::default() };
        assert!(b.holds_input());
        assert!(!b.presented(record(Phase::Settle, 0.0, coarse), t0, Some(2)));
        assert_eq!(b.phase, Phase::Settle, "not complete yet");
        let filling = ViewWork { complete: true, full_px: 50, backdrop_px: 50, ..Default::default() };
        assert!(!b.presented(record(Phase::Settle, 0.0, filling), t0, Some(2)));
        assert_eq!(b.phase, Phase::Settle, "the backdrop is not complete yet");
        assert!(!b.presented(record(Phase::Settle, 5.0, full), t0, Some(2)));
        assert_eq!(b.phase, Phase::Moving);
        assert!(!b.holds_input());
        let moving = ViewWork { level_px: 100, ..Default::default() };
        b.presented(record(Phase::Moving, 20.0, moving), t0, Some(2));
        b.finished(3, &[PassTime { pass: "raycast", ms: 7.0 }]);
        b.presented(record(Phase::Moving, 30.0, coarse), t0, Some(2));
        assert_eq!(b.phase, Phase::Rest);
        assert!(!b.presented(record(Phase::Rest, 10.0, coarse), t0, Some(2)));
        assert!(b.presented(record(Phase::Rest, 10.0, full), t0, Some(2)), "over once back at full quality");
        let r = b.report(&[Level { index: 0, scale: 1.0, step_factor: 1.0 }], "lens");
        assert_eq!(r["settle"]["frames"], 3);
        assert_eq!(r["settle"]["complete_when_motion_began"], true);
        assert_eq!(r["moving_frames"], 2);
        assert_eq!(r["adaptive_changing"]["frames"], 2);
        assert_eq!(r["adaptive_changing_outside_at_full_quality"]["frames"], 1);
        assert_eq!(r["rest"]["frames"], 2);
        assert!(r["rest"]["back_to_full_quality_ms"].as_f64().is_some());
        let frames = r["frames"].as_array().unwrap();
        assert_eq!(frames.len(), 7);
        assert_eq!(frames[3]["gpu_ms"], 7.0);
        assert_eq!(
            (frames[3]["outside_full"].as_bool(), frames[4]["outside_full"].as_bool()),
            (Some(true), Some(false))
        );
        assert_eq!(frames[6]["phase"], "rest");
    }
}
