//! `[transfer]` tables (the context's, and a region's or selection's
//! `transfer`): a preset or colour and opacity points, shifted.

use toml::Spanned;

use super::check::{fmt_list, one_of, Checker, FieldError};
use super::raw::RawTransfer;
use crate::scene::presets::{preset_info, PRESET_NAMES};
use crate::scene::quality::Shading;
use crate::scene::transfer::{ColorPoint, OpacityPoint, TransferFunction};

/// The transfer function, and the preset's shading coefficients if a preset
/// was named. `key` names the table in messages (`transfer`,
/// `region[0].transfer`).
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
    let (mut tf, shading) = match (raw.preset, raw.color, raw.opacity) {
        (Some(p), None, None) => match preset_info(p.get_ref()) {
            Some(info) => (info.transfer_function(), Some(info.shading)),
            None => {
                return Err(cx.at(&p, &format!("{key}.preset"), one_of(&PRESET_NAMES), format!("{:?}", p.get_ref())))
            }
        },
        (None, Some(color), Some(opacity)) => (points(cx, &color, &opacity, key)?, None),
        (None, None, None) => {
            return Err(cx.error(Some(span), key, "`preset` or `color` + `opacity`", "neither"));
        }
        (Some(p), _, _) => {
            return Err(cx.at(&p, key, "either `preset` or `color` + `opacity`", "both"));
        }
        (None, Some(_), None) => {
            return Err(cx.error(Some(span), &format!("{key}.opacity"), "[[x, a], ...] to go with `color`", "nothing"));
        }
        (None, None, Some(_)) => {
            return Err(cx.error(
                Some(span),
                &format!("{key}.color"),
                "[[x, r, g, b], ...] to go with `opacity`",
                "nothing",
            ));
        }
    };
    for p in &mut tf.color {
        p.x += shift;
    }
    for p in &mut tf.opacity {
        p.x += shift;
    }
    Ok((tf, shading))
}

fn points(
    cx: &Checker,
    color: &Spanned<Vec<Spanned<Vec<f64>>>>,
    opacity: &Spanned<Vec<Spanned<Vec<f64>>>>,
    key: &str,
) -> Result<TransferFunction, FieldError> {
    let in01 = |c: &f64| (0.0..=1.0).contains(c);
    let mut cs = Vec::new();
    for (i, p) in color.get_ref().iter().enumerate() {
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
    if cs.is_empty() {
        return Err(cx.at(color, &format!("{key}.color"), "at least one [x, r, g, b] point", "[]"));
    }
    if os.is_empty() {
        return Err(cx.at(opacity, &format!("{key}.opacity"), "at least one [x, a] point", "[]"));
    }
    TransferFunction::new(cs, os).map_err(|message| cx.at(color, key, "a valid transfer function", message))
}
