//! The adaptive quality controller: keeps the GPU time of a frame within a
//! budget by drawing the pixels that changed (the renderer's kept view
//! draws only those) at a level: fewer pixels (a smaller resolution,
//! scaled up) and fewer samples (a longer step). With what is left of the
//! budget the kept view refines its coarse tiles at full quality.
//!
//! It steers on the GPU's own timestamps of each frame, which arrive when
//! that frame's fence signals, two frames after its level was chosen, and
//! tagged with the level and the pixels it drew ([`FrameCost`]). Its model
//! is `fixed + per_pixel(level) × pixels`: each level's cost per pixel is a
//! running average of what the GPU measured at that level, and a level
//! not yet measured is predicted from the nearest measured one by
//! `scale² / step_factor`. A frame over budget drops to the finest level
//! predicted to fit; a finer level is taken again only when predicted to
//! fit within `refine_margin` of the budget (hysteresis against flicker),
//! one level at a time, and only once the present level has been measured
//! since it was taken: with the feedback two frames late, a prediction
//! from a coarser level must not carry the view several levels finer
//! before the first of them has been timed (a lens starting to move went
//! from the floor to level 1 in three frames, 260 ms each).

/// What the controller may do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Frame-time budget while moving, in milliseconds.
    pub budget_ms: f64,
    /// Smallest render-resolution scale (per side), in (0, 1].
    pub min_scale: f64,
    /// Largest step multiplier, at least 1.
    pub max_step_factor: f64,
    /// Levels between full quality and the floor (inclusive of both).
    pub levels: usize,
    /// Only go to a finer level when the prediction there stays below
    /// this share of the budget (hysteresis against flicker); refinement
    /// fills a moving frame up to it (a frame at rest, up to the budget).
    pub refine_margin: f64,
    /// Weight of the newest measurement in the running averages, (0, 1].
    pub smoothing: f64,
    /// Full-quality pixels a frame with nothing else to draw refines at
    /// least, so that the view always reaches full quality.
    pub min_refine_px: u64,
    /// After a change, the first this many frames at rest refine only
    /// `min_refine_px`: the pixels left coarse may cost several times what
    /// the model learned elsewhere (a stopped lens's footprint is all
    /// inside the lens), and the first piece's time arrives only after the
    /// frames in flight (two) have been chosen.
    pub probe_frames: u32,
}

/// The default floor: an eighth of the resolution per side (a 1280×680
/// view turns at 160×85, 13 600 rays) and four times the step. A quarter
/// (54 400 rays) took 90–110 ms a turned frame on two lavapipe cores, an
/// eighth about 30; the picture stays a recognisable, smoothly scaled-up
/// head while it turns, and is refined at rest.
pub const DEFAULT_FLOOR_SCALE: f64 = 0.125;
/// The default floor's step factor.
pub const DEFAULT_FLOOR_STEP: f64 = 4.0;
/// Levels from full quality to the default floor: each about 1.85 times
/// cheaper than the one before (`(scale² / step)` over 9 steps), about the
/// ratio the quarter floor had over 7.
pub const DEFAULT_LEVELS: usize = 10;

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            budget_ms: 33.0,
            min_scale: DEFAULT_FLOOR_SCALE,
            max_step_factor: DEFAULT_FLOOR_STEP,
            levels: DEFAULT_LEVELS,
            refine_margin: 0.7,
            smoothing: 0.25,
            // Four of the kept view's 16-pixel tiles: about 20 ms where a
            // full-quality pixel is dearest (inside a shaded lens).
            min_refine_px: 4 * 16 * 16,
            probe_frames: 3,
        }
    }
}

impl ControllerConfig {
    /// Checks the values; the error names the setting and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.budget_ms.is_finite() && self.budget_ms > 0.0) {
            return Err(format!("budget: expected a positive number of milliseconds, found {}", self.budget_ms));
        }
        if !(self.min_scale > 0.0 && self.min_scale <= 1.0) {
            return Err(format!("floor scale: expected a number in (0, 1], found {}", self.min_scale));
        }
        if !(self.max_step_factor.is_finite() && self.max_step_factor >= 1.0) {
            return Err(format!("floor step: expected a factor of at least 1, found {}", self.max_step_factor));
        }
        if !(2..=64).contains(&self.levels) {
            return Err(format!("levels: expected 2 to 64, found {}", self.levels));
        }
        if !(self.refine_margin > 0.0 && self.refine_margin <= 1.0) {
            return Err(format!("refine margin: expected a share in (0, 1], found {}", self.refine_margin));
        }
        if !(self.smoothing > 0.0 && self.smoothing <= 1.0) {
            return Err(format!("smoothing: expected a weight in (0, 1], found {}", self.smoothing));
        }
        Ok(())
    }
}

/// One quality level: render resolution scale (per side) and step factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    pub index: usize,
    pub scale: f64,
    pub step_factor: f64,
}

impl Level {
    /// Relative cost against full quality (1 at level 0).
    pub fn cost(&self) -> f64 {
        self.scale * self.scale / self.step_factor
    }

    /// The render size for a view of `width`×`height` pixels, at least 1×1.
    pub fn render_size(&self, width: u32, height: u32) -> (u32, u32) {
        let s = |v: u32| ((v as f64 * self.scale).round() as u32).clamp(1, v.max(1));
        (s(width), s(height))
    }
}

/// One finished frame as its GPU timestamps measured it, tagged with what
/// it drew: the level of its change and the view pixels that covers, the
/// full-quality pixels it refined, and the GPU time of each part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameCost {
    pub level: usize,
    pub level_px: u64,
    pub level_ms: f64,
    pub full_px: u64,
    pub full_ms: f64,
    /// The whole frame on the GPU, from its first pass to its last.
    pub total_ms: f64,
}

/// What the next frame draws: the level of its change and how many
/// full-quality pixels it may refine besides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    pub level: Level,
    pub refine_px: u64,
}

/// The controller's state.
#[derive(Clone, Debug)]
pub struct Controller {
    pub config: ControllerConfig,
    levels: Vec<Level>,
    current: usize,
    /// Running average of the GPU time per view pixel, per level.
    per_px_ms: Vec<Option<f64>>,
    /// Running average of the part of a frame no pixel count explains.
    fixed_ms: Option<f64>,
    /// The last measured GPU time per full-quality pixel: where it is
    /// half as dear again as the average, the next refinement piece is
    /// sized by it, so that after a piece inside a lens (several times the
    /// view's average) the next is not planned at the average; the noise
    /// within that margin does not shrink every piece.
    last_full_ms: Option<f64>,
    /// Frames chosen at rest since the last change (none before the first).
    since_change: Option<u32>,
    /// Frames whose change was drawn at each level, for the report.
    used: Vec<u64>,
    /// A frame of the present level has been measured since it was taken.
    measured: bool,
    /// The part of a frame's period outside its GPU work (acquiring the
    /// image, the copy to the window), as the display measured it: the
    /// GPU gets the budget less this.
    host_ms: f64,
}

fn blend(old: Option<f64>, new: f64, weight: f64) -> Option<f64> {
    Some(old.map_or(new, |o| o + weight * (new - o)))
}

impl Controller {
    pub fn new(config: ControllerConfig) -> Controller {
        let n = config.levels.max(2);
        // Geometric from full quality to the floor in both knobs, so each
        // level costs the same factor less than the one before.
        let levels: Vec<Level> = (0..n)
            .map(|i| {
                let f = i as f64 / (n - 1) as f64;
                Level { index: i, scale: config.min_scale.powf(f), step_factor: config.max_step_factor.powf(f) }
            })
            .collect();
        // Nothing measured yet: the first change is drawn at the floor.
        Controller {
            config,
            current: n - 1,
            per_px_ms: vec![None; n],
            fixed_ms: None,
            last_full_ms: None,
            since_change: None,
            used: vec![0; n],
            levels,
            measured: false,
            host_ms: 0.0,
        }
    }

    pub fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// The level the last choice drew its change at.
    pub fn level(&self) -> Level {
        self.levels[self.current]
    }

    /// Frames whose change was drawn at each level so far.
    pub fn usage(&self) -> &[u64] {
        &self.used
    }

    /// The model's GPU time per view pixel at `level`: measured there, or
    /// predicted from the nearest measured level by the cost ratio.
    pub fn per_px_ms(&self, level: usize) -> Option<f64> {
        if let Some(v) = self.per_px_ms[level] {
            return Some(v);
        }
        let n = self.levels.len();
        let nearest = (0..n).filter(|&m| self.per_px_ms[m].is_some()).min_by_key(|&m| m.abs_diff(level))?;
        Some(self.per_px_ms[nearest]? * self.levels[level].cost() / self.levels[nearest].cost())
    }

    /// Predicted GPU time of a frame drawing `px` view pixels at `level`.
    pub fn predict_ms(&self, level: usize, px: u64) -> Option<f64> {
        let per = if px == 0 { 0.0 } else { self.per_px_ms(level)? };
        Some(self.fixed_ms.unwrap_or(0.0) + per * px as f64)
    }

    /// Chooses the next frame's level for a change of `change_px` view
    /// pixels, besides `full_px` pixels it must draw at full quality (a
    /// moving lens's trail), and its refinement.
    pub fn choose(&mut self, change_px: u64, full_px: u64) -> Choice {
        let budget = self.gpu_budget_ms();
        let floor = self.levels.len() - 1;
        let full_ms = if full_px == 0 { 0.0 } else { self.per_px_ms(0).unwrap_or(0.0) * full_px as f64 };
        if change_px > 0 {
            let predict = |l: usize| self.predict_ms(l, change_px).map(|ms| ms + full_ms);
            let fits = |l: usize, share: f64| predict(l).is_some_and(|ms| ms <= budget * share);
            let cur = self.current;
            let finer = cur.checked_sub(1).filter(|&l| self.measured && fits(l, self.config.refine_margin));
            self.current = if predict(cur).is_none() {
                floor
            } else if let Some(finer) = finer {
                finer
            } else if fits(cur, 1.0) {
                cur
            } else {
                (cur + 1..=floor).find(|&l| fits(l, 1.0)).unwrap_or(floor)
            };
            if self.current != cur {
                self.measured = false;
            }
            self.used[self.current] += 1;
        }
        let spent = self.predict_ms(self.current, change_px).map(|ms| ms + full_ms);
        // While moving, up to the margin: noise on a frame filled to the
        // budget would put every other one over it. At rest no change is
        // waiting to be drawn: up to the budget, so that the picture is
        // whole again sooner.
        let fill = if change_px == 0 { budget } else { budget * self.config.refine_margin };
        let per_full = match (self.per_px_ms(0), self.last_full_ms) {
            (Some(avg), Some(last)) if last > 1.5 * avg => Some(last),
            (avg, last) => avg.or(last),
        };
        let refine_px = match (spent, per_full) {
            (Some(spent), Some(per)) if per > 0.0 => ((fill - spent).max(0.0) / per) as u64,
            // Nothing known about full quality yet: one piece, to learn it.
            _ => self.config.min_refine_px,
        };
        self.since_change = match change_px {
            0 => self.since_change.map(|n| n.saturating_add(1)),
            _ => Some(0),
        };
        let probing = self.since_change.is_some_and(|n| n >= 1 && n <= self.config.probe_frames);
        let refine_px = match change_px {
            0 if probing => self.config.min_refine_px,
            0 => refine_px.max(self.config.min_refine_px),
            _ => refine_px,
        };
        Choice { level: self.level(), refine_px }
    }

    /// Whether `px` pixels at full quality (a moving lens's trail) fit in
    /// the budget beside a change of `change_px` pixels at the floor (so
    /// that every pixel outside the change stays at full quality while it
    /// moves); unknown, they do not.
    pub fn affords_full(&self, px: u64, change_px: u64) -> bool {
        let floor = self.levels.len() - 1;
        let Some(per) = self.per_px_ms(0) else { return px == 0 };
        let base = self.predict_ms(floor, change_px).unwrap_or(0.0);
        px == 0 || base + per * px as f64 <= self.gpu_budget_ms()
    }

    /// Feeds one frame's period outside its GPU work (present to present
    /// less its GPU time), averaged like the GPU's costs; NaN, infinite or
    /// negative samples are ignored.
    pub fn observe_host(&mut self, ms: f64) {
        if ms.is_finite() && ms >= 0.0 {
            self.host_ms += self.config.smoothing * (ms - self.host_ms);
        }
    }

    /// The GPU's share of the budget: the budget less the host's part, at
    /// least half of it.
    pub fn gpu_budget_ms(&self) -> f64 {
        (self.config.budget_ms - self.host_ms).max(self.config.budget_ms * 0.5)
    }

    /// Feeds one finished frame's GPU times, whenever its fence signalled
    /// (the frames chosen since then do not matter: it is tagged).
    pub fn observe(&mut self, c: &FrameCost) {
        let w = self.config.smoothing;
        let ok = |ms: f64| ms.is_finite() && ms >= 0.0;
        if !(ok(c.level_ms) && ok(c.full_ms) && ok(c.total_ms)) || c.level >= self.levels.len() {
            return;
        }
        // Too few pixels say more about a pass's own overhead than about a pixel.
        let enough = self.config.min_refine_px / 4;
        if c.level_px >= enough {
            self.per_px_ms[c.level] = blend(self.per_px_ms[c.level], c.level_ms / c.level_px as f64, w);
            self.measured |= c.level == self.current;
        }
        if c.full_px >= enough {
            self.per_px_ms[0] = blend(self.per_px_ms[0], c.full_ms / c.full_px as f64, w);
            self.last_full_ms = Some(c.full_ms / c.full_px as f64);
        }
        self.fixed_ms = blend(self.fixed_ms, (c.total_ms - c.level_ms - c.full_ms).max(0.0), w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A simulated GPU whose cost is not the controller's model: a fixed
    /// part, a per-pixel part whose dependence on the level is not
    /// `scale² / step_factor`, and noise, fed back two frames late.
    struct Gpu {
        seed: u64,
        in_flight: std::collections::VecDeque<FrameCost>,
    }

    impl Gpu {
        fn new() -> Gpu {
            Gpu { seed: 0x9e37_79b9_7f4a_7c15, in_flight: Default::default() }
        }

        /// Uniform noise in [-1, 1] (a fixed LCG: the test is the same every run).
        fn noise(&mut self) -> f64 {
            self.seed = self.seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (self.seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }

        /// Runs a frame; returns its GPU time and the frame whose fence
        /// signals now (the one submitted two frames earlier).
        fn run(&mut self, l: Level, level_px: u64, full_px: u64) -> (f64, Option<FrameCost>) {
            // Per view pixel: the pixels raycast (not quite scale²), their
            // samples (not quite 1 / step) plus a per-ray part, and the
            // upscale.
            let per_px = l.scale.powf(2.2) * (0.001 / l.step_factor.powf(0.7) + 0.0001) + 0.000_005;
            let level_ms = level_px as f64 * per_px * (1.0 + 0.15 * self.noise());
            let full_ms = full_px as f64 * 0.0011 * (1.0 + 0.15 * self.noise());
            let total_ms = 4.0 + 1.5 * self.noise() + level_ms + full_ms;
            self.in_flight.push_back(FrameCost { level: l.index, level_px, level_ms, full_px, full_ms, total_ms });
            let done = if self.in_flight.len() > 2 { self.in_flight.pop_front() } else { None };
            (total_ms, done)
        }
    }

    #[test]
    fn levels_run_from_full_quality_to_the_floor() {
        let c = Controller::new(ControllerConfig {
            min_scale: 0.25,
            max_step_factor: 4.0,
            levels: 5,
            ..Default::default()
        });
        let l = c.levels();
        assert_eq!(l.len(), 5);
        assert_eq!((l[0].scale, l[0].step_factor), (1.0, 1.0));
        assert!((l[4].scale - 0.25).abs() < 1e-12 && (l[4].step_factor - 4.0).abs() < 1e-12);
        assert!(l.windows(2).all(|w| w[1].cost() < w[0].cost()), "each level is cheaper");
        assert_eq!(l[4].render_size(1280, 720), (320, 180));
        assert_eq!(l[4].render_size(2, 2), (1, 1), "never a zero-sized image");
    }

    #[test]
    fn the_default_ladder_reaches_an_eighth_in_even_steps() {
        let c = Controller::new(ControllerConfig::default());
        let l = c.levels();
        assert_eq!(l.len(), DEFAULT_LEVELS);
        let floor = l[l.len() - 1];
        assert!((floor.scale - 0.125).abs() < 1e-12 && (floor.step_factor - 4.0).abs() < 1e-12);
        // A 1280×680 view (the kiosk at 1280×720) turns at 160×85.
        assert_eq!(floor.render_size(1280, 680), (160, 85));
        // Each level about 1.85 times cheaper than the one before, as the
        // quarter floor's 8 levels were (1.81).
        for w in l.windows(2) {
            let ratio = w[0].cost() / w[1].cost();
            assert!((1.8..1.9).contains(&ratio), "levels {} and {}: {ratio:.3}", w[0].index, w[1].index);
        }
    }

    /// Runs `frames` frames of a change of `px` pixels; returns each
    /// frame's level and GPU time.
    fn drive(c: &mut Controller, gpu: &mut Gpu, px: u64, frames: usize) -> Vec<(usize, f64, u64)> {
        (0..frames)
            .map(|_| {
                let choice = c.choose(px, 0);
                let (ms, done) = gpu.run(choice.level, px, choice.refine_px);
                if let Some(d) = done {
                    c.observe(&d);
                }
                (choice.level.index, ms, choice.refine_px)
            })
            .collect()
    }

    fn changes(levels: &[usize]) -> usize {
        levels.windows(2).filter(|w| w[0] != w[1]).count()
    }

    #[test]
    fn delayed_noisy_feedback_holds_the_budget_without_oscillating() {
        let budget = 33.0;
        for (px, what) in [(921_600, "whole view (rotation)"), (40_000, "lens footprint")] {
            let mut c = Controller::new(ControllerConfig { budget_ms: budget, ..Default::default() });
            let mut gpu = Gpu::new();
            let run = drive(&mut c, &mut gpu, px, 300);
            let tail = &run[30..];
            let levels: Vec<usize> = tail.iter().map(|r| r.0).collect();
            let over = tail.iter().filter(|r| r.1 > budget).count();
            assert!(over * 20 <= tail.len(), "{what}: {over} of {} frames over budget: {run:?}", tail.len());
            assert!(changes(&levels) <= 2, "{what}: the level oscillates: {levels:?}");
            // It uses the budget rather than hiding at the floor: the
            // next finer level would not fit.
            let l = levels[levels.len() - 1];
            if l > 0 {
                let finer = c.levels()[l - 1];
                let mut probe = Gpu::new();
                let mean: f64 = (0..50).map(|_| probe.run(finer, px, 0).0).sum::<f64>() / 50.0;
                assert!(mean > budget * 0.7, "{what}: level {l} chosen, but level {} takes {mean:.1} ms", l - 1);
            }
        }
    }

    #[test]
    fn a_change_climbs_from_the_floor_one_measured_level_at_a_time() {
        let budget = 33.0;
        let mut c = Controller::new(ControllerConfig { budget_ms: budget, ..Default::default() });
        let mut gpu = Gpu::new();
        let run = drive(&mut c, &mut gpu, 40_000, 60);
        let levels: Vec<usize> = run.iter().map(|r| r.0).collect();
        assert_eq!(levels[0], c.levels().len() - 1, "the first change at the floor");
        let finer: Vec<usize> = (1..levels.len()).filter(|&k| levels[k] < levels[k - 1]).collect();
        assert!(finer.len() >= 2, "it climbs: {levels:?}");
        for &k in &finer {
            assert_eq!(levels[k - 1] - levels[k], 1, "one level at a time: {levels:?}");
        }
        // A level is timed two frames after it was chosen: the next step
        // finer comes at least three frames later.
        for w in finer.windows(2) {
            assert!(w[1] - w[0] >= 3, "finer again before the last step was measured: {levels:?}");
        }
        let worst = run.iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(worst < 2.0 * budget, "the climb overshoots to {worst:.1} ms: {run:?}");
    }

    #[test]
    fn at_rest_refinement_comes_in_pieces_within_the_budget_and_moving_stays_responsive() {
        let budget = 33.0;
        let mut c = Controller::new(ControllerConfig { budget_ms: budget, ..Default::default() });
        let mut gpu = Gpu::new();
        // A rotation, then rest: the kept view refines 921600 pixels.
        drive(&mut c, &mut gpu, 921_600, 40);
        let mut left: i64 = 921_600;
        let mut frames = 0;
        while left > 0 {
            let run = drive(&mut c, &mut gpu, 0, 1);
            let (_, ms, px) = run[0];
            assert!(px > 0, "every resting frame refines");
            if frames > 3 {
                assert!(ms <= budget * 1.25, "a refinement piece of {px} px took {ms:.1} ms");
            }
            left -= px as i64;
            frames += 1;
            assert!(frames < 400, "refinement never finishes");
        }
        // A hand moving again at any moment: the first moving frame is
        // chosen from what is known, not after a full-quality frame.
        let run = drive(&mut c, &mut gpu, 40_000, 1);
        assert!(run[0].1 <= budget * 1.25, "first moving frame after rest: {:.1} ms", run[0].1);
    }

    #[test]
    fn the_first_change_goes_to_the_floor_and_the_floor_holds_when_nothing_fits() {
        let mut c = Controller::new(ControllerConfig { budget_ms: 1.0, ..Default::default() });
        let floor = c.levels().len() - 1;
        assert_eq!(c.choose(1000, 0).level.index, floor, "nothing measured yet: the floor");
        c.observe(&FrameCost { level: floor, level_px: 1000, level_ms: 50.0, total_ms: 60.0, ..Default::default() });
        assert_eq!(c.choose(1000, 0).level.index, floor);
        assert_eq!(c.choose(0, 0).refine_px, c.config.min_refine_px, "at rest, always some refinement");
    }

    /// A refinement piece of 10 000 full-quality pixels that took `ms`.
    fn piece(ms: f64) -> FrameCost {
        FrameCost { full_px: 10_000, full_ms: ms, total_ms: ms, ..Default::default() }
    }

    /// A controller that has learned the view's average: 2 µs a
    /// full-quality pixel.
    fn at_the_average() -> Controller {
        let mut c = Controller::new(ControllerConfig::default());
        for _ in 0..20 {
            c.observe(&piece(20.0));
        }
        c
    }

    #[test]
    fn after_a_dear_piece_the_next_is_planned_at_its_cost_not_the_average() {
        let mut c = at_the_average();
        let cheap = c.choose(0, 0).refine_px;
        // One piece inside the lens, ten times dearer: the next is sized at
        // that cost, not at the average it barely moved.
        c.observe(&piece(200.0));
        let dear = c.choose(0, 0).refine_px;
        assert!(dear * 8 < cheap, "{dear} px after a dear piece against {cheap}");
        assert!(dear as f64 * 0.02 <= c.gpu_budget_ms() + 1e-9, "{dear} px at 20 µs fit the budget");
        // Back over the background: the pieces grow again at once.
        c.observe(&piece(20.0));
        let again = c.choose(0, 0).refine_px;
        assert!(again > dear * 3, "{again} px once pieces are cheap again, {dear} before");
    }

    #[test]
    fn the_first_frames_at_rest_after_a_change_refine_the_least_until_one_is_timed() {
        let mut c = at_the_average();
        let before = c.choose(0, 0).refine_px;
        assert!(before > 4 * c.config.min_refine_px, "{before} px at rest before any change");
        c.choose(5_000, 0);
        for n in 1..=c.config.probe_frames {
            assert_eq!(c.choose(0, 0).refine_px, c.config.min_refine_px, "rest frame {n} after the change");
        }
        assert_eq!(c.choose(0, 0).refine_px, before, "then the model's piece");
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = ControllerConfig { budget_ms: -1.0, ..Default::default() };
        assert!(bad.validate().unwrap_err().starts_with("budget"));
        let bad = ControllerConfig { min_scale: 0.0, ..Default::default() };
        assert!(bad.validate().unwrap_err().starts_with("floor scale"));
        let bad = ControllerConfig { max_step_factor: 0.5, ..Default::default() };
        assert!(bad.validate().unwrap_err().starts_with("floor step"));
        let bad = ControllerConfig { smoothing: 0.0, ..Default::default() };
        assert!(bad.validate().unwrap_err().starts_with("smoothing"));
        assert!(ControllerConfig::default().validate().is_ok());
    }
}
