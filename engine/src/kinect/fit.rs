//! The tracker's fits: the levelling rotation from an estimate of the
//! vertical, and least-squares plane and quadric fits through grid points
//! (the torso's front, and the curved chest that a hand held against it
//! stands before). Pure functions; no state.

use glam::{DMat3, DVec3};

/// The rotation taking camera coordinates to a frame whose y is `up`
/// (the camera's x kept as level as it can be).
pub(super) fn levelling(up: DVec3) -> DMat3 {
    let y = up.normalize_or_zero();
    if y.length_squared() < 0.5 {
        return DMat3::IDENTITY;
    }
    let x = (DVec3::X - y * y.x).normalize_or_zero();
    let z = x.cross(y);
    DMat3::from_cols(x, y, z).transpose()
}

/// Least-squares plane z = a + b x + c y through points; `None` for fewer than 10.
pub(super) fn fit_plane(points: impl Iterator<Item = DVec3>) -> Option<(f64, f64, f64)> {
    let (mut sxx, mut syy, mut sxy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let pts: Vec<DVec3> = points.collect();
    if pts.len() < 10 {
        return None;
    }
    let m = pts.iter().fold(DVec3::ZERO, |a, &p| a + p) / pts.len() as f64;
    for p in &pts {
        let d = *p - m;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
        sxz += d.x * d.z;
        syz += d.y * d.z;
    }
    let det = sxx * syy - sxy * sxy;
    if det.abs() < 1e-9 {
        return None;
    }
    let b = (sxz * syy - syz * sxy) / det;
    let c = (syz * sxx - sxz * sxy) / det;
    Some((m.z - b * m.x - c * m.y, b, c))
}

/// Least-squares quadric z = a + b x + c y + d x² + e y² + f xy through
/// points (centred on their mean, returned with it); `None` for fewer than 30
/// or a degenerate spread.
pub(super) fn fit_quadric(points: impl Iterator<Item = DVec3>) -> Option<([f64; 6], DVec3)> {
    let pts: Vec<DVec3> = points.collect();
    if pts.len() < 30 {
        return None;
    }
    let m = pts.iter().fold(DVec3::ZERO, |a, &p| a + p) / pts.len() as f64;
    let mut a = [[0.0f64; 7]; 6];
    for p in &pts {
        let d = *p - m;
        // Scaled to metres so the normal equations stay well conditioned.
        let (x, y) = (d.x * 1e-3, d.y * 1e-3);
        let row = [1.0, x, y, x * x, y * y, x * y];
        for r in 0..6 {
            for k in 0..6 {
                a[r][k] += row[r] * row[k];
            }
            a[r][6] += row[r] * d.z;
        }
    }
    // Gaussian elimination with partial pivoting.
    for col in 0..6 {
        let piv = (col..6).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        let pivot_row = a[col];
        for (r, row) in a.iter_mut().enumerate() {
            if r != col {
                let f = row[col] / pivot_row[col];
                for (x, &p) in row.iter_mut().zip(pivot_row.iter()).skip(col) {
                    *x -= f * p;
                }
            }
        }
    }
    let mut coef = [0.0; 6];
    for (r, c) in coef.iter_mut().enumerate() {
        *c = a[r][6] / a[r][r];
    }
    Some((coef, m))
}

/// The quadric's depth under point `p`'s x and y.
pub(super) fn quadric_z(fit: &([f64; 6], DVec3), p: DVec3) -> f64 {
    let (c, m) = fit;
    let (x, y) = ((p.x - m.x) * 1e-3, (p.y - m.y) * 1e-3);
    m.z + c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * y * y + c[5] * x * y
}
