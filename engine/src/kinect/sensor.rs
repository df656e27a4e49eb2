//! What a Kinect v1 does to exact depth, for synthetic subjects: disparity
//! noise and quantization through the camera's own zero plane, projector
//! shadows beside near objects, dropped pixels on depth edges and random
//! holes. Pure arithmetic on depth images; only `synthetic` uses it.

use super::calibration::ZeroPlane;
use super::frame::Intrinsics;
use super::shapes::Rng;

/// The Kinect's working range.
const RANGE_MM: (f64, f64) = (500.0, 4500.0);

/// How a frame is degraded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    /// Standard deviation of the disparity noise, in raw Kinect units.
    pub disparity_sigma: f64,
    /// Quantize depth to the Kinect's 11-bit disparity steps.
    pub quantize: bool,
    /// Projector shadows beside near objects.
    pub shadows: bool,
    /// Probability of dropping a pixel on a depth edge.
    pub edge_dropout: f64,
    /// Probability of dropping any pixel.
    pub hole_rate: f64,
}

impl SensorModel {
    /// What a Kinect v1 does to depth, roughly.
    pub const KINECT_V1: SensorModel =
        SensorModel { disparity_sigma: 0.35, quantize: true, shadows: true, edge_dropout: 0.3, hole_rate: 0.005 };
    /// Exact depth, for tests of geometry.
    pub const IDEAL: SensorModel =
        SensorModel { disparity_sigma: 0.0, quantize: false, shadows: false, edge_dropout: 0.0, hole_rate: 0.0 };
}

/// Applies the sensor model to exact depth, through the camera's own zero plane.
pub fn degrade(
    exact: &[f64],
    width: u32,
    height: u32,
    k: &Intrinsics,
    plane: &ZeroPlane,
    s: &SensorModel,
    rng: &mut Rng,
) -> Vec<u16> {
    let (w, h) = (width as usize, height as usize);
    let mut out = vec![0u16; w * h];
    // The IR projector sits this far to the camera's right (cm in the zero plane).
    let baseline = plane.dcmos_emitter_dist * 10.0;
    for y in 0..h {
        for x in 0..w {
            let i = x + w * y;
            let z = exact[i];
            if !(RANGE_MM.0..=RANGE_MM.1).contains(&z) {
                continue;
            }
            if s.shadows {
                let shadowed = (1..=12).any(|kx| {
                    x + kx < w && {
                        let zn = exact[i + kx];
                        zn < z - 20.0 && (kx as f64) <= k.fx * baseline * (1.0 / zn - 1.0 / z)
                    }
                });
                if shadowed {
                    continue;
                }
            }
            if s.edge_dropout > 0.0 {
                let edge = [
                    (x > 0).then(|| i - 1),
                    (x + 1 < w).then(|| i + 1),
                    (y > 0).then(|| i - w),
                    (y + 1 < h).then(|| i + w),
                ]
                .into_iter()
                .flatten()
                .any(|n| (exact[n] - z).abs() > 60.0);
                if edge && rng.uniform() < s.edge_dropout {
                    continue;
                }
            }
            if s.hole_rate > 0.0 && rng.uniform() < s.hole_rate {
                continue;
            }
            let mm = if s.quantize || s.disparity_sigma > 0.0 {
                let raw = plane.mm_to_raw_f64(z) + s.disparity_sigma * rng.gaussian();
                if s.quantize {
                    plane.raw_to_mm(raw.round().clamp(0.0, 2046.0) as u16) as f64
                } else {
                    plane.raw_to_mm_f64(raw)
                }
            } else {
                z
            };
            out[i] = mm.round().clamp(0.0, 65535.0) as u16;
        }
    }
    out
}
