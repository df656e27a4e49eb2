//! `loupe study`: the dissertation's user studies (section 3.5, chapter 5),
//! runnable. `run` walks one participant through a study file's trials in
//! the kiosk's window (or headless, for a simulated participant), logging
//! a CSV row per trial and resuming where a stopped run left off;
//! `analyse` turns a folder of logs into tables, tests and box plots;
//! `voxelize` makes a volume from a mesh (the bunny of
//! datasets-scripts/fetch-study). Only `window.rs` touches the GPU, through
//! the kiosk's display code.

mod analyse;
mod file;
mod log;
mod measure;
mod protocol;
mod runner;
mod sim;
mod stats;
#[cfg(test)]
mod tests;
mod trial;
mod window;

use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};

pub use file::load_study;

#[derive(clap::Subcommand)]
pub enum StudyCmd {
    /// Run one participant through a study file's trials (resumes a stopped run).
    Run(RunArgs),
    /// Tables, tests and box plots from a folder of logs.
    Analyse {
        /// The folder `study run --logs` wrote.
        logs: PathBuf,
        /// Where the report (report.md, means.csv, PNG box plots) goes.
        #[arg(short, long)]
        out: PathBuf,
    },
    /// Voxelize a mesh (.off or .obj) into a volume (.nrrd, .mha, .json).
    Voxelize {
        mesh: PathBuf,
        out: PathBuf,
        /// Voxels along the mesh's longest side, margin included.
        #[arg(long, default_value_t = 96)]
        side: u32,
        /// Empty voxels around the mesh.
        #[arg(long, default_value_t = 4)]
        margin: u32,
    },
}

#[derive(clap::Args)]
pub struct RunArgs {
    pub study: PathBuf,
    /// The participant's id, as the study file lists it.
    #[arg(long)]
    pub participant: String,
    /// The folder for the logs (ID.csv, ID.json, ID-questionnaire.csv, generated volumes).
    #[arg(long)]
    pub logs: PathBuf,
    /// A simulated participant with this seed drives the study (scripted mouse and gesture input).
    #[arg(long)]
    pub simulate: Option<u64>,
    /// No window: only with --simulate; the protocol, input mapping and logs without rendering.
    #[arg(long)]
    pub headless: bool,
    /// Window size WIDTHxHEIGHT (default 1280x720).
    #[arg(long, value_parser = crate::parse_size)]
    pub size: Option<(u32, u32)>,
    /// The gesture source besides the mouse: mouse (none), kinect, kinect:URI, replay:FILE or
    /// synthetic:GESTURE, as `loupe kiosk --input`.
    #[arg(long, default_value = "mouse")]
    pub input: String,
    /// Test hook: stop inside this trial (from 0) until killed.
    #[arg(long, hide = true)]
    pub pause_in_trial: Option<u32>,
}

/// The simulated participant's frame interval on the study's clock (s).
pub const SIM_DT: f64 = 1.0 / 30.0;

pub fn run(cmd: &StudyCmd) -> Result<()> {
    match cmd {
        StudyCmd::Run(a) => run_participant(a),
        StudyCmd::Analyse { logs, out } => {
            let report = analyse::analyse(logs, out)?;
            println!("wrote {}", report.display());
            Ok(())
        }
        StudyCmd::Voxelize { mesh, out, side, margin } => {
            let is_off = mesh.extension().is_some_and(|e| e.eq_ignore_ascii_case("off"));
            let m = if is_off { loupe_engine::mesh::load_off(mesh)? } else { loupe_engine::mesh::load_obj(mesh)? };
            let v =
                loupe_engine::mesh::voxelize(&m, loupe_engine::mesh::VoxelGrid { max_side: *side, margin: *margin })?;
            loupe_engine::volume::save(&v, out, true).with_context(|| format!("writing {}", out.display()))?;
            println!("{}: {} triangles -> {:?} voxels", out.display(), m.triangle_count(), v.dims);
            Ok(())
        }
    }
}

fn run_participant(a: &RunArgs) -> Result<()> {
    let study = load_study(&a.study)?;
    let (w, h) = a.size.unwrap_or((1280, 720));
    if !(64..=8192).contains(&w) || !(64..=8192).contains(&h) {
        bail!("--size {w}x{h}: expected 64 to 8192 pixels a side");
    }
    let screen = trial::Screen::new(w, h);
    let mut runner = runner::Runner::open(study, &a.participant, &a.logs, screen, a.simulate, &a.input)?;
    runner.pause_in_trial = a.pause_in_trial;
    let before = runner.done_trials();
    if a.headless {
        if a.simulate.is_none() {
            bail!("--headless: a person needs the window; expected --simulate SEED with it");
        }
        let mut frame = 0u64;
        while !runner.finished() {
            runner.frame(frame as f64 * SIM_DT, Vec::new())?;
            frame += 1;
            if frame > 50_000_000 {
                bail!("the simulated participant did not finish (stuck at trial {})", runner.done_trials());
            }
        }
    } else {
        window::run(&mut runner, a)?;
    }
    println!(
        "participant {}: {} trials logged ({} this run) in {}",
        runner.id,
        runner.done_trials(),
        runner.done_trials() - before,
        a.logs.join(format!("{}.csv", runner.id)).display()
    );
    Ok(())
}
