//! `loupe sweep`: the speed-vs-accuracy trade made visible. Each setting of
//! the quality knobs (sample step, proxy vertex count, early-ray-termination
//! threshold, image size, jitter) is rendered on the GPU and timed together
//! with the dataset's own setting, the base, round by round in the
//! alternating order `loupe bench` uses ([`members`]), each setting's time
//! reported as a ratio to the base's with a bootstrap interval; its last
//! frame is compared with the f64 CPU reference rendered with a fine step
//! and no early termination: RMSE, PSNR, max error, and SSIM on luminance.
//! The shading's gradient (central or forward differences, and the image
//! weight below which a sample takes none) is varied alone, judged against
//! the exact central-difference reference.
//! The brush's inside test (depth image or analytic) is the editing knob:
//! its settings run erase strokes and are judged against the same strokes
//! applied exactly (see [`brush_knob`]), by brush time.
//! Output: a table, sweep.csv, sweep.json (schema `loupe-sweep/2`),
//! pareto.png (error against frame time, the non-dominated settings
//! joined) and, with brush settings, brush.png (position error against
//! brush time). The settings are made in [`mod@settings`], the file's schema
//! is [`schema`], its table and CSV are written by `super::report`.

pub mod brush_knob;
pub mod members;
pub mod schema;
pub mod settings;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use indicatif::ProgressBar;
use loupe_engine::gpu::{Context, ContextOptions};
use loupe_engine::mesh::Mesh;
use loupe_engine::reference::{self, RefImage};
use loupe_engine::render::{proxy_mesh, InsideTest};
use loupe_engine::scene::{Proxy, Quality, Scene, STEP_LIMITS};

use brush_knob::parse_inside_test;
use members::{Measured, Member};
pub use schema::{ReferenceInfo, SettingResult, SweepFile, ORDER, SCHEMA};
pub use settings::{on_off, parse_gradient, parse_on_off, settings, Knobs, Setting};

use super::datasets;
use super::json::{self, SceneInfo};
use super::plot::{self, ParetoPoint};
use super::report;
use super::scene_info::{proxy_kind, vertex_target};
use super::stats::pareto_front;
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
    /// Shading gradients to try: central, forward or volume (the gradient volume), each optionally @FLOOR (no gradient below that image
    /// weight), e.g. central,central@0.002,forward. Not crossed by --grid.
    #[arg(long, value_delimiter = ',', value_parser = parse_gradient)]
    pub gradient: Vec<(loupe_engine::scene::Gradient, f64)>,
    /// Empty-space skipping settings to try: on, off (the image is the same; only the time differs). Not
    /// crossed by --grid.
    #[arg(long, value_delimiter = ',', value_parser = parse_on_off)]
    pub skip: Vec<bool>,
    /// Shading settings to try: on, off (off is the scene unshaded: shaded/plain is the ratio of the
    /// base to it). Not crossed by --grid.
    #[arg(long, value_delimiter = ',', value_parser = parse_on_off)]
    pub shading: Vec<bool>,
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
        gradient: (scene.quality.gradient, scene.quality.shade_floor),
        skip: scene.quality.skip,
        shading: scene.quality.shading.is_some(),
    };
    let list = settings(&base, &knobs, a.grid);
    let finest = list.iter().map(|s| s.step_voxels).fold(f64::INFINITY, f64::min);
    let ref_step = match a.reference_step {
        Some(s) if s.is_finite() && (STEP_LIMITS.0..=STEP_LIMITS.1).contains(&s) => s,
        Some(s) => bail!("--reference-step: expected voxels in {}..={}, found {s}", STEP_LIMITS.0, STEP_LIMITS.1),
        None => (finest / 4.0).min(0.05).max(STEP_LIMITS.0),
    };
    let ctx = Context::new(&ContextOptions::from_env()).context("creating the Vulkan device")?;
    let result = run_settings(&ctx, &scene, &base, &list, ref_step, a);
    let messages = ctx.messages();
    let device = super::device_info(&ctx);
    drop(ctx);
    for m in &messages {
        eprintln!("validation: {m}");
    }
    let run = result?;
    let base_scene = SceneInfo::of(&scene, run.base_mesh.0, run.base_mesh.1);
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
            truncated_rays: run.truncated,
        },
        frames: a.frames,
        warmup: a.warmup,
        rounds: run.rounds,
        order: ORDER.into(),
        mode: if a.grid { "grid".into() } else { "one-at-a-time".into() },
        base: run.base,
        settings: run.settings,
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
            && r.knob != "gradient"
            && r.knob != "skip"
            && r.knob != "shading"
            && r.step_voxels == base.step_voxels
            && r.ert_threshold == base.ert_threshold
            && r.jitter == base.jitter
            && (r.width, r.height) == base.size
    };
    let mut points: Vec<ParetoPoint> = Vec::new();
    // The base is timed on its own; a setting equal to it plots as "base"
    // once. Brush settings alone make no rendering plot.
    let rendering = file.settings.iter().any(|r| r.brush.is_none());
    let with_base = rendering.then_some(&file.base);
    for r in with_base.into_iter().chain(&file.settings).filter(|r| r.brush.is_none()) {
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

/// The settings' results, the base's, the base proxy's vertex and triangle
/// counts, the reference's truncated rays, and the timed rounds.
struct Run {
    settings: Vec<SettingResult>,
    base: SettingResult,
    base_mesh: (usize, usize),
    truncated: u64,
    rounds: usize,
}

/// The scene of setting `s`: `scene` with its knob values.
fn scene_of(scene: &Scene, s: &Setting) -> Scene {
    let mut sc = scene.clone();
    sc.quality = Quality {
        step_voxels: s.step_voxels,
        ert_threshold: s.ert_threshold,
        jitter: s.jitter,
        gradient: s.gradient.0,
        shade_floor: s.gradient.1,
        skip: s.skip,
        shading: if s.shading { scene.quality.shading.or(Some(Default::default())) } else { None },
        ..scene.quality
    };
    sc.proxy = s.proxy;
    (sc.width, sc.height) = s.size;
    sc
}

/// Renders the reference of every size the rendering settings use, then
/// times the base and every setting together, round by round
/// ([`members::run_members`]), and computes each one's ratio to the base.
fn run_settings(
    ctx: &Context,
    scene: &Scene,
    base: &Setting,
    list: &[Setting],
    ref_step: f64,
    a: &SweepArgs,
) -> Result<Run> {
    let mut meshes: HashMap<String, Mesh> = HashMap::new();
    let mut mesh_for = |s: &Scene| -> Mesh {
        let key = format!("{:?}", s.proxy);
        meshes.entry(key).or_insert_with(|| proxy_mesh(s, &|_, _| {})).clone()
    };
    let base_mesh = mesh_for(scene);
    let all = members::lineup(base, list);
    let mut references: BTreeMap<(u32, u32), RefImage> = BTreeMap::new();
    let mut truncated = 0;
    for (_, s) in all.iter().filter(|(_, s)| s.brush.is_none()) {
        if references.contains_key(&s.size) {
            continue;
        }
        let sc = scene_of(scene, s);
        // Exact shading: each gradient setting's error is its own cost.
        let rq = Quality {
            step_voxels: ref_step,
            ert_threshold: 1.0,
            jitter: false,
            gradient: loupe_engine::scene::Gradient::Central,
            shade_floor: 0.0,
            ..scene.quality
        };
        let t = Instant::now();
        let r = reference::render(&sc.volume, &sc.tf, &sc.camera, &rq, s.size.0, s.size.1, 0.0);
        truncated += r.truncated_rays;
        eprintln!("reference {}x{} at step {ref_step}: {:.1} s", s.size.0, s.size.1, t.elapsed().as_secs_f64());
        references.insert(s.size, r);
    }
    let mut members = Vec::new();
    for (label, s) in all {
        let sc = scene_of(scene, s);
        let built = match s.brush {
            Some(test) => Member::brush(ctx, label, &sc, test, a.warmup + a.frames, base_mesh.vertex_count()),
            None => Member::render(ctx, label, sc.clone(), &mesh_for(&sc)),
        };
        match built {
            Ok(m) => members.push(m),
            Err(e) => {
                for m in members {
                    m.destroy(ctx);
                }
                return Err(e);
            }
        }
    }
    let bar = ProgressBar::new(members.len() as u64 * (a.warmup + a.frames) as u64);
    bar.set_style(super::bar_style());
    bar.set_message(format!("{} settings and the base, interleaved", list.len()));
    let run = members::run_members(ctx, members, a.frames, a.warmup, &references, &bar);
    bar.finish_and_clear();
    let (measured, rounds) = run?;
    let result = |s: &Setting, m: &Measured, ratio| SettingResult {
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
        ratio,
        error: m.error.clone(),
        pareto: false,
        brush: m.brush.clone(),
    };
    let base_series = &measured[0].series;
    let mut out: Vec<SettingResult> = list
        .iter()
        .zip(&measured[1..])
        .enumerate()
        .map(|(i, (s, m))| {
            let name = format!("{i}:{}={}", s.knob, s.value);
            result(s, m, members::ratios_to_base(&m.series, base_series, &name))
        })
        .collect();
    // Each kind has its own front: their times and errors measure different things.
    for brush in [false, true] {
        let idx: Vec<usize> = (0..out.len()).filter(|&i| out[i].brush.is_some() == brush).collect();
        let pts: Vec<(f64, f64)> = idx.iter().map(|&i| (time_of(&out[i]), error_of(&out[i]))).collect();
        for (&i, on) in idx.iter().zip(pareto_front(&pts)) {
            out[i].pareto = on;
        }
    }
    Ok(Run {
        base: result(base, &measured[0], BTreeMap::new()),
        settings: out,
        base_mesh: (base_mesh.vertex_count(), base_mesh.triangle_count()),
        truncated,
        rounds,
    })
}
