//! The `[kiosk]` table: what `loupe kiosk` uses where its flags say
//! nothing, each key checked as its flag is, and the controls: the
//! `[kiosk.chords]` and `[kiosk.gestures]` of each action, the lens
//! region's presets, the procedure's saved states, the lens step and the
//! undo budget.

use super::check::{Checker, FieldError};
use super::raw::{Field, RawKiosk, RawKioskActions};
use super::transfer::transfer;
use crate::kiosk::controls::{Action, ControlsSpec, NamedPreset, Trigger};
use crate::kiosk::Chord;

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
    pub controls: ControlsSpec,
}

/// The `[kiosk]` table, each key checked as its `loupe kiosk` flag is.
pub(super) fn kiosk(cx: &Checker, raw: Option<RawKiosk>) -> Result<KioskSpec, FieldError> {
    let Some(mut raw) = raw else { return Ok(KioskSpec::default()) };
    let controls = controls(cx, &mut raw)?;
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
        controls,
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
    for (chord, key) in [(&spec.exit_chord, "kiosk.exit_chord"), (&spec.save_chord, "kiosk.save_chord")] {
        let Some(c) = chord.as_deref().and_then(|c| Chord::parse(c).ok()) else { continue };
        let taken = spec.controls.chords.iter().find(|(_, k)| *k == c).map(|(a, _)| a.key()).or_else(|| {
            Action::ALL.into_iter().find(|a| Chord::parse(a.default_chord()).ok() == Some(c.clone())).map(Action::key)
        });
        if let Some(action) = taken {
            let at = if key == "kiosk.exit_chord" { &raw.exit_chord } else { &raw.save_chord };
            let at = at.as_ref().expect("set");
            return Err(cx.at(at, key, format!("a chord that {action} does not use"), format!("{:?}", at.get_ref())));
        }
    }
    Ok(spec)
}

fn entries(t: &Option<RawKioskActions>) -> Vec<(Action, &toml::Spanned<String>)> {
    let Some(t) = t else { return Vec::new() };
    Action::ALL.into_iter().zip(t.entries()).filter_map(|(a, v)| v.as_ref().map(|v| (a, v))).collect()
}

/// The controls' keys of the `[kiosk]` table.
fn controls(cx: &Checker, raw: &mut RawKiosk) -> Result<ControlsSpec, FieldError> {
    let mut spec = ControlsSpec::default();
    for (action, v) in entries(&raw.chords) {
        let key = format!("kiosk.chords.{}", action.key());
        let chord = Chord::parse(v.get_ref()).map_err(|e| cx.at(v, &key, e, format!("{:?}", v.get_ref())))?;
        if let Some((other, _)) = spec.chords.iter().find(|(_, c)| *c == chord) {
            return Err(cx.at(v, &key, format!("a chord other than kiosk.chords.{}", other.key()), chord));
        }
        spec.chords.push((action, chord));
    }
    for (action, v) in entries(&raw.gestures) {
        let key = format!("kiosk.gestures.{}", action.key());
        let trigger = Trigger::parse(v.get_ref()).map_err(|e| cx.at(v, &key, e, format!("{:?}", v.get_ref())))?;
        if let Some((other, _)) = spec.gestures.iter().find(|(_, t)| trigger.is_some() && *t == trigger) {
            return Err(cx.at(v, &key, format!("a gesture other than kiosk.gestures.{}", other.key()), v.get_ref()));
        }
        spec.gestures.push((action, trigger));
    }
    for (i, t) in raw.lens_presets.take().into_iter().flatten().enumerate() {
        let key = format!("kiosk.lens_presets[{i}]");
        let name = match (&t.get_ref().preset, &t.get_ref().shift) {
            (Some(p), Some(s)) => format!("{} {:+}", p.get_ref(), s.get_ref()),
            (Some(p), None) => p.get_ref().clone(),
            (None, _) => format!("preset {}", i + 1),
        };
        let (tf, _) = transfer(cx, t, &key)?;
        spec.presets.push(NamedPreset { name, tf });
    }
    if let Some(states) = &raw.states {
        for (i, s) in states.get_ref().iter().enumerate() {
            let name = s.get_ref();
            let ok = !name.is_empty()
                && name.len() <= 40
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
            if !ok {
                let expected = "a name of 1 to 40 letters, digits, - or _ (it names a file)";
                return Err(cx.at(s, &format!("kiosk.states[{i}]"), expected, format!("{name:?}")));
            }
            if states.get_ref()[..i].iter().any(|o| o.get_ref() == name) {
                return Err(cx.at(s, &format!("kiosk.states[{i}]"), "a name not listed before", format!("{name:?}")));
            }
            spec.states.push(name.clone());
        }
    }
    if let Some(v) = &raw.lens_step {
        spec.lens_step =
            Some(cx.number(v, "kiosk.lens_step", "a number above 1 and at most 4", |x| x > 1.0 && x <= 4.0)?);
    }
    if let Some(v) = &raw.undo_budget_mb {
        spec.undo_budget_mb =
            Some(cx.number(v, "kiosk.undo_budget_mb", "a number of MiB from 1 to 4096", |x| {
                (1.0..=4096.0).contains(&x)
            })?);
    }
    Ok(spec)
}
