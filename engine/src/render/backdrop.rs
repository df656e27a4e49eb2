//! The kept view's backdrop (the third part of the incremental view): the
//! same view at full quality with the scene's lenses left out. A ray that
//! stays outside a lens's conservative footprint never enters the lens, so
//! there the backdrop is the picture itself: the pixels a moving lens
//! leaves are copied from it instead of raycast again, and a move costs
//! only the lens's new footprint.
//!
//! The backdrop fills while the view rests: a tile the kept view holds at
//! full quality outside every lens's footprint is copied from it, a tile
//! under a footprint is raycast with the lenses left out, within what the
//! refinement's pixel budget leaves once the kept view is complete. A
//! change of the view, or of any region that is not a lens (its pose,
//! transfer function or dataset), empties it; a lens's own changes do not
//! touch it. Only plain lenses are left out: a scene with selections keeps
//! no backdrop (their layers are drawn incrementally, frame after frame).

use glam::DMat4;

use crate::edit::PixelRect;
use crate::scene::Camera;

use super::renderer::{Method, Renderer};

/// What the backdrop holds.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct BackdropState {
    /// Per region: left out of the backdrop (a lens).
    pub(super) omitted: Vec<bool>,
    /// Per region: its mesh-to-patient transform when the backdrop was
    /// drawn (a lens's does not matter).
    poses: Vec<DMat4>,
    /// Per kept-view tile, row-major: the backdrop holds it at full quality.
    pub(super) fine: Vec<bool>,
}

impl BackdropState {
    pub(super) fn complete(&self) -> bool {
        self.fine.iter().all(|f| *f)
    }
}

impl Renderer {
    /// The regions a backdrop leaves out (every lens that is not the
    /// context), or `None` where the view keeps no backdrop: no lens, a
    /// selection in the scene, or a baseline method.
    pub(super) fn backdrop_omits(&self) -> Option<Vec<bool>> {
        if self.method != Method::Segmented || self.selection_count() > 0 {
            return None;
        }
        let last = self.regions.len().checked_sub(1)?;
        let omit: Vec<bool> = (self.regions.iter().enumerate())
            .map(|(i, r)| i < last && r.desc.lens.is_some() && r.deformed.is_none())
            .collect();
        omit.iter().any(|o| *o).then_some(omit)
    }

    /// An empty backdrop for the regions as they are now.
    pub(super) fn new_backdrop(&self, omitted: Vec<bool>, tiles: usize) -> BackdropState {
        let poses = self.regions.iter().map(|r| r.desc.mesh_to_patient).collect();
        BackdropState { omitted, poses, fine: vec![false; tiles] }
    }

    /// Whether `b` still shows the scene without its lenses: the same
    /// regions left out, and none of the others moved or changed since.
    pub(super) fn backdrop_current(&self, b: &BackdropState) -> bool {
        self.backdrop_omits().as_ref() == Some(&b.omitted)
            && (self.regions.iter().enumerate())
                .all(|(i, r)| b.omitted[i] || (!self.changed[i] && b.poses.get(i) == Some(&r.desc.mesh_to_patient)))
    }

    /// The union of the left-out lenses' conservative footprints at their
    /// present poses.
    pub(super) fn lens_footprints(&self, omitted: &[bool], camera: &Camera, size: (u32, u32)) -> PixelRect {
        (self.regions.iter().enumerate())
            .filter(|(i, _)| omitted.get(*i).copied().unwrap_or(false))
            .map(|(i, r)| self.region_footprint(i, r.desc.mesh_to_patient, camera, size))
            .fold(PixelRect::EMPTY, |u, r| u.union(&r))
    }
}
