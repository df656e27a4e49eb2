//! The `[quality]` table: sampling, early termination, shading, the mode,
//! empty-space skipping, the gradient and the shading floor, and the proxy that bounds the rays; also the `shading` value regions and
//! selections share, and hull vertex budgets.

use toml::Spanned;

use super::check::{Checker, FieldError};
use super::raw::{Field, RawQuality, RawShading};
use crate::scene::quality::{Gradient, Mode, Quality, Shading};

/// Sample steps (voxels) the scene file accepts.
pub const STEP_LIMITS: (f64, f64) = (1e-4, 100.0);
/// Proxy hull vertex budgets the scene file accepts.
pub const HULL_VERTEX_LIMITS: (u32, u32) = (8, 50_000_000);
/// A hull's vertex budget when the file gives none.
pub(super) const DEFAULT_HULL_VERTICES: u32 = 30_000;

/// How the raycast's ray intervals are bounded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Proxy {
    /// A marching-cubes hull of the visible voxels with about this many vertices.
    Hull { vertices: u32 },
    /// The volume's bounding box.
    Box,
}

pub(super) fn quality(
    cx: &Checker,
    raw: Option<RawQuality>,
    preset_shading: Option<Shading>,
) -> Result<(Quality, Proxy), FieldError> {
    let defaults = Quality::default();
    let Some(raw) = raw else { return Ok((defaults, Proxy::Hull { vertices: DEFAULT_HULL_VERTICES })) };
    let step_voxels = match &raw.step {
        None => defaults.step_voxels,
        Some(v) => {
            let s = cx.positive(v, "quality.step")?;
            let (lo, hi) = STEP_LIMITS;
            cx.number(v, "quality.step", &format!("a step in [{lo}, {hi}] voxels"), |_| (lo..=hi).contains(&s))?
        }
    };
    let ert_threshold = match &raw.ert {
        None => defaults.ert_threshold,
        Some(v) => {
            cx.number(v, "quality.ert", "a number in (0, 1] (1 turns early termination off)", |x| x > 0.0 && x <= 1.0)?
        }
    };
    let jitter = raw.jitter.map_or(defaults.jitter, Spanned::into_inner);
    let shading = match raw.shading {
        None => None,
        Some(s) => shading(cx, s.into_inner(), preset_shading.unwrap_or_default(), "quality.shading")?,
    };
    let mode = match &raw.mode {
        None => defaults.mode,
        Some(m) => match cx.choice(m, "quality.mode", &["composite", "mip"])? {
            "mip" => Mode::Mip,
            _ => Mode::Composite,
        },
    };
    let opacity_unit_mm = match &raw.opacity_unit_mm {
        None => defaults.opacity_unit_mm,
        Some(v) => cx.positive(v, "quality.opacity_unit_mm")?,
    };
    let skip = raw.skip.map_or(defaults.skip, Spanned::into_inner);
    let gradient = match &raw.gradient {
        None => defaults.gradient,
        Some(g) => match cx.choice(g, "quality.gradient", &["central", "forward", "volume"])? {
            "forward" => Gradient::Forward,
            "volume" => Gradient::Volume,
            _ => Gradient::Central,
        },
    };
    let shade_floor = match &raw.shade_floor {
        None => defaults.shade_floor,
        Some(v) => cx.number(v, "quality.shade_floor", "a number in [0, 1)", |x| (0.0..1.0).contains(&x))?,
    };
    let is_box = match &raw.proxy {
        None => false,
        Some(p) => cx.choice(p, "quality.proxy", &["hull", "box"])? == "box",
    };
    let proxy = match (&raw.hull_vertices, is_box) {
        (Some(v), true) => {
            return Err(cx.at(v, "quality.hull_vertices", "no hull_vertices with proxy = \"box\"", v.get_ref()))
        }
        (None, true) => Proxy::Box,
        (None, false) => Proxy::Hull { vertices: DEFAULT_HULL_VERTICES },
        (Some(v), false) => Proxy::Hull { vertices: hull_vertices(cx, v, "quality.hull_vertices")? },
    };
    let quality =
        Quality { step_voxels, ert_threshold, jitter, shading, mode, opacity_unit_mm, skip, gradient, shade_floor };
    Ok((quality, proxy))
}

/// `shading = true | false | { ambient, diffuse, specular, shininess }`;
/// `true` and the table's missing keys take `base`.
pub(super) fn shading(cx: &Checker, raw: RawShading, base: Shading, key: &str) -> Result<Option<Shading>, FieldError> {
    Ok(match raw {
        RawShading::Flag(false) => None,
        RawShading::Flag(true) => Some(base),
        RawShading::Params(p) => {
            let coeff = |v: &Field<f64>, name: &str, base: f64| {
                v.as_ref().map_or(Ok(base), |v| {
                    cx.number(v, &format!("{key}.{name}"), "a number in [0, 1]", |x| (0.0..=1.0).contains(&x))
                })
            };
            Some(Shading {
                ambient: coeff(&p.ambient, "ambient", base.ambient)?,
                diffuse: coeff(&p.diffuse, "diffuse", base.diffuse)?,
                specular: coeff(&p.specular, "specular", base.specular)?,
                shininess: match &p.shininess {
                    None => base.shininess,
                    Some(v) => cx.number(v, &format!("{key}.shininess"), "a number >= 0", |x| x >= 0.0)?,
                },
            })
        }
    })
}

/// A hull's vertex budget (`hull_vertices`, a selection's `vertices`).
pub(super) fn hull_vertices(cx: &Checker, v: &Spanned<i64>, key: &str) -> Result<u32, FieldError> {
    let (lo, hi) = HULL_VERTEX_LIMITS;
    let n = *v.get_ref();
    if (lo as i64..=hi as i64).contains(&n) {
        Ok(n as u32)
    } else {
        Err(cx.at(v, key, format!("an integer in {lo}..={hi}"), n))
    }
}
