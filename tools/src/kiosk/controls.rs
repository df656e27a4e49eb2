//! The kiosk's controls on the GPU side: the actions the key chords and
//! hand poses fire (`kiosk::controls` decides which, and when), carried out
//! on the renderer: undo and redo of whole strokes (one raise of the left
//! hand) through the engine's undo log within its memory budget, the lens
//! region's preset, the lens's size, the procedure's stages (each a saved
//! state, saved into as it is left), and the brush behind its dead man's
//! switch. Each says on the heads-up line what it did.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, Result};
use loupe_engine::edit::{StrokeRecord, UndoLog};
use loupe_engine::gpu::GpuError;
use loupe_engine::kiosk::controls::{Action, Controls, ControlsSpec, Effect, StrokeEdge, DEFAULT_UNDO_BUDGET_MB};
use loupe_engine::kiosk::Chord;
use loupe_engine::scene::{Lens, Shape, TransferFunction};

use super::display::Gpu;
use super::session::Session;

/// The controls' state, kept across device losses.
pub struct KioskControls {
    pub controls: Controls,
    pub undo: UndoLog,
    /// What the open stroke moved so far: (vertex, old, new) per application.
    stroke: Vec<(u32, [f32; 3], [f32; 3])>,
    /// Actions the keys fired since the last frame.
    pub queued: Vec<Action>,
    /// The lens region's own transfer function, then each preset's.
    tfs: Vec<TransferFunction>,
    /// The lens's shape in the scene, which the size control scales.
    base_shape: Option<Shape>,
    started: Instant,
}

impl KioskControls {
    /// `lens_tf` is the lens region's transfer function in the scene;
    /// `exit` and `save` are the chords the controls must leave alone.
    pub fn new(
        spec: &ControlsSpec,
        lens: Option<(&Lens, &TransferFunction)>,
        exit: &Chord,
        save: &Chord,
    ) -> Result<KioskControls> {
        let controls = Controls::new(spec, "scene").map_err(|e| anyhow!("{e}"))?;
        for (chord, flag) in [(exit, "--exit-chord"), (save, "--save-chord")] {
            if let Some(a) = controls.uses_chord(chord) {
                anyhow::bail!("{flag} {chord}: the {} control uses it; expected another chord", a.key());
            }
        }
        let budget = spec.undo_budget_mb.unwrap_or(DEFAULT_UNDO_BUDGET_MB);
        let mut tfs: Vec<TransferFunction> = lens.iter().map(|l| l.1.clone()).collect();
        tfs.extend(spec.presets.iter().map(|p| p.tf.clone()));
        Ok(KioskControls {
            controls,
            undo: UndoLog::new((budget * 1024.0 * 1024.0) as usize),
            stroke: Vec::new(),
            queued: Vec::new(),
            tfs,
            base_shape: lens.map(|l| l.0.shape.clone()),
            started: Instant::now(),
        })
    }

    fn now(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// The message on the heads-up line now.
    pub fn message(&self) -> Option<String> {
        self.controls.message(self.now()).map(str::to_string)
    }

    /// Closes the open stroke into the undo log.
    fn end_stroke(&mut self) -> Option<String> {
        if self.stroke.is_empty() {
            return None;
        }
        let record = StrokeRecord::from_moves(0, std::mem::take(&mut self.stroke));
        let pushed = self.undo.push(record);
        (pushed.evicted > 0 || !pushed.kept).then(|| {
            format!(
                "undo log: {} oldest strokes dropped ({} bytes) to stay within {} bytes",
                pushed.evicted,
                pushed.evicted_bytes,
                self.undo.budget()
            )
        })
    }
}

/// The file of a stage's saved state: `head.kiosk-state` becomes
/// `head.approach.kiosk-state`; without stages, the file itself.
pub fn stage_path(base: &Path, stage: Option<&str>) -> PathBuf {
    let Some(stage) = stage else { return base.to_path_buf() };
    let stem = base.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match base.extension() {
        Some(e) => format!("{stem}.{stage}.{}", e.to_string_lossy()),
        None => format!("{stem}.{stage}"),
    };
    base.with_file_name(name)
}

fn gpu_or_log(session: &mut Session, what: &str, e: anyhow::Error) -> Result<(), GpuError> {
    match e.downcast::<GpuError>() {
        Ok(g) => Err(g),
        Err(e) => {
            session.log.event(&format!("{what}: {e:#}"));
            Ok(())
        }
    }
}

impl Session {
    /// The current stage's state file.
    pub fn state_path(&self, base: &Path) -> PathBuf {
        stage_path(base, self.controls.controls.state_name())
    }

    /// Fires the actions the keys queued and the hands made, then runs the
    /// brush behind the dead man's switch. Returns whether the picture
    /// changed; a GPU error is the caller's to recover from.
    pub fn run_controls(&mut self, gpu: &mut Gpu, state_base: &Path) -> Result<bool, GpuError> {
        let mut actions = std::mem::take(&mut self.controls.queued);
        // Frozen input (the test hook) holds the last hands still: they must
        // not fire a gesture's control by dwelling there.
        if let (Some(g), true) = (&self.gestures, self.failover.accepts_gestures() && !self.frozen) {
            let now = self.controls.now();
            actions.extend(self.controls.controls.on_hands(&g.mapper.hands(), now));
        }
        let mut changed = false;
        for a in actions {
            let effect = self.controls.controls.apply(a);
            match self.carry_out(gpu, effect, state_base) {
                Ok((text, c)) => {
                    changed |= c;
                    self.log.event(&format!("control {}: {text}", a.key()));
                    let now = self.controls.now();
                    self.controls.controls.say(text, now);
                }
                Err(e) => gpu_or_log(self, &format!("control {}", a.key()), e)?,
            }
        }
        let editing = self.view.editing && !self.editing.is_empty();
        let on = self.controls.controls.brush_on(editing);
        match self.controls.controls.stroke(on) {
            Some(StrokeEdge::Begin) => self.log.event("brush on: a stroke begins"),
            Some(StrokeEdge::End) => {
                let moves = self.controls.stroke.len();
                self.log.event(&format!("brush off: the stroke ends ({moves} vertex moves)"));
                if let Some(m) = self.controls.end_stroke() {
                    self.log.event(&m);
                }
            }
            None => {}
        }
        if let (true, Some(lens)) = (on, self.view.lens.clone()) {
            // The brush writes positions the frames in flight draw from.
            gpu.wait_idle()?;
            let camera = self.view.camera;
            match self.editing.brush(&gpu.ctx, &mut gpu.renderer, &lens, &camera) {
                Ok(Some(r)) => {
                    changed |= !r.is_empty();
                    let moves = r.indices().iter().zip(r.old_positions()).zip(r.new_positions());
                    self.controls.stroke.extend(moves.map(|((&i, &o), &n)| (i, o, n)));
                }
                Ok(None) => {}
                Err(e) => gpu_or_log(self, "brush", e)?,
            }
        }
        Ok(changed)
    }

    /// Does one action's effect; returns what the HUD says and whether the picture changed.
    fn carry_out(&mut self, gpu: &mut Gpu, effect: Effect, state_base: &Path) -> Result<(String, bool)> {
        match effect {
            Effect::Undo | Effect::Redo => {
                let redo = effect == Effect::Redo;
                if let Some(m) = self.controls.end_stroke() {
                    self.log.event(&m);
                }
                gpu.wait_idle()?;
                let r = &mut gpu.renderer;
                let moved = if redo { r.redo(&mut self.controls.undo)? } else { r.undo(&mut self.controls.undo)? };
                let word = if redo { "redo" } else { "undo" };
                let Some(n) = moved else { return Ok((format!("nothing to {word}"), false)) };
                gpu.renderer.invalidate_kept_view();
                self.editing.capture(&gpu.renderer)?;
                let left = if redo { self.controls.undo.redo_depth() } else { self.controls.undo.undo_depth() };
                Ok((format!("{word}: {n} vertices ({left} more)"), true))
            }
            Effect::Preset(i) => {
                let Some(region) = self.lens_region else { return Ok(("no lens region".into(), false)) };
                let tf = self.controls.tfs.get(i).ok_or_else(|| anyhow!("no preset {i}"))?.clone();
                gpu.wait_idle()?;
                gpu.renderer.set_region_transfer_function(&gpu.ctx, region, &tf)?;
                Ok((format!("lens: {}", self.controls.controls.preset_names()[i]), true))
            }
            Effect::LensScale(k) => {
                let (Some(lens), Some(base)) = (&mut self.view.lens, &self.controls.base_shape) else {
                    return Ok(("no lens".into(), false));
                };
                lens.shape = base.scaled(k);
                Ok((format!("lens size x{k:.2}"), true))
            }
            Effect::SwitchState { from, to } => {
                if let Some(m) = self.controls.end_stroke() {
                    self.log.event(&m);
                }
                let names = self.controls.controls.states().to_vec();
                let (from_path, to_path) =
                    (stage_path(state_base, Some(&names[from])), stage_path(state_base, Some(&names[to])));
                let saved = self.editing.save(&from_path)?;
                let loaded = if to_path.exists() {
                    gpu.wait_idle()?;
                    self.editing.load(&to_path)?;
                    self.editing.restore(&mut gpu.renderer)?;
                    self.editing.capture(&gpu.renderer)?;
                    gpu.renderer.invalidate_kept_view();
                    true
                } else {
                    false
                };
                // The strokes belong to the state they were made in.
                self.controls.undo = UndoLog::new(self.controls.undo.budget());
                let how = match (saved.is_some(), loaded) {
                    (_, true) => "loaded",
                    (true, false) => "new, from the last",
                    (false, false) => "new",
                };
                Ok((format!("state {} ({how})", names[to]), loaded))
            }
            Effect::Nothing(why) => Ok((why, false)),
        }
    }

    /// After the GPU side was rebuilt: the lens region's preset again (the
    /// lens size comes back with the next frame's lens).
    pub fn reapply_controls(&self, gpu: &mut Gpu) -> Result<()> {
        let i = self.controls.controls.preset();
        if let (Some(region), true) = (self.lens_region, i > 0) {
            gpu.renderer.set_region_transfer_function(&gpu.ctx, region, &self.controls.tfs[i])?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_have_their_own_files_beside_the_state() {
        let base = Path::new("/tmp/k/head.kiosk-state");
        assert_eq!(stage_path(base, None), base);
        assert_eq!(stage_path(base, Some("approach")), Path::new("/tmp/k/head.approach.kiosk-state"));
        assert_eq!(stage_path(Path::new("state"), Some("a")), Path::new("state.a"));
    }
}
