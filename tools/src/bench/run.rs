//! `loupe bench`: the scenarios asked for, grouped with their bases, built
//! on each dataset (or on each `--scene` file, with the scenarios derived
//! from it, [`super::scenarios::for_scene`]) and run interleaved by the measuring loop
//! ([`super::measure::run_rounds`]); every timed frame is kept, summarised,
//! and each variant's ratio to its base computed round by round. Writes the
//! result (schema `loupe-bench/1`) and, if asked, a Chrome trace.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use indicatif::ProgressBar;
use loupe_engine::gpu::{Context, ContextOptions};

use super::json::{self, BenchFile, FrameRecord, Group, ScenarioResult, SceneFile, SceneInfo, Settings, Skipped};
use super::measure::{self, Budget, DEFAULT_FRAMES};
use super::scenarios::{self, GroupPlan, Scenario};
use super::workloads::Workload;
use super::{
    bar_style, dataset_options, datasets, device_info, git_commit, host_info, now_unix_s, parse_dims, parse_size,
};
use super::{report, trace};

#[derive(clap::Args, Debug)]
#[command(after_help = scenarios::help_text())]
pub struct BenchArgs {
    /// Scenario to run (repeatable). A variant runs interleaved with its base.
    #[arg(long = "scenario", value_name = "NAME")]
    pub scenarios: Vec<String>,
    /// A named set of scenarios: `dissertation` (on phantom and head-ct unless --dataset is given).
    #[arg(long, value_name = "NAME")]
    pub builtin: Option<String>,
    /// A scene file to benchmark (repeatable): every scenario it derives
    /// (listed under "Scene files" below) runs on it, or those --scenario
    /// names. Without --dataset or --builtin, only the scene files run.
    #[arg(long = "scene", value_name = "FILE.toml")]
    pub scene_files: Vec<PathBuf>,
    /// Dataset to run on (repeatable): phantom, head-ct [default: phantom; with --builtin, both].
    #[arg(long = "dataset", value_name = "NAME")]
    pub datasets: Vec<String>,
    /// Image size, WxH [default: the dataset's, 512x512].
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Timed frames per scenario [default: 30, or as many as --time allows].
    #[arg(long)]
    pub frames: Option<u32>,
    /// Untimed frames per scenario first (pipelines, caches).
    #[arg(long, default_value_t = 3)]
    pub warmup: u32,
    /// Time budget in seconds for the timed frames (stops after the round that crosses it).
    #[arg(long, value_name = "SECONDS")]
    pub time: Option<f64>,
    /// Phantom voxels per axis, XxYxZ, keeping its physical size [default: 512x512x345] (the built-in phantom's; a --scene file keeps its own).
    #[arg(long, value_name = "XxYxZ", value_parser = parse_dims)]
    pub phantom_dims: Option<[u32; 3]>,
    /// Sample step in voxels (overrides the dataset's scene).
    #[arg(long)]
    pub step: Option<f64>,
    /// Proxy hull vertex budget (overrides the dataset's scene).
    #[arg(long)]
    pub hull_vertices: Option<u32>,
    /// Turn the per-pixel jitter of the first sample off.
    #[arg(long)]
    pub no_jitter: bool,
    /// Turn empty-space skipping off (the scene's `quality.skip`).
    #[arg(long)]
    pub no_skip: bool,
    /// Write the result (schema loupe-bench/1) to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write a Chrome trace-event file (Perfetto, chrome://tracing).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
}

/// A scenario built and running: its description and its frames so far.
struct Running {
    scenario: &'static Scenario,
    workload: Box<dyn Workload>,
    scene: SceneInfo,
    params: BTreeMap<String, serde_json::Value>,
    setup_ms: f64,
    passes: Vec<String>,
    frames: Vec<FrameRecord>,
}

fn destroy_all(ctx: &Context, running: Vec<Running>) {
    for r in running {
        r.workload.destroy(ctx);
    }
}

/// Builds a group's members and runs them interleaved: each round renders
/// every member once, in the alternating order of `measure::round_order`
/// (listed, reversed, listed, …); rounds before `warmup` are not recorded.
fn run_group(
    ctx: &Context,
    dataset: &str,
    scene_file: Option<&SceneFile>,
    base_scene: &loupe_engine::scene::Scene,
    plan: &GroupPlan,
    budget: Budget,
    run_start: Instant,
) -> Result<Group> {
    let mut running: Vec<Running> = Vec::new();
    for &sc in &plan.members {
        let bar = ProgressBar::new(1);
        bar.set_style(bar_style());
        bar.set_message(format!("{dataset} {} setup", sc.name));
        let t = Instant::now();
        let built = sc.build(ctx, base_scene.clone(), &|done, total| {
            bar.set_length(total.max(1));
            bar.set_position(done);
        });
        bar.finish_and_clear();
        match built {
            Ok(b) => {
                let scene = SceneInfo::of(&b.scene, b.proxy_size.0, b.proxy_size.1);
                running.push(Running {
                    scenario: sc,
                    workload: b.workload,
                    scene,
                    params: b.params,
                    setup_ms: t.elapsed().as_secs_f64() * 1e3,
                    passes: Vec::new(),
                    frames: Vec::new(),
                });
            }
            Err(e) => {
                destroy_all(ctx, running);
                return Err(anyhow::Error::new(e).context(format!("{dataset}: building scenario {}", sc.name)));
            }
        }
    }
    let names: Vec<&str> = plan.members.iter().map(|s| s.name.as_str()).collect();
    let rounds_max = budget.warmup as u64 + budget.frames as u64;
    let bar = ProgressBar::new(rounds_max * running.len() as u64);
    bar.set_style(bar_style());
    bar.set_message(format!("{dataset} {}", names.join("|")));
    let rounds = measure::run_rounds(
        &mut running,
        budget,
        run_start,
        &bar,
        |r, _| r.workload.render(ctx),
        |r, at, frame| {
            for t in &frame.times {
                if !r.passes.iter().any(|p| p == t.pass) {
                    r.passes.push(t.pass.to_string());
                }
            }
            r.frames.push(FrameRecord {
                index: at.index,
                start_ms: at.start_ms,
                cpu_ms: frame.cpu_ms,
                gpu_ms: frame.times.iter().map(|t| (t.pass.to_string(), t.ms)).collect(),
                nonfinite: frame.nonfinite_count() as u64,
                brush_ran: r.workload.brush_ran(),
                slot: Some(at.slot),
            });
        },
    );
    let timed_rounds = match rounds {
        Ok(n) => n,
        Err((i, e)) => {
            bar.finish_and_clear();
            let name = running[i].scenario.name.clone();
            destroy_all(ctx, running);
            return Err(anyhow::Error::new(e).context(format!("{dataset}: rendering scenario {name}")));
        }
    };
    bar.finish_and_clear();
    let mut results = Vec::new();
    for r in running.drain(..) {
        r.workload.destroy(ctx);
        let metrics = json::summarize_frames(&r.passes, &r.frames);
        results.push(ScenarioResult {
            scenario: r.scenario.name.clone(),
            base: r.scenario.base.clone(),
            scene_hash: r.scene.hash(&r.params),
            scene: r.scene,
            params: r.params,
            setup_ms: r.setup_ms,
            nonfinite_pixels: r.frames.iter().map(|f| f.nonfinite).sum(),
            passes: r.passes,
            frames: r.frames,
            metrics,
        });
    }
    let ratios = json::ratios_of(dataset, &results);
    let mut group = Group {
        dataset: dataset.into(),
        scene_file: scene_file.cloned(),
        members: names.iter().map(|s| s.to_string()).collect(),
        rounds: timed_rounds,
        results,
        ratios,
        efficiency: BTreeMap::new(),
    };
    group.efficiency = group.implied_efficiency();
    Ok(group)
}

/// The scenarios asked for, in order, and the ones that are not available yet.
fn requested(args: &BenchArgs) -> Result<(Vec<&'static Scenario>, Vec<Skipped>)> {
    let mut list = Vec::new();
    let mut skipped = Vec::new();
    if let Some(b) = &args.builtin {
        let Some((_, names)) = scenarios::BUILTINS.iter().find(|(n, _)| n == b) else {
            let expected = scenarios::BUILTINS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ");
            return Err(scenarios::ScenarioError::UnknownBuiltin { name: b.clone(), expected }.into());
        };
        for n in names.iter() {
            match scenarios::find(n) {
                Ok(s) => list.push(s),
                Err(_) => skipped.push(Skipped {
                    scenario: n.to_string(),
                    needs: scenarios::PLANNED.iter().find(|p| p.name == *n).map_or("unknown", |p| p.needs).into(),
                }),
            }
        }
    }
    for n in &args.scenarios {
        list.push(scenarios::find(n)?);
    }
    if list.is_empty() {
        bail!(
            "loupe bench: give --scenario NAME (available: {}) or --builtin dissertation",
            scenarios::available_names()
        );
    }
    Ok((list, skipped))
}

/// `loupe bench`.
pub fn bench(args: &BenchArgs) -> Result<()> {
    let on_datasets = args.scene_files.is_empty() || !args.datasets.is_empty() || args.builtin.is_some();
    let (list, skipped) = if on_datasets { requested(args)? } else { (Vec::new(), Vec::new()) };
    let budget = Budget::new(args.frames, args.warmup, args.time)?;
    let mut opts =
        dataset_options(args.size, args.phantom_dims, args.step, args.hull_vertices, args.no_jitter.then_some(false))?;
    opts.skip = args.no_skip.then_some(false);
    let dataset_names: Vec<String> = if !args.datasets.is_empty() {
        args.datasets.clone()
    } else if args.builtin.is_some() {
        datasets::DATASETS.iter().map(|d| d.name.to_string()).collect()
    } else if on_datasets {
        vec!["phantom".into()]
    } else {
        Vec::new()
    };
    // Scene files load (and their scenarios are checked) before the device starts.
    let mut scene_runs = Vec::new();
    for path in &args.scene_files {
        let (scene, file) = datasets::load_scene_file(path, &opts)?;
        let table = scenarios::for_scene(&scene);
        let wanted = scenarios::find_in(table, &args.scenarios, &file.path)?;
        scene_runs.push((scene, file, scenarios::plan_in(table, &wanted)));
    }
    let datasets: Vec<_> = dataset_names.iter().map(|n| datasets::find_dataset(n)).collect::<Result<_, _>>()?;
    for s in &skipped {
        eprintln!("loupe bench: skipping {} (not yet available: needs {})", s.scenario, s.needs);
    }
    let plans = scenarios::plan(&list);
    let mut overrides = BTreeMap::new();
    if let Some(d) = args.phantom_dims {
        overrides.insert("phantom_dims".to_string(), serde_json::json!(d));
    }
    if let Some(s) = args.step {
        overrides.insert("step_voxels".to_string(), serde_json::json!(s));
    }
    if let Some(v) = args.hull_vertices {
        overrides.insert("hull_vertices".to_string(), serde_json::json!(v));
    }
    if args.no_jitter {
        overrides.insert("jitter".to_string(), serde_json::json!(false));
    }
    if args.no_skip {
        overrides.insert("skip".to_string(), serde_json::json!(false));
    }
    let settings = Settings {
        frames: args.frames.or((args.time.is_none()).then_some(DEFAULT_FRAMES)),
        warmup: args.warmup,
        time_budget_s: args.time,
        size: args.size.map(|(w, h)| [w, h]),
        builtin: args.builtin.clone(),
        scenarios: if on_datasets { list.iter().map(|s| s.name.clone()).collect() } else { args.scenarios.clone() },
        datasets: dataset_names.clone(),
        scene_files: args.scene_files.iter().map(|p| p.display().to_string()).collect(),
        order: "alternating".into(),
        overrides,
    };
    let created = now_unix_s();
    let commit = git_commit();
    let ctx = Context::new(&ContextOptions::from_env()).context("creating the Vulkan device")?;
    let device = device_info(&ctx);
    let run_start = Instant::now();
    let mut groups = Vec::new();
    let mut failure = None;
    'datasets: for d in &datasets {
        let scene = match datasets::load_dataset(d, &opts) {
            Ok(s) => s,
            Err(e) => {
                failure = Some(anyhow::Error::new(e));
                break;
            }
        };
        for p in &plans {
            match run_group(&ctx, d.name, None, &scene, p, budget, run_start) {
                Ok(g) => groups.push(g),
                Err(e) => {
                    failure = Some(e);
                    break 'datasets;
                }
            }
        }
    }
    'scenes: for (scene, file, plans) in scene_runs.iter().filter(|_| failure.is_none()) {
        for p in plans {
            match run_group(&ctx, &file.path, Some(file), scene, p, budget, run_start) {
                Ok(g) => groups.push(g),
                Err(e) => {
                    failure = Some(e);
                    break 'scenes;
                }
            }
        }
    }
    let messages = ctx.messages();
    drop(ctx);
    for m in &messages {
        eprintln!("validation: {m}");
    }
    if let Some(e) = failure {
        return Err(e);
    }
    let file = BenchFile {
        schema: json::SCHEMA.into(),
        created_unix_s: created,
        loupe_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: commit,
        device,
        host: host_info(),
        settings,
        groups,
        skipped,
        validation_messages: messages,
    };
    report::print_summary(&file);
    if let Some(p) = &args.json {
        let text = serde_json::to_vec_pretty(&file)?;
        json::write_atomic(p, &text).with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    if let Some(p) = &args.trace {
        let text = serde_json::to_vec(&trace::trace_json(&file))?;
        json::write_atomic(p, &text).with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    let nonfinite: u64 = file.groups.iter().flat_map(|g| &g.results).map(|r| r.nonfinite_pixels).sum();
    if nonfinite > 0 {
        bail!(
            "{nonfinite} pixels with NaN or Inf (the engine must never emit them); see nonfinite_pixels in the result"
        );
    }
    Ok(())
}
