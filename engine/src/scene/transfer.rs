//! 1D transfer functions: piecewise-linear colour and opacity over the
//! volume's physical value (e.g. Hounsfield units), as 3D Slicer and VTK
//! define them, with Slicer's CT-Bone, CT-Soft-Tissue and MR-Default presets.
//!
//! Opacity is per `opacity_unit_mm` of ray length (VTK's scalar opacity unit
//! distance), so an image does not change with the sample step or spacing.

/// A colour control point: value, then linear RGB in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorPoint {
    pub x: f64,
    pub rgb: [f64; 3],
}

/// An opacity control point: value, then opacity in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpacityPoint {
    pub x: f64,
    pub a: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TransferFunction {
    /// Sorted by `x`, at least one point.
    pub color: Vec<ColorPoint>,
    /// Sorted by `x`, at least one point.
    pub opacity: Vec<OpacityPoint>,
}

/// Number of entries in the GPU lookup table.
pub const LUT_SIZE: usize = 4096;

/// Piecewise-linear interpolation over points sorted by their key, clamped
/// at both ends.
fn lerp_points<P: Copy, const N: usize>(pts: &[P], x: f64, key: impl Fn(P) -> (f64, [f64; N])) -> [f64; N] {
    let (x_first, v_first) = key(pts[0]);
    let (x_last, v_last) = key(pts[pts.len() - 1]);
    if x <= x_first || x.is_nan() {
        return v_first;
    }
    if x >= x_last {
        return v_last;
    }
    // Points are few (tens at most): a linear scan is fine.
    for w in pts.windows(2) {
        let (x0, v0) = key(w[0]);
        let (x1, v1) = key(w[1]);
        if x <= x1 {
            let span = x1 - x0;
            let f = if span > 0.0 { (x - x0) / span } else { 1.0 };
            let mut out = [0.0; N];
            for i in 0..N {
                out[i] = v0[i] + (v1[i] - v0[i]) * f;
            }
            return out;
        }
    }
    v_last
}

impl TransferFunction {
    /// Sorts the points; returns a message naming what is wrong if the
    /// function is empty or holds values outside [0, 1] or non-finite.
    pub fn new(mut color: Vec<ColorPoint>, mut opacity: Vec<OpacityPoint>) -> Result<Self, String> {
        if color.is_empty() {
            return Err("colour has no control points (expected at least one)".into());
        }
        if opacity.is_empty() {
            return Err("opacity has no control points (expected at least one)".into());
        }
        for (i, p) in color.iter().enumerate() {
            if !p.x.is_finite() || p.rgb.iter().any(|c| !(0.0..=1.0).contains(c)) {
                return Err(format!("colour point {i} must have a finite value and r, g, b in [0, 1]"));
            }
        }
        for (i, p) in opacity.iter().enumerate() {
            if !p.x.is_finite() || !(0.0..=1.0).contains(&p.a) {
                return Err(format!("opacity point {i} must have a finite value and opacity in [0, 1]"));
            }
        }
        color.sort_by(|a, b| a.x.total_cmp(&b.x));
        opacity.sort_by(|a, b| a.x.total_cmp(&b.x));
        Ok(TransferFunction { color, opacity })
    }

    /// Colour (RGB) and opacity at a physical value, in f64.
    pub fn eval(&self, x: f64) -> [f64; 4] {
        let rgb = lerp_points(&self.color, x, |p| (p.x, p.rgb));
        let a = lerp_points(&self.opacity, x, |p| (p.x, [p.a]))[0];
        [rgb[0], rgb[1], rgb[2], a]
    }

    /// The value domain the lookup table covers: all control points.
    pub fn domain(&self) -> (f64, f64) {
        let lo = self.color[0].x.min(self.opacity[0].x);
        let hi = self.color[self.color.len() - 1].x.max(self.opacity[self.opacity.len() - 1].x);
        if hi > lo {
            (lo, hi)
        } else {
            (lo, lo + 1.0)
        }
    }

    /// The value below which the function is fully transparent: the proxy
    /// hull's iso value. `None` if it is transparent everywhere.
    pub fn transparent_below(&self) -> Option<f64> {
        let o = &self.opacity;
        if o[0].a > 0.0 {
            return Some(f64::NEG_INFINITY);
        }
        for w in o.windows(2) {
            if w[1].a > 0.0 {
                return Some(w[0].x);
            }
        }
        None
    }

    /// Bakes `LUT_SIZE` RGBA entries over `domain()`, entry i at the value
    /// `lo + (hi - lo) * i / (LUT_SIZE - 1)`.
    pub fn bake(&self) -> Vec<[f32; 4]> {
        let (lo, hi) = self.domain();
        (0..LUT_SIZE)
            .map(|i| {
                let x = lo + (hi - lo) * i as f64 / (LUT_SIZE - 1) as f64;
                let v = self.eval(x);
                [v[0] as f32, v[1] as f32, v[2] as f32, v[3] as f32]
            })
            .collect()
    }

    /// A grey ramp from transparent at `lo` to opaque white at `hi`.
    pub fn ramp(lo: f64, hi: f64) -> Self {
        TransferFunction {
            color: vec![ColorPoint { x: lo, rgb: [0.0; 3] }, ColorPoint { x: hi, rgb: [1.0; 3] }],
            opacity: vec![OpacityPoint { x: lo, a: 0.0 }, OpacityPoint { x: hi, a: 1.0 }],
        }
    }
}
