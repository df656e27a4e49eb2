//! The adaptive quality controller: keeps the frame time within a budget
//! while the lens or the view moves by rendering fewer pixels (a smaller
//! render resolution, scaled up on screen) and fewer samples (a longer
//! step), and goes back to full quality once the scene has been at rest
//! for a short settle time, well within a second.
//!
//! Levels run from 0 (full resolution, the scene's step) to the floor; a
//! level's cost is modelled as pixels × samples, `scale² / step_factor`, so
//! one measured frame predicts every other level and a single frame over
//! budget jumps straight to the level that fits instead of creeping down.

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
    /// Rest this long (seconds) before refining back to full quality.
    pub settle_s: f64,
    /// Only step one level finer while moving when the prediction there
    /// stays below this share of the budget (hysteresis against flicker).
    pub refine_margin: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            budget_ms: 33.0,
            min_scale: 0.25,
            max_step_factor: 4.0,
            levels: 8,
            settle_s: 0.25,
            refine_margin: 0.7,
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
        if !(self.settle_s.is_finite() && (0.0..=0.9).contains(&self.settle_s)) {
            return Err(format!("settle time: expected 0 to 0.9 s, found {}", self.settle_s));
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

/// The controller's state.
#[derive(Clone, Debug)]
pub struct Controller {
    pub config: ControllerConfig,
    levels: Vec<Level>,
    current: usize,
    /// Seconds (on the caller's clock) of the last frame that moved.
    last_motion: Option<f64>,
    /// The level each frame used, counted, for the report.
    used: Vec<u64>,
}

impl Controller {
    pub fn new(config: ControllerConfig) -> Controller {
        let n = config.levels.max(2);
        // Geometric from full quality to the floor in both knobs, so each
        // level costs the same factor less than the one before.
        let levels = (0..n)
            .map(|i| {
                let f = i as f64 / (n - 1) as f64;
                Level { index: i, scale: config.min_scale.powf(f), step_factor: config.max_step_factor.powf(f) }
            })
            .collect();
        Controller { config, levels, current: 0, last_motion: None, used: vec![0; n] }
    }

    pub fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// The level the next frame renders at.
    pub fn level(&self) -> Level {
        self.levels[self.current]
    }

    /// Frames rendered at each level so far.
    pub fn usage(&self) -> &[u64] {
        &self.used
    }

    /// Feeds one finished frame: the level it used (`level()` when it was
    /// recorded), its measured time, whether the lens or view moved in it,
    /// and the time it ended (seconds, any monotonic origin). Returns the
    /// level for the next frame.
    pub fn update(&mut self, used: Level, frame_ms: f64, moving: bool, now_s: f64) -> Level {
        if let Some(n) = self.used.get_mut(used.index) {
            *n += 1;
        }
        if moving {
            self.last_motion = Some(now_s);
        }
        let resting = self.last_motion.is_none_or(|t| now_s - t >= self.config.settle_s);
        if resting {
            self.current = 0;
            return self.level();
        }
        if !(frame_ms.is_finite() && frame_ms > 0.0) {
            return self.level();
        }
        // Predicted time of level l from this frame: frame_ms scaled by cost.
        let per_cost = frame_ms / used.cost().max(1e-12);
        let predict = |l: &Level| per_cost * l.cost();
        let budget = self.config.budget_ms;
        if frame_ms > budget {
            // The finest level predicted to fit; the floor when none does.
            let fit = self.levels.iter().find(|l| l.index > used.index && predict(l) <= budget);
            self.current = fit.map_or(self.levels.len() - 1, |l| l.index);
        } else if used.index > 0 {
            let finer = self.levels[used.index - 1];
            if predict(&finer) <= budget * self.config.refine_margin {
                self.current = used.index - 1;
            } else {
                self.current = used.index;
            }
        }
        self.level()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A renderer whose frame time is proportional to the level's cost,
    /// with a fixed overhead that no level removes.
    fn frame_ms(level: Level, full_ms: f64) -> f64 {
        2.0 + (full_ms - 2.0) * level.cost()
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
    fn holds_the_budget_while_moving_and_refines_to_full_quality_at_rest() {
        let config = ControllerConfig { budget_ms: 33.0, ..Default::default() };
        let mut c = Controller::new(config);
        let full_ms = 250.0; // lavapipe at 1280x720: far over budget at full quality
        let mut t = 0.0;
        let mut over_budget_after_settling = 0;
        // Two seconds of scripted motion.
        for frame in 0..200 {
            let level = c.level();
            let ms = frame_ms(level, full_ms);
            t += ms * 1e-3;
            if t > 2.0 {
                break;
            }
            if frame >= 3 && ms > config.budget_ms {
                over_budget_after_settling += 1;
            }
            c.update(level, ms, true, t);
        }
        assert_eq!(over_budget_after_settling, 0, "every frame after the first few fits the budget");
        assert!(c.level().index > 0, "moving: below full quality");
        // At rest: back to full within a second.
        let rest_start = t;
        let mut full_at = None;
        while t - rest_start < 2.0 {
            let level = c.level();
            let ms = frame_ms(level, full_ms);
            t += ms * 1e-3;
            if c.update(level, ms, false, t).index == 0 && full_at.is_none() {
                full_at = Some(t - rest_start);
            }
        }
        let full_at = full_at.expect("refined to full quality");
        assert!(full_at < 1.0, "full quality {full_at} s after rest");
        assert_eq!(c.level().index, 0);
        assert!(c.usage().iter().sum::<u64>() > 10);
    }

    #[test]
    fn refines_while_moving_when_the_budget_allows_without_flicker() {
        let mut c = Controller::new(ControllerConfig { budget_ms: 33.0, ..Default::default() });
        // A cheap scene: full quality fits, so motion never lowers it.
        for i in 0..50 {
            let l = c.level();
            c.update(l, frame_ms(l, 20.0), true, i as f64 * 0.02);
            assert_eq!(c.level().index, 0);
        }
        // A scene twice the budget: the level settles and stays.
        let mut c = Controller::new(ControllerConfig { budget_ms: 33.0, ..Default::default() });
        let mut seen = Vec::new();
        for i in 0..60 {
            let l = c.level();
            c.update(l, frame_ms(l, 66.0), true, i as f64 * 0.03);
            seen.push(c.level().index);
        }
        let tail = &seen[10..];
        assert!(tail.iter().all(|&l| l == tail[0]), "no oscillation: {seen:?}");
        assert!(tail[0] > 0);
    }

    #[test]
    fn the_floor_holds_when_nothing_fits() {
        let mut c = Controller::new(ControllerConfig { budget_ms: 1.0, ..Default::default() });
        let l = c.level();
        let next = c.update(l, 500.0, true, 0.1);
        assert_eq!(next.index, c.levels().len() - 1);
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = ControllerConfig { budget_ms: -1.0, ..Default::default() };
        assert!(bad.validate().unwrap_err().starts_with("budget"));
        let bad = ControllerConfig { min_scale: 0.0, ..Default::default() };
        assert!(bad.validate().unwrap_err().starts_with("floor scale"));
        let bad = ControllerConfig { max_step_factor: 0.5, ..Default::default() };
        assert!(bad.validate().unwrap_err().starts_with("floor step"));
        assert!(ControllerConfig::default().validate().is_ok());
    }
}
