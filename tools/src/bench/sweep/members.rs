//! The sweep's settings built and timed together: the base and every
//! setting become members of one run of the measuring loop
//! ([`measure::run_rounds`]), so each round times every one of them in the
//! alternating order `loupe bench` uses, a repeated setting is timed again
//! in its own frames, and each setting's times pair up round by round with
//! the base's. Afterwards each member's last image is judged (the
//! reference, or the exact brush) and its renderer freed.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::{Context as _, Result};
use indicatif::ProgressBar;
use loupe_engine::gpu::{Context, PassTime};
use loupe_engine::mesh::Mesh;
use loupe_engine::reference::RefImage;
use loupe_engine::render::{Frame, Renderer};
use loupe_engine::scene::Scene;

use super::brush_knob::{test_name, BrushInfo, BrushRun};
use super::settings::Setting;
use crate::bench::image_metrics::{image_error, ErrorInfo};
use crate::bench::measure::{self, Budget, Series};
use crate::bench::stats::{paired_ratio, seed_for, RatioStats, Summary};

/// What is being timed: the plain renderer over a setting's proxy, or a
/// brush setting's strokes.
enum Work {
    Render { renderer: Renderer, scene: Scene, last: Option<Frame> },
    Brush(BrushRun),
}

/// One member of the run: its work and its timed frames.
pub struct Member {
    /// Names the member in errors and seeds ("step=0.5", "base").
    pub label: String,
    work: Work,
    series: Series,
    proxy_vertices: usize,
}

/// A member's result.
pub struct Measured {
    pub times: BTreeMap<String, Summary>,
    pub error: ErrorInfo,
    pub proxy_vertices: usize,
    pub brush: Option<BrushInfo>,
    pub series: Series,
}

impl Member {
    /// The plain renderer of `scene` over `mesh`.
    pub fn render(ctx: &Context, label: String, scene: Scene, mesh: &Mesh) -> Result<Member> {
        let mut renderer =
            Renderer::new(ctx, &scene.volume, &scene.tf, &mesh.positions, &mesh.indices, scene.width, scene.height)
                .with_context(|| format!("setting {label}"))?;
        // Built at upload, as a scene's are, not in the first frame.
        if let Err(e) = renderer.ensure_gradients(ctx, &scene.quality) {
            renderer.destroy(ctx);
            return Err(e).with_context(|| format!("setting {label}: the gradient volume"));
        }
        if let (bytes, Some(ms)) = renderer.gradient_info() {
            eprintln!(
                "setting {label}: gradient volume {bytes} bytes ({:.1} MiB), built in {ms:.1} ms",
                bytes as f64 / 1048576.0
            );
        }
        let work = Work::Render { renderer, scene, last: None };
        Ok(Member { label, work, series: Series::default(), proxy_vertices: mesh.vertex_count() })
    }

    /// A brush setting: `strokes` erase strokes with the inside test `test`.
    pub fn brush(
        ctx: &Context,
        label: String,
        scene: &Scene,
        test: loupe_engine::render::InsideTest,
        strokes: u32,
        proxy_vertices: usize,
    ) -> Result<Member> {
        let run =
            BrushRun::new(ctx, scene, test, strokes).with_context(|| format!("brush setting {}", test_name(test)))?;
        Ok(Member { label, work: Work::Brush(run), series: Series::default(), proxy_vertices })
    }

    fn frame(&mut self, ctx: &Context, round: u64) -> Result<(Vec<PassTime>, f64)> {
        match &mut self.work {
            Work::Render { renderer, scene, last } => {
                let f = renderer.render(ctx, &scene.camera, &scene.quality)?;
                let t = (f.times.clone(), f.cpu_ms);
                *last = Some(f);
                Ok(t)
            }
            Work::Brush(run) => run.stroke(ctx, round),
        }
    }

    /// Judges the last image (rendering settings: against `references` of
    /// their size) and frees the renderer.
    fn finish(self, ctx: &Context, references: &BTreeMap<(u32, u32), RefImage>) -> Result<Measured> {
        let Member { label, work, series, proxy_vertices } = self;
        let (error, brush) = match work {
            Work::Render { renderer, scene, last } => {
                renderer.destroy(ctx);
                let frame = last.context("no frame rendered")?;
                let reference = references.get(&(scene.width, scene.height)).context("no reference of its size")?;
                (image_error(&frame, &reference.pixels).with_context(|| format!("setting {label}"))?, None)
            }
            Work::Brush(run) => {
                let m = run.finish(ctx)?;
                (m.error, Some(m.info))
            }
        };
        Ok(Measured { times: series.summaries(), error, proxy_vertices, brush, series })
    }

    pub fn destroy(self, ctx: &Context) {
        match self.work {
            Work::Render { renderer, .. } => renderer.destroy(ctx),
            Work::Brush(run) => run.destroy(ctx),
        }
    }
}

/// Runs `members` interleaved for `warmup` + `frames` rounds and judges
/// each; returns their results in order and the timed rounds run. Every
/// member is freed, on success and on failure.
pub fn run_members(
    ctx: &Context,
    mut members: Vec<Member>,
    frames: u32,
    warmup: u32,
    references: &BTreeMap<(u32, u32), RefImage>,
    bar: &ProgressBar,
) -> Result<(Vec<Measured>, usize)> {
    let rounds = measure::run_rounds(
        &mut members,
        Budget::frames(frames, warmup),
        Instant::now(),
        bar,
        |m, round| m.frame(ctx, round),
        |m, _, (times, cpu_ms)| m.series.push(&times, cpu_ms),
    );
    let rounds = match rounds {
        Ok(n) => n,
        Err((i, e)) => {
            let label = members[i].label.clone();
            for m in members {
                m.destroy(ctx);
            }
            return Err(e.context(format!("timing setting {label}")));
        }
    };
    let mut out = Vec::new();
    let mut failure = None;
    for m in members {
        if failure.is_some() {
            m.destroy(ctx);
            continue;
        }
        match m.finish(ctx, references) {
            Ok(x) => out.push(x),
            Err(e) => failure = Some(e),
        }
    }
    match failure {
        Some(e) => Err(e),
        None => Ok((out, rounds)),
    }
}

/// The members of a sweep in their listed order, with their labels: the
/// base first, then every setting as given, a setting equal to the base
/// (or to another) still a member of its own, timed in its own frames.
pub fn lineup<'a>(base: &'a Setting, list: &'a [Setting]) -> Vec<(String, &'a Setting)> {
    std::iter::once(("base".to_string(), base))
        .chain(list.iter().map(|s| (format!("{}={}", s.knob, s.value), s)))
        .collect()
}

/// `setting / base` per timed round for every metric both have, its
/// median and 95 % bootstrap interval (seeded by `name` and the metric).
pub fn ratios_to_base(setting: &Series, base: &Series, name: &str) -> BTreeMap<String, RatioStats> {
    let base_metrics = base.metrics();
    setting
        .metrics()
        .into_iter()
        .filter(|m| base_metrics.contains(m))
        .filter_map(|m| {
            let seed = seed_for(&format!("sweep:{name}:{m}"));
            paired_ratio(&setting.values(m), &base.values(m), seed).map(|r| (m.to_string(), r))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::sweep::settings::{settings, test_base, Knobs};

    /// The sweep's schedule: every (round, member) pair of a small sweep
    /// whose step 0.5 repeats the base's, with one warm-up round.
    #[test]
    fn a_sweep_times_the_base_and_every_setting_in_every_round_alternating() {
        let base = test_base();
        let list = settings(&base, &Knobs { steps: vec![1.0, 0.5], ..Default::default() }, false);
        let mut members: Vec<String> = lineup(&base, &list).into_iter().map(|(l, _)| l).collect();
        assert_eq!(members, ["base", "step=1", "step=0.5"]);
        let mut order = Vec::new();
        let mut timed = Vec::new();
        let rounds = measure::run_rounds(
            &mut members,
            Budget::frames(3, 1),
            Instant::now(),
            &ProgressBar::hidden(),
            |m, round| -> Result<(), ()> {
                order.push(format!("{round}:{m}"));
                Ok(())
            },
            |m, t, ()| timed.push((t.index, t.slot, m.clone())),
        );
        assert_eq!(rounds, Ok(3));
        let want = [
            "0:step=0.5",
            "0:step=1",
            "0:base", // the warm-up round, reversed
            "1:base",
            "1:step=1",
            "1:step=0.5", // timed round 0, as listed
            "2:step=0.5",
            "2:step=1",
            "2:base",
            "3:base",
            "3:step=1",
            "3:step=0.5",
        ];
        assert_eq!(order, want);
        assert_eq!(timed.len(), 9);
        assert!(timed.iter().filter(|t| t.2 == "step=0.5").map(|t| (t.0, t.1)).eq([(0, 2), (1, 0), (2, 2)]));
    }

    #[test]
    fn ratios_pair_rounds_and_keep_the_shared_metrics() {
        let (mut base, mut s) = (Series::default(), Series::default());
        for k in 0..4 {
            let drift = 1.0 + k as f64;
            base.push(&[PassTime { pass: "raycast", ms: drift }], 10.0 * drift);
            s.push(&[PassTime { pass: "raycast", ms: 2.0 * drift }, PassTime { pass: "edit", ms: 1.0 }], 10.0 * drift);
        }
        let r = ratios_to_base(&s, &base, "x");
        assert_eq!(r.keys().collect::<Vec<_>>(), ["cpu_frame", "gpu_frame", "raycast"]);
        assert_eq!(r["raycast"].per_pair, [2.0; 4]);
        assert_eq!((r["raycast"].median, r["raycast"].ci95), (2.0, [2.0, 2.0]));
        assert_eq!(r["cpu_frame"].median, 1.0);
    }
}
