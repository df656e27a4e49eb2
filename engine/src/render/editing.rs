//! Volume editing on a renderer: the brush applied over a stroke's lens
//! poses, undo and redo through the log, and the saved state of every
//! selection. Selection k is the k-th selection region (a region with a
//! deformable mesh) in priority order: `selection` arguments count
//! selections, not regions.
//!
//! The deformable positions live in host-visible GPU buffers, so undo, redo
//! and a loaded state write them straight back, bit for bit; the old
//! positions of the vertices a stroke moved come from the brush pass itself.

use crate::edit::{EditMode, ExpectedSelection, SelectionState, State, StateError, StrokeRecord, UndoError, UndoLog};
use crate::gpu::{Context, GpuError};
use crate::mesh::Mesh;
use crate::scene::{Camera, Lens};

use super::brush::{BrushIo, BrushPass, InsideTest};
use super::renderer::Renderer;

#[derive(Debug, thiserror::Error)]
pub enum EditError {
    /// A GPU failure; the message is the GPU layer's.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Undo(#[from] UndoError),
    #[error(transparent)]
    State(#[from] StateError),
    #[error("selection {selection}: expected one of the scene's {count} selections (0..{count})")]
    NoSelection { selection: usize, count: usize },
    #[error(
        "the depth inside test reads the brush's depth from the pre-pass, so the scene needs a lens region with the \
         stroke's shape ({shape}); it has none (use the analytic test, or add the lens as a [[region]])"
    )]
    NoLensRegion { shape: String },
    #[error("selection {selection}: the state is a {found} selection; expected {expected}, as in the scene")]
    Mode { selection: u32, expected: &'static str, found: &'static str },
    #[error("selection {selection}: {count} positions; expected {expected}, one per vertex of its mesh")]
    Positions { selection: usize, count: usize, expected: usize },
}

impl EditError {
    /// As a GPU error, for callers whose error type is the GPU layer's.
    pub fn into_gpu(self) -> GpuError {
        match self {
            EditError::Gpu(g) => g,
            other => GpuError::Limit(other.to_string()),
        }
    }
}

/// A brush application that moved nothing: the same one again would not.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct IdleBrush {
    selection: usize,
    lens: Lens,
    camera: Camera,
    size: (u32, u32),
    generation: u64,
}

/// The vertices a brush application moved, each with its position before.
pub type OldPositions = Vec<(u32, [f32; 3])>;

/// What [`Renderer::brush_with`] does with a brush held where its last
/// application moved nothing (the analytic test: the same lens, camera and
/// positions).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Repeat {
    /// Skips the pass: it would move nothing again. What a user holding
    /// the brush still gets.
    Skip,
    /// Runs the pass anyway (it moves nothing, so the image stays the
    /// skipped brush's): a benchmark timing the brush at work.
    Run,
}

/// What one stroke did.
#[derive(Clone, Debug)]
pub struct StrokeReport {
    /// The vertices it moved, their positions before and after: the undo step.
    pub record: StrokeRecord,
    /// GPU time of the brush at each pose (ms), where the device times it.
    pub brush_ms: Vec<f64>,
    /// GPU time of the pre-passes the depth test drew the lens with (ms).
    pub prepass_ms: Vec<f64>,
}

impl Renderer {
    /// How many selections the renderer holds.
    pub fn selection_count(&self) -> usize {
        self.regions.iter().filter(|r| r.deformed.is_some()).count()
    }

    /// The region index of selection `selection`.
    fn selection_region(&self, selection: usize) -> Result<usize, EditError> {
        self.regions
            .iter()
            .enumerate()
            .filter(|(_, r)| r.deformed.is_some())
            .nth(selection)
            .map(|(i, _)| i)
            .ok_or(EditError::NoSelection { selection, count: self.selection_count() })
    }

    /// What selection `selection` does.
    pub fn selection_mode(&self, selection: usize) -> Option<EditMode> {
        let i = self.selection_region(selection).ok()?;
        self.regions[i].desc.deformed.as_ref().map(|d| d.mode)
    }

    /// Whether a selection's kept mesh is the context's proxy (then the
    /// pre-pass draws only its deformable copy).
    pub fn selection_shares_proxy(&self, selection: usize) -> Option<bool> {
        let i = self.selection_region(selection).ok()?;
        Some(self.regions[i].kept_shared)
    }

    /// The kept (original) mesh of a selection, in its own space.
    pub fn selection_mesh(&self, selection: usize) -> Option<&Mesh> {
        let i = self.selection_region(selection).ok()?;
        Some(&self.regions[i].desc.mesh)
    }

    /// The kept (original) mesh positions of a selection.
    pub fn original_positions(&self, selection: usize) -> Option<&[[f32; 3]]> {
        self.selection_mesh(selection).map(|m| m.positions.as_slice())
    }

    /// Applies the lens once as a brush to `selection` and returns the
    /// moved vertices' old positions, as the brush pass gathered them. The
    /// depth test reads the interval layer of lens region `lens_region` as
    /// the last frame or pre-pass left it, which must have used `camera`.
    /// A brush held where it last moved nothing is skipped
    /// ([`Repeat::Skip`]).
    pub fn brush(
        &mut self,
        ctx: &Context,
        selection: usize,
        lens: &Lens,
        lens_region: Option<usize>,
        camera: &Camera,
        test: InsideTest,
    ) -> Result<Vec<(u32, [f32; 3])>, EditError> {
        let applied = self.brush_with(ctx, selection, lens, lens_region, camera, test, Repeat::Skip)?;
        Ok(applied.unwrap_or_default())
    }

    /// [`Renderer::brush`], with the choice of what a brush held where it
    /// last moved nothing does; `None` when its pass was skipped.
    #[allow(clippy::too_many_arguments)]
    pub fn brush_with(
        &mut self,
        ctx: &Context,
        selection: usize,
        lens: &Lens,
        lens_region: Option<usize>,
        camera: &Camera,
        test: InsideTest,
        repeat: Repeat,
    ) -> Result<Option<OldPositions>, EditError> {
        let index = self.selection_region(selection)?;
        if test == InsideTest::Depth && lens_region.is_none_or(|l| l >= self.regions.len()) {
            return Err(EditError::NoLensRegion { shape: format!("{:?}", lens.shape) });
        }
        // The analytic brush is a pure function of the lens, the camera and
        // the positions: applied again where its last application moved
        // nothing, it moves nothing again, so it need not run (a brush held
        // still costs nothing). The depth test reads a layer that may have
        // changed since, so it always runs.
        let generation = self.regions[index].footprint.as_ref().map_or(0, |f| f.generation());
        let key = IdleBrush { selection, lens: lens.clone(), camera: *camera, size: self.size(), generation };
        if repeat == Repeat::Skip && test == InsideTest::Analytic && self.idle_brush.as_ref() == Some(&key) {
            if let Some(b) = self.brush.as_mut() {
                b.last_ms = None;
            }
            return Ok(None);
        }
        if self.brush.is_none() {
            self.brush = Some(BrushPass::new(ctx)?);
        }
        let region = &self.regions[index];
        let positions = region.deformed.as_ref().expect("a selection region");
        let io = BrushIo {
            positions,
            vertex_count: region.desc.mesh.positions.len() as u32,
            mesh_to_patient: region.desc.mesh_to_patient,
            lens,
            camera,
            test,
            layers: &self.targets.layers,
            lens_layer: lens_region.unwrap_or(0) as u32,
        };
        let old = self.brush.as_mut().expect("built above").apply(ctx, &io)?;
        // The footprint learns where the moved vertices went.
        let region = &mut self.regions[index];
        let bytes = region.deformed.as_ref().and_then(|b| b.mapped()).unwrap_or(&[]);
        let f = |i: usize| f32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let moved: Vec<(u32, [f32; 3])> = old
            .iter()
            .filter(|(v, _)| bytes.len() >= 12 * (*v as usize + 1))
            .map(|&(v, _)| {
                let at = 12 * v as usize;
                (v, [f(at), f(at + 4), f(at + 8)])
            })
            .collect();
        if let Some(fp) = region.footprint.as_mut() {
            fp.moved(&region.desc.mesh, &moved);
        }
        self.idle_brush = (old.is_empty() && test == InsideTest::Analytic).then_some(key);
        Ok(Some(old))
    }

    /// The lens region the depth test draws a stroke's lens with: the
    /// first whose shape is the stroke's.
    pub fn lens_region_for(&self, lens: &Lens) -> Option<usize> {
        self.regions.iter().position(|r| r.desc.lens.as_ref().is_some_and(|l| l.shape == lens.shape))
    }

    /// A stroke: the brush at each of `lenses` in turn on `selection`, each
    /// pose working on the surface the last one left. The depth test first
    /// moves the scene's lens region of the same shape to the pose and
    /// draws the pre-pass (it stays at the last pose). The record holds
    /// every vertex the stroke moved, once, with its position before the
    /// stroke and after it.
    pub fn apply_stroke(
        &mut self,
        ctx: &Context,
        selection: usize,
        lenses: &[Lens],
        camera: &Camera,
        test: InsideTest,
    ) -> Result<StrokeReport, EditError> {
        self.selection_region(selection)?;
        let mut old: Vec<(u32, [f32; 3])> = Vec::new();
        let mut brush_ms = Vec::new();
        let mut prepass_ms = Vec::new();
        for lens in lenses {
            let lens_region = match test {
                InsideTest::Analytic => None,
                InsideTest::Depth => {
                    let l = self
                        .lens_region_for(lens)
                        .ok_or_else(|| EditError::NoLensRegion { shape: format!("{:?}", lens.shape) })?;
                    self.set_lens(l, lens)?;
                    prepass_ms.extend(self.prepass_only(ctx, camera)?);
                    Some(l)
                }
            };
            old.extend(self.brush(ctx, selection, lens, lens_region, camera, test)?);
            brush_ms.extend(self.last_edit_ms());
        }
        let after = self.selection_positions(selection).expect("checked above");
        let record = StrokeRecord::from_old_positions(selection as u32, old, &after)?;
        Ok(StrokeReport { record, brush_ms, prepass_ms })
    }

    /// Applies a stroke and pushes its record onto `log`.
    pub fn apply_stroke_logged(
        &mut self,
        ctx: &Context,
        selection: usize,
        lenses: &[Lens],
        camera: &Camera,
        test: InsideTest,
        log: &mut UndoLog,
    ) -> Result<StrokeReport, EditError> {
        let report = self.apply_stroke(ctx, selection, lenses, camera, test)?;
        log.push(report.record.clone());
        Ok(report)
    }

    /// Undoes the last stroke in `log`: its vertices return to their
    /// positions before it, bit for bit. `None` when there is nothing to undo.
    pub fn undo(&mut self, log: &mut UndoLog) -> Result<Option<usize>, EditError> {
        self.step(log, false)
    }

    /// Redoes the last undone stroke; `None` when there is nothing to redo.
    pub fn redo(&mut self, log: &mut UndoLog) -> Result<Option<usize>, EditError> {
        self.step(log, true)
    }

    fn step(&mut self, log: &mut UndoLog, redo: bool) -> Result<Option<usize>, EditError> {
        let next = if redo { log.peek_redo() } else { log.peek_undo() };
        let Some(selection) = next.map(|r| r.selection() as usize) else { return Ok(None) };
        let mut positions = self.positions_of(selection)?;
        let moved = if redo { log.apply_redo(&mut positions)? } else { log.apply_undo(&mut positions)? };
        let moved = moved.map(|r| r.len());
        self.set_selection_positions(selection, &positions)?;
        Ok(moved)
    }

    fn positions_of(&self, selection: usize) -> Result<Vec<[f32; 3]>, EditError> {
        self.selection_positions(selection).ok_or(EditError::NoSelection { selection, count: self.selection_count() })
    }

    /// GPU time of the last brush application, in milliseconds.
    pub fn last_edit_ms(&self) -> Option<f64> {
        self.brush.as_ref().and_then(|b| b.last_ms)
    }

    /// A selection's current deformable positions.
    pub fn selection_positions(&self, selection: usize) -> Option<Vec<[f32; 3]>> {
        let i = self.selection_region(selection).ok()?;
        let bytes = self.regions[i].deformed.as_ref()?.mapped()?;
        let f = |c: &[u8], i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
        Some(bytes.chunks_exact(12).map(|c| [f(c, 0), f(c, 4), f(c, 8)]).collect())
    }

    /// Replaces a selection's deformable positions (undo, redo, a loaded state).
    pub fn set_selection_positions(&mut self, selection: usize, positions: &[[f32; 3]]) -> Result<(), EditError> {
        let i = self.selection_region(selection)?;
        let region = &mut self.regions[i];
        let expected = region.desc.mesh.positions.len();
        if positions.len() != expected {
            return Err(EditError::Positions { selection, count: positions.len(), expected });
        }
        let bytes: Vec<u8> = positions.iter().flat_map(|v| v.iter().flat_map(|c| c.to_le_bytes())).collect();
        region.deformed.as_mut().expect("a selection region").write(0, &bytes)?;
        if let Some(fp) = region.footprint.as_mut() {
            fp.set_positions(&region.desc.mesh, positions);
        }
        Ok(())
    }

    /// What a saved state must have been made for: each selection's id
    /// (its index), vertex count and original mesh's hash.
    pub fn expected_selections(&self) -> Vec<ExpectedSelection> {
        (0..self.selection_count())
            .map(|k| {
                let r = &self.regions[self.selection_region(k).expect("k < count")];
                ExpectedSelection {
                    id: k as u32,
                    vertex_count: r.desc.mesh.positions.len() as u32,
                    mesh_hash: r.kept_hash,
                }
            })
            .collect()
    }

    /// The editing state of every selection, for `edit::save_state`.
    pub fn editing_state(&self) -> Result<State, EditError> {
        let mut selections = Vec::new();
        for (k, e) in self.expected_selections().into_iter().enumerate() {
            let desc = &self.regions[self.selection_region(k)?].desc;
            let current = self.positions_of(k)?;
            let mode = desc.deformed.as_ref().expect("a selection region").mode;
            selections.push(SelectionState::capture_with_hash(
                e.id,
                mode,
                e.mesh_hash,
                &desc.mesh.positions,
                &current,
            )?);
        }
        Ok(State::new(selections)?)
    }

    /// Puts a state onto the selections: all of it or, on any mismatch
    /// (ids, vertex counts, mesh hashes, modes), nothing. Selections the
    /// state does not hold keep their positions.
    pub fn restore_state(&mut self, state: &State) -> Result<(), EditError> {
        let expected = self.expected_selections();
        let mut writes = Vec::new();
        for s in state.selections() {
            let k = s.id() as usize;
            let Some(e) = expected.get(k) else {
                return Err(EditError::NoSelection { selection: k, count: expected.len() });
            };
            if s.expected() != *e {
                return Err(EditError::State(StateError::Selection {
                    id: s.id(),
                    field: "mesh".into(),
                    expected: format!("{} vertices, hash {:016x}", e.vertex_count, e.mesh_hash),
                    found: format!("{} vertices, hash {:016x}", s.vertex_count(), s.mesh_hash()),
                }));
            }
            let mode = self.selection_mode(k).expect("k < count");
            if s.mode() != mode {
                return Err(EditError::Mode { selection: s.id(), expected: mode.name(), found: s.mode().name() });
            }
            let original = self.original_positions(k).expect("k < count");
            writes.push((k, s.positions(original)?));
        }
        for (k, p) in writes {
            self.set_selection_positions(k, &p)?;
        }
        Ok(())
    }
}
