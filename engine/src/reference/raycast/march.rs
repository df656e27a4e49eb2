//! The marcher: one ray traced front to back through its cells, each piece
//! given to its owning layer (hull spans and selection carving found
//! first), then composited or maximized, with early ray termination and the
//! cut at `MAX_STEPS_PER_RAY`.
//! Plain f64 maths; no GPU code.

use glam::DVec3;

use super::segments::{piece, slab, union, within, Piece, RayInDataset};
use super::setup::Setup;
use super::{Owner, MAX_STEPS_PER_RAY};
use crate::scene::{corrected_opacity, Lens, Mode, Shading};

/// One ray: its colour and whether it was cut at [`MAX_STEPS_PER_RAY`].
pub(super) fn trace(setup: &Setup, o: DVec3, d: DVec3) -> ([f64; 4], bool) {
    if !o.is_finite() || !d.is_finite() {
        return ([0.0; 4], false);
    }
    let rays: Vec<RayInDataset> = setup
        .datasets
        .iter()
        .map(|s| {
            let oi = s.patient_to_index.transform_point3(o);
            let di = s.patient_to_index.transform_vector3(d);
            let span = if oi.is_finite() && di.is_finite() { slab(oi, di, s.box_hi) } else { None };
            RayInDataset { oi, di, span }
        })
        .collect();
    let spans = union(
        setup.layers.iter().filter_map(|l| rays[l.dataset].span).map(|(t0, t1)| (t0.max(setup.near), t1)).collect(),
    );
    let (Some(&(t0, _)), Some(&(_, t1))) = (spans.first(), spans.last()) else {
        return ([0.0; 4], false);
    };
    let k_first = setup.cell(t0);
    let k_last = setup.cell(t1);
    let cells = (k_last - k_first + 1.0).max(0.0);
    let truncated = cells > MAX_STEPS_PER_RAY as f64;
    let cells = cells.min(MAX_STEPS_PER_RAY as f64) as u64;
    let pieces = |f: &mut dyn FnMut(f64, Piece) -> bool| {
        for n in 0..cells {
            let k = k_first + n as f64;
            let p = piece(setup.edge(k), setup.edge(k + 1.0), setup.sample_t(k), &spans);
            if p.len.is_nan() || p.len <= 0.0 {
                continue;
            }
            if !f(k, p) {
                break;
            }
        }
    };

    // Hull layers: the first and last cell at or above their iso value;
    // selections: the context's first such cell.
    let mut hull_cells: Vec<Option<(f64, f64)>> = vec![None; setup.layers.len()];
    if setup.any_hull {
        pieces(&mut |k, p| {
            for (l, cells) in setup.layers.iter().zip(hull_cells.iter_mut()) {
                let (dataset, iso) = match l.owner {
                    Owner::Hull => (l.dataset, l.iso),
                    Owner::Selection { iso, .. } => (0, iso),
                    _ => continue,
                };
                let Some(iso) = iso else { continue };
                let ray = &rays[dataset];
                if !within(p.t_own, ray.span) {
                    continue;
                }
                let value = setup.datasets[dataset].grid.value(ray.oi + ray.di * setup.sample_t(k));
                if value >= iso {
                    *cells = Some(cells.map_or((k, k), |(first, _)| (first, k)));
                }
            }
            true
        });
    }
    // Each selection's carving depth along this ray.
    let carved: Vec<f64> = setup
        .layers
        .iter()
        .zip(&hull_cells)
        .map(|(l, cells)| match (l.owner, cells) {
            (Owner::Selection { lenses, iso: Some(iso) }, Some((first, _))) => {
                let ray = &rays[0];
                let value = |t: f64| setup.datasets[0].grid.value(ray.oi + ray.di * t);
                carve(lenses, o, d, crossing(&value, iso, setup.sample_t(*first - 1.0), setup.sample_t(*first)))
            }
            _ => f64::NEG_INFINITY,
        })
        .collect();
    let owner = |k: f64, t: f64| {
        setup.layers.iter().enumerate().find_map(|(i, l)| {
            let owns = match l.owner {
                Owner::Selection { .. } => {
                    within(t, rays[l.dataset].span) && hull_cells[i].is_some_and(|(a, _)| k >= a) && t < carved[i]
                }
                Owner::Lens(lens) => lens.contains(o + d * t),
                Owner::Hull => within(t, rays[l.dataset].span) && hull_cells[i].is_some_and(|(a, b)| k >= a && k <= b),
                Owner::Context => within(t, rays[l.dataset].span),
            };
            owns.then_some(l)
        })
    };

    let mut color = [0.0f64; 3];
    let mut alpha = 0.0f64;
    let mut max_level = 0.0f64;
    let mut any_piece = false;
    pieces(&mut |k, p| {
        let Some(layer) = owner(k, p.t_own) else { return true };
        any_piece = true;
        let ray = &rays[layer.dataset];
        let sampler = &setup.datasets[layer.dataset];
        let q = ray.oi + ray.di * setup.sample_t(k);
        let value = sampler.grid.value(q);
        match setup.mode {
            Mode::Mip => {
                let (lo, hi) = layer.domain;
                max_level = max_level.max(clamp01((value - lo) / (hi - lo)));
            }
            Mode::Composite => {
                let [r, g, b, a] = layer.tf.eval(value);
                let a_step = corrected_opacity(a, p.len, setup.opacity_unit);
                if a_step.is_nan() || a_step <= 0.0 {
                    return true;
                }
                let mut rgb = [r, g, b];
                let w = (1.0 - alpha) * a_step;
                if let Some(sh) = layer.shading.as_ref().filter(|_| w >= setup.shade_floor) {
                    rgb = shade(rgb, sampler.gradient(q, value, setup.gradient), d, sh, layer.gradient_floor);
                }
                for (c, s) in color.iter_mut().zip(rgb) {
                    *c += w * s;
                }
                alpha += w;
                if alpha >= setup.ert {
                    return false;
                }
            }
        }
        true
    });
    let rgba = match setup.mode {
        Mode::Composite => [color[0], color[1], color[2], alpha],
        Mode::Mip if any_piece => [max_level, max_level, max_level, 1.0],
        Mode::Mip => [0.0; 4],
    };
    (rgba, truncated)
}

/// Where `value` rises to `iso` between `t0` (below it) and `t1` (at or
/// above it), by bisection; `t1` itself if `t0` is not below, or if `iso`
/// is not finite (a box proxy: the surface is where the ray enters).
fn crossing(value: &dyn Fn(f64) -> f64, iso: f64, t0: f64, t1: f64) -> f64 {
    if !iso.is_finite() || value(t0) >= iso {
        return t1;
    }
    let (mut lo, mut hi) = (t0, t1);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if value(mid) >= iso {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// How deep the brush carves along the ray `o + t·d` from the front
/// surface at `t_surface`: each lens, in order, that holds the point at the
/// current depth takes the depth to where the ray leaves it.
fn carve(lenses: &[Lens], o: DVec3, d: DVec3, t_surface: f64) -> f64 {
    let mut depth = t_surface;
    for lens in lenses {
        if lens.contains(o + d * depth) {
            if let Some((_, exit)) = lens.ray_interval(o, d) {
                depth = depth.max(exit);
            }
        }
    }
    depth
}

/// Two-sided headlight Blinn–Phong: light and view both along -d, so the
/// half vector is the view vector and n·h = n·l = |n·d|.
fn shade(rgb: [f64; 3], g: DVec3, d: DVec3, sh: &Shading, floor: f64) -> [f64; 3] {
    let len = g.length();
    if !len.is_finite() || len < floor {
        return rgb;
    }
    let ndl = clamp01((g / len).dot(d).abs());
    let specular = sh.specular * ndl.powf(sh.shininess);
    rgb.map(|c| clamp01(c * (sh.ambient + sh.diffuse * ndl) + specular))
}

/// Like `clamp(0, 1)`, but NaN becomes 0 instead of staying NaN.
#[inline]
pub(super) fn clamp01(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(0.0, 1.0)
    }
}
