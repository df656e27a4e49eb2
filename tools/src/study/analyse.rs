//! `loupe study analyse LOGS/ -o REPORT/`: every participant's mean error
//! and time per interface (training trials left out), Experiment I's
//! paired two-tailed t-test (K2HR against TMR), Experiment II's one-way
//! repeated-measures ANOVA over MS, KS and ML with pairwise paired t-tests,
//! effect sizes, the questionnaire's answer counts, box plots as PNG drawn
//! like the dissertation's (figures 5.7 and 5.9) and a Markdown report that
//! sets the results beside the dissertation's. Writes every file atomically.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context as _, Result};
use plotters::prelude::*;

use super::file::{Experiment, Interface};
use super::log::{read_rows, Row};
use super::stats::{box_stats, mean, paired_t, rm_anova, sd, TTest};
use crate::bench::plot::{index_label, render_png};

/// Per participant, per interface: (mean error, mean time).
type Means = BTreeMap<String, BTreeMap<Interface, (f64, f64)>>;

pub struct Analysis {
    pub rows: Vec<Row>,
    pub means: BTreeMap<Experiment, Means>,
    pub answers: Vec<(String, usize, usize, String)>,
}

/// Reads every `*.csv` trial log (and `*-questionnaire.csv`) in `dir`.
pub fn read_logs(dir: &Path) -> Result<Analysis> {
    let mut rows = Vec::new();
    let mut answers = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    names.sort();
    for p in names {
        if p.file_name().is_some_and(|n| n.to_string_lossy().ends_with("-questionnaire.csv")) {
            let text = std::fs::read_to_string(&p)?;
            for l in text.lines().skip(1) {
                let f: Vec<&str> = l.split(',').collect();
                if let [id, q, a, label, _] = f.as_slice() {
                    answers.push((id.to_string(), q.parse().unwrap_or(0), a.parse().unwrap_or(0), label.to_string()));
                }
            }
        } else {
            rows.extend(read_rows(&p)?);
        }
    }
    if rows.is_empty() {
        bail!("{}: no trial logs (ID.csv files written by `loupe study run`)", dir.display());
    }
    let mut sums: BTreeMap<(Experiment, String, Interface), Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows.iter().filter(|r| !r.training) {
        sums.entry((r.experiment, r.participant.clone(), r.interface)).or_default().push((r.error, r.time_s));
    }
    let mut means: BTreeMap<Experiment, Means> = BTreeMap::new();
    for ((e, p, i), v) in sums {
        let m = (mean(&v.iter().map(|x| x.0).collect::<Vec<_>>()), mean(&v.iter().map(|x| x.1).collect::<Vec<_>>()));
        means.entry(e).or_default().entry(p).or_default().insert(i, m);
    }
    Ok(Analysis { rows, means, answers })
}

/// The participants with every interface, as rows[participant][interface].
fn complete(m: &Means, interfaces: &[Interface], time: bool) -> Vec<Vec<f64>> {
    m.values()
        .filter(|row| interfaces.iter().all(|i| row.contains_key(i)))
        .map(|row| interfaces.iter().map(|i| if time { row[i].1 } else { row[i].0 }).collect())
        .collect()
}

fn p_text(p: f64) -> String {
    if p < 1e-4 {
        "< .0001".into()
    } else {
        format!("{p:.4}")
    }
}

fn t_line(out: &mut String, what: &str, t: Option<TTest>) {
    match t {
        Some(t) => {
            let _ = writeln!(
                out,
                "| {what} | {:.4} | {} | {} | {:.4} | {:.3} |",
                t.t,
                t.df,
                p_text(t.p),
                t.mean_diff,
                t.dz
            );
        }
        None => {
            let _ = writeln!(out, "| {what} | – | – | – | – | – |");
        }
    }
}

const DISSERTATION: &str = "The dissertation (section 5.3.1, 15 participants): Experiment I, paired t-test with 14 \
degrees of freedom, error p = 0.0066 and time p < .0001, K2HR better than TMR in both; Experiment II, ANOVA over \
the three interfaces p = 0.056, time ML against MS p = 0.017, error MS and KS better than ML (p < 0.01), MS against \
KS p = 0.068. Its box plots are figures 5.7 (Experiment I) and 5.9 (Experiment II).";

/// Writes `report.md`, `means.csv` and the box plots into `out`; returns the report's path.
pub fn analyse(logs: &Path, out: &Path) -> Result<std::path::PathBuf> {
    let a = read_logs(logs)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut md = String::new();
    let participants: std::collections::BTreeSet<_> = a.rows.iter().map(|r| r.participant.clone()).collect();
    let _ = writeln!(md, "# Loupe user study: results\n");
    let _ = writeln!(
        md,
        "{} participants, {} trials ({} training trials left out). Inputs: {}.\n",
        participants.len(),
        a.rows.len(),
        a.rows.iter().filter(|r| r.training).count(),
        a.rows
            .iter()
            .map(|r| r.input.clone())
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut csv = String::from("experiment,participant,interface,mean_error,mean_time_s\n");
    for (e, m) in &a.means {
        for (p, row) in m {
            for (i, (err, t)) in row {
                let _ = writeln!(csv, "{},{p},{},{err:.9},{t:.6}", e.name(), i.name());
            }
        }
    }
    loupe_engine::files::write_atomic(&out.join("means.csv"), csv.as_bytes())?;
    for (e, m) in &a.means {
        let interfaces: Vec<Interface> =
            e.interfaces().iter().copied().filter(|i| m.values().any(|r| r.contains_key(i))).collect();
        let unit = a
            .rows
            .iter()
            .find(|r| r.experiment == *e && r.interface != Interface::Ml)
            .map_or("", |r| r.error_unit.as_str());
        let title = match e {
            Experiment::Rotation => "Experiment I: rotation",
            Experiment::Localization => "Experiment II: target localization",
        };
        let _ = writeln!(md, "## {title}\n");
        let _ = writeln!(
            md,
            "Per-participant means (error in {unit}{}, time in s):\n",
            if *e == Experiment::Localization { "; ML in px" } else { "" }
        );
        let _ = write!(md, "| participant |");
        for i in &interfaces {
            let _ = write!(md, " {0} error | {0} time |", i.name());
        }
        let _ = writeln!(md, "\n|---|{}", "---|---|".repeat(interfaces.len()));
        for (p, row) in m {
            let _ = write!(md, "| {p} |");
            for i in &interfaces {
                match row.get(i) {
                    Some((err, t)) => {
                        let _ = write!(md, " {err:.4} | {t:.2} |");
                    }
                    None => {
                        let _ = write!(md, " – | – |");
                    }
                }
            }
            let _ = writeln!(md);
        }
        let _ = writeln!(md, "\n| interface | mean error | sd | mean time (s) | sd |\n|---|---|---|---|---|");
        for (k, i) in interfaces.iter().enumerate() {
            let errs: Vec<f64> = complete(m, &interfaces, false).iter().map(|r| r[k]).collect();
            let times: Vec<f64> = complete(m, &interfaces, true).iter().map(|r| r[k]).collect();
            let _ = writeln!(
                md,
                "| {} | {:.4} | {:.4} | {:.3} | {:.3} |",
                i.name(),
                mean(&errs),
                sd(&errs),
                mean(&times),
                sd(&times)
            );
        }
        let _ = writeln!(md);
        for (time, what) in [(false, "error"), (true, "time")] {
            let data = complete(m, &interfaces, time);
            if interfaces.len() > 2 {
                let _ =
                    writeln!(md, "Repeated-measures ANOVA, {what}:\n\n| F | df | p | partial η² |\n|---|---|---|---|");
                match rm_anova(&data) {
                    Some(r) => {
                        let _ = writeln!(
                            md,
                            "| {:.4} | {}, {} | {} | {:.3} |\n",
                            r.f,
                            r.df1,
                            r.df2,
                            p_text(r.p),
                            r.eta2_partial
                        );
                    }
                    None => {
                        let _ = writeln!(md, "| – | – | – | – |\n");
                    }
                }
            }
            let _ = writeln!(md, "Paired two-tailed t-tests, {what}:\n\n| pair | t | df | p | mean difference | Cohen's d_z |\n|---|---|---|---|---|---|");
            for x in 0..interfaces.len() {
                for y in x + 1..interfaces.len() {
                    let col = |k: usize| data.iter().map(|r| r[k]).collect::<Vec<_>>();
                    t_line(
                        &mut md,
                        &format!("{} − {}", interfaces[x].name(), interfaces[y].name()),
                        paired_t(&col(x), &col(y)),
                    );
                }
            }
            let name = format!("{}-{what}.png", e.name());
            let labels: Vec<String> = interfaces.iter().map(|i| i.name().to_string()).collect();
            let columns: Vec<Vec<f64>> = (0..interfaces.len()).map(|k| data.iter().map(|r| r[k]).collect()).collect();
            let axis = if time { "mean time per trial (s)".to_string() } else { format!("mean error ({unit})") };
            boxplot(&out.join(&name), &format!("{title}: {what}"), &labels, &columns, &axis)?;
            let _ = writeln!(md, "\n![{title}, {what}]({name})\n");
        }
    }
    if !a.answers.is_empty() {
        let _ = writeln!(md, "## Questionnaire\n\n| question | answer | count |\n|---|---|---|");
        let mut counts: BTreeMap<(usize, usize, String), usize> = BTreeMap::new();
        for (_, q, ans, label) in &a.answers {
            *counts.entry((*q, *ans, label.clone())).or_default() += 1;
        }
        for ((q, ans, label), n) in counts {
            let _ = writeln!(md, "| {q} | {ans} ({label}) | {n} |");
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "## Beside the dissertation\n\n{DISSERTATION}\n");
    let path = out.join("report.md");
    loupe_engine::files::write_atomic(&path, md.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// Horizontal box plots, one per interface: the box from the first to the
/// third quartile, the median a vertical line, the mean a star, whiskers to
/// 1.5 IQR, outliers as red squares (the dissertation's footnote 1).
fn boxplot(path: &Path, title: &str, labels: &[String], columns: &[Vec<f64>], x_desc: &str) -> Result<()> {
    let stats: Vec<_> = columns.iter().map(|c| box_stats(c)).collect();
    let all: Vec<f64> = columns.iter().flatten().copied().collect();
    let (lo, hi) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = ((hi - lo) * 0.1).max(1e-6);
    let n = labels.len() as f64;
    render_png(path, |root| {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d((lo - pad)..(hi + pad), -0.5..(n - 0.5))
            .map_err(|x| e(&x))?;
        let label = |y: &f64| index_label(labels, *y);
        chart
            .configure_mesh()
            .y_labels(labels.len() * 2 + 1)
            .y_label_formatter(&label)
            .x_desc(x_desc)
            .disable_y_mesh()
            .draw()
            .map_err(|x| e(&x))?;
        for (k, s) in stats.iter().enumerate() {
            let Some(s) = s else { continue };
            let y = k as f64;
            let blue = RGBColor(40, 90, 170);
            chart
                .draw_series([Rectangle::new([(s.q1, y - 0.25), (s.q3, y + 0.25)], blue.mix(0.25).filled())])
                .map_err(|x| e(&x))?;
            chart
                .draw_series([Rectangle::new([(s.q1, y - 0.25), (s.q3, y + 0.25)], blue.stroke_width(2))])
                .map_err(|x| e(&x))?;
            let lines = [
                vec![(s.median, y - 0.25), (s.median, y + 0.25)],
                vec![(s.low, y), (s.q1, y)],
                vec![(s.q3, y), (s.high, y)],
                vec![(s.low, y - 0.12), (s.low, y + 0.12)],
                vec![(s.high, y - 0.12), (s.high, y + 0.12)],
            ];
            chart
                .draw_series(lines.into_iter().map(|l| PathElement::new(l, blue.stroke_width(2))))
                .map_err(|x| e(&x))?;
            chart
                .draw_series([Text::new("*", (s.mean, y), ("sans-serif", 28).into_font().color(&BLACK))])
                .map_err(|x| e(&x))?;
            chart
                .draw_series(
                    s.outliers.iter().map(|&x| {
                        Rectangle::new([(x - pad * 0.05, y - 0.05), (x + pad * 0.05, y + 0.05)], RED.filled())
                    }),
                )
                .map_err(|x| e(&x))?;
        }
        Ok(())
    })?;
    Ok(())
}
