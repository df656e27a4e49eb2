//! `loupe sweep`: the speed-vs-accuracy trade made visible. Each setting of
//! the quality knobs (sample step, proxy vertex count, early-ray-termination
//! threshold, image size, jitter) is rendered on the GPU, timed, and its
//! last frame compared with the f64 CPU reference rendered with a fine step
//! and no early termination: RMSE, PSNR, max error, and SSIM on luminance.
//! The brush's inside test (depth image or analytic) is the editing knob:
//! its settings run erase strokes and are judged against the same strokes
//! applied exactly (see [`brush_knob`]), by brush time.
//! Output: a table, sweep.csv, sweep.json (schema `loupe-sweep/1`),
//! pareto.png (error against frame time, the non-dominated settings
//! joined) and, with brush settings, brush.png (position error against
//! brush time). The settings are made in [`mod@settings`], the file's schema
//! is [`schema`], its table and CSV are written by `super::report`.

pub mod brush_knob;
pub mod schema;
pub mod settings;

use std::collections::hash_map::Entry;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use indicatif::ProgressBar;
use loupe_engine::gpu::{Context, ContextOptions};
use loupe_engine::mesh::Mesh;
use loupe_engine::reference::{self, RefImage};
use loupe_engine::render::{proxy_mesh, InsideTest, Renderer};
use loupe_engine::scene::{Proxy, Quality, Scene, STEP_LIMITS};

use brush_knob::{parse_inside_test, test_name, BrushInfo};
pub use schema::{ReferenceInfo, SettingResult, SweepFile, SCHEMA};
pub use settings::{on_off, parse_on_off, settings, Knobs, Setting};

use super::datasets;
use super::image_metrics::{image_error, ErrorInfo};
use super::json::{self, SceneInfo};
use super::measure::{self, Budget, Series};
use super::plot::{self, ParetoPoint};
use super::report;
use super::scene_info::{proxy_kind, vertex_target};
use super::stats::{pareto_front, Summary};
use super::{parse_dims, parse_size};

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Dataset: phantom or head-ct.
    #[arg(long, default_value = "phantom")]
    pub dataset: String,
    /// Phantom voxels per axis, XxYxZ, keeping its physical size.
    #[arg(long, value_name = "XxYxZ", value_parser = parse_dims, default_value = "128x128x128")]
    pub phantom_dims: [u32; 3],
    /// Image size of every setting that does not sweep it.
    #[arg(long, value_name = "WxH", value_parser = parse_size, default_value = "128x128")]
    pub size: (u32, u32),
    /// Sample steps (voxels) to try, comma-separated [default when no knob is given: 0.25,0.5,1,2,4].
    #[arg(long, value_delimiter = ',')]
    pub steps: Vec<f64>,
    /// Proxy hull vertex budgets to try; "box" for the bounding box.
    #[arg(long, value_delimiter = ',')]
    pub vertices: Vec<String>,
    /// Early-ray-termination thresholds to try (1 turns it off).
    #[arg(long, value_delimiter = ',')]
    pub ert: Vec<f64>,
    /// Image sizes to try, WxH.
    #[arg(long, value_delimiter = ',', value_parser = parse_size)]
    pub sizes: Vec<(u32, u32)>,
    /// Jitter settings to try: on, off.
    #[arg(long, value_delimiter = ',', value_parser = parse_on_off)]
    pub jitter: Vec<bool>,
    /// Brush inside tests to try (erase strokes on a selection): depth, analytic. Not crossed by --grid.
    #[arg(long, value_delimiter = ',', value_parser = parse_inside_test)]
    pub brush: Vec<InsideTest>,
    /// Every combination of the knobs instead of one knob at a time.
    #[arg(long)]
    pub grid: bool,
    /// Timed frames per setting.
    #[arg(long, default_value_t = 5)]
    pub frames: u32,
    /// Untimed frames per setting first.
    #[arg(long, default_value_t = 1)]
    pub warmup: u32,
    /// The reference's step in voxels [default: the smaller of 0.05 and a quarter of the finest step swept].
    #[arg(long)]
    pub reference_step: Option<f64>,
    /// Output folder for sweep.csv, sweep.json and pareto.png.
    #[arg(short, long, default_value = "out/sweep")]
    pub out: PathBuf,
}

/// The time a setting is judged by: the GPU frame if timestamps exist;
/// for brush settings, the brush pass.
fn time_of(r: &SettingResult) -> f64 {
    let metric = if r.brush.is_some() { "edit" } else { json::GPU_FRAME };
    r.times.get(metric).or_else(|| r.times.get(json::CPU_FRAME)).map_or(f64::NAN, |s| s.median)
}

/// The error a setting is judged by: RMSE against the reference image; for
/// brush settings, the moved vertices' distance from their exact places.
fn error_of(r: &SettingResult) -> f64 {
    r.brush.as_ref().map_or(r.error.rmse, |b| b.position_rmse_mm)
}

struct Measured {
    times: BTreeMap<String, Summary>,
    error: ErrorInfo,
    proxy_vertices: usize,
    brush: Option<BrushInfo>,
}

/// Renders `warmup + frames` frames of the plain renderer over `mesh`
/// and compares the last with the reference.
fn measure(
    ctx: &Context,
    scene: &Scene,
    mesh: &Mesh,
    reference: &RefImage,
    frames: u32,
    warmup: u32,
    bar: &ProgressBar,
) -> Result<Measured> {
    let mut renderer =
        Renderer::new(ctx, &scene.volume, &scene.tf, &mesh.positions, &mesh.indices, scene.width, scene.height)?;
    let mut kept = (Series::default(), None);
    let run = measure::run_rounds(
        std::slice::from_mut(&mut kept),
        Budget::frames(frames, warmup),
        Instant::now(),
        bar,
        |_, _| renderer.render(ctx, &scene.camera, &scene.quality),
        |(series, last), _, f| {
            series.push(&f.times, f.cpu_ms);
            *last = Some(f);
        },
    );
    renderer.destroy(ctx);
    run.map_err(|(_, e)| e)?;
    let (series, last) = kept;
    let frame = last.context("no frame rendered")?;
    Ok(Measured {
        times: series.summaries(),
        error: image_error(&frame, &reference.pixels)?,
        proxy_vertices: mesh.vertex_count(),
        brush: None,
    })
}

/// `loupe sweep`.
pub fn sweep(a: &SweepArgs) -> Result<()> {
    let knobs = Knobs::from_args(a)?;
    if a.frames == 0 {
        bail!("--frames: expected at least 1");
    }
    let d = datasets::find_dataset(&a.dataset)?;
    let opts =
        datasets::DatasetOptions { phantom_dims: Some(a.phantom_dims), size: Some(a.size), ..Default::default() };
    let scene = datasets::load_dataset(d, &opts)?;
    let base = Setting {
        knob: "base".into(),
        value: String::new(),
        step_voxels: scene.quality.step_voxels,
        proxy: scene.proxy,
        ert_threshold: scene.quality.ert_threshold,
        jitter: scene.quality.jitter,
        size: (scene.width, scene.height),
        brush: None,
    };
    let list = settings(&base, &knobs, a.grid);
    let finest = list.iter().map(|s| s.step_voxels).fold(f64::INFINITY, f64::min);
    let ref_step = match a.reference_step {
        Some(s) if s.is_finite() && (STEP_LIMITS.0..=STEP_LIMITS.1).contains(&s) => s,
        Some(s) => bail!("--reference-step: expected voxels in {}..={}, found {s}", STEP_LIMITS.0, STEP_LIMITS.1),
        None => (finest / 4.0).min(0.05).max(STEP_LIMITS.0),
    };
    let ctx = Context::new(&ContextOptions::from_env()).context("creating the Vulkan device")?;
    let result = run_settings(&ctx, &scene, &list, ref_step, a);
    let messages = ctx.messages();
    let device = super::device_info(&ctx);
    drop(ctx);
    for m in &messages {
        eprintln!("validation: {m}");
    }
    let (results, base_vertices, truncated) = result?;
    let base_scene = SceneInfo::of(&scene, base_vertices.0, base_vertices.1);
    let file = SweepFile {
        schema: SCHEMA.into(),
        created_unix_s: super::now_unix_s(),
        loupe_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: super::git_commit(),
        device,
        host: super::host_info(),
        dataset: d.name.into(),
        scene: base_scene,
        reference: ReferenceInfo {
            step_voxels: ref_step,
            ert_threshold: 1.0,
            grid_offset: 0.0,
            truncated_rays: truncated,
        },
        frames: a.frames,
        warmup: a.warmup,
        mode: if a.grid { "grid".into() } else { "one-at-a-time".into() },
        settings: results,
    };
    report::print_sweep_table(&file);
    let csv_path = a.out.join("sweep.csv");
    json::write_atomic(&csv_path, report::sweep_csv(&file).as_bytes())
        .with_context(|| format!("writing {}", csv_path.display()))?;
    let json_path = a.out.join("sweep.json");
    json::write_atomic(&json_path, &serde_json::to_vec_pretty(&file)?)
        .with_context(|| format!("writing {}", json_path.display()))?;
    println!("wrote {} and {}", csv_path.display(), json_path.display());
    write_plots(&file, &base, &a.out);
    let nonfinite: u64 = file.settings.iter().map(|r| r.error.nonfinite).sum();
    if nonfinite > 0 {
        bail!("{nonfinite} pixels with NaN or Inf (the engine must never emit them)");
    }
    Ok(())
}

/// pareto.png (rendering settings: RMSE against frame time) and, with
/// brush settings, brush.png (position error against brush time), in `out`.
fn write_plots(file: &SweepFile, base: &Setting, out: &Path) {
    // The base setting recurs under every knob it belongs to; plot it once.
    let is_base = |r: &SettingResult| {
        let proxy = match base.proxy {
            Proxy::Hull { vertices } => r.proxy == "hull" && r.vertex_target == Some(vertices),
            Proxy::Box => r.proxy == "box",
        };
        proxy
            && r.brush.is_none()
            && r.step_voxels == base.step_voxels
            && r.ert_threshold == base.ert_threshold
            && r.jitter == base.jitter
            && (r.width, r.height) == base.size
    };
    let mut points: Vec<ParetoPoint> = Vec::new();
    for r in file.settings.iter().filter(|r| r.brush.is_none()) {
        let (knob, label) =
            if is_base(r) { ("base".to_string(), "base".to_string()) } else { (r.knob.clone(), r.value.clone()) };
        if knob == "base" && points.iter().any(|p| p.knob == "base") {
            continue;
        }
        points.push(ParetoPoint { knob, label, time_ms: time_of(r), error: r.error.rmse, on_front: r.pareto });
    }
    let v = file.scene.volume.dims;
    let mut plots = Vec::new();
    if !points.is_empty() {
        let title = format!(
            "{} {}×{}×{}, RMSE vs f64 reference (step {}) — {}",
            file.dataset, v[0], v[1], v[2], file.reference.step_voxels, file.device.name
        );
        let axes = ("GPU frame time, median (ms)", "RMSE against the reference");
        plots.push((out.join("pareto.png"), title, points, axes));
    }
    let brush_points: Vec<ParetoPoint> = file
        .settings
        .iter()
        .filter(|r| r.brush.is_some())
        .map(|r| ParetoPoint {
            knob: "brush".into(),
            label: r.value.clone(),
            time_ms: time_of(r),
            error: error_of(r),
            on_front: r.pareto,
        })
        .collect();
    if !brush_points.is_empty() {
        let title = format!(
            "{} {}×{}×{}, erase strokes vs the exact brush — {}",
            file.dataset, v[0], v[1], v[2], file.device.name
        );
        let axes = ("brush pass GPU time, median (ms)", "moved vertices' position error, RMS (mm)");
        plots.push((out.join("brush.png"), title, brush_points, axes));
    }
    for (png, title, points, (x_desc, y_desc)) in plots {
        match plot::pareto_png(&png, &title, &points, x_desc, y_desc) {
            Ok(()) => println!("wrote {}", png.display()),
            // The numbers are written; a missing font should not lose them.
            Err(e) => eprintln!("loupe sweep: no plot: {e}"),
        }
    }
}

type Run = (Vec<SettingResult>, (usize, usize), u64);

fn run_settings(ctx: &Context, scene: &Scene, list: &[Setting], ref_step: f64, a: &SweepArgs) -> Result<Run> {
    let bar = ProgressBar::new(list.len() as u64 * (a.warmup + a.frames) as u64);
    bar.set_style(super::bar_style());
    let mut meshes: HashMap<String, Mesh> = HashMap::new();
    let mut references: HashMap<(u32, u32), RefImage> = HashMap::new();
    let mut measured: HashMap<String, Measured> = HashMap::new();
    let mut out = Vec::new();
    let mut truncated = 0;
    let mut mesh_for = |s: &Scene| -> (usize, usize, Mesh) {
        let key = format!("{:?}", s.proxy);
        let m = meshes.entry(key).or_insert_with(|| proxy_mesh(s, &|_, _| {})).clone();
        (m.vertex_count(), m.triangle_count(), m)
    };
    let base_mesh = mesh_for(scene);
    for s in list {
        let mut sc = scene.clone();
        sc.quality =
            Quality { step_voxels: s.step_voxels, ert_threshold: s.ert_threshold, jitter: s.jitter, ..scene.quality };
        sc.proxy = s.proxy;
        (sc.width, sc.height) = s.size;
        bar.set_message(format!("{}={}", s.knob, s.value));
        if let Some(test) = s.brush {
            let m = brush_knob::measure(ctx, &sc, test, a.frames, a.warmup, &bar)
                .with_context(|| format!("brush setting {}", test_name(test)))?;
            let vertices = base_mesh.0;
            measured.insert(
                s.key(),
                Measured { times: m.times, error: m.error, proxy_vertices: vertices, brush: Some(m.info) },
            );
        } else if let Entry::Vacant(slot) = references.entry(s.size) {
            bar.set_message(format!("reference {}x{}", s.size.0, s.size.1));
            let rq = Quality { step_voxels: ref_step, ert_threshold: 1.0, jitter: false, ..scene.quality };
            let t = Instant::now();
            let r = reference::render(&sc.volume, &sc.tf, &sc.camera, &rq, s.size.0, s.size.1, 0.0);
            truncated += r.truncated_rays;
            bar.println(format!(
                "reference {}x{} at step {ref_step}: {:.1} s",
                s.size.0,
                s.size.1,
                t.elapsed().as_secs_f64()
            ));
            slot.insert(r);
        }
        let key = s.key();
        if s.brush.is_some() {
            // Measured above, once per setting.
        } else if !measured.contains_key(&key) {
            let (_, _, mesh) = mesh_for(&sc);
            let m = measure(ctx, &sc, &mesh, &references[&s.size], a.frames, a.warmup, &bar)?;
            measured.insert(key.clone(), m);
        } else {
            bar.inc((a.warmup + a.frames) as u64);
        }
        let m = &measured[&key];
        out.push(SettingResult {
            knob: s.knob.clone(),
            value: s.value.clone(),
            step_voxels: s.step_voxels,
            proxy: proxy_kind(s.proxy).into(),
            vertex_target: vertex_target(s.proxy),
            proxy_vertices: m.proxy_vertices,
            ert_threshold: s.ert_threshold,
            jitter: s.jitter,
            width: s.size.0,
            height: s.size.1,
            times: m.times.clone(),
            error: m.error.clone(),
            pareto: false,
            brush: m.brush.clone(),
        });
    }
    bar.finish_and_clear();
    // Each kind has its own front: their times and errors measure different things.
    for brush in [false, true] {
        let idx: Vec<usize> = (0..out.len()).filter(|&i| out[i].brush.is_some() == brush).collect();
        let pts: Vec<(f64, f64)> = idx.iter().map(|&i| (time_of(&out[i]), error_of(&out[i]))).collect();
        for (&i, on) in idx.iter().zip(pareto_front(&pts)) {
            out[i].pareto = on;
        }
    }
    Ok((out, (base_mesh.0, base_mesh.1), truncated))
}
