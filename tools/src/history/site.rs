//! `loupe history site`: the store as static HTML that opens from the file
//! system: `index.html` (the series whose latest commit regressed, the
//! latest steps across all series, every series by device) and one page
//! per series (the metric per commit with the 95 % bootstrap interval of
//! its median, each ratio to the base with its interval, the steps, and
//! the commits where `loupe compare` against the previous one would have
//! failed). No server, no script: plots are inline SVG ([`super::plot`]).
//! Writes only inside the output folder, each page atomically.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::changepoint::Step;
use super::plot::{commits_svg, Line, Marks};
use super::store::{self, Series};
use super::{judge, JudgeArgs, Judged, SiteArgs};
use crate::bench::compare::Verdict;
use crate::bench::json;
use crate::bench::plot::PlotError;
use crate::bench::stats::{bootstrap_median_ci, seed_for, CONFIDENCE, RESAMPLES};

#[derive(Debug, thiserror::Error)]
pub enum SiteError {
    #[error(transparent)]
    Store(#[from] store::StoreError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("{file}: {source}")]
    Write {
        file: String,
        #[source]
        source: std::io::Error,
    },
}

/// HTML text escaping.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn short(c: &str) -> String {
    c.chars().take(10).collect()
}

/// The page of a series, relative to the site's root.
pub fn page_name(s: &Series) -> String {
    let k = &s.key;
    format!("{}--{}--{}.html", store::slug(&k.scenario), store::slug(&k.dataset), store::slug(&k.device))
}

const STYLE: &str =
    "body{font-family:sans-serif;margin:1.5em;max-width:1000px}table{border-collapse:collapse;margin:.5em 0}\
td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}.slower{color:#c81e1e;font-weight:bold}\
.faster{color:#148c28;font-weight:bold}.plot svg{max-width:100%;height:auto}code{font-size:90%}";

fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head>\n<body>\n{body}</body></html>\n",
        esc(title)
    )
}

fn verdict_cell(v: Verdict) -> String {
    format!("<span class=\"{}\">{}</span>", v.word(), v.word())
}

fn step_text(s: &Step) -> String {
    format!(
        "{} {:.3} → {:.3} ms (×{:.3}, 95% CI [{:.3}, {:.3}])",
        verdict_cell(s.verdict),
        s.before,
        s.after,
        s.ratio,
        s.ci.0,
        s.ci.1
    )
}

/// (first, end, level) of each segment between the confirmed steps.
fn levels(j: &Judged, n: usize) -> Vec<(usize, usize, f64)> {
    let steps: Vec<&Step> = j.steps.iter().filter(|s| s.verdict != Verdict::Same).collect();
    let mut out = Vec::new();
    let mut start = 0;
    for (k, s) in steps.iter().enumerate() {
        out.push((start, s.at, s.before));
        start = s.at;
        if k + 1 == steps.len() {
            out.push((start, n, s.after));
        }
    }
    out
}

fn series_page(
    store_dir: &Path,
    j: &Judged,
    judge: &JudgeArgs,
    pages: &BTreeMap<(String, String, String), String>,
) -> Result<String, SiteError> {
    let s = j.series;
    let k = &s.key;
    let labels: Vec<String> = s.entries.iter().map(|e| e.commit.chars().take(7).collect()).collect();
    let mut body = format!("<p><a href=\"index.html\">← all series</a></p>\n<h1>{}</h1>\n", esc(&k.label()));
    let base_link = k.base.as_ref().map(|b| match pages.get(&(k.device.clone(), k.dataset.clone(), b.clone())) {
        Some(p) => format!("<a href=\"{}\">{}</a>", esc(p), esc(b)),
        None => esc(b),
    });
    let scene_file = k.scene_file.as_ref().map_or("none".into(), |f| format!("{} ({})", esc(&f.path), esc(&f.hash)));
    let _ = writeln!(
        body,
        "<table><tr><th>device</th><td>{}</td></tr><tr><th>dataset</th><td>{}</td></tr><tr><th>scenario</th><td>{}</td></tr>\
<tr><th>base</th><td>{}</td></tr><tr><th>scene hash</th><td><code>{}</code></td></tr><tr><th>scene file</th><td>{scene_file}</td></tr>\
<tr><th>commits</th><td>{}</td></tr><tr><th>store folder</th><td><code>{}</code></td></tr></table>",
        esc(&k.device),
        esc(&k.dataset),
        esc(&k.scenario),
        base_link.unwrap_or_else(|| "none (a base scenario)".into()),
        esc(&k.scene_hash),
        s.entries.len(),
        esc(&s.dir.strip_prefix(store_dir).unwrap_or(&s.dir).display().to_string())
    );
    match &j.regression {
        Some(r) => {
            let _ = writeln!(
                body,
                "<p class=\"slower\">The latest commit regressed: since <code>{}</code> {}.</p>",
                esc(&short(&s.entries[r.at].commit)),
                step_text(r)
            );
        }
        None => body.push_str("<p>The latest commit did not regress against the series.</p>\n"),
    }
    // The metric with the interval of each commit's median.
    let mut main = Line { name: String::new(), points: Vec::new() };
    let mut cis = Vec::new();
    for (i, (p, e)) in j.points.iter().zip(&s.entries).enumerate() {
        let Some(p) = p else {
            cis.push(None);
            continue;
        };
        let (lo, hi) =
            bootstrap_median_ci(&p.frames, RESAMPLES, CONFIDENCE, seed_for(&format!("{}@{}", k.label(), e.commit)));
        main.points.push((i, p.median, lo, hi));
        cis.push(Some((p.median, lo, hi)));
    }
    let marks = Marks {
        levels: levels(j, s.entries.len()),
        steps: j.steps.iter().filter(|s| s.verdict != Verdict::Same).map(|s| (s.at, s.verdict)).collect(),
        failed: (0..s.entries.len())
            .filter(|&i| !j.compare_slower[i].is_empty())
            .filter_map(|i| cis[i].map(|c| (i, c.0)))
            .collect(),
        reference: None,
    };
    let m = &judge.metric;
    let _ = write!(body, "<h2>{} per commit</h2>\n<p>Median of the frames with its 95 % bootstrap interval; grey: the level between steps; dashed: a step (red slower, green faster); red ×: <code>loupe compare</code> with the previous commit fails (threshold {:.1} %).</p>\n", esc(m), judge.threshold * 100.0);
    if main.points.is_empty() {
        // A device without timestamps has no GPU metrics: say so, draw nothing.
        let _ = writeln!(body, "<p>No commit of this series has <code>{}</code> (see --metric).</p>", esc(m));
    } else {
        let svg = commits_svg(&format!("{m} — {}", k.scenario), &labels, &[main], &marks, &format!("{m} (ms)"))?;
        let _ = writeln!(body, "<div class=\"plot\">{svg}</div>");
    }
    // Every ratio to the base, one line per metric.
    let mut ratio_lines: BTreeMap<String, Line> = BTreeMap::new();
    for (i, e) in s.entries.iter().enumerate() {
        for (metric, r) in &e.ratios {
            let l =
                ratio_lines.entry(metric.clone()).or_insert_with(|| Line { name: metric.clone(), points: Vec::new() });
            l.points.push((i, r.median, r.ci95[0], r.ci95[1]));
        }
    }
    if !ratio_lines.is_empty() {
        let base = k.base.clone().unwrap_or_default();
        let _ = write!(body, "<h2>Ratios to {}</h2>\n<p>{} / {} per metric, paired frame by frame within each run, with the 95 % bootstrap interval of the median.</p>\n", esc(&base), esc(&k.scenario), esc(&base));
        let lines: Vec<Line> = ratio_lines.into_values().collect();
        let marks = Marks { reference: Some(1.0), ..Marks::default() };
        let svg = commits_svg(&format!("{} / {base}", k.scenario), &labels, &lines, &marks, "ratio")?;
        let _ = writeln!(body, "<div class=\"plot\">{svg}</div>");
    }
    let eff: Vec<(usize, f64, f64, f64)> = (s.entries.iter().enumerate())
        .filter_map(|(i, e)| e.efficiency.as_ref().map(|r| (i, r.median, r.ci95[0], r.ci95[1])))
        .collect();
    if !eff.is_empty() {
        body.push_str("<h2>Efficiency</h2>\n<p>Roofline / raycast pass time, with its 95 % interval.</p>\n");
        let lines = [Line { name: String::new(), points: eff }];
        let svg = commits_svg(
            &format!("efficiency — {}", k.scenario),
            &labels,
            &lines,
            &Marks::default(),
            "roofline / raycast",
        )?;
        let _ = writeln!(body, "<div class=\"plot\">{svg}</div>");
    }
    body.push_str("<h2>Commits</h2>\n<table><tr><th>#</th><th>commit</th><th>date</th><th>median (ms)</th><th>95 % CI</th><th>compare with previous</th><th>step</th></tr>\n");
    for (i, e) in s.entries.iter().enumerate() {
        let (med, ci) = match cis[i] {
            Some((m, lo, hi)) => (format!("{m:.3}"), format!("[{lo:.3}, {hi:.3}]")),
            None => ("–".into(), "–".into()),
        };
        let cmp = if i == 0 {
            "–".into()
        } else if j.compare_slower[i].is_empty() {
            "passes".into()
        } else {
            format!("<span class=\"slower\">fails: {} slower</span>", esc(&j.compare_slower[i].join(", ")))
        };
        let step = j.steps.iter().find(|st| st.at == i && st.verdict != Verdict::Same).map_or(String::new(), step_text);
        let _ = writeln!(
            body,
            "<tr><td>{i}</td><td><code>{}</code></td><td>{}</td><td>{med}</td><td>{ci}</td><td>{cmp}</td><td>{step}</td></tr>",
            esc(&short(&e.commit)),
            esc(&e.commit_date)
        );
    }
    body.push_str("</table>\n");
    Ok(page(&k.label(), &body))
}

fn index_page(judged: &[Judged], names: &[String], judge: &JudgeArgs) -> String {
    let commits: std::collections::BTreeSet<&str> =
        judged.iter().flat_map(|j| j.series.entries.iter().map(|e| e.commit.as_str())).collect();
    let mut body = format!(
        "<h1>Loupe frame-timing history</h1>\n<p>{} series over {} commits. Steps in <code>{}</code> of at least {:.1} % (statistic above {}), confirmed on the frames; the latest commit regressed when the last step is slower and at most {} commits old.</p>\n",
        judged.len(),
        commits.len(),
        esc(&judge.metric),
        judge.threshold * 100.0,
        judge.z,
        judge.window
    );
    let link = |i: usize| format!("<a href=\"{}\">{}</a>", esc(&names[i]), esc(&judged[i].series.key.label()));
    body.push_str("<h2>Latest commit regressed</h2>\n");
    let regressed: Vec<usize> = (0..judged.len()).filter(|&i| judged[i].regression.is_some()).collect();
    if regressed.is_empty() {
        body.push_str("<p>No series.</p>\n");
    } else {
        body.push_str("<ul>\n");
        for &i in &regressed {
            let r = judged[i].regression.as_ref().expect("filtered");
            let since = short(&judged[i].series.entries[r.at].commit);
            let _ = writeln!(body, "<li>{}: since <code>{}</code> {}</li>", link(i), esc(&since), step_text(r));
        }
        body.push_str("</ul>\n");
    }
    body.push_str("<h2>Latest regressions and improvements</h2>\n<table><tr><th>date</th><th>commit</th><th>series</th><th>step</th></tr>\n");
    let mut steps: Vec<(usize, &Step)> = (0..judged.len())
        .flat_map(|i| judged[i].steps.iter().filter(|s| s.verdict != Verdict::Same).map(move |s| (i, s)))
        .collect();
    steps.sort_by_key(|(i, s)| std::cmp::Reverse(judged[*i].series.entries[s.at].commit_unix_s));
    if steps.is_empty() {
        body.push_str("<tr><td colspan=\"4\">no step in any series</td></tr>\n");
    }
    for (i, s) in steps.iter().take(30) {
        let e = &judged[*i].series.entries[s.at];
        let _ = writeln!(
            body,
            "<tr><td>{}</td><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
            esc(&e.commit_date),
            esc(&short(&e.commit)),
            link(*i),
            step_text(s)
        );
    }
    body.push_str("</table>\n");
    let mut by_device: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, j) in judged.iter().enumerate() {
        by_device.entry(&j.series.key.device).or_default().push(i);
    }
    for (device, idx) in by_device {
        let _ = write!(body, "<h2>{}</h2>\n<table><tr><th>series</th><th>commits</th><th>latest commit</th><th>latest {} (ms)</th><th>compare with previous</th></tr>\n", esc(device), esc(&judge.metric));
        for i in idx {
            let j = &judged[i];
            let n = j.series.entries.len();
            let latest = j.series.entries.last().map_or(String::new(), |e| short(&e.commit));
            let med = j.points.last().and_then(|p| p.as_ref()).map_or("–".into(), |p| format!("{:.3}", p.median));
            let cmp = match j.compare_slower.last() {
                _ if n < 2 => "–".to_string(),
                Some(v) if v.is_empty() => "passes".into(),
                Some(v) => format!("<span class=\"slower\">fails: {}</span>", esc(&v.join(", "))),
                None => "–".into(),
            };
            // The device is the table's heading: the link names dataset and scenario.
            let k = &j.series.key;
            let _ = writeln!(
                body,
                "<tr><td><a href=\"{}\">{} / {}</a></td><td>{n}</td><td><code>{}</code></td><td>{med}</td><td>{cmp}</td></tr>",
                esc(&names[i]),
                esc(&k.dataset),
                esc(&k.scenario),
                esc(&latest)
            );
        }
        body.push_str("</table>\n");
    }
    page("Loupe frame-timing history", &body)
}

fn write(dir: &Path, name: &str, text: &str) -> Result<(), SiteError> {
    let p = dir.join(name);
    json::write_atomic(&p, text.as_bytes()).map_err(|source| SiteError::Write { file: p.display().to_string(), source })
}

/// Renders every series of `store` into `out`; returns the pages written.
pub fn render(store_dir: &Path, out: &Path, judge_args: &JudgeArgs) -> Result<Vec<String>, SiteError> {
    let all = store::load(store_dir)?;
    let judged: Vec<Judged> = all.iter().map(|s| judge(s, judge_args, true)).collect();
    let names: Vec<String> = all.iter().map(page_name).collect();
    let pages: BTreeMap<(String, String, String), String> = all
        .iter()
        .zip(&names)
        .map(|(s, n)| ((s.key.device.clone(), s.key.dataset.clone(), s.key.scenario.clone()), n.clone()))
        .collect();
    for (j, name) in judged.iter().zip(&names) {
        write(out, name, &series_page(store_dir, j, judge_args, &pages)?)?;
    }
    write(out, "index.html", &index_page(&judged, &names, judge_args))?;
    let mut written = vec!["index.html".to_string()];
    written.extend(names);
    Ok(written)
}

pub fn run(a: &SiteArgs) -> Result<i32, SiteError> {
    let pages = render(&a.store, &a.output, &a.judge)?;
    println!("wrote {} pages to {} (open {})", pages.len(), a.output.display(), a.output.join("index.html").display());
    Ok(0)
}

#[cfg(test)]
#[path = "site_tests.rs"]
mod tests;
