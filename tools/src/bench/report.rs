//! The human- and spreadsheet-facing writers: the summary `loupe bench`
//! prints, the comparison's text and Markdown tables, the sweep's table and
//! its CSV. Each formats a result that is already computed (the JSON
//! schemas are [`super::json`] and [`super::sweep::SweepFile`]); nothing
//! here measures or decides.

use std::fmt::Write as _;

use super::compare::{Row, Verdict};
use super::json::{self, BenchFile};
use super::scenarios;
use super::sweep::{on_off, SweepFile};

/// A bench run's summary on standard output: per group the metrics of
/// each member, its ratios and efficiency.
pub fn print_summary(b: &BenchFile) {
    println!("{} · {} · commit {}", b.device.identity(), b.schema, &b.git_commit[..b.git_commit.len().min(12)]);
    for g in &b.groups {
        let size = g.results.first().map_or(String::new(), |r| format!("{}×{}", r.scene.width, r.scene.height));
        let dims = g.results.first().map_or(String::new(), |r| {
            let d = r.scene.volume.dims;
            format!("{}×{}×{}", d[0], d[1], d[2])
        });
        println!("\n{} ({dims} voxels, {size} pixels): {} rounds of {}", g.dataset, g.rounds, g.members.join(" | "));
        println!(
            "  {:<14} {:<10} {:>10} {:>10} {:>10} {:>10}   (ms)",
            "scenario", "metric", "median", "p5", "p95", "min"
        );
        for r in &g.results {
            for m in json::metric_names(&r.passes) {
                if let Some(s) = r.metrics.get(&m) {
                    println!(
                        "  {:<14} {:<10} {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
                        r.scenario, m, s.median, s.p5, s.p95, s.min
                    );
                }
            }
            let nf =
                if r.nonfinite_pixels == 0 { "0".to_string() } else { format!("{} (must be 0)", r.nonfinite_pixels) };
            println!(
                "  {:<14} proxy {} ({} vertices), setup {:.0} ms, non-finite pixels {nf}",
                r.scenario, r.scene.proxy.kind, r.scene.proxy.vertices, r.setup_ms
            );
        }
        for (name, per) in &g.ratios {
            for (m, s) in per {
                println!("  {name:<14} {m:<10} ratio {:.3}  95% CI [{:.3}, {:.3}]", s.median, s.ci95[0], s.ci95[1]);
            }
        }
        for (name, s) in &g.efficiency {
            println!(
                "  {name:<14} efficiency (roofline / raycast) {:.3}  95% CI [{:.3}, {:.3}]",
                s.median, s.ci95[0], s.ci95[1]
            );
            let roofline = g.results.iter().find(|r| r.scenario == scenarios::ROOFLINE);
            let samples = roofline.and_then(|r| r.params.get("roofline_samples")).and_then(|v| v.as_f64());
            let ms = roofline.and_then(|r| r.metrics.get(scenarios::EFFICIENCY_METRIC)).map(|m| m.median);
            if let (Some(n), Some(ms)) = (samples, ms) {
                println!("  {:<14} {:.1} Msamples/s at the roofline", scenarios::ROOFLINE, n / ms / 1e3);
            }
        }
    }
    if !b.skipped.is_empty() {
        let names: Vec<&str> = b.skipped.iter().map(|s| s.scenario.as_str()).collect();
        println!("\nnot yet available, skipped: {}", names.join(", "));
    }
}

fn cells(r: &Row) -> [String; 9] {
    [
        r.dataset.clone(),
        r.scenario.clone(),
        r.metric.clone(),
        format!("{:.3}", r.base_median),
        format!("{:.3}", r.new_median),
        format!("{:.3}", r.ratio),
        format!("[{:.3}, {:.3}]", r.ci.0, r.ci.1),
        format!("{:.3}", r.p),
        r.verdict.word().to_string(),
    ]
}

const HEADER: [&str; 9] =
    ["dataset", "scenario", "metric", "base ms", "new ms", "new/base", "95% CI", "p (M-W)", "verdict"];

/// The comparison as an aligned text table.
pub fn text_table(rows: &[Row]) -> String {
    let all: Vec<[String; 9]> = std::iter::once(HEADER.map(String::from)).chain(rows.iter().map(cells)).collect();
    let widths: Vec<usize> = (0..9).map(|c| all.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
    let mut s = String::new();
    for r in &all {
        let line: Vec<String> =
            r.iter()
                .enumerate()
                .map(|(c, v)| {
                    if c < 3 || c == 8 {
                        format!("{v:<w$}", w = widths[c])
                    } else {
                        format!("{v:>w$}", w = widths[c])
                    }
                })
                .collect();
        let _ = writeln!(s, "  {}", line.join("  ").trim_end());
    }
    s
}

/// The comparison as a Markdown table (`--markdown`), changes in bold.
pub fn markdown_table(rows: &[Row], threshold: f64) -> String {
    let mut s =
        format!("Threshold {:.1} %; ratio = median new / median base, 95 % bootstrap CI.\n\n", threshold * 100.0);
    let _ = writeln!(s, "| {} |", HEADER.join(" | "));
    let _ = writeln!(s, "|{}|", ["---", "---", "---", "---:", "---:", "---:", "---:", "---:", "---"].join("|"));
    for r in rows {
        let mut c = cells(r);
        if r.verdict != Verdict::Same {
            c[8] = format!("**{}**", c[8]);
        }
        let _ = writeln!(s, "| {} |", c.join(" | "));
    }
    s
}

/// The sweep's table on standard output: the base first, then each
/// setting with its frame-time ratio to the base.
pub fn print_sweep_table(f: &SweepFile) {
    println!(
        "{}: {} settings and the base, {} rounds of every one ({} order), against the f64 reference at step {} \
         (no early termination)",
        f.device.identity(),
        f.settings.len(),
        f.rounds,
        f.order,
        f.reference.step_voxels
    );
    println!(
        "  {:<9} {:<10} {:>10} {:>10} {:>7} {:>15} {:>10} {:>9} {:>9} {:>7} {:>6}",
        "knob", "value", "gpu ms", "raycast", "/base", "95% CI", "rmse", "psnr dB", "max", "ssim", "front"
    );
    for r in std::iter::once(&f.base).chain(&f.settings) {
        let t = |m: &str| r.times.get(m).map_or(f64::NAN, |s| s.median);
        let (ratio, ci) = r.frame_ratio().map_or((String::new(), String::new()), |q| {
            (format!("{:.3}", q.median), format!("[{:.3}, {:.3}]", q.ci95[0], q.ci95[1]))
        });
        println!(
            "  {:<9} {:<10} {:>10.3} {:>10.3} {:>7} {:>15} {:>10.2e} {:>9} {:>9.4} {:>7.4} {:>6}",
            r.knob,
            r.value,
            t(json::GPU_FRAME),
            t("raycast"),
            ratio,
            ci,
            r.error.rmse,
            r.error.psnr_db.map_or("inf".into(), |p| format!("{p:.2}")),
            r.error.max_abs,
            r.error.ssim,
            if r.pareto { "*" } else { "" }
        );
    }
    for r in &f.settings {
        if let Some(b) = &r.brush {
            let edit = r.times.get("edit").map_or(f64::NAN, |s| s.median);
            println!(
                "  brush {:<9} edit {edit:.3} ms: {} of {} vertices moved ({} exactly), {} misclassified, \
                 position error RMS {:.3e} mm, max {:.3e} mm",
                b.inside_test,
                b.moved_vertices,
                b.selection_vertices,
                b.reference_moved_vertices,
                b.misclassified_vertices,
                b.position_rmse_mm,
                b.position_max_mm
            );
        }
    }
}

/// The sweep as CSV (sweep.csv): the base's row first (knob "base"), then
/// one row per setting; `frame_ratio` and its interval are the frame time's
/// ratio to the base (empty on the base's row).
pub fn sweep_csv(f: &SweepFile) -> String {
    let mut s = String::from(
        "knob,value,step_voxels,proxy,vertex_target,proxy_vertices,ert_threshold,jitter,width,height,\
         gpu_frame_ms,raycast_ms,prepass_ms,cpu_frame_ms,rmse,psnr_db,max_abs,mean_abs,ssim,nonfinite,pareto,\
         inside_test,edit_ms,misclassified_vertices,position_rmse_mm,frame_ratio,frame_ratio_ci95_lo,\
         frame_ratio_ci95_hi\n",
    );
    for r in std::iter::once(&f.base).chain(&f.settings) {
        let t = |m: &str| r.times.get(m).map_or(String::new(), |s| format!("{:.4}", s.median));
        let q =
            |k: usize| r.frame_ratio().map_or(String::new(), |q| format!("{:.5}", [q.median, q.ci95[0], q.ci95[1]][k]));
        let _ = writeln!(
            s,
            "{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{:.6e},{},{:.6e},{:.6e},{:.6},{},{},{},{},{},{},{},{},{}",
            r.knob,
            r.value,
            r.step_voxels,
            r.proxy,
            r.vertex_target.map_or(String::new(), |v| v.to_string()),
            r.proxy_vertices,
            r.ert_threshold,
            on_off(r.jitter),
            r.width,
            r.height,
            t(json::GPU_FRAME),
            t("raycast"),
            t("prepass"),
            t(json::CPU_FRAME),
            r.error.rmse,
            r.error.psnr_db.map_or(String::new(), |p| format!("{p:.3}")),
            r.error.max_abs,
            r.error.mean_abs,
            r.error.ssim,
            r.error.nonfinite,
            r.pareto,
            r.brush.as_ref().map_or("", |b| b.inside_test.as_str()),
            if r.brush.is_some() { t("edit") } else { String::new() },
            r.brush.as_ref().map_or(String::new(), |b| b.misclassified_vertices.to_string()),
            r.brush.as_ref().map_or(String::new(), |b| format!("{:.6e}", b.position_rmse_mm)),
            q(0),
            q(1),
            q(2),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::compare::compare_runs;
    use crate::bench::json::tests_support::{noisy, synthetic};
    use crate::bench::stats::Rng;

    #[test]
    fn markdown_marks_changes() {
        let mut rng = Rng::new(5);
        let base = synthetic(&[("plain", noisy(&mut rng, 20, 10.0))]);
        let fast = synthetic(&[("plain", noisy(&mut rng, 20, 8.0))]);
        let rows = compare_runs(&base, &fast, ("b", "n"), 0.03, false).unwrap();
        let md = markdown_table(&rows, 0.03);
        assert!(md.contains("| phantom | plain | raycast |") && md.contains("**faster**"), "{md}");
        assert!(text_table(&rows).contains("verdict"));
    }
}
