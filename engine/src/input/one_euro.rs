//! The One Euro filter (Casiez, Roussel and Vogel, "1€ Filter: A Simple
//! Speed-based Low-pass Filter for Noisy Input in Interactive Systems",
//! CHI 2012): an exponential low-pass whose cutoff rises with the speed of
//! the signal, so a still hand is steady and a moving hand does not lag.
//! The derivative is taken from the previous raw sample, as in the authors'
//! reference implementation.

use glam::DVec3;

/// The filter's three parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuroConfig {
    /// Cutoff (Hz) when the signal is still: lower is steadier.
    pub min_cutoff: f64,
    /// How fast the cutoff rises with speed (per unit of speed): higher lags less.
    pub beta: f64,
    /// Cutoff (Hz) of the speed estimate.
    pub d_cutoff: f64,
}

impl Default for OneEuroConfig {
    /// Tuned for hands in mm at 30 Hz: still jitter of a few mm is removed,
    /// a 1 m/s sweep lags by well under a frame's motion.
    fn default() -> Self {
        OneEuroConfig { min_cutoff: 1.0, beta: 0.007, d_cutoff: 1.0 }
    }
}

/// The smoothing factor of a first-order low-pass at `cutoff` Hz for a step of `dt` s.
pub fn alpha(cutoff: f64, dt: f64) -> f64 {
    let tau = 1.0 / (std::f64::consts::TAU * cutoff.max(1e-9));
    1.0 / (1.0 + tau / dt)
}

/// One scalar channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuro {
    pub config: OneEuroConfig,
    last: Option<(f64, f64, f64, f64)>, // (time s, raw, filtered, filtered speed)
}

impl OneEuro {
    pub fn new(config: OneEuroConfig) -> Self {
        OneEuro { config, last: None }
    }

    /// Filters sample `x` taken at `t` seconds. A sample not later than the
    /// previous one returns the previous output unchanged.
    pub fn filter(&mut self, x: f64, t: f64) -> f64 {
        let Some((t0, raw0, y0, dy0)) = self.last else {
            self.last = Some((t, x, x, 0.0));
            return x;
        };
        let dt = t - t0;
        if dt.is_nan() || dt <= 0.0 || !x.is_finite() {
            return y0;
        }
        let c = self.config;
        let dx = (x - raw0) / dt;
        let dy = dy0 + alpha(c.d_cutoff, dt) * (dx - dy0);
        let cutoff = c.min_cutoff + c.beta * dy.abs();
        let y = y0 + alpha(cutoff, dt) * (x - y0);
        self.last = Some((t, x, y, dy));
        y
    }

    pub fn reset(&mut self) {
        self.last = None;
    }

    pub fn value(&self) -> Option<f64> {
        self.last.map(|l| l.2)
    }
}

/// Three channels for a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuro3 {
    ch: [OneEuro; 3],
}

impl OneEuro3 {
    pub fn new(config: OneEuroConfig) -> Self {
        OneEuro3 { ch: [OneEuro::new(config); 3] }
    }

    pub fn filter(&mut self, p: DVec3, t: f64) -> DVec3 {
        DVec3::new(self.ch[0].filter(p.x, t), self.ch[1].filter(p.y, t), self.ch[2].filter(p.z, t))
    }

    pub fn reset(&mut self) {
        self.ch.iter_mut().for_each(OneEuro::reset);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_matches_hand_computed_values() {
        // 60 Hz, min cutoff 1 Hz, beta 0.1, d cutoff 1 Hz, a step from 0 to 1.
        // tau = 1/(2π) = 0.1591549 s, alpha = 1/(1 + 60 tau) = 0.0947931.
        // Sample 1: speed 60/s, filtered speed 0.0947931 * 60 = 5.687583,
        // cutoff 1.5687583 Hz, 60 tau = 6.087169, alpha = 0.1411001 = output.
        // Sample 2: speed 0, filtered speed 5.687583 * (1 - 0.0947931) = 5.148440,
        // cutoff 1.5148440 Hz, 60 tau = 6.303815, alpha = 0.1369147,
        // output 0.1411001 + 0.1369147 * (1 - 0.1411001) = 0.2586961.
        let mut f = OneEuro::new(OneEuroConfig { min_cutoff: 1.0, beta: 0.1, d_cutoff: 1.0 });
        let dt = 1.0 / 60.0;
        assert_eq!(f.filter(0.0, 0.0), 0.0);
        assert!((alpha(1.0, dt) - 0.0947931).abs() < 1e-6);
        let y1 = f.filter(1.0, dt);
        assert!((y1 - 0.1411001).abs() < 1e-6, "{y1}");
        let y2 = f.filter(1.0, 2.0 * dt);
        assert!((y2 - 0.2586961).abs() < 1e-6, "{y2}");
    }

    #[test]
    fn beta_zero_is_an_exponential_low_pass() {
        let mut f = OneEuro::new(OneEuroConfig { min_cutoff: 2.0, beta: 0.0, d_cutoff: 1.0 });
        let dt = 1.0 / 30.0;
        let a = alpha(2.0, dt);
        f.filter(0.0, 0.0);
        for n in 1..=20 {
            let y = f.filter(1.0, n as f64 * dt);
            let expect = 1.0 - (1.0 - a).powi(n);
            assert!((y - expect).abs() < 1e-12, "sample {n}: {y} vs {expect}");
        }
    }

    #[test]
    fn fast_motion_lags_less_than_slow_cutoff() {
        // A 1 m/s ramp in mm at 30 Hz: with beta the lag shrinks.
        let run = |beta: f64| {
            let mut f = OneEuro::new(OneEuroConfig { min_cutoff: 1.0, beta, d_cutoff: 1.0 });
            let mut lag = 0.0;
            for n in 0..60 {
                let t = n as f64 / 30.0;
                lag = 1000.0 * t - f.filter(1000.0 * t, t);
            }
            lag
        };
        let (slow, fast) = (run(0.0), run(0.007));
        assert!(slow > 100.0 && fast < slow * 0.3, "lag without beta {slow} mm, with {fast} mm");
        // Repeated timestamps and NaN leave the output alone.
        let mut f = OneEuro::new(OneEuroConfig::default());
        f.filter(5.0, 1.0);
        assert_eq!(f.filter(9.0, 1.0), 5.0);
        assert_eq!(f.filter(f64::NAN, 2.0), 5.0);
    }
}
