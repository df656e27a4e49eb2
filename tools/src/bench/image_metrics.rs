//! How far a rendered image is from a reference image: RMSE, PSNR, the
//! absolute errors (per channel, from the reference module's comparison),
//! and SSIM on luminance. Plain f64 maths over pixels; no GPU object.

use anyhow::Result;
use loupe_engine::reference::{self, Channel};
use loupe_engine::render::Frame;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorInfo {
    pub rmse: f64,
    /// dB for a peak of 1; null when the images are identical.
    pub psnr_db: Option<f64>,
    pub max_abs: f64,
    pub mean_abs: f64,
    pub p99_abs: f64,
    pub ssim: f64,
    pub nonfinite: u64,
}

/// A frame's error against a reference image of the same size.
pub fn image_error<C: Channel>(frame: &Frame, reference: &[[C; 4]]) -> Result<ErrorInfo> {
    let e = reference::compare(&frame.pixels, reference)?;
    let (w, h) = (frame.width as usize, frame.height as usize);
    let ssim = ssim(&luminance(&frame.pixels), &luminance(reference), w, h).unwrap_or(f64::NAN);
    Ok(ErrorInfo {
        rmse: e.rmse,
        psnr_db: e.psnr.is_finite().then_some(e.psnr),
        max_abs: e.max_abs,
        mean_abs: e.mean_abs,
        p99_abs: e.p99_abs,
        ssim,
        nonfinite: frame.nonfinite_count() as u64,
    })
}

/// Rec. 709 luminance of premultiplied RGBA, i.e. of the colour over black.
pub fn luminance<C: Channel>(pixels: &[[C; 4]]) -> Vec<f64> {
    pixels
        .iter()
        .map(|p| {
            let c = |i: usize| {
                let v = p[i].to_f64();
                if v.is_finite() {
                    v.clamp(0.0, 1.0)
                } else {
                    1.0
                }
            };
            0.2126 * c(0) + 0.7152 * c(1) + 0.0722 * c(2)
        })
        .collect()
}

/// Mean SSIM (Wang et al. 2004: 11-tap Gaussian window, σ = 1.5, K1 = 0.01,
/// K2 = 0.03, dynamic range 1) over the window positions inside the image.
/// Images narrower than the window use the largest odd window that fits.
/// 1 for identical images; `None` when the sizes do not match `w × h`.
pub fn ssim(a: &[f64], b: &[f64], w: usize, h: usize) -> Option<f64> {
    if a.len() != w * h || b.len() != w * h || w == 0 || h == 0 {
        return None;
    }
    let n = {
        let m = w.min(h).min(11);
        if m.is_multiple_of(2) {
            m - 1
        } else {
            m
        }
    };
    let sigma = 1.5 * n as f64 / 11.0;
    let half = (n / 2) as f64;
    let mut k: Vec<f64> = (0..n).map(|i| (-((i as f64 - half).powi(2)) / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f64 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= sum);
    let (ow, oh) = (w - n + 1, h - n + 1);
    // Separable 'valid' filtering: rows, then columns.
    let filter = |img: &dyn Fn(usize) -> f64| -> Vec<f64> {
        let mut rows = vec![0.0; ow * h];
        for y in 0..h {
            for x in 0..ow {
                rows[y * ow + x] = (0..n).map(|i| k[i] * img(y * w + x + i)).sum();
            }
        }
        let mut out = vec![0.0; ow * oh];
        for y in 0..oh {
            for x in 0..ow {
                out[y * ow + x] = (0..n).map(|i| k[i] * rows[(y + i) * ow + x]).sum();
            }
        }
        out
    };
    let ma = filter(&|i| a[i]);
    let mb = filter(&|i| b[i]);
    let saa = filter(&|i| a[i] * a[i]);
    let sbb = filter(&|i| b[i] * b[i]);
    let sab = filter(&|i| a[i] * b[i]);
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    let total: f64 = (0..ow * oh)
        .map(|i| {
            let (ua, ub) = (ma[i], mb[i]);
            let va = saa[i] - ua * ua;
            let vb = sbb[i] - ub * ub;
            let cov = sab[i] - ua * ub;
            ((2.0 * ua * ub + c1) * (2.0 * cov + c2)) / ((ua * ua + ub * ub + c1) * (va + vb + c2))
        })
        .sum();
    Some(total / (ow * oh) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::stats::Rng;

    #[test]
    fn ssim_is_one_for_identical_and_falls_with_noise() {
        let (w, h) = (32, 24);
        let img: Vec<f64> = (0..w * h).map(|i| (i % w) as f64 / w as f64 * 0.8 + (i / w) as f64 * 0.005).collect();
        assert!((ssim(&img, &img, w, h).unwrap() - 1.0).abs() < 1e-12);
        let mut rng = Rng::new(3);
        let mut last = 1.0;
        for amp in [0.01, 0.05, 0.2] {
            let noisy: Vec<f64> = img.iter().map(|v| (v + amp * rng.normal()).clamp(0.0, 1.0)).collect();
            let s = ssim(&img, &noisy, w, h).unwrap();
            assert!(s < last && s > -1.0, "amp {amp}: {s} after {last}");
            assert!((s - ssim(&noisy, &img, w, h).unwrap()).abs() < 1e-12, "symmetric");
            last = s;
        }
        // A small image uses a smaller window and still gives 1 when equal.
        assert!((ssim(&img[..25], &img[..25], 5, 5).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(ssim(&img, &img, w + 1, h), None);
    }

    #[test]
    fn luminance_weights() {
        let l = luminance(&[
            [1.0f32, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0, 1.0],
            [f32::NAN, 0.0, 0.0, 1.0],
        ]);
        assert!((l[0] - 0.2126).abs() < 1e-9 && (l[1] - 0.7152).abs() < 1e-9 && (l[2] - 1.0).abs() < 1e-9);
        assert!((l[3] - 0.2126).abs() < 1e-9);
    }
}
