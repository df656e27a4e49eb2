//! The kiosk benchmark's GPU side: the finished frames' timestamps broken
//! into their passes (pre-pass, refinement, the change's raycast, its
//! upscale, the conversion to the display image, the composition), as
//! percentiles per pass, and the fixed part of a frame (what does not
//! scale with the pixels raycast: composition, conversion, upscale). Plain numbers in, JSON out.

use loupe_engine::gpu::PassTime;
use loupe_engine::render::ViewWork;

use super::session::Session;

fn percentile(v: &[f64], p: f64) -> f64 {
    Session::percentile(v, p)
}

fn spread(v: &[f64]) -> serde_json::Value {
    serde_json::json!({"frames": v.len(), "p50_ms": percentile(v, 50.0), "p95_ms": percentile(v, 95.0),
        "max_ms": v.iter().copied().fold(0.0, f64::max)})
}

/// Per pass and in total, over the frames `keep` selects.
pub fn passes(frames: &[(bool, ViewWork, Vec<PassTime>)], keep: impl Fn(bool, &ViewWork) -> bool) -> serde_json::Value {
    let names = ["prepass", "refine", "raycast", "upscale", "convert", "compose"];
    let chosen: Vec<&Vec<PassTime>> = frames.iter().filter(|(f, w, _)| keep(*f, w)).map(|(_, _, p)| p).collect();
    let sum = |p: &[PassTime], names: &[&str]| p.iter().filter(|t| names.contains(&t.pass)).map(|t| t.ms).sum::<f64>();
    let mut out = serde_json::Map::new();
    for name in names {
        let v: Vec<f64> = chosen.iter().map(|p| sum(p, &[name])).collect();
        out.insert(name.into(), spread(&v));
    }
    let total: Vec<f64> = chosen.iter().map(|p| p.iter().map(|t| t.ms).sum()).collect();
    out.insert("gpu_total".into(), spread(&total));
    let fixed: Vec<f64> = chosen.iter().map(|p| sum(p, &["compose", "convert", "upscale"])).collect();
    out.insert("fixed_compose_convert_upscale".into(), spread(&fixed));
    let works: Vec<&ViewWork> = frames.iter().filter(|(f, w, _)| keep(*f, w)).map(|(_, w, _)| w).collect();
    let px = |f: fn(&ViewWork) -> u64| {
        let v: Vec<f64> = works.iter().map(|w| f(w) as f64).collect();
        serde_json::json!({"p50": percentile(&v, 50.0), "p95": percentile(&v, 95.0)})
    };
    out.insert("whole_frames".into(), works.iter().filter(|w| w.whole).count().into());
    out.insert("change_px".into(), px(|w| w.level_px));
    out.insert("raycast_px".into(), px(|w| w.level_render_px));
    out.insert("refined_px".into(), px(|w| w.full_px));
    serde_json::Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_are_summed_per_frame_and_split_by_name() {
        let t = |pass, ms| PassTime { pass, ms };
        let work = ViewWork { level_px: 10, ..Default::default() };
        let frames = vec![
            (false, work, vec![t("prepass", 1.0), t("raycast", 10.0), t("prepass", 2.0), t("compose", 3.0)]),
            (true, work, vec![t("raycast", 100.0)]),
        ];
        let v = passes(&frames, |fixed, _| !fixed);
        assert_eq!(v["prepass"]["p50_ms"], 3.0);
        assert_eq!(v["gpu_total"]["p50_ms"], 16.0);
        assert_eq!(v["fixed_compose_convert_upscale"]["p95_ms"], 3.0);
        assert_eq!(v["raycast"]["frames"], 1);
        assert_eq!(percentile(&[], 50.0), 0.0);
    }
}
