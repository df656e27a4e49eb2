//! Volume editing from the command line: `loupe render --strokes FILE`
//! (scripted strokes, undo, saved states) and `loupe animate` (keyframes to
//! numbered PNG frames). The checks that need no GPU (stroke targets and
//! modes against the scene's selections) run before the device is touched.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use loupe_engine::edit::{load_state, load_strokes, save_state, Keyframe, Sequence, State, Stroke, UndoLog};
use loupe_engine::gpu::{Context, ContextOptions};
use loupe_engine::render::Renderer;
use loupe_engine::scene::{camera_for, load_animation, load_scene, Scene};

use crate::progress_bar;

/// Editing flags of `loupe render`.
#[derive(clap::Args, Debug, Default)]
pub struct EditArgs {
    /// Apply the strokes of this stroke file (README: Editing) before rendering.
    #[arg(long, value_name = "FILE")]
    pub strokes: Option<PathBuf>,
    /// Load this saved editing state first (it must be made for the scene's selections).
    #[arg(long, value_name = "FILE")]
    pub load_state: Option<PathBuf>,
    /// Save the editing state here after the strokes (atomically).
    #[arg(long, value_name = "FILE")]
    pub save_state: Option<PathBuf>,
    /// Undo this many of the strokes after applying them.
    #[arg(long, default_value_t = 0)]
    pub undo: usize,
    /// Memory the undo log may hold, in MiB; the oldest strokes go first.
    #[arg(long, default_value_t = 256)]
    pub undo_budget_mib: usize,
}

impl EditArgs {
    pub fn any(&self) -> bool {
        self.strokes.is_some() || self.load_state.is_some() || self.save_state.is_some()
    }
}

/// The strokes of `args`, checked against the scene's selections.
pub fn checked_strokes(scene: &Scene, args: &EditArgs) -> Result<Vec<Stroke>> {
    if args.any() && scene.selections.is_empty() {
        bail!("{}: the scene has no [[selection]] to edit (README: Editing)", scene.source);
    }
    let Some(path) = &args.strokes else {
        if args.undo > 0 {
            bail!("--undo: there are no strokes to undo without --strokes");
        }
        return Ok(Vec::new());
    };
    let strokes = load_strokes(path)?;
    let file = path.display();
    for (i, s) in strokes.iter().enumerate() {
        let n = scene.selections.len();
        let Some(sel) = scene.selections.get(s.selection as usize) else {
            bail!("{file}: stroke[{i}].selection: expected a selection of the scene (0..{n}), found {}", s.selection);
        };
        if sel.mode != s.mode {
            bail!(
                "{file}: stroke[{i}].mode: expected {} (selection {} \"{}\" is an {} selection), found {}",
                sel.mode.name(),
                s.selection,
                sel.name,
                sel.mode.name(),
                s.mode.name()
            );
        }
    }
    if args.undo > strokes.len() {
        bail!("--undo: expected at most the {} strokes of {file}, found {}", strokes.len(), args.undo);
    }
    Ok(strokes)
}

/// Loads the state, applies the strokes, undoes, saves: as `args` say.
pub fn apply(ctx: &Context, renderer: &mut Renderer, scene: &Scene, strokes: &[Stroke], args: &EditArgs) -> Result<()> {
    if let Some(path) = &args.load_state {
        let state = load_state(path, &renderer.expected_selections())?;
        renderer.restore_state(&state).with_context(|| format!("{}: restoring the state", path.display()))?;
        println!("loaded {}: {} selection(s)", path.display(), state.selections().len());
    }
    let mut log = UndoLog::new(args.undo_budget_mib.saturating_mul(1 << 20));
    let file = args.strokes.as_deref().map(Path::display);
    for (i, s) in strokes.iter().enumerate() {
        let lenses: Vec<_> = s.lenses().collect();
        let report = renderer
            .apply_stroke_logged(ctx, s.selection as usize, &lenses, &scene.camera, s.inside_test, &mut log)
            .with_context(|| format!("{}: stroke[{i}]", file.as_ref().expect("strokes come from a file")))?;
        let brush: f64 = report.brush_ms.iter().sum();
        println!(
            "stroke[{i}] ({} on selection {}, {} test, {} poses): {} vertices moved, undo step {} bytes, brush {brush:.2} ms (GPU)",
            s.mode.name(),
            s.selection,
            s.inside_test.name(),
            lenses.len(),
            report.record.len(),
            report.record.bytes()
        );
    }
    for _ in 0..args.undo {
        match renderer.undo(&mut log)? {
            Some(n) => println!("undo: {n} vertices restored"),
            None => println!("undo: nothing left to undo (the undo budget dropped older strokes)"),
        }
    }
    if !strokes.is_empty() {
        println!(
            "undo log: {} step(s) to undo, {} to redo, {} bytes of a {} byte budget",
            log.undo_depth(),
            log.redo_depth(),
            log.bytes(),
            log.budget()
        );
    }
    if let Some(path) = &args.save_state {
        let t = Instant::now();
        let state = renderer.editing_state()?;
        let bytes = save_state(path, &state)?;
        println!("saved {}: {bytes} bytes in {:.1} ms", path.display(), t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
pub struct AnimateArgs {
    /// The animation file (README: Editing).
    pub animation: PathBuf,
    /// Folder for the numbered frames (frame-00000.png, ...).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Frame size WxH (overrides the scene).
    #[arg(long, value_parser = crate::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Frames per second (overrides the file).
    #[arg(long)]
    pub fps: Option<f64>,
}

/// `loupe animate`: the keyframes' states and cameras, interpolated, to PNGs.
pub fn animate(args: &AnimateArgs) -> Result<()> {
    let spec = load_animation(&args.animation)?;
    let mut scene = load_scene(&spec.scene)?;
    if let Some((w, h)) = args.size {
        scene.width = w;
        scene.height = h;
    }
    let fps = args.fps.unwrap_or(spec.fps);
    if spec.keyframes.iter().any(|k| k.state.is_some()) && scene.selections.is_empty() {
        bail!("{}: keyframes name states, but {} has no [[selection]]", spec.source, scene.source);
    }
    std::fs::create_dir_all(&args.output).with_context(|| format!("creating {}", args.output.display()))?;
    let ctx = Context::new(&ContextOptions::from_env()).context("creating the Vulkan device")?;
    let bar = progress_bar("proxy hull");
    let mut renderer = Renderer::for_scene(&ctx, &scene, &|done, total| {
        bar.set_length(total.max(1));
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    let result = render_frames(&ctx, &mut renderer, &scene, &spec, fps, &args.output);
    renderer.destroy(&ctx);
    for m in ctx.messages() {
        eprintln!("validation: {m}");
    }
    let (frames, ms) = result?;
    println!(
        "{}: {frames} frames at {fps} fps -> {}/frame-NNNNN.png, {:.1} ms per frame",
        spec.source,
        args.output.display(),
        ms / frames.max(1) as f64
    );
    Ok(())
}

fn render_frames(
    ctx: &Context,
    renderer: &mut Renderer,
    scene: &Scene,
    spec: &loupe_engine::scene::AnimationSpec,
    fps: f64,
    out: &Path,
) -> Result<(usize, f64)> {
    let unedited = renderer.editing_state()?;
    let mut keyframes = Vec::new();
    for (i, k) in spec.keyframes.iter().enumerate() {
        let state: State = match &k.state {
            None => unedited.clone(),
            Some(path) => {
                let s = load_state(path, &renderer.expected_selections())?;
                for sel in s.selections() {
                    let mode = renderer.selection_mode(sel.id() as usize).expect("checked by load_state");
                    if sel.mode() != mode {
                        bail!(
                            "{}: keyframe[{i}]: selection {} is {} in the state but {} in the scene",
                            path.display(),
                            sel.id(),
                            sel.mode().name(),
                            mode.name()
                        );
                    }
                }
                s
            }
        };
        let camera = k.camera.as_ref().map_or_else(|| scene.camera, |c| camera_for(&scene.volume, c));
        keyframes.push(Keyframe { state, camera, duration_s: k.duration_s });
    }
    let sequence = Sequence::new(keyframes).with_context(|| spec.source.clone())?;
    let times = sequence.frames(fps).with_context(|| spec.source.clone())?;
    let originals: Vec<(u32, Vec<[f32; 3]>)> = (0..renderer.selection_count())
        .map(|k| (k as u32, renderer.original_positions(k).expect("k < count").to_vec()))
        .collect();
    let refs: Vec<(u32, &[[f32; 3]])> = originals.iter().map(|(k, p)| (*k, p.as_slice())).collect();
    let bar = progress_bar("frames");
    bar.set_length(times.len() as u64);
    let t = Instant::now();
    for ft in &times {
        let frame = sequence.frame(ft, &refs)?;
        for s in &frame.selections {
            renderer.set_selection_positions(s.id as usize, &s.positions)?;
        }
        let image = renderer.render(ctx, &frame.camera, &scene.quality)?;
        if image.nonfinite_count() > 0 {
            bail!("frame {}: {} non-finite pixels", ft.index, image.nonfinite_count());
        }
        let path = out.join(format!("frame-{:05}.png", ft.index));
        image.write_png(&path).with_context(|| format!("writing {}", path.display()))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok((times.len(), t.elapsed().as_secs_f64() * 1e3))
}
