//! The `[image]` table: the rendered image's size.

use super::check::{Checker, FieldError};
use super::raw::{Field, RawImage};

/// Image sizes the scene file accepts, per side.
pub const IMAGE_SIZE_LIMITS: (u32, u32) = (1, 16384);
/// Either side when the file gives none (and the demo's).
pub(super) const DEFAULT_SIZE: u32 = 512;

pub(super) fn image(cx: &Checker, raw: Option<RawImage>) -> Result<(u32, u32), FieldError> {
    let Some(raw) = raw else { return Ok((DEFAULT_SIZE, DEFAULT_SIZE)) };
    let (lo, hi) = IMAGE_SIZE_LIMITS;
    let side = |v: Field<i64>, key: &str| match v {
        None => Ok(DEFAULT_SIZE),
        Some(v) => {
            let n = *v.get_ref();
            if (lo as i64..=hi as i64).contains(&n) {
                Ok(n as u32)
            } else {
                Err(cx.at(&v, key, format!("an integer in {lo}..={hi} (pixels)"), n))
            }
        }
    };
    Ok((side(raw.width, "image.width")?, side(raw.height, "image.height")?))
}
