//! `[transfer]` tables (the context's, and a region's or selection's
//! `transfer`): a preset, a Slicer `.vp` file or opacity points, with the
//! colour of the preset or file, colour points or a ParaView colour map;
//! shifted.

use toml::Spanned;

use super::check::{fmt_list, one_of, Checker, FieldError};
use super::raw::RawTransfer;
use crate::scene::paraview::load_color_map;
use crate::scene::presets::{preset_info, PRESET_NAMES};
use crate::scene::quality::Shading;
use crate::scene::slicer_vp::load_slicer_vp;
use crate::scene::transfer::{ColorPoint, OpacityPoint, TransferFunction};

/// The transfer function, and the preset's (or `.vp` file's) shading
/// coefficients if one was named. `key` names the table in messages
/// (`transfer`, `region[0].transfer`).
pub(super) fn transfer(
    cx: &Checker,
    raw: Spanned<RawTransfer>,
    key: &str,
) -> Result<(TransferFunction, Option<Shading>), FieldError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let shift = match &raw.shift {
        None => 0.0,
        Some(v) => cx.number(v, &format!("{key}.shift"), "a finite number", |_| true)?,
    };
    let mut map = color_map(cx, &raw, key)?;
    let neither = "`preset` or `color` + `opacity` (or `slicer_vp`, or `color_map` + `opacity`)";
    let (mut tf, shading) = match (&raw.preset, &raw.slicer_vp, &raw.color, &raw.opacity) {
        (Some(p), Some(_), _, _) => return Err(cx.at(p, key, "either `preset` or `slicer_vp`", "both")),
        (Some(p), None, None, None) => match preset_info(p.get_ref()) {
            Some(info) => (info.transfer_function(), Some(info.shading)),
            None => {
                return Err(cx.at(p, &format!("{key}.preset"), one_of(&PRESET_NAMES), format!("{:?}", p.get_ref())))
            }
        },
        (None, Some(f), None, None) => {
            if f.get_ref().is_empty() {
                return Err(cx.at(f, &format!("{key}.slicer_vp"), "a Slicer .vp file name", "\"\""));
            }
            let vp = load_slicer_vp(&cx.base.join(f.get_ref()))?;
            (vp.tf, Some(vp.shading))
        }
        (None, None, None, Some(_)) if map.is_none() => {
            return Err(cx.error(
                Some(span),
                &format!("{key}.color"),
                "[[x, r, g, b], ...] (or `color_map`) to go with `opacity`",
                "nothing",
            ));
        }
        (None, None, color, Some(opacity)) => {
            let (cs, os) = points(cx, color.as_ref(), opacity, key)?;
            let cs = map.take().unwrap_or(cs);
            let tf = TransferFunction::new(cs, os)
                .map_err(|message| cx.at(opacity, key, "a valid transfer function", message))?;
            (tf, None)
        }
        (None, None, None, None) => return Err(cx.error(Some(span), key, neither, "neither")),
        (Some(p), _, _, _) => return Err(cx.at(p, key, "either `preset` or `color` + `opacity`", "both")),
        (None, Some(f), _, _) => return Err(cx.at(f, key, "either `slicer_vp` or `color` + `opacity`", "both")),
        (None, None, Some(_), None) => {
            return Err(cx.error(Some(span), &format!("{key}.opacity"), "[[x, a], ...] to go with `color`", "nothing"));
        }
    };
    if let Some(color) = map {
        tf = TransferFunction::new(color, tf.opacity)
            .map_err(|m| cx.error(Some(span.clone()), &format!("{key}.color_map"), "a valid colour map", m))?;
    }
    for p in &mut tf.color {
        p.x += shift;
    }
    for p in &mut tf.opacity {
        p.x += shift;
    }
    Ok((tf, shading))
}

/// The colour points of `color_map` (a ParaView JSON file), or `None`.
fn color_map(cx: &Checker, raw: &RawTransfer, key: &str) -> Result<Option<Vec<ColorPoint>>, FieldError> {
    let Some(file) = &raw.color_map else {
        if let Some(v) = &raw.color_map_name {
            return Err(cx.at(v, &format!("{key}.color_map_name"), "a `color_map` file to pick the map from", "none"));
        }
        if let Some(v) = &raw.color_map_range {
            return Err(cx.at(v, &format!("{key}.color_map_range"), "a `color_map` to rescale", "none"));
        }
        return Ok(None);
    };
    if let Some(c) = &raw.color {
        return Err(cx.at(c, key, "either `color` or `color_map`", "both"));
    }
    if file.get_ref().is_empty() {
        return Err(cx.at(file, &format!("{key}.color_map"), "a ParaView colour-map JSON file name", "\"\""));
    }
    let range = match &raw.color_map_range {
        None => None,
        Some(v) => match v.get_ref().as_slice() {
            &[lo, hi] if lo.is_finite() && hi.is_finite() && lo < hi => Some((lo, hi)),
            other => {
                return Err(cx.at(v, &format!("{key}.color_map_range"), "[lo, hi], finite, lo < hi", fmt_list(other)))
            }
        },
    };
    let name = raw.color_map_name.as_ref().map(|n| n.get_ref().as_str());
    load_color_map(&cx.base.join(file.get_ref()), name, range).map(Some)
}

/// The colour points (none without `color`) and the opacity points, checked.
fn points(
    cx: &Checker,
    color: Option<&Spanned<Vec<Spanned<Vec<f64>>>>>,
    opacity: &Spanned<Vec<Spanned<Vec<f64>>>>,
    key: &str,
) -> Result<(Vec<ColorPoint>, Vec<OpacityPoint>), FieldError> {
    let in01 = |c: &f64| (0.0..=1.0).contains(c);
    let mut cs = Vec::new();
    for (i, p) in color.map_or(&[][..], |c| c.get_ref()).iter().enumerate() {
        match p.get_ref().as_slice() {
            &[x, r, g, b] if x.is_finite() && [r, g, b].iter().all(in01) => cs.push(ColorPoint { x, rgb: [r, g, b] }),
            other => {
                return Err(cx.at(
                    p,
                    &format!("{key}.color[{i}]"),
                    "[x, r, g, b] with x finite and r, g, b in [0, 1]",
                    fmt_list(other),
                ))
            }
        }
    }
    let mut os = Vec::new();
    for (i, p) in opacity.get_ref().iter().enumerate() {
        match p.get_ref().as_slice() {
            &[x, a] if x.is_finite() && in01(&a) => os.push(OpacityPoint { x, a }),
            other => {
                return Err(cx.at(
                    p,
                    &format!("{key}.opacity[{i}]"),
                    "[x, a] with x finite and a in [0, 1]",
                    fmt_list(other),
                ))
            }
        }
    }
    if let Some(color) = color.filter(|_| cs.is_empty()) {
        return Err(cx.at(color, &format!("{key}.color"), "at least one [x, r, g, b] point", "[]"));
    }
    if os.is_empty() {
        return Err(cx.at(opacity, &format!("{key}.opacity"), "at least one [x, a] point", "[]"));
    }
    Ok((cs, os))
}
