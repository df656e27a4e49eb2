//! The segment builder: where one ray meets each dataset's box (the slab
//! test in index space), the union of those intervals, and each sample
//! cell's piece of it, with the point where the cell's owner is decided.
//! Plain f64 maths; no GPU code.

use glam::DVec3;

/// Ray ∩ box [-0.5, dims - 0.5]^3 in index space; `t` is the parameter of
/// `oi + t * di`. `None` if the ray misses. An axis along which the ray does
/// not move constrains nothing if the origin lies within the slab (faces
/// included) and excludes the ray otherwise, so no 0/0 is formed.
pub(super) fn slab(oi: DVec3, di: DVec3, hi: DVec3) -> Option<(f64, f64)> {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    for a in 0..3 {
        let (o, d, lo, hi) = (oi[a], di[a], -0.5, hi[a]);
        if d == 0.0 {
            if !(o >= lo && o <= hi) {
                return None;
            }
        } else {
            let ta = (lo - o) / d;
            let tb = (hi - o) / d;
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    (t0.is_finite() && t1.is_finite()).then_some((t0, t1))
}

/// One dataset along one ray: the ray in its index space and its box's
/// interval (before the near clamp), `None` if the ray misses it.
pub(super) struct RayInDataset {
    pub(super) oi: DVec3,
    pub(super) di: DVec3,
    pub(super) span: Option<(f64, f64)>,
}

/// One cell's piece of the ray: its length inside the union of the
/// datasets' intervals, and the point of it nearest the sample (where
/// ownership is decided).
pub(super) struct Piece {
    pub(super) len: f64,
    pub(super) t_own: f64,
}

/// The cell `[e0, e1]` with sample `s` against the union `spans` (sorted,
/// disjoint).
pub(super) fn piece(e0: f64, e1: f64, s: f64, spans: &[(f64, f64)]) -> Piece {
    let mut len = 0.0;
    let mut t_own = s;
    let mut best = f64::INFINITY;
    for &(a, b) in spans {
        let (lo, hi) = (e0.max(a), e1.min(b));
        let l = hi - lo;
        if l > 0.0 {
            len += l;
            let c = s.clamp(lo, hi);
            if (c - s).abs() < best {
                best = (c - s).abs();
                t_own = c;
            }
        }
    }
    Piece { len, t_own }
}

/// The sorted, disjoint union of the intervals (empty ones dropped).
pub(super) fn union(mut spans: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    spans.retain(|(a, b)| b > a);
    spans.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(spans.len());
    for (a, b) in spans {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

#[inline]
pub(super) fn within(t: f64, span: Option<(f64, f64)>) -> bool {
    span.is_some_and(|(a, b)| t >= a && t <= b)
}
