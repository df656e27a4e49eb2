//! The sweep's settings: the knobs' values as given and checked, and the
//! settings they make (the base changed one knob at a time, or every
//! combination); the brush's inside test, the shading's gradient, shading
//! itself and empty-space skipping are always varied alone.

use anyhow::{bail, Result};
use loupe_engine::render::InsideTest;
use loupe_engine::scene::{Gradient, Proxy, STEP_LIMITS};

use super::brush_knob::test_name;
use super::SweepArgs;

/// Steps swept when no knob is given.
pub const DEFAULT_STEPS: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];

pub fn parse_on_off(s: &str) -> Result<bool, String> {
    match s.trim() {
        "on" | "true" | "1" => Ok(true),
        "off" | "false" | "0" => Ok(false),
        _ => Err(format!("expected on or off, found {s:?}")),
    }
}

/// One combination of knob values.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The knob this setting varies ("grid" for a combination, "base").
    pub knob: String,
    pub value: String,
    pub step_voxels: f64,
    pub proxy: Proxy,
    pub ert_threshold: f64,
    pub jitter: bool,
    pub size: (u32, u32),
    /// Brush settings: the inside test of the erase strokes.
    pub brush: Option<InsideTest>,
    /// The shaded samples' gradient and shading floor
    /// (`Quality::gradient`, `Quality::shade_floor`).
    pub gradient: (Gradient, f64),
    /// Empty-space skipping (`Quality::skip`).
    pub skip: bool,
    /// Shading (`Quality::shading`): off renders the scene unshaded, the
    /// denominator of shaded/plain.
    pub shading: bool,
}

/// A `--gradient` value: `central`, `forward` or `volume`, optionally `@FLOOR`, the
/// image weight below which a sample takes no gradient (default 0).
pub fn parse_gradient(s: &str) -> Result<(Gradient, f64), String> {
    let (kind, floor) = s.trim().split_once('@').unwrap_or((s.trim(), "0"));
    let g = match kind {
        "central" => Gradient::Central,
        "forward" => Gradient::Forward,
        "volume" => Gradient::Volume,
        _ => return Err(format!("expected central, forward or volume, optionally @FLOOR, found {s:?}")),
    };
    match floor.parse::<f64>() {
        Ok(f) if (0.0..1.0).contains(&f) => Ok((g, f)),
        _ => Err(format!("expected a shading floor in [0, 1) after @, found {s:?}")),
    }
}

/// The label of a `--gradient` value, as it parses.
pub fn gradient_label((g, floor): (Gradient, f64)) -> String {
    let kind = match g {
        Gradient::Central => "central",
        Gradient::Forward => "forward",
        Gradient::Volume => "volume",
    };
    if floor > 0.0 {
        format!("{kind}@{floor}")
    } else {
        kind.into()
    }
}

fn proxy_label(p: Proxy) -> String {
    match p {
        Proxy::Hull { vertices } => vertices.to_string(),
        Proxy::Box => "box".into(),
    }
}

/// The knobs' values, checked.
#[derive(Clone, Debug, Default)]
pub struct Knobs {
    pub steps: Vec<f64>,
    pub proxies: Vec<Proxy>,
    pub ert: Vec<f64>,
    pub sizes: Vec<(u32, u32)>,
    pub jitter: Vec<bool>,
    pub brush: Vec<InsideTest>,
    pub gradient: Vec<(Gradient, f64)>,
    pub skip: Vec<bool>,
    pub shading: Vec<bool>,
}

impl Knobs {
    pub fn from_args(a: &SweepArgs) -> Result<Knobs> {
        for &s in &a.steps {
            if !(s.is_finite() && (STEP_LIMITS.0..=STEP_LIMITS.1).contains(&s)) {
                bail!("--steps: expected voxels in {}..={}, found {s}", STEP_LIMITS.0, STEP_LIMITS.1);
            }
        }
        for &t in &a.ert {
            if !(t.is_finite() && t > 0.0 && t <= 1.0) {
                bail!("--ert: expected thresholds in (0, 1], found {t}");
            }
        }
        let proxies = a
            .vertices
            .iter()
            .map(|v| match v.trim() {
                "box" => Ok(Proxy::Box),
                n => match n.parse::<u32>() {
                    Ok(c)
                        if (loupe_engine::scene::HULL_VERTEX_LIMITS.0..=loupe_engine::scene::HULL_VERTEX_LIMITS.1)
                            .contains(&c) =>
                    {
                        Ok(Proxy::Hull { vertices: c })
                    }
                    _ => bail!("--vertices: expected vertex budgets (8..=50000000) or box, found {v:?}"),
                },
            })
            .collect::<Result<Vec<_>>>()?;
        let mut k = Knobs {
            steps: a.steps.clone(),
            proxies,
            ert: a.ert.clone(),
            sizes: a.sizes.clone(),
            jitter: a.jitter.clone(),
            brush: a.brush.clone(),
            gradient: a.gradient.clone(),
            skip: a.skip.clone(),
            shading: a.shading.clone(),
        };
        let none = k.steps.is_empty() && k.proxies.is_empty() && k.ert.is_empty() && k.sizes.is_empty();
        if none
            && k.jitter.is_empty()
            && k.brush.is_empty()
            && k.gradient.is_empty()
            && k.skip.is_empty()
            && k.shading.is_empty()
        {
            k.steps = DEFAULT_STEPS.to_vec();
        }
        Ok(k)
    }
}

/// The settings to run: the base changed one knob at a time, or (`grid`)
/// every combination of the given rendering knobs. The brush's inside test
/// changes editing, not rendering, so it is always varied alone.
pub fn settings(base: &Setting, k: &Knobs, grid: bool) -> Vec<Setting> {
    let mut out = rendering_settings(base, k, grid);
    for &t in &k.brush {
        out.push(Setting { knob: "brush".into(), value: test_name(t).into(), brush: Some(t), ..base.clone() });
    }
    for &g in &k.gradient {
        out.push(Setting { knob: "gradient".into(), value: gradient_label(g), gradient: g, ..base.clone() });
    }
    for &skip in &k.skip {
        out.push(Setting { knob: "skip".into(), value: on_off(skip).into(), skip, ..base.clone() });
    }
    for &shading in &k.shading {
        out.push(Setting { knob: "shading".into(), value: on_off(shading).into(), shading, ..base.clone() });
    }
    out
}

fn rendering_settings(base: &Setting, k: &Knobs, grid: bool) -> Vec<Setting> {
    let mut out = Vec::new();
    if grid && k.steps.len() + k.proxies.len() + k.ert.len() + k.sizes.len() + k.jitter.len() == 0 {
        return out;
    }
    if grid {
        let steps = if k.steps.is_empty() { vec![base.step_voxels] } else { k.steps.clone() };
        let proxies = if k.proxies.is_empty() { vec![base.proxy] } else { k.proxies.clone() };
        let erts = if k.ert.is_empty() { vec![base.ert_threshold] } else { k.ert.clone() };
        let sizes = if k.sizes.is_empty() { vec![base.size] } else { k.sizes.clone() };
        let jitters = if k.jitter.is_empty() { vec![base.jitter] } else { k.jitter.clone() };
        for &step_voxels in &steps {
            for &proxy in &proxies {
                for &ert_threshold in &erts {
                    for &size in &sizes {
                        for &jitter in &jitters {
                            let value = format!(
                                "step={step_voxels} proxy={} ert={ert_threshold} size={}x{} jitter={}",
                                proxy_label(proxy),
                                size.0,
                                size.1,
                                on_off(jitter)
                            );
                            out.push(Setting {
                                knob: "grid".into(),
                                value,
                                step_voxels,
                                proxy,
                                ert_threshold,
                                jitter,
                                size,
                                brush: None,
                                gradient: base.gradient,
                                skip: base.skip,
                                shading: base.shading,
                            });
                        }
                    }
                }
            }
        }
        return out;
    }
    let with = |knob: &str, value: String, f: &dyn Fn(&mut Setting)| {
        let mut s = base.clone();
        f(&mut s);
        s.knob = knob.into();
        s.value = value;
        s
    };
    out.extend(k.steps.iter().map(|&v| with("step", v.to_string(), &|s| s.step_voxels = v)));
    out.extend(k.proxies.iter().map(|&v| with("vertices", proxy_label(v), &|s| s.proxy = v)));
    out.extend(k.ert.iter().map(|&v| with("ert", v.to_string(), &|s| s.ert_threshold = v)));
    out.extend(k.sizes.iter().map(|&v| with("size", format!("{}x{}", v.0, v.1), &|s| s.size = v)));
    out.extend(k.jitter.iter().map(|&v| with("jitter", on_off(v).into(), &|s| s.jitter = v)));
    out
}

pub fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}

/// The tests' base: the phantom scene's knob values.
#[cfg(test)]
pub(super) fn test_base() -> Setting {
    Setting {
        knob: "base".into(),
        value: String::new(),
        step_voxels: 0.5,
        proxy: Proxy::Hull { vertices: 30000 },
        ert_threshold: 0.99,
        jitter: true,
        size: (128, 128),
        brush: None,
        gradient: (Gradient::Central, 0.0),
        skip: true,
        shading: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Setting {
        test_base()
    }

    #[test]
    fn one_at_a_time_and_grid() {
        let k = Knobs { steps: vec![0.25, 1.0], ert: vec![0.9], proxies: vec![Proxy::Box], ..Default::default() };
        let s = settings(&base(), &k, false);
        assert_eq!(s.len(), 4);
        assert_eq!((s[1].knob.as_str(), s[1].step_voxels, s[1].ert_threshold), ("step", 1.0, 0.99));
        assert_eq!((s[2].knob.as_str(), s[2].proxy), ("vertices", Proxy::Box));
        assert_eq!((s[3].knob.as_str(), s[3].step_voxels, s[3].ert_threshold), ("ert", 0.5, 0.9));
        let g = settings(&base(), &k, true);
        assert_eq!(g.len(), 2);
        assert!(g.iter().all(|x| x.proxy == Proxy::Box && x.ert_threshold == 0.9));
        // The brush's inside test is varied alone from the base, grid or not.
        let k = Knobs { steps: vec![1.0], brush: vec![InsideTest::Depth, InsideTest::Analytic], ..Default::default() };
        for grid in [false, true] {
            let s = settings(&base(), &k, grid);
            assert_eq!(s.len(), 3);
            assert_eq!(
                (s[1].knob.as_str(), s[1].value.as_str(), s[1].brush),
                ("brush", "depth", Some(InsideTest::Depth))
            );
            assert_eq!(s[2].step_voxels, 0.5);
            assert!(s[0].brush.is_none() && (s[0].step_voxels, s[0].brush) != (s[1].step_voxels, s[1].brush));
            assert_ne!(s[1].brush, s[2].brush);
        }
        assert!(settings(&base(), &Knobs { brush: vec![InsideTest::Depth], ..Default::default() }, true).len() == 1);
    }

    #[test]
    fn knobs_are_checked() {
        let mut a = <SweepArgs as clap::FromArgMatches>::from_arg_matches(
            &<SweepArgs as clap::Args>::augment_args(clap::Command::new("t")).get_matches_from(["t"]),
        )
        .unwrap();
        assert_eq!(Knobs::from_args(&a).unwrap().steps, DEFAULT_STEPS.to_vec());
        a.vertices = vec!["box".into(), "2000".into()];
        assert_eq!(Knobs::from_args(&a).unwrap().proxies, [Proxy::Box, Proxy::Hull { vertices: 2000 }]);
        a.vertices = vec!["lots".into()];
        assert!(Knobs::from_args(&a).unwrap_err().to_string().contains("--vertices"));
        a.vertices.clear();
        a.ert = vec![1.5];
        assert!(Knobs::from_args(&a).unwrap_err().to_string().contains("--ert"));
    }

    #[test]
    fn gradient_values_parse_and_are_varied_alone() {
        assert_eq!(parse_gradient("forward@0.002"), Ok((Gradient::Forward, 0.002)));
        assert_eq!(parse_gradient("central"), Ok((Gradient::Central, 0.0)));
        assert!(parse_gradient("sobel").is_err() && parse_gradient("central@1.5").is_err());
        assert_eq!(parse_gradient("volume"), Ok((Gradient::Volume, 0.0)));
        assert_eq!(gradient_label((Gradient::Volume, 0.0)), "volume");
        assert_eq!(gradient_label((Gradient::Forward, 0.002)), "forward@0.002");
        let k = Knobs { steps: vec![1.0], gradient: vec![(Gradient::Forward, 0.0)], ..Default::default() };
        let s = settings(&base(), &k, true);
        assert_eq!(s.len(), 2);
        assert_eq!((s[1].knob.as_str(), s[1].step_voxels, s[1].gradient), ("gradient", 0.5, (Gradient::Forward, 0.0)));
    }
}
