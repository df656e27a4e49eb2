//! The editing state on the CPU side: every selection region's deformable
//! positions, copied from the GPU when a state is saved and after edits, so
//! a lost device loses nothing; saved atomically (edit::save_state) on the
//! save chord and at exit, and reloaded at the next start of the scene.

use std::path::Path;

use anyhow::Result;
use loupe_engine::edit::{load_state, mesh_hash, save_state, EditMode, ExpectedSelection, SelectionState, State};
use loupe_engine::render::{RegionDesc, Renderer};

struct Selection {
    region: usize,
    id: u32,
    mode: EditMode,
    original: Vec<[f32; 3]>,
    hash: u64,
    current: Vec<[f32; 3]>,
}

pub struct Editing {
    selections: Vec<Selection>,
}

impl Editing {
    /// The scene's selection regions (those with a deformable mesh), ids in region order.
    pub fn new(regions: &[RegionDesc]) -> Editing {
        let selections = regions
            .iter()
            .enumerate()
            .filter_map(|(region, r)| {
                let current = r.deformed.clone()?;
                // A clear transfer function erases what the selection holds.
                let mode = if r.tf.transparent_below().is_none() { EditMode::Erase } else { EditMode::Select };
                Some((region, r, mode, current))
            })
            .enumerate()
            .map(|(id, (region, r, mode, current))| Selection {
                region,
                id: id as u32,
                mode,
                hash: mesh_hash(&r.mesh.positions, &r.mesh.indices),
                original: r.mesh.positions.clone(),
                current,
            })
            .collect();
        Editing { selections }
    }

    pub fn is_empty(&self) -> bool {
        self.selections.is_empty()
    }

    /// The mode of the selection the lens edits (the first).
    pub fn mode(&self) -> Option<EditMode> {
        self.selections.first().map(|s| s.mode)
    }

    fn expected(&self) -> Vec<ExpectedSelection> {
        self.selections
            .iter()
            .map(|s| ExpectedSelection { id: s.id, vertex_count: s.original.len() as u32, mesh_hash: s.hash })
            .collect()
    }

    /// Copies the renderer's current positions to the CPU side.
    pub fn capture(&mut self, renderer: &Renderer) {
        for s in &mut self.selections {
            if let Some(p) = renderer.selection_positions(s.region) {
                s.current = p;
            }
        }
    }

    /// Puts the CPU side's positions on the GPU (a rebuilt renderer, a loaded state).
    pub fn restore(&self, renderer: &mut Renderer) -> Result<()> {
        for s in &self.selections {
            renderer.set_selection_positions(s.region, &s.current)?;
        }
        Ok(())
    }

    /// Saves atomically; returns the file's size.
    pub fn save(&self, path: &Path) -> Result<usize> {
        let states = self
            .selections
            .iter()
            .map(|s| SelectionState::capture_with_hash(s.id, s.mode, s.hash, &s.original, &s.current))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(save_state(path, &State::new(states)?)?)
    }

    /// Loads a state saved for these selections; on any error nothing changes.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let state = load_state(path, &self.expected())?;
        let mut next = Vec::new();
        for s in &self.selections {
            let saved =
                state.selection(s.id).ok_or_else(|| anyhow::anyhow!("{}: no selection {}", path.display(), s.id))?;
            next.push(saved.positions(&s.original)?);
        }
        for (s, p) in self.selections.iter_mut().zip(next) {
            s.current = p;
        }
        Ok(())
    }
}
