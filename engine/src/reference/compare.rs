//! Image comparison: error statistics between two RGBA images of the same
//! size (typically a GPU readback against the f64 reference), over every
//! channel of every pixel, and the worst error per channel over the pixels
//! the volume covers. No GPU code here.

use serde::Serialize;

/// A channel type an image may be stored in, read as a value in [0, 1].
pub trait Channel: Copy {
    fn to_f64(self) -> f64;
}

impl Channel for f64 {
    fn to_f64(self) -> f64 {
        self
    }
}

impl Channel for f32 {
    fn to_f64(self) -> f64 {
        self as f64
    }
}

/// 8-bit channels are read as `v / 255`.
impl Channel for u8 {
    fn to_f64(self) -> f64 {
        self as f64 / 255.0
    }
}

/// Error statistics of |a - b| over all RGBA channels.
///
/// A channel where either image holds NaN or ±Inf is counted in
/// `nan_count` and enters the other statistics as an error of 1.0 (the
/// largest a [0, 1] channel can have), so a broken image never looks good.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImageError {
    pub mean_abs: f64,
    /// 99th percentile of the absolute channel error.
    pub p99_abs: f64,
    pub max_abs: f64,
    pub rmse: f64,
    /// 10·log10(1 / MSE) in dB for a peak of 1.0; +∞ for identical images
    /// (serde_json writes it as null).
    pub psnr: f64,
    pub nan_count: u64,
    /// The largest |a - b| per channel (r, g, b, a) over the covered pixels:
    /// those where either image's alpha is not 0 (a NaN alpha counts as
    /// covered). The background both images leave clear is excluded, so a
    /// test's bound speaks of the volume's pixels only.
    pub max_covered: [f64; 4],
    /// How many pixels are covered.
    pub covered_pixels: u64,
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum CompareError {
    #[error("image sizes differ: {a} pixels against {b} pixels (expected the same size)")]
    SizeMismatch { a: usize, b: usize },
}

/// Compares two images pixel by pixel. Two empty images compare as equal.
pub fn compare<A: Channel, B: Channel>(a: &[[A; 4]], b: &[[B; 4]]) -> Result<ImageError, CompareError> {
    if a.len() != b.len() {
        return Err(CompareError::SizeMismatch { a: a.len(), b: b.len() });
    }
    let mut errors = Vec::with_capacity(a.len() * 4);
    let mut nan_count = 0u64;
    let mut max_covered = [0.0f64; 4];
    let mut covered_pixels = 0u64;
    for (pa, pb) in a.iter().zip(b) {
        let covered = pa[3].to_f64() != 0.0 || pb[3].to_f64() != 0.0;
        covered_pixels += covered as u64;
        for (c, (&ca, &cb)) in pa.iter().zip(pb).enumerate() {
            let (x, y) = (ca.to_f64(), cb.to_f64());
            let e = if x.is_finite() && y.is_finite() {
                (x - y).abs()
            } else {
                nan_count += 1;
                1.0
            };
            errors.push(e);
            if covered {
                max_covered[c] = max_covered[c].max(e);
            }
        }
    }
    Ok(ImageError { max_covered, covered_pixels, ..stats(&errors, nan_count) })
}

fn stats(errors: &[f64], nan_count: u64) -> ImageError {
    if errors.is_empty() {
        return ImageError {
            mean_abs: 0.0,
            p99_abs: 0.0,
            max_abs: 0.0,
            rmse: 0.0,
            psnr: f64::INFINITY,
            nan_count,
            max_covered: [0.0; 4],
            covered_pixels: 0,
        };
    }
    let n = errors.len() as f64;
    let mean_abs = errors.iter().sum::<f64>() / n;
    let mse = errors.iter().map(|e| e * e).sum::<f64>() / n;
    let max_abs = errors.iter().copied().fold(0.0, f64::max);
    let psnr = if mse > 0.0 { -10.0 * mse.log10() } else { f64::INFINITY };
    ImageError {
        mean_abs,
        p99_abs: percentile(errors, 99.0),
        max_abs,
        rmse: mse.sqrt(),
        psnr,
        nan_count,
        max_covered: [0.0; 4],
        covered_pixels: 0,
    }
}

/// The `p`-th percentile (p in [0, 100], clamped) of `values`, linearly
/// interpolated between the closest ranks (numpy's default). NaN values are
/// ignored; an empty (or all-NaN) input gives 0.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| !v.is_nan()).collect();
    sorted.sort_unstable_by(f64::total_cmp);
    percentile_of_sorted(&sorted, p)
}

/// [`percentile`] of values already sorted ascending, without NaN.
pub fn percentile_of_sorted(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let p = if p.is_nan() { 50.0 } else { p.clamp(0.0, 100.0) };
    let rank = p / 100.0 * (sorted.len() - 1) as f64;
    let lo = rank.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    let f = rank - lo as f64;
    if f == 0.0 {
        sorted[lo]
    } else {
        sorted[lo] + (sorted[hi] - sorted[lo]) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_interpolates_between_ranks() {
        let v = [5.0, 1.0, 4.0, 2.0, 3.0];
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 50.0), 3.0);
        assert_eq!(percentile(&v, 100.0), 5.0);
        assert_eq!(percentile(&v, 62.5), 3.5);
        assert_eq!(percentile(&v, 250.0), 5.0);
        assert_eq!(percentile(&[f64::NAN, 2.0], 90.0), 2.0);
        assert_eq!(percentile(&[], 99.0), 0.0);
        let big: Vec<f64> = (0..=1000).map(f64::from).collect();
        assert!((percentile(&big, 99.0) - 990.0).abs() < 1e-9);
    }

    #[test]
    fn statistics_of_a_known_difference() {
        let a = vec![[0.5f32, 0.5, 0.5, 1.0]; 100];
        let mut b = vec![[0.5f64, 0.5, 0.5, 1.0]; 100];
        b[7][2] = 0.75;
        let e = compare(&a, &b).unwrap();
        assert!((e.max_abs - 0.25).abs() < 1e-12);
        assert!((e.mean_abs - 0.25 / 400.0).abs() < 1e-12);
        assert!((e.rmse - (0.0625f64 / 400.0).sqrt()).abs() < 1e-12);
        assert!((e.psnr - -10.0 * (0.0625f64 / 400.0).log10()).abs() < 1e-9);
        // One channel in 400 differs: the 99th percentile of the sorted
        // errors lies between the zeros.
        assert_eq!(e.p99_abs, 0.0);
        assert_eq!(e.nan_count, 0);
        assert_eq!(e.max_covered, [0.0, 0.0, 0.25, 0.0]);
        assert_eq!(e.covered_pixels, 100);
    }

    #[test]
    fn the_worst_pixel_is_taken_per_channel_over_covered_pixels_only() {
        // Pixel 0 is background in both; pixel 1 covered in `b` only; pixel
        // 2 in both. A colour error in the background would be a bug of the
        // comparison's callers, but it is not the volume's: it is left out.
        let a = [[0.3f64, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.5, 0.4, 0.1, 0.9]];
        let b = [[0.0f64, 0.0, 0.0, 0.0], [0.0, 0.2, 0.0, 0.5], [0.5, 0.1, 0.1, 1.0]];
        let e = compare(&a, &b).unwrap();
        assert_eq!(e.covered_pixels, 2);
        assert_eq!(e.max_covered[0], 0.0);
        assert!((e.max_covered[1] - 0.3).abs() < 1e-12);
        assert_eq!(e.max_covered[2], 0.0);
        assert!((e.max_covered[3] - 0.5).abs() < 1e-12);
        assert!((e.max_abs - 0.5).abs() < 1e-12);
    }

    #[test]
    fn identical_images_have_infinite_psnr() {
        let a = vec![[0.1f64, 0.2, 0.3, 0.4]; 9];
        let e = compare(&a, &a).unwrap();
        assert_eq!((e.mean_abs, e.max_abs, e.rmse), (0.0, 0.0, 0.0));
        assert_eq!(e.psnr, f64::INFINITY);
        assert_eq!(compare::<f64, f64>(&[], &[]).unwrap().psnr, f64::INFINITY);
    }

    #[test]
    fn nan_counts_as_the_largest_error() {
        let a = vec![[f32::NAN, 0.0, f32::INFINITY, 0.0], [0.0; 4]];
        let b = vec![[0.0f64; 4]; 2];
        let e = compare(&a, &b).unwrap();
        assert_eq!(e.nan_count, 2);
        assert_eq!(e.max_abs, 1.0);
        assert!((e.mean_abs - 2.0 / 8.0).abs() < 1e-12);
    }

    #[test]
    fn sizes_must_match_and_u8_is_scaled() {
        let a = vec![[255u8, 0, 51, 255]; 3];
        assert_eq!(compare(&a, &[[0.0f64; 4]; 2]).unwrap_err(), CompareError::SizeMismatch { a: 3, b: 2 });
        let e = compare(&a, &[[1.0f64, 0.0, 0.2, 1.0]; 3]).unwrap();
        assert!(e.max_abs < 1e-12);
    }
}
