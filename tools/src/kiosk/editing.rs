//! The kiosk's editing: while the left hand is raised (or the mouse's edit
//! button held) the lens is a brush on the scene's first selection; the
//! state of every selection is mirrored on the CPU after each application,
//! so a lost device loses nothing (and the mouse pick sees the edited
//! surface); it is saved atomically (edit::save_state) on the save chord
//! and at exit, into the current stage's file, and reloaded at the next
//! start.

use std::path::Path;

use anyhow::Result;
use loupe_engine::edit::{load_state, mesh_hash, save_state, EditMode, ExpectedSelection, State, StrokeRecord};
use loupe_engine::gpu::Context;
use loupe_engine::render::{InsideTest, RegionDesc, Renderer};
use loupe_engine::scene::{Camera, Lens};

pub struct Editing {
    /// Per selection, in order: its mode and what a state must be made for.
    selections: Vec<(EditMode, ExpectedSelection)>,
    /// The CPU mirror of the GPU's deformable positions (`None`: unedited).
    state: Option<State>,
    /// Brush applications since the start, and vertices they moved.
    pub applications: u64,
    pub moved: u64,
    /// Each selection's deformed positions as last captured (`None`: unedited).
    deformed: Vec<Option<Vec<[f32; 3]>>>,
}

impl Editing {
    /// The scene's selection regions (those with a deformable mesh), in order.
    pub fn new(regions: &[RegionDesc]) -> Editing {
        let selections = regions
            .iter()
            .filter_map(|r| r.deformed.as_ref().map(|d| (r, d.mode)))
            .enumerate()
            .map(|(id, (r, mode))| {
                let e = ExpectedSelection {
                    id: id as u32,
                    vertex_count: r.mesh.positions.len() as u32,
                    mesh_hash: mesh_hash(&r.mesh.positions, &r.mesh.indices),
                };
                (mode, e)
            })
            .collect();
        Editing { selections, state: None, applications: 0, moved: 0, deformed: Vec::new() }
    }

    pub fn is_empty(&self) -> bool {
        self.selections.is_empty()
    }

    /// The mode of the selection the brush edits (the first).
    pub fn mode(&self) -> Option<EditMode> {
        self.selections.first().map(|s| s.0)
    }

    /// One brush application at `lens` on the first selection, mirrored.
    /// The analytic inside test: the lens's layer of a frame still in
    /// flight is not this pose's. The caller has waited for its frames.
    /// Returns what it moved, for the stroke's undo record.
    pub fn brush(
        &mut self,
        ctx: &Context,
        renderer: &mut Renderer,
        lens: &Lens,
        camera: &Camera,
    ) -> Result<Option<StrokeRecord>> {
        if self.is_empty() {
            return Ok(None);
        }
        let report = renderer.apply_stroke(ctx, 0, std::slice::from_ref(lens), camera, InsideTest::Analytic)?;
        self.applications += 1;
        self.moved += report.record.len() as u64;
        if !report.record.is_empty() {
            self.capture(renderer)?;
        }
        Ok(Some(report.record))
    }

    /// Copies the renderer's current positions to the CPU mirror.
    pub fn capture(&mut self, renderer: &Renderer) -> Result<()> {
        if !self.is_empty() {
            self.state = Some(renderer.editing_state()?);
            self.deformed = (0..self.selections.len()).map(|i| renderer.selection_positions(i)).collect();
        }
        Ok(())
    }

    /// The erase selections' deformed positions, by selection index, as last captured.
    pub fn erased(&self) -> impl Iterator<Item = (usize, &[[f32; 3]])> {
        self.deformed.iter().enumerate().filter_map(|(i, d)| match (d, self.selections.get(i)) {
            (Some(d), Some((EditMode::Erase, _))) => Some((i, d.as_slice())),
            _ => None,
        })
    }

    /// Puts the CPU mirror on the GPU (a rebuilt renderer, a loaded state).
    pub fn restore(&self, renderer: &mut Renderer) -> Result<()> {
        if let Some(s) = &self.state {
            renderer.restore_state(s)?;
        }
        Ok(())
    }

    /// Saves atomically; returns the file's size. Unedited, nothing is written.
    pub fn save(&self, path: &Path) -> Result<Option<usize>> {
        match &self.state {
            Some(s) => Ok(Some(save_state(path, s)?)),
            None => Ok(None),
        }
    }

    /// Loads a state saved for these selections (and their modes); on any
    /// error nothing changes.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let expected: Vec<ExpectedSelection> = self.selections.iter().map(|s| s.1).collect();
        let state = load_state(path, &expected)?;
        for s in state.selections() {
            let mode = self.selections[s.id() as usize].0;
            if s.mode() != mode {
                anyhow::bail!(
                    "{}: selection {} is {} in the state but {} in the scene",
                    path.display(),
                    s.id(),
                    s.mode().name(),
                    mode.name()
                );
            }
        }
        self.state = Some(state);
        Ok(())
    }
}
