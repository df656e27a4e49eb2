//! PNG plots with plotters: a benchmark history (one line per scenario,
//! median with its p5–p95 band, run after run) and a sweep's Pareto plot
//! (error against frame time, the non-dominated settings joined).
//!
//! Text is drawn with DejaVu Sans read at run time (Debian's
//! fonts-dejavu-core, installed by ci/setup; `LOUPE_FONT` names another
//! TrueType file), so no font is compiled in and no system font library is
//! linked. Images are drawn into memory and written by the engine's PNG
//! writer, atomically.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

/// Where the font is looked for after `LOUPE_FONT`.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error(
        "no font for the plot's text: tried {tried} (install fonts-dejavu-core, or set LOUPE_FONT to a .ttf file)"
    )]
    NoFont { tried: String },
    #[error("{file}: drawing the plot: {message}")]
    Draw { file: String, message: String },
    #[error("{file}: writing the plot: {source}")]
    Write {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: nothing to plot ({why})")]
    Empty { file: String, why: String },
}

static FONT: OnceLock<Result<(), String>> = OnceLock::new();

pub(crate) fn ensure_font() -> Result<(), PlotError> {
    let r = FONT.get_or_init(|| {
        let mut tried: Vec<String> = Vec::new();
        let candidates = std::env::var("LOUPE_FONT").ok().into_iter().chain(FONT_PATHS.iter().map(|s| s.to_string()));
        for path in candidates {
            match std::fs::read(&path) {
                Ok(bytes) => {
                    // plotters keeps fonts for the life of the process.
                    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                    if register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                        return Ok(());
                    }
                    tried.push(format!("{path} (not a TrueType font)"));
                }
                Err(_) => tried.push(path),
            }
        }
        Err(tried.join(", "))
    });
    r.clone().map_err(|tried| PlotError::NoFont { tried })
}

const SIZE: (u32, u32) = (1000, 640);

/// Draws into an RGB buffer with `draw`, then writes it as PNG.
pub(crate) fn render_png(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    ensure_font()?;
    let file = path.display().to_string();
    let mut buf = vec![255u8; SIZE.0 as usize * SIZE.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw(&root).map_err(|message| PlotError::Draw { file: file.clone(), message })?;
        root.present().map_err(|e| PlotError::Draw { file: file.clone(), message: e.to_string() })?;
    }
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|source| PlotError::Write { file: file.clone(), source })?;
        }
    }
    loupe_engine::render::write_png_rgb8(path, SIZE.0, SIZE.1, &buf).map_err(|source| PlotError::Write { file, source })
}

pub(crate) fn color(i: usize) -> RGBColor {
    let (r, g, b) = Palette99::pick(i).rgb();
    RGBColor(r, g, b)
}

/// The label of the run or commit at a whole x; none between them.
pub(crate) fn index_label(labels: &[String], x: f64) -> String {
    let i = x.round();
    if (x - i).abs() < 1e-6 && i >= 0.0 {
        labels.get(i as usize).cloned().unwrap_or_default()
    } else {
        String::new()
    }
}

/// A chart with a labelled whole x per run or commit (-0.5 to n - 0.5)
/// and `y` up, its mesh drawn.
pub(crate) type IndexChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

pub(crate) fn index_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    labels: &[String],
    y: std::ops::Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> Result<IndexChart<'a, DB>, String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let n = labels.len().max(1);
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(60)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), y)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(n.min(12))
        .x_label_formatter(&|x| index_label(labels, *x))
        .draw()
        .map_err(|x| e(&x))?;
    Ok(chart)
}

/// A line in the legend under `name`.
pub(crate) fn named_line<DB: DrawingBackend>(
    chart: &mut IndexChart<'_, DB>,
    name: &str,
    points: impl IntoIterator<Item = (f64, f64)>,
    c: RGBColor,
) -> Result<(), String> {
    chart
        .draw_series(LineSeries::new(points, c.stroke_width(2)))
        .map_err(|x| x.to_string())?
        .label(name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    Ok(())
}

/// The legend of the named lines, upper left.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut IndexChart<'a, DB>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|x| x.to_string())
}

/// (run index, median, p5, p95).
pub type HistoryPoint = (usize, f64, f64, f64);

/// One line of the history plot: a point per run it appears in.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<HistoryPoint>,
}

/// Runs along x (labelled by `run_labels`), milliseconds up.
pub fn history_png(
    path: &Path,
    title: &str,
    run_labels: &[String],
    series: &[Series],
    y_desc: &str,
) -> Result<(), PlotError> {
    let ymax = series.iter().flat_map(|s| s.points.iter().map(|p| p.3.max(p.1))).fold(0.0f64, f64::max);
    if series.iter().all(|s| s.points.is_empty()) || !(ymax.is_finite() && ymax > 0.0) {
        return Err(PlotError::Empty { file: path.display().to_string(), why: "no run has this metric".into() });
    }
    render_png(path, |root| {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = index_chart(root, title, run_labels, 0.0..ymax * 1.1, "run (oldest first)", y_desc)?;
        for (k, s) in series.iter().enumerate() {
            let c = color(k);
            let band: Vec<(f64, f64)> = s
                .points
                .iter()
                .map(|p| (p.0 as f64, p.3))
                .chain(s.points.iter().rev().map(|p| (p.0 as f64, p.2)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.15)))).map_err(|x| e(&x))?;
            named_line(&mut chart, &s.name, s.points.iter().map(|p| (p.0 as f64, p.1)), c)?;
            chart
                .draw_series(s.points.iter().map(|p| Circle::new((p.0 as f64, p.1), 4, c.filled())))
                .map_err(|x| e(&x))?;
        }
        legend(&mut chart)
    })
}

/// One setting of a sweep.
#[derive(Clone, Debug)]
pub struct ParetoPoint {
    /// The knob varied (colour and legend).
    pub knob: String,
    /// The value, written beside the point.
    pub label: String,
    pub time_ms: f64,
    pub error: f64,
    pub on_front: bool,
}

/// Error (log scale) against frame time; the Pareto front as a dashed line.
pub fn pareto_png(
    path: &Path,
    title: &str,
    points: &[ParetoPoint],
    x_desc: &str,
    y_desc: &str,
) -> Result<(), PlotError> {
    let pts: Vec<&ParetoPoint> = points.iter().filter(|p| p.time_ms.is_finite() && p.error.is_finite()).collect();
    if pts.is_empty() {
        return Err(PlotError::Empty {
            file: path.display().to_string(),
            why: "no setting has a time and an error".into(),
        });
    }
    // Log axes need positive values: an exact match sits on the floor.
    let floor = pts.iter().map(|p| p.error).filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min);
    let floor = if floor.is_finite() { floor * 0.5 } else { 1e-6 };
    let ey = |v: f64| v.max(floor);
    let (tmin, tmax) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.time_ms), b.max(p.time_ms)));
    let (emin, emax) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(ey(p.error)), b.max(ey(p.error))));
    let pad = ((tmax - tmin) * 0.08).max(tmax * 0.02).max(1e-3);
    let mut knobs: Vec<&str> = Vec::new();
    for p in &pts {
        if !knobs.contains(&p.knob.as_str()) {
            knobs.push(&p.knob);
        }
    }
    render_png(path, |root| {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d((tmin - pad).max(0.0)..tmax + pad, (emin / 1.5..emax * 1.5).log_scale())
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .y_labels(8)
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .draw()
            .map_err(|x| e(&x))?;
        let mut front: Vec<(f64, f64)> = pts.iter().filter(|p| p.on_front).map(|p| (p.time_ms, ey(p.error))).collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(DashedLineSeries::new(front, 8, 5, BLACK.stroke_width(1)))
            .map_err(|x| e(&x))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        for (k, knob) in knobs.iter().enumerate() {
            let c = color(k);
            let mine: Vec<&&ParetoPoint> = pts.iter().filter(|p| p.knob == *knob).collect();
            chart
                .draw_series(mine.iter().map(|p| {
                    let size = if p.on_front { 6 } else { 4 };
                    EmptyElement::at((p.time_ms, ey(p.error)))
                        + Circle::new((0, 0), size, c.filled())
                        + Text::new(p.label.clone(), (7, -14), ("sans-serif", 13).into_font().color(&c))
                }))
                .map_err(|x| e(&x))?
                .label(*knob)
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|x| e(&x))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn font_present() -> bool {
        std::env::var("LOUPE_FONT").is_ok() || FONT_PATHS.iter().any(|p| Path::new(p).is_file())
    }

    fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
        let d = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut r = d.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        (info.width, info.height, buf)
    }

    #[test]
    fn plots_are_pngs_with_ink() {
        assert!(font_present(), "install fonts-dejavu-core (ci/setup does) or set LOUPE_FONT");
        let dir = std::env::temp_dir().join(format!("loupe-plot-test-{}", std::process::id()));
        let p = dir.join("pareto.png");
        let pts = vec![
            ParetoPoint { knob: "step".into(), label: "0.25".into(), time_ms: 8.0, error: 0.001, on_front: true },
            ParetoPoint { knob: "step".into(), label: "1".into(), time_ms: 2.0, error: 0.01, on_front: true },
            ParetoPoint { knob: "ert".into(), label: "1.0".into(), time_ms: 9.0, error: 0.0, on_front: false },
        ];
        pareto_png(&p, "sweep", &pts, "ms", "RMSE").unwrap();
        let (w, h, px) = decode(&p);
        assert_eq!((w, h), SIZE);
        let dark = px.chunks(3).filter(|c| c.iter().all(|&v| v < 80)).count();
        assert!(dark > 500, "axes and text should be drawn: {dark} dark pixels");
        let h = dir.join("history.png");
        let s =
            vec![Series { name: "phantom/plain".into(), points: vec![(0, 10.0, 9.0, 11.0), (1, 12.0, 11.0, 13.0)] }];
        history_png(&h, "history", &["abc".into(), "def".into()], &s, "ms").unwrap();
        assert_eq!(decode(&h).0, SIZE.0);
        let e = history_png(&dir.join("empty.png"), "t", &[], &[], "ms").unwrap_err();
        assert!(matches!(e, PlotError::Empty { .. }), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
