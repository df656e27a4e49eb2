//! The history site's plots, drawn by plotters into SVG text that the pages
//! inline: one or more lines over commits, each point with its 95 %
//! interval as an error bar, the segments' levels between steps, steps as
//! dashed verticals (red slower, green faster) and the commits where
//! `loupe compare` against the previous commit would have failed as red
//! crosses. Text uses the font of [`crate::bench::plot`].

use plotters::prelude::*;

use crate::bench::compare::Verdict;
use crate::bench::plot::{color, ensure_font, index_chart, legend, named_line, PlotError};

const SIZE: (u32, u32) = (900, 400);

/// (commit index, value, interval low, interval high).
pub type CommitPoint = (usize, f64, f64, f64);

#[derive(Clone, Debug)]
pub struct Line {
    pub name: String,
    pub points: Vec<CommitPoint>,
}

/// What is drawn over the lines.
#[derive(Clone, Debug, Default)]
pub struct Marks {
    /// (first commit, last commit + 1, level) of each segment between steps.
    pub levels: Vec<(usize, usize, f64)>,
    /// (first commit at the new level, verdict).
    pub steps: Vec<(usize, Verdict)>,
    /// Commits where `compare` with the previous commit fails, and the value to mark.
    pub failed: Vec<(usize, f64)>,
    /// A horizontal reference (1 for ratios).
    pub reference: Option<f64>,
}

const RED: RGBColor = RGBColor(200, 30, 30);
const GREEN: RGBColor = RGBColor(20, 140, 40);

/// The plot as an `<svg>` element.
pub fn commits_svg(
    title: &str,
    labels: &[String],
    lines: &[Line],
    marks: &Marks,
    y_desc: &str,
) -> Result<String, PlotError> {
    ensure_font()?;
    let values = lines.iter().flat_map(|l| l.points.iter().flat_map(|p| [p.1, p.2, p.3]));
    let values: Vec<f64> = values.chain(marks.reference).filter(|v| v.is_finite()).collect();
    if values.is_empty() {
        return Err(PlotError::Empty { file: title.into(), why: "no commit has this metric".into() });
    }
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let pad = ((hi - lo) * 0.1).max(hi.abs() * 0.02).max(1e-6);
    let n = labels.len().max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let e = |e: &dyn std::fmt::Display| PlotError::Draw { file: title.into(), message: e.to_string() };
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let y = (lo - pad).max(0.0)..hi + pad;
        let mut chart = index_chart(&root, title, labels, y, "commit (oldest first)", y_desc)
            .map_err(|m| PlotError::Draw { file: title.into(), message: m })?;
        if let Some(r) = marks.reference {
            let line = vec![(-0.5, r), (n as f64 - 0.5, r)];
            chart.draw_series(LineSeries::new(line, BLACK.mix(0.4))).map_err(|x| e(&x))?;
        }
        for &(a, b, level) in &marks.levels {
            let seg = vec![(a as f64 - 0.4, level), (b as f64 - 0.6, level)];
            chart.draw_series(LineSeries::new(seg, BLACK.mix(0.5).stroke_width(3))).map_err(|x| e(&x))?;
        }
        for (k, l) in lines.iter().enumerate() {
            let c = color(k);
            chart
                .draw_series(l.points.iter().map(|p| ErrorBar::new_vertical(p.0 as f64, p.2, p.1, p.3, c.filled(), 6)))
                .map_err(|x| e(&x))?;
            named_line(&mut chart, &l.name, l.points.iter().map(|p| (p.0 as f64, p.1)), c).map_err(|m| e(&m))?;
        }
        for &(at, v) in &marks.steps {
            let c = if v == Verdict::Slower { RED } else { GREEN };
            let x = at as f64 - 0.5;
            let y = (lo - pad).max(0.0)..hi + pad;
            chart
                .draw_series(DashedLineSeries::new(vec![(x, y.start), (x, y.end)], 6, 4, c.stroke_width(2)))
                .map_err(|x| e(&x))?;
        }
        chart
            .draw_series(marks.failed.iter().map(|&(i, v)| Cross::new((i as f64, v), 7, RED.stroke_width(3))))
            .map_err(|x| e(&x))?;
        if lines.len() > 1 || lines.first().is_some_and(|l| !l.name.is_empty()) {
            legend(&mut chart).map_err(|m| e(&m))?;
        }
        root.present().map_err(|x| e(&x))?;
    }
    Ok(svg)
}
