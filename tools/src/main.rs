//! `loupe`: the command line of the Loupe engine (demo, render, animate,
//! info, convert, mesh, kinect, bench, compare, sweep, history, kiosk).
//! Errors end here as anyhow reports; the engine's own errors name the file
//! and field.

mod bench;
mod dicom_cmd;
mod edit_cmd;
mod history;
mod kinect_cmd;
mod kiosk;
mod study;
#[cfg(test)]
mod workflow_tests;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use loupe_engine::gpu::{Context, ContextOptions};
use loupe_engine::mesh::{hull_for_vertex_target, write_obj};
use loupe_engine::render::{Frame, Method, Renderer};
use loupe_engine::scene::{
    default_demo_scene, load_scene_with, parse_lens_arg, preset, IntervalSource, Proxy, Region, Scene, MAX_REGIONS,
    PRESET_NAMES,
};
use loupe_engine::volume;

#[derive(Parser)]
#[command(name = "loupe", version, about = "Focus+context volume rendering on Vulkan")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ProxyArg {
    Hull,
    Box,
}

#[derive(clap::Args)]
struct Overrides {
    /// Image width in pixels (overrides the scene).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long)]
    height: Option<u32>,
    /// Sample step in voxels (overrides the scene).
    #[arg(long)]
    step: Option<f64>,
    /// Proxy geometry bounding the rays (overrides the scene).
    #[arg(long, value_enum)]
    proxy: Option<ProxyArg>,
    /// Proxy hull vertex budget (overrides the scene).
    #[arg(long)]
    hull_vertices: Option<u32>,
    /// Frames to render; times are reported for the last (the first builds pipelines).
    #[arg(long, default_value_t = 2)]
    frames: u32,
    /// Add a lens (repeatable, first = highest priority): sphere:R@X,Y,Z, box:SX,SY,SZ@X,Y,Z,
    /// cylinder:R,H@X,Y,Z or ellipsoid:A,B,C@X,Y,Z (mm, patient space; without @X,Y,Z at the volume centre; /RX,RY,RZ rotates).
    #[arg(long)]
    lens: Vec<String>,
    /// Transfer-function preset inside command-line lenses.
    #[arg(long, default_value = "CT-Bone")]
    lens_transfer: String,
    /// How regions are found along the ray: Loupe's segments, or a baseline.
    #[arg(long, value_enum, default_value = "segmented")]
    method: MethodArg,
    /// Label volume resolution (voxels along its longest side) for --method mask.
    #[arg(long, default_value_t = 256)]
    mask_resolution: u32,
}

/// Where a volume's header may send the loader.
#[derive(clap::Args)]
struct DataArgs {
    /// Let a header's data-file field (NRRD `data file`, raw+JSON `data`, MetaImage `ElementDataFile`,
    /// a DICOMDIR's references) name a file outside the header's folder (absolute, or climbing with ..).
    #[arg(long)]
    allow_outside_data: bool,
}

impl DataArgs {
    fn options(&self) -> volume::LoadOptions {
        volume::LoadOptions::allowing_outside_data(self.allow_outside_data)
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    Segmented,
    Branching,
    Mask,
}

impl Overrides {
    fn method(&self) -> Method {
        match self.method {
            MethodArg::Segmented => Method::Segmented,
            MethodArg::Branching => Method::Branching,
            MethodArg::Mask => Method::Mask { resolution: self.mask_resolution.max(1) },
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Render the built-in Shepp–Logan phantom to out/demo.png and print per-pass GPU times.
    Demo {
        #[arg(short, long, default_value = "out/demo.png")]
        output: PathBuf,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Render a scene file to a PNG, after scripted editing strokes if given.
    Render {
        scene: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        data: DataArgs,
        #[command(flatten)]
        overrides: Overrides,
        #[command(flatten)]
        edit: edit_cmd::EditArgs,
    },
    /// Render the transition between keyframes (saved states + cameras) to numbered PNG frames.
    Animate(edit_cmd::AnimateArgs),
    /// Print a volume's header, value range and histogram summary; for a
    /// DICOM folder, DICOMDIR or file, its series first.
    Info {
        file: PathBuf,
        /// Which DICOM series: its number in the listing or its Series Instance UID.
        #[arg(long, value_parser = dicom_cmd::parse_series)]
        series: Option<volume::SeriesPick>,
        /// Also print the patient's name, ID and birth date (hidden by default).
        #[arg(long)]
        show_identity: bool,
        #[command(flatten)]
        data: DataArgs,
    },
    /// Convert any volume Loupe reads to MetaImage (.mha, .mhd), NRRD (.nrrd) or raw + JSON (.json), geometry kept.
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Compress the voxels (zlib for MetaImage, gzip for NRRD).
        #[arg(long)]
        compress: bool,
        #[command(flatten)]
        data: DataArgs,
    },
    /// Build the proxy hull of a scene's volume (or of a volume file at --iso) and write it as OBJ in patient mm.
    Mesh {
        /// A scene file (.toml) or a volume file.
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Target vertex count.
        #[arg(long, default_value_t = 30000)]
        vertices: usize,
        /// Iso value (physical units); default: where the scene's transfer function becomes visible.
        #[arg(long)]
        iso: Option<f64>,
        #[command(flatten)]
        data: DataArgs,
    },
    /// Depth camera: probe, record, replay, track.
    Kinect {
        #[command(subcommand)]
        command: KinectArgs,
    },
    /// Benchmark named scenarios: per-pass GPU times, JSON (loupe-bench/1), Chrome trace.
    Bench(bench::BenchArgs),
    /// Compare two benchmark results (exit 1 if slower, 2 on bad input), or plot a folder of them.
    Compare(bench::CompareArgs),
    /// Sweep quality knobs: frame time against error versus the f64 reference, with a Pareto plot.
    Sweep(bench::SweepArgs),
    /// Regression history across commits and machines: file results, write a static site, check for steps.
    History {
        #[command(subcommand)]
        command: history::HistoryCommand,
    },
    /// The operating-room display: full screen, gestures or mouse, adaptive quality, locked down.
    Kiosk(kiosk::KioskArgs),
    /// The dissertation's user studies: run a participant, analyse the logs, voxelize the bunny.
    #[command(subcommand)]
    Study(study::StudyCmd),
}

#[derive(Subcommand)]
enum KinectArgs {
    /// List the OpenNI2 library and drivers, USB depth cameras and OpenNI2 devices.
    Probe,
    /// Record depth frames to a Loupe recording (.ldr).
    Record {
        #[arg(short, long)]
        output: PathBuf,
        /// OpenNI2 URI ("Dummy" works anywhere); first device if omitted.
        #[arg(long)]
        uri: Option<String>,
        #[arg(long, default_value_t = 90)]
        frames: u32,
        /// WIDTHxHEIGHT
        #[arg(long, value_parser = parse_size)]
        size: Option<(u32, u32)>,
    },
    /// Replay a recording (.ldr) or a fakenect folder, printing tracked joints and commands.
    Replay {
        input: PathBuf,
        #[arg(long)]
        fast: bool,
        /// Also write one CSV row per depth frame (index, timestamps, state, joints in mm; empty when lost).
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Track a synthetic gesture of the original subject (right-sweep, left-raise, two-hand-rotate, leave-box, rest-thigh, hands-cross, front-torso, all; the kiosk's scripts raise-then-lower and right-lift) and print accuracy.
    Track {
        #[arg(long)]
        synthetic: String,
        #[arg(long, default_value_t = 320)]
        width: u32,
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// The tracker's accuracy over a population of synthetic subjects, by gesture and by condition.
    Accuracy {
        /// Seed set: tuning (for adjusting the tracker) or heldout (the reported figures).
        #[arg(long, default_value = "heldout")]
        set: String,
        /// Clips (subjects) per gesture.
        #[arg(long, default_value_t = 16)]
        seeds: usize,
        #[arg(long, default_value_t = 8.0)]
        fps: f64,
        /// One gesture only (default: all).
        #[arg(long)]
        gesture: Option<String>,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        #[arg(long)]
        json: Option<PathBuf>,
        /// Also print one line per clip (seed, conditions, its figures).
        #[arg(long)]
        clips: bool,
        /// Instead, print every frame of one clip: GESTURE:SEED (SEED "ref" = the original subject).
        #[arg(long)]
        frames_of: Option<String>,
    },
    /// Time the tracker per frame on one thread (population subjects), and the frame-to-pose latency.
    Bench {
        #[arg(long, default_value_t = 640)]
        width: u32,
        #[arg(long, default_value_t = 120)]
        frames: u32,
    },
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once('x').ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT"))?;
    Ok((w.parse().map_err(|e| format!("{s:?}: {e}"))?, h.parse().map_err(|e| format!("{s:?}: {e}"))?))
}

fn progress_bar(label: &str) -> ProgressBar {
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {percent:>3}% {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(label.to_string());
    bar
}

fn apply(scene: &mut Scene, o: &Overrides) -> Result<()> {
    if let Some(w) = o.width {
        scene.width = w;
    }
    if let Some(h) = o.height {
        scene.height = h;
    }
    if let Some(s) = o.step {
        if !(s.is_finite() && s > 0.0) {
            bail!("--step: expected a positive number of voxels, found {s}");
        }
        scene.quality.step_voxels = s;
    }
    match (o.proxy, o.hull_vertices) {
        (Some(ProxyArg::Box), _) => scene.proxy = Proxy::Box,
        (Some(ProxyArg::Hull), v) => {
            let d = match scene.proxy {
                Proxy::Hull { vertices } => vertices,
                Proxy::Box => 30000,
            };
            scene.proxy = Proxy::Hull { vertices: v.unwrap_or(d) };
        }
        (None, Some(v)) => scene.proxy = Proxy::Hull { vertices: v },
        (None, None) => {}
    }
    if o.frames == 0 {
        bail!("--frames: expected at least 1");
    }
    if !o.lens.is_empty() {
        let (tf, shading) = preset(&o.lens_transfer).ok_or_else(|| {
            anyhow::anyhow!("--lens-transfer: expected one of {}, found {}", PRESET_NAMES.join(", "), o.lens_transfer)
        })?;
        let mut lenses = Vec::new();
        for (i, text) in o.lens.iter().enumerate() {
            // Without a centre, the volume's: it goes before any "/rotation".
            let full = if text.contains('@') {
                text.clone()
            } else {
                let c = scene.volume.center();
                let (shape, rotation) =
                    text.split_once('/').map(|(a, b)| (a, format!("/{b}"))).unwrap_or((text, String::new()));
                format!("{shape}@{},{},{}{rotation}", c.x, c.y, c.z)
            };
            let lens = parse_lens_arg(&full).map_err(|e| anyhow::anyhow!("--lens {text}: {e}"))?;
            lenses.push(Region {
                name: format!("lens{i}"),
                source: IntervalSource::Lens(lens),
                dataset: 0,
                tf: tf.clone(),
                shading: scene.quality.shading.map(|_| shading),
            });
        }
        // Command-line lenses go above the scene's own regions.
        lenses.append(&mut scene.regions);
        scene.regions = lenses;
        if scene.selections.len() + scene.regions.len() + 1 > MAX_REGIONS {
            bail!("--lens: a scene holds at most {} regions and selections besides the context", MAX_REGIONS - 1);
        }
    }
    Ok(())
}

fn render_scene(scene: &Scene, frames: u32, method: Method, output: &Path, edit: &edit_cmd::EditArgs) -> Result<Frame> {
    let strokes = edit_cmd::checked_strokes(scene, edit)?;
    let ctx = Context::new(&ContextOptions::from_env()).context("creating the Vulkan device")?;
    println!("device: {} ({})", ctx.caps.device_name, ctx.caps.driver_info);
    let bar = progress_bar("proxy hull");
    let t = Instant::now();
    let mut renderer = Renderer::for_scene_with(&ctx, scene, method, &|done, total| {
        bar.set_length(total.max(1));
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let mut last = None;
    let mut err = edit_cmd::apply(&ctx, &mut renderer, scene, &strokes, edit).err();
    for _ in 0..if err.is_none() { frames } else { 0 } {
        match renderer.render(&ctx, &scene.camera, &scene.quality) {
            Ok(f) => last = Some(f),
            Err(e) => {
                err = Some(e.into());
                break;
            }
        }
    }
    renderer.destroy(&ctx);
    let messages = ctx.messages();
    drop(ctx);
    if let Some(e) = err {
        return Err(e);
    }
    let frame = last.expect("at least one frame");
    if let Some(dir) = output.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    frame.write_png(output).with_context(|| format!("writing {}", output.display()))?;
    println!("setup (upload + proxy): {setup_ms:.1} ms");
    for m in &messages {
        eprintln!("validation: {m}");
    }
    Ok(frame)
}

fn report(scene: &Scene, frame: &Frame, output: &Path) {
    let v = &scene.volume;
    println!(
        "{}: {}×{}×{} voxels, {} region(s), {}×{} pixels, step {} voxels, proxy {:?} -> {}",
        scene.source,
        v.dims[0],
        v.dims[1],
        v.dims[2],
        scene.selections.len() + scene.regions.len() + 1,
        frame.width,
        frame.height,
        scene.quality.step_voxels,
        scene.proxy,
        output.display()
    );
    for t in &frame.times {
        println!("  {:<10} {:>9.3} ms (GPU)", t.pass, t.ms);
    }
    println!("  {:<10} {:>9.3} ms (CPU, whole frame)", "frame", frame.cpu_ms);
    println!("  non-finite pixels: {}", frame.nonfinite_count());
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    dicom_cmd::install_progress();
    match cli.command {
        Command::Demo { output, overrides } => {
            let mut scene = default_demo_scene();
            apply(&mut scene, &overrides)?;
            let frame =
                render_scene(&scene, overrides.frames, overrides.method(), &output, &edit_cmd::EditArgs::default())?;
            report(&scene, &frame, &output);
        }
        Command::Render { scene, output, data, overrides, edit } => {
            let mut s = load_scene_with(&scene, &data.options())?;
            apply(&mut s, &overrides)?;
            let frame = render_scene(&s, overrides.frames, overrides.method(), &output, &edit)?;
            report(&s, &frame, &output);
        }
        Command::Animate(args) => edit_cmd::animate(&args)?,
        Command::Info { file, series, show_identity, data } => {
            dicom_cmd::info(&file, series, show_identity, &data.options())?
        }
        Command::Convert { input, output, compress, data } => {
            let v = volume::load_with(&input, &data.options())?;
            volume::save(&v, &output, compress)?;
            let rescaled = (v.slope, v.intercept) != (1.0, 0.0);
            let metaimage =
                output.extension().is_some_and(|e| e.eq_ignore_ascii_case("mha") || e.eq_ignore_ascii_case("mhd"));
            println!(
                "{} -> {}: {}×{}×{} {}{}",
                input.display(),
                output.display(),
                v.dims[0],
                v.dims[1],
                v.dims[2],
                if rescaled && metaimage { "f32" } else { v.voxels.type_name() },
                if rescaled && metaimage { " (physical values: MetaImage has no rescale)" } else { "" }
            );
        }
        Command::Mesh { input, output, vertices, iso, data } => {
            let is_scene = input.extension().map(|e| e == "toml").unwrap_or(false);
            let (vol, scene_iso) = if is_scene {
                let s = load_scene_with(&input, &data.options())?;
                let iso = s.tf.transparent_below();
                (s.volume, iso)
            } else {
                (volume::load_with(&input, &data.options())?, None)
            };
            let iso = match (iso, scene_iso) {
                (Some(i), _) => i,
                (None, Some(i)) if i.is_finite() => i,
                (None, Some(_)) => {
                    bail!("{}: the transfer function is visible everywhere; give --iso", input.display())
                }
                (None, None) if is_scene => {
                    bail!("{}: the transfer function is transparent everywhere; give --iso", input.display())
                }
                (None, None) => bail!("{}: a volume file needs --iso VALUE (physical units)", input.display()),
            };
            let bar = progress_bar("marching");
            let t = Instant::now();
            let (mesh, cell) = hull_for_vertex_target(&vol, iso, vertices, &|done, total| {
                bar.set_length(total.max(1));
                bar.set_position(done);
            });
            bar.finish_and_clear();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            write_obj(&output, &mesh, vol.index_to_patient)?;
            println!(
                "{}: iso {iso}, cell {cell} voxels, {} vertices, {} triangles in {ms:.0} ms -> {}",
                input.display(),
                mesh.vertex_count(),
                mesh.triangle_count(),
                output.display()
            );
        }
        Command::Kinect { command } => kinect_cmd::run(match command {
            KinectArgs::Probe => kinect_cmd::KinectCommand::Probe,
            KinectArgs::Record { output, uri, frames, size } => {
                kinect_cmd::KinectCommand::Record { output, uri, frames, size }
            }
            KinectArgs::Replay { input, fast, csv } => kinect_cmd::KinectCommand::Replay { input, fast, csv },
            KinectArgs::Track { synthetic, width, json } => {
                kinect_cmd::KinectCommand::Track { gesture: synthetic, width, json }
            }
            KinectArgs::Accuracy { set, seeds, fps, gesture, threads, json, clips, frames_of } => {
                kinect_cmd::KinectCommand::Accuracy { set, seeds, fps, gesture, threads, json, clips, frames_of }
            }
            KinectArgs::Bench { width, frames } => kinect_cmd::KinectCommand::Bench { width, frames },
        })?,
        Command::Bench(args) => bench::bench(&args)?,
        Command::Compare(args) => std::process::exit(bench::compare::run(&args)),
        Command::Sweep(args) => bench::sweep::sweep(&args)?,
        Command::History { command } => std::process::exit(history::run(&command)),
        Command::Kiosk(args) => kiosk::run(&args)?,
        Command::Study(cmd) => study::run(&cmd)?,
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("loupe: {e:#}");
        std::process::exit(1);
    }
}
