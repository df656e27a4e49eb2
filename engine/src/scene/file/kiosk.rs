//! The `[kiosk]` table: what `loupe kiosk` uses where its flags say
//! nothing, each key checked as its flag is.

use super::check::{Checker, FieldError};
use super::raw::{Field, RawKiosk};

/// The scene's `[kiosk]` table: what `loupe kiosk` uses where its flags
/// say nothing (`None`: the flag's default). Checked as the flags are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KioskSpec {
    pub input: Option<String>,
    pub layout: Option<String>,
    pub budget_ms: Option<f64>,
    pub floor_scale: Option<f64>,
    pub floor_step: Option<f64>,
    pub exit_chord: Option<String>,
    pub save_chord: Option<String>,
}

/// The `[kiosk]` table, each key checked as its `loupe kiosk` flag is.
pub(super) fn kiosk(cx: &Checker, raw: Option<RawKiosk>) -> Result<KioskSpec, FieldError> {
    let Some(raw) = raw else { return Ok(KioskSpec::default()) };
    let text = |v: &Field<String>, key: &str, parse: &dyn Fn(&str) -> Result<(), String>| match v {
        None => Ok(None),
        Some(s) => match parse(s.get_ref()) {
            Ok(()) => Ok(Some(s.get_ref().clone())),
            Err(e) => Err(cx.at(s, key, e, format!("{:?}", s.get_ref()))),
        },
    };
    let positive = |v: &Field<f64>, key: &str| v.as_ref().map(|x| cx.positive(x, key)).transpose();
    let spec = KioskSpec {
        input: text(&raw.input, "kiosk.input", &|s| crate::kiosk::InputSpec::parse(s).map(drop))?,
        layout: text(&raw.layout, "kiosk.layout", &|s| crate::kiosk::Arrangement::parse(s).map(drop))?,
        budget_ms: positive(&raw.budget_ms, "kiosk.budget_ms")?,
        floor_scale: positive(&raw.floor_scale, "kiosk.floor_scale")?,
        floor_step: positive(&raw.floor_step, "kiosk.floor_step")?,
        exit_chord: text(&raw.exit_chord, "kiosk.exit_chord", &|s| crate::kiosk::Chord::parse(s).map(drop))?,
        save_chord: text(&raw.save_chord, "kiosk.save_chord", &|s| crate::kiosk::Chord::parse(s).map(drop))?,
    };
    if spec.exit_chord.is_some() && spec.exit_chord == spec.save_chord {
        let at = raw.save_chord.as_ref().expect("set");
        return Err(cx.at(
            at,
            "kiosk.save_chord",
            "a chord other than kiosk.exit_chord",
            format!("{:?}", at.get_ref()),
        ));
    }
    Ok(spec)
}
