//! The kept view (the kiosk's 3D view, the incremental half of
//! `Renderer`): a full-size RGBA32F image that holds the picture on
//! screen, so that a frame raycasts only the pixels that changed since the
//! last one and keeps every other.
//!
//! What changes a pixel: a lens's move (the union of its mesh's bounding
//! box projected with the old pose and with the new one: a conservative
//! footprint), a region's transfer function or dataset (its hull's
//! footprint), a brush stroke (the selection's redrawn rectangle, which
//! `edit::Footprint` already bounds). A camera, size or quality change
//! changes every pixel. The change is drawn at the controller's level
//! (fewer samples, and outside editing scenes a lower resolution blitted
//! up into the kept image); the kept image is then refined back to full
//! quality [`TILE`]-pixel tiles at a time, as many as the caller's pixel
//! budget allows, so no frame ever waits for a whole full-quality image.
//! A lens's trail is copied from the backdrop where it holds it
//! (`backdrop.rs`: the view without its lenses, filled at rest), so a
//! moving lens costs only its new footprint. At rest, once every tile of
//! the kept view and of the backdrop is at full quality, nothing is
//! raycast.
//!
//! Reads and writes only the renderer's own images (the kept image, the
//! output, the layers); the caller composes [`Renderer::kept_image`].

use std::sync::Arc;

use ash::vk;
use glam::DMat4;

use crate::edit::{PixelRect, ScreenProjection};
use crate::gpu::{Context, GpuError, Image, ImageDesc, ImageState, PassImages, SavedStates, Timestamps};
use crate::scene::{Camera, Quality};

use super::backdrop::BackdropState;
use super::plan::{vk_rect, FramePlan, Layers, ProxyDetail, Target};
use super::raycast::OUTPUT_FORMAT;
use super::readback::{decode_rgba32f, record_copy_to_host};
use super::renderer::{RecordedView, Renderer};
use super::uniforms::prepass_push;

/// Side of the square tiles the kept view is refined in, in pixels: small
/// enough that one tile over the densest part of a head CT is a fraction
/// of a 33 ms budget on two CPU cores (a 64-pixel tile there took
/// 100–380 ms).
pub const TILE: u32 = 16;

/// One plan of a kept-view frame: the plan, the blit from the output into
/// the kept image that follows it (source, destination), its raycast's label.
type Part = (FramePlan, Option<(PixelRect, PixelRect)>, &'static str);

/// The kept image and what it holds.
pub(super) struct Kept {
    pub(super) image: Image,
    /// The view without its lenses (`backdrop.rs`), made on first need.
    pub(super) backdrop: Option<Image>,
    pub(super) state: Option<KeptState>,
}

/// What the kept image holds: the view it was drawn for, each region's
/// pose then, and which tiles are at full quality.
#[derive(Clone, Debug)]
pub(super) struct KeptState {
    camera: Camera,
    size: (u32, u32),
    quality: Quality,
    poses: Vec<DMat4>,
    /// Per tile, row-major: every pixel of it is at full quality.
    fine: Vec<bool>,
    /// The tiles in the order they are refined ([`refine_order`]), shared
    /// by every state of the same size (a turn makes a new state a frame).
    order: Arc<[u32]>,
    /// The renderer's pre-pass count right after this frame's and the
    /// pixels it drew, when that drew this view's layers over every pixel
    /// then left to refine and was the frame's last
    /// ([`Layers::DrawWithin`]): a later rest frame of the view reuses them
    /// while the count is unchanged.
    layers: Option<(u64, PixelRect)>,
    /// Every pixel not at full quality lies in this rectangle (empty: none
    /// does), where that is known to the pixel.
    coarse_within: Option<PixelRect>,
    /// A whole-view change drawn at a lower resolution and not yet blitted
    /// into the kept image (source in the output, destination): the next
    /// frame that does not redraw everything does it first, so a rotation
    /// never pays for it.
    pending: Option<(PixelRect, PixelRect)>,
    /// What the backdrop holds, where the scene keeps one.
    backdrop: Option<BackdropState>,
}

/// What the next view frame must draw again, before its level is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewChange {
    /// The camera, the view's size or the quality changed, or nothing is
    /// kept yet: every pixel.
    pub whole: bool,
    /// The pixels to draw again (every pixel when `whole`).
    pub rect: PixelRect,
    /// The part of `rect` drawn at the controller's level: the lenses'
    /// new footprints (then the trail is drawn at full quality, so the
    /// picture outside the footprint is at full quality while it moves).
    pub level_rect: PixelRect,
    /// At full quality, as up to four strips: the bounds of the old
    /// footprints and of every pixel not yet at full quality, outside
    /// `level_rect` (the trail a moving lens leaves, and what an earlier
    /// frame left coarse around it).
    pub trail: [PixelRect; 4],
    /// `level_rect` and `trail` are split so: once drawn, every pixel not
    /// at full quality lies in `level_rect`.
    pub split: bool,
    /// Pixels of the view in tiles not yet at full quality.
    pub coarse_px: u64,
    /// The trail is copied from the backdrop, not raycast: it costs no
    /// raycast.
    pub trail_copied: bool,
}

/// The level the changed pixels are drawn at: a resolution scale per side
/// and the quality (the scene's, with a longer step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewLevel {
    pub scale: f64,
    pub quality: Quality,
}

/// One view frame: the camera, the full quality the kept view converges
/// to, the view's size, the level of the changed pixels, and how many
/// full-quality pixels of refinement the frame may draw besides.
pub struct ViewRequest<'a> {
    pub camera: &'a Camera,
    pub quality: &'a Quality,
    pub size: (u32, u32),
    pub level: ViewLevel,
    pub refine_px: u64,
    /// Draw a moving lens's trail at full quality ([`ViewChange::trail`]);
    /// if not, all of the change at the level.
    pub trail: bool,
}

/// What a recorded view frame raycasts, for the quality controller.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewWork {
    pub whole: bool,
    /// View pixels drawn at the level (the change's area).
    pub level_px: u64,
    /// Pixels raycast for them (fewer at a lower resolution).
    pub level_render_px: u64,
    /// Full-quality pixels raycast besides: refined tiles, brush strokes,
    /// the backdrop's.
    pub full_px: u64,
    /// Of `full_px`, those raycast into the backdrop.
    pub backdrop_px: u64,
    /// Pixels copied from the backdrop (a moving lens's trail).
    pub copied_px: u64,
    /// Once it ran, every pixel of the view is at full quality.
    pub complete: bool,
    /// Once it ran, nothing is left to draw while nothing changes: the
    /// view is complete and so is its backdrop, if it keeps one.
    pub idle: bool,
    /// Once it ran, at most this many pixels outside the change as drawn
    /// at its level are not at full quality (0: every pixel outside it is
    /// at full quality, to the pixel).
    pub coarse_outside_px: u64,
    /// The picture is the top-left part of this size of the renderer's
    /// output (a whole-view change at a lower resolution, to be scaled
    /// up), not the kept image.
    pub in_output: Option<(u32, u32)>,
    /// The bounds of the kept image's pixels it wrote.
    pub drawn: PixelRect,
    /// Its refinement reused the layers an earlier rest frame of the view
    /// drew (no pre-pass).
    pub layers_reused: bool,
}

fn tiles_of((w, h): (u32, u32)) -> (u32, u32) {
    (w.div_ceil(TILE), h.div_ceil(TILE))
}

fn tile_rect(i: usize, (w, h): (u32, u32)) -> PixelRect {
    let cols = tiles_of((w, h)).0 as usize;
    let (x, y) = ((i % cols) as u32 * TILE, (i / cols) as u32 * TILE);
    PixelRect { x0: x, y0: y, x1: (x + TILE).min(w), y1: (y + TILE).min(h) }
}

/// `r` scaled from a `from`-sized image to a `to`-sized one, rounded
/// outward, within `to`.
fn scale_rect(r: PixelRect, from: (u32, u32), to: (u32, u32)) -> PixelRect {
    let (sx, sy) = (to.0 as f64 / from.0 as f64, to.1 as f64 / from.1 as f64);
    let lo = |v: u32, s: f64| (v as f64 * s).floor() as u32;
    let hi = |v: u32, s: f64, n: u32| ((v as f64 * s).ceil() as u32).min(n);
    PixelRect { x0: lo(r.x0, sx), y0: lo(r.y0, sy), x1: hi(r.x1, sx, to.0), y1: hi(r.y1, sy, to.1) }
}

impl Renderer {
    /// Gives the renderer a kept view (for the kiosk): from then on
    /// [`Renderer::record_kept_view`] draws only what changed.
    pub fn keep_view(&mut self, ctx: &Context) -> Result<(), GpuError> {
        if self.kept.is_some() {
            return Ok(());
        }
        let image = Image::new(ctx, "view.kept", self.kept_desc())?;
        self.kept = Some(Kept { image, backdrop: None, state: None });
        Ok(())
    }

    /// The kept image's (and its backdrop's) description: the renderer's
    /// size, the output's format.
    fn kept_desc(&self) -> ImageDesc {
        let (width, height) = self.size();
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT
            | vk::ImageUsageFlags::TRANSFER_SRC
            | vk::ImageUsageFlags::TRANSFER_DST;
        ImageDesc {
            kind: vk::ImageType::TYPE_2D,
            view: vk::ImageViewType::TYPE_2D,
            extent: vk::Extent3D { width, height, depth: 1 },
            layers: 1,
            format: OUTPUT_FORMAT,
            usage,
        }
    }

    /// Makes the backdrop's image where the scene keeps one and it is not
    /// made yet (a scene without lenses never pays for it).
    fn ensure_backdrop(&mut self, ctx: &Context) -> Result<(), GpuError> {
        if self.backdrop_omits().is_none() || self.kept.as_ref().is_none_or(|k| k.backdrop.is_some()) {
            return Ok(());
        }
        let image = Image::new(ctx, "view.backdrop", self.kept_desc())?;
        if let Some(k) = &mut self.kept {
            k.backdrop = Some(image);
        }
        Ok(())
    }

    /// Forgets what the kept view holds, so the next frame draws every
    /// pixel again (at the controller's level, then refined): for changes
    /// whose pixels it cannot bound, such as an undo or a loaded state.
    pub fn invalidate_kept_view(&mut self) {
        if let Some(k) = &mut self.kept {
            k.state = None;
        }
    }

    /// The kept view's image (RGBA32F, premultiplied, row 0 at the top):
    /// its top-left view-sized part is the picture.
    pub fn kept_image(&self) -> Option<&Image> {
        self.kept.as_ref().map(|k| &k.image)
    }

    /// Region `i`'s conservative footprint with mesh-to-patient `pose`.
    pub(super) fn region_footprint(&self, i: usize, pose: DMat4, camera: &Camera, (w, h): (u32, u32)) -> PixelRect {
        let far = self.far_distance(camera);
        let clip = prepass_push(pose, camera, w, h, far).index_to_clip;
        let corners = self.regions[i].corners.map(|c| c.as_vec3().to_array());
        ScreenProjection { clip, width: w, height: h }.pixels_of(corners)
    }

    /// What the next kept-view frame with this camera, size and full
    /// quality must draw again. Changes nothing.
    pub fn view_change(&self, camera: &Camera, size: (u32, u32), quality: &Quality) -> ViewChange {
        let whole = PixelRect::full(size.0, size.1);
        let kept = self.kept.as_ref().and_then(|k| k.state.as_ref());
        let Some(k) = kept.filter(|k| k.camera == *camera && k.size == size && k.quality == *quality) else {
            let none = [PixelRect::EMPTY; 4];
            let coarse_px = whole.area();
            let trail_copied = false;
            return ViewChange {
                whole: true,
                rect: whole,
                level_rect: whole,
                trail: none,
                split: false,
                coarse_px,
                trail_copied,
            };
        };
        let (mut rect, mut new, mut old_rect) = (PixelRect::EMPTY, PixelRect::EMPTY, PixelRect::EMPTY);
        for (i, r) in self.regions.iter().enumerate() {
            let pose = r.desc.mesh_to_patient;
            if k.poses.get(i) != Some(&pose) {
                let old = k.poses.get(i).copied().unwrap_or(pose);
                let now = self.region_footprint(i, pose, camera, size);
                let before = self.region_footprint(i, old, camera, size);
                rect = rect.union(&before).union(&now);
                old_rect = old_rect.union(&before);
                new = new.union(&now);
            } else if self.changed[i] {
                let now = self.region_footprint(i, pose, camera, size);
                rect = rect.union(&now);
                new = new.union(&now);
            }
        }
        let coarse_px = k.fine.iter().enumerate().filter(|(_, f)| !**f).map(|(i, _)| tile_rect(i, size).area()).sum();
        // The trail: the old footprints and the coarse pixels, outside the
        // new footprints. Afterwards every coarse pixel is in those.
        let (level_rect, trail, split) = match k.coarse_within {
            Some(coarse) if !rect.is_empty() => {
                let outer = old_rect.union(&coarse);
                (new, strips(outer, outer.intersect(&new)), true)
            }
            _ => (rect, [PixelRect::EMPTY; 4], false),
        };
        let trail_copied = split && self.backdrop_holds(k, &trail);
        ViewChange { whole: false, rect, level_rect, trail, split, coarse_px, trail_copied }
    }

    /// Whether the kept view's backdrop is current and holds every tile
    /// `rects` touch at full quality.
    fn backdrop_holds(&self, k: &KeptState, rects: &[PixelRect]) -> bool {
        let Some(b) = k.backdrop.as_ref().filter(|b| self.backdrop_current(b)) else { return false };
        (b.fine.iter().enumerate())
            .all(|(i, f)| *f || rects.iter().all(|r| r.intersect(&tile_rect(i, k.size)).is_empty()))
    }

    /// Records one kept-view frame into `cmd` (see the module's notes):
    /// the refined tiles and brush strokes at full quality, then the
    /// change at its level, into the kept image; `timestamps` (reset by
    /// the caller) time each pass. Hand the view to
    /// [`Renderer::view_submitted`].
    pub fn record_kept_view(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        req: &ViewRequest,
        timestamps: Option<&Timestamps>,
    ) -> Result<(RecordedView, ViewWork), GpuError> {
        self.ensure_backdrop(ctx)?;
        let Some(kept) = &self.kept else {
            return Err(GpuError::Limit("record_kept_view needs Renderer::keep_view first".into()));
        };
        let (w, h) = req.size;
        let (rw, rh) = self.size();
        if w == 0 || h == 0 || w > rw || h > rh {
            return Err(GpuError::Limit(format!("a view of {w}×{h} pixels does not fit this renderer's {rw}×{rh}")));
        }
        let mut change = self.view_change(req.camera, req.size, req.quality);
        if !req.trail {
            (change.level_rect, change.trail, change.split) = (change.rect, [PixelRect::EMPTY; 4], false);
            change.trail_copied = false;
        }
        let pending = kept.state.as_ref().and_then(|s| s.pending).filter(|_| !change.whole);
        let mut state = match &kept.state {
            Some(s) if !change.whole => KeptState { pending: None, ..s.clone() },
            _ => {
                let (cols, rows) = tiles_of(req.size);
                KeptState {
                    camera: *req.camera,
                    size: req.size,
                    quality: *req.quality,
                    poses: Vec::new(),
                    fine: vec![false; (cols * rows) as usize],
                    order: (kept.state.as_ref().filter(|s| s.size == req.size))
                        .map_or_else(|| refine_order((cols, rows)).into(), |s| s.order.clone()),
                    layers: None,
                    pending: None,
                    coarse_within: None,
                    backdrop: None,
                }
            }
        };
        let tiles = state.fine.len();
        state.backdrop = match (self.backdrop_omits(), state.backdrop.take()) {
            (None, _) => None,
            (Some(_), Some(b)) if self.backdrop_current(&b) => Some(b),
            (Some(omit), _) => Some(self.new_backdrop(omit, tiles)),
        };
        state.poses = self.regions.iter().map(|r| r.desc.mesh_to_patient).collect();
        let level = req.level;
        let full_level = level.scale >= 1.0 && level.quality == *req.quality;
        // An editing scene draws its change at full resolution: a second
        // projection would make every selection's layer start afresh.
        let selections = self.selection_count() > 0;
        let scale = if change.whole || !selections { level.scale.clamp(1e-3, 1.0) } else { 1.0 };
        let change_rect = change.level_rect;
        let split = change.split;
        let small = (
            (w as f64 * scale).round().clamp(1.0, w as f64) as u32,
            (h as f64 * scale).round().clamp(1.0, h as f64) as u32,
        );
        // The kept pixels the change at its level writes: scaled up from a
        // smaller image, its rectangle rounded outward.
        let level_dst = if change_rect.is_empty() || full_level {
            PixelRect::EMPTY
        } else if small == req.size {
            change_rect
        } else {
            scale_rect(scale_rect(change_rect, req.size, small), small, req.size)
        };

        let trail: Vec<PixelRect> = change.trail.iter().copied().filter(|r| !r.is_empty()).collect();
        // The trail copied from the backdrop, or raycast at full quality.
        let (copies, mut full_rects) = if change.trail_copied { (trail, Vec::new()) } else { (Vec::new(), trail) };
        if full_level && !change_rect.is_empty() {
            full_rects.push(change_rect);
        }
        // Refinement: the coarse tiles the change does not draw, in
        // `refine_order` (spread over the view, so a piece of the budget's
        // pixels costs about that share of the whole view wherever the
        // head lies), as many as the budget allows; a row's consecutive
        // tiles are one rectangle. Not after a split: its trail already
        // brings every tile the change does not reach to full quality
        // (refining them again cost a whole tile, 40-100 ms, in a moving
        // lens's frames).
        let mut refined: Vec<usize> = Vec::new();
        let mut budget = req.refine_px;
        if (!change.whole || full_level) && !split {
            for i in state.order.iter().map(|&i| i as usize) {
                let (t, fine) = (tile_rect(i, req.size), &state.fine[i]);
                let drawn_anyway =
                    if full_level { change_rect.contains(&t) } else { !t.intersect(&level_dst).is_empty() };
                if *fine || budget == 0 || drawn_anyway {
                    continue;
                }
                // Within the budget: a tile past it waits for the next
                // frame, unless it would be the frame's only one.
                if t.area() > budget && !refined.is_empty() {
                    break;
                }
                budget = budget.saturating_sub(t.area());
                refined.push(i);
            }
        }
        refined.sort_unstable();
        let refined_rects = runs_of(&refined, req.size);
        // A rest frame (nothing changed, no selection whose layers keep
        // what earlier frames drew) draws the layers over every tile left
        // to refine once, and the rest frames after it reuse them until
        // something else draws into them.
        let rest = !change.whole && change.rect.is_empty() && !selections;
        let held = kept.state.as_ref().and_then(|s| s.layers);
        let left = (state.fine.iter().enumerate().filter(|(_, f)| !**f))
            .fold(PixelRect::EMPTY, |u, (i, _)| u.union(&tile_rect(i, req.size)));
        let layers = match held {
            Some((serial, within)) if rest && serial == self.prepass_serial.get() => {
                let inside = refined_rects.iter().all(|r| within.contains(r));
                if inside {
                    Layers::Reuse
                } else {
                    Layers::DrawWithin(vk_rect(left))
                }
            }
            _ if rest => Layers::DrawWithin(vk_rect(left)),
            _ => Layers::Draw,
        };
        full_rects.extend(refined_rects);

        let mut plans: Vec<Part> = Vec::new();
        let mut full_px = 0;
        if !full_rects.is_empty() || (selections && !change.whole) {
            let mut plan = self.plan(ctx, req.camera, Some(req.quality), req.size)?;
            if selections && !change.whole {
                full_rects.extend(plan.regions.iter().filter_map(|d| d.redraw.as_ref()).map(|d| d.rect));
            }
            plan.clip(&full_rects);
            plan.target = Target::Kept;
            plan.layers = layers;
            full_px = full_rects.iter().map(|r| r.intersect(&PixelRect::full(w, h)).area()).sum();
            plans.push((plan, None, "refine"));
        }
        let mut level_render_px = 0;
        if !change_rect.is_empty() && !full_level {
            let proxy = ProxyDetail::for_size(small, req.size);
            let mut plan = self.plan_with(ctx, req.camera, Some(&level.quality), small, proxy)?;
            if small == req.size {
                plan.clip(&[change_rect]);
                plan.target = Target::Kept;
                level_render_px = change_rect.area();
                plans.push((plan, None, "raycast"));
            } else {
                let src = scale_rect(change_rect, req.size, small);
                let dst = scale_rect(src, small, req.size);
                plan.clip(&[src]);
                level_render_px = src.area();
                if change.whole {
                    state.pending = Some((src, dst));
                    plans.push((plan, None, "raycast"));
                } else {
                    plans.push((plan, Some((src, dst)), "raycast"));
                }
            }
        }

        // Tiles the change drew at a lower level are coarse again; those
        // drawn (refined, or wholly inside a full-quality change) are fine.
        // After a split every coarse pixel is in the new footprint as
        // drawn: the tiles it does not reach are at full quality.
        for (i, fine) in state.fine.iter_mut().enumerate() {
            let t = tile_rect(i, req.size);
            let touched = !t.intersect(&level_dst).is_empty();
            if refined.binary_search(&i).is_ok() || (full_level && change_rect.contains(&t)) || (split && !touched) {
                *fine = true;
            } else if !full_level && touched {
                *fine = false;
            }
        }
        let all = PixelRect::full(w, h);
        state.coarse_within = if change.whole {
            Some(if full_level { PixelRect::EMPTY } else { all })
        } else if split {
            Some(level_dst)
        } else if full_level {
            state.coarse_within
        } else {
            state.coarse_within.map(|r| r.union(&level_dst))
        };
        // The coarse tiles bound it too.
        let tiles = (state.fine.iter().enumerate().filter(|(_, f)| !**f))
            .fold(PixelRect::EMPTY, |u, (i, _)| u.union(&tile_rect(i, req.size)));
        state.coarse_within = Some(state.coarse_within.map_or(tiles, |r| r.intersect(&tiles)));

        // The backdrop: copied from the kept view where that is at full
        // quality and no lens reaches; under the lenses raycast without
        // them, with what the budget leaves once the kept view is complete.
        let (mut to_backdrop, mut backdrop_tiles) = (Vec::new(), Vec::new());
        let complete = state.fine.iter().all(|f| *f);
        if let Some(b) = state.backdrop.as_mut() {
            let lenses = self.lens_footprints(&b.omitted, req.camera, req.size);
            for (i, fine) in b.fine.iter_mut().enumerate().filter(|(_, f)| !**f) {
                let t = tile_rect(i, req.size);
                let first = refined.is_empty() && backdrop_tiles.is_empty();
                if t.intersect(&lenses).is_empty() {
                    if state.fine[i] {
                        to_backdrop.push(i);
                        *fine = true;
                    }
                } else if complete && budget > 0 && (t.area() <= budget || first) {
                    budget = budget.saturating_sub(t.area());
                    backdrop_tiles.push(i);
                    *fine = true;
                }
            }
        }
        let mut backdrop_px = 0;
        if let Some(b) = state.backdrop.as_ref().filter(|_| !backdrop_tiles.is_empty()) {
            let runs = runs_of(&backdrop_tiles, req.size);
            let mut plan = self.plan(ctx, req.camera, Some(req.quality), req.size)?;
            plan.omit(&b.omitted);
            plan.clip(&runs);
            plan.target = Target::Backdrop;
            backdrop_px = runs.iter().map(|r| r.area()).sum();
            plans.push((plan, None, "backdrop"));
        }
        let to_backdrop = runs_of(&to_backdrop, req.size);
        let work = ViewWork {
            whole: change.whole,
            level_px: change_rect.area(),
            level_render_px,
            full_px: full_px + backdrop_px,
            backdrop_px,
            copied_px: copies.iter().map(|r| r.area()).sum(),
            complete,
            idle: complete && state.backdrop.as_ref().is_none_or(|b| b.complete()),
            in_output: state.pending.map(|(src, _)| (src.x1, src.y1)),
            drawn: {
                let blits = plans.iter().filter_map(|p| p.1.map(|b| b.1)).chain(pending.map(|p| p.1));
                let kept = plans.iter().filter(|p| p.0.target == Target::Kept).filter_map(|p| p.0.bounds).map(rect_of);
                blits.chain(kept).chain(copies.iter().copied()).fold(PixelRect::EMPTY, |u, r| u.union(&r))
            },
            layers_reused: layers == Layers::Reuse && !full_rects.is_empty(),
            coarse_outside_px: match state.coarse_within {
                Some(r) if level_dst.contains(&r) => 0,
                within => {
                    let tiles: u64 = (state.fine.iter().enumerate())
                        .map(|(i, f)| (f, tile_rect(i, req.size)))
                        .filter(|(f, t)| !**f && t.intersect(&level_dst).is_empty())
                        .map(|(_, t)| t.area())
                        .sum();
                    let near = within.map_or(0, |r| r.area() - r.intersect(&level_dst).area());
                    tiles.max(near)
                }
            },
        };

        let saved = SavedStates::of(&self.images());
        let upscale = |(src, dst): (PixelRect, PixelRect)| {
            if let Some(k) = &self.kept {
                if let Some(t) = timestamps {
                    t.begin(ctx, cmd, "upscale");
                }
                blit_rect(ctx, cmd, (&self.targets.output, src), (&k.image, dst), vk::Filter::LINEAR);
                if let Some(t) = timestamps {
                    t.end(ctx, cmd);
                }
            }
        };
        // Copies between the kept image and its backdrop, to the pixel.
        let copy = |to_kept: bool, rects: &[PixelRect]| {
            let Some((k, b)) = self.kept.as_ref().and_then(|k| Some((&k.image, k.backdrop.as_ref()?))) else { return };
            if rects.is_empty() {
                return;
            }
            if let Some(t) = timestamps {
                t.begin(ctx, cmd, "copy");
            }
            let (from, to) = if to_kept { (b, k) } else { (k, b) };
            for r in rects {
                blit_rect(ctx, cmd, (from, *r), (to, *r), vk::Filter::NEAREST);
            }
            if let Some(t) = timestamps {
                t.end(ctx, cmd);
            }
        };
        // The last whole-view change, before anything draws over the output.
        if let Some(p) = pending {
            upscale(p);
        }
        copy(true, &copies);
        for (plan, blit, label) in &plans {
            self.record(ctx, cmd, plan, false, timestamps, label);
            if let Some(b) = blit {
                upscale(*b);
            }
        }
        copy(false, &to_backdrop);
        // The layers hold a rest frame's pre-pass if it was the frame's
        // last (or, drawing none, what they held).
        let last = plans.iter().rev().find(|p| p.0.layers != Layers::Reuse);
        state.layers = match last.map(|p| p.0.layers) {
            None => held,
            Some(Layers::DrawWithin(r)) => Some((self.prepass_serial.get(), rect_of(r))),
            Some(_) => None,
        };
        let plans = plans.into_iter().map(|(p, _, _)| p).collect();
        Ok((RecordedView { saved, plans, kept: Some(state) }, work))
    }

    /// A kept-view frame submitted and waited for here (tests, and the
    /// headless equivalent of a kiosk frame).
    pub fn render_kept(&mut self, ctx: &Context, req: &ViewRequest) -> Result<ViewWork, GpuError> {
        let saved = SavedStates::of(&self.images());
        match ctx.submit_and_wait("kept_view", |cmd| self.record_kept_view(ctx, cmd, req, None)) {
            Ok(Ok((view, work))) => {
                self.view_submitted(view, true);
                Ok(work)
            }
            Ok(Err(e)) | Err(e) => {
                saved.restore(&self.images());
                Err(e)
            }
        }
    }

    /// The kept view's pixels (the renderer's size, row-major), for tests.
    pub fn read_kept(&self, ctx: &Context) -> Result<Vec<[f32; 4]>, GpuError> {
        let Some(k) = &self.kept else {
            return Err(GpuError::Limit("read_kept needs Renderer::keep_view first".into()));
        };
        let readback = &self.targets.readback;
        ctx.submit_tracked("read_kept", &[&k.image], |cmd| record_copy_to_host(ctx, cmd, &k.image, readback))?;
        readback.mapped().map(decode_rgba32f).ok_or_else(|| GpuError::Unsupported("readback is not mapped".into()))
    }
}

/// The order the tiles of a `cols`×`rows` grid are refined in: by the
/// bit-reversed interleaving of their column and row bits, so that any run
/// of consecutive tiles is spread evenly over the view. Row by row, a run
/// over the head cost several times its share of the view (one 64-pixel
/// tile there 100–380 ms against 1–5 ms over the background); spread, a
/// piece costs about its share, and llvmpipe, which rasterizes by 64-pixel
/// screen bins, shares one frame's pieces among its threads.
fn refine_order((cols, rows): (u32, u32)) -> Vec<u32> {
    let bits = cols.max(rows).max(1).next_power_of_two().trailing_zeros();
    let key = |c: u32, r: u32| {
        let morton = (0..bits)
            .fold(0u64, |m, b| m | (((c >> b) & 1) as u64) << (2 * b) | (((r >> b) & 1) as u64) << (2 * b + 1));
        morton.reverse_bits().checked_shr(64 - 2 * bits).unwrap_or(0)
    };
    let mut order: Vec<u32> = (0..cols * rows).collect();
    order.sort_by_cached_key(|&i| key(i % cols, i / cols));
    order
}

/// Tiles `tiles` (indices, ascending) as rectangles: a row's consecutive
/// tiles are one.
fn runs_of(tiles: &[usize], size: (u32, u32)) -> Vec<PixelRect> {
    let mut runs: Vec<PixelRect> = Vec::new();
    let mut last = None;
    for &i in tiles {
        let t = tile_rect(i, size);
        match (last, runs.last_mut()) {
            (Some(j), Some(run)) if j + 1 == i && run.y0 == t.y0 => run.x1 = t.x1,
            _ => runs.push(t),
        }
        last = Some(i);
    }
    runs
}

fn rect_of(r: vk::Rect2D) -> PixelRect {
    let (x, y) = (r.offset.x.max(0) as u32, r.offset.y.max(0) as u32);
    PixelRect { x0: x, y0: y, x1: x + r.extent.width, y1: y + r.extent.height }
}

/// Blits `src` of one image onto `dst` of another (scaled with `filter`),
/// keeping the rest of the destination; each image goes from the state its
/// last user left.
pub fn blit_rect(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    (from, src): (&Image, PixelRect),
    (to, dst): (&Image, PixelRect),
    filter: vk::Filter,
) {
    if src.is_empty() || dst.is_empty() {
        return;
    }
    PassImages::new("blit")
        .read(from, ImageState::BLIT_SOURCE)
        .write(to, ImageState::BLIT_DESTINATION)
        .require(ctx, cmd);
    let layers = vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1);
    let corners = |r: PixelRect| {
        [vk::Offset3D { x: r.x0 as i32, y: r.y0 as i32, z: 0 }, vk::Offset3D { x: r.x1 as i32, y: r.y1 as i32, z: 1 }]
    };
    let blit = vk::ImageBlit::default()
        .src_subresource(layers)
        .src_offsets(corners(src))
        .dst_subresource(layers)
        .dst_offsets(corners(dst));
    unsafe {
        ctx.device.cmd_blit_image(
            cmd,
            from.raw,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            to.raw,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            &[blit],
            filter,
        )
    };
}

/// `outer` outside `inner` (which lies within it) as up to four strips:
/// left and right full height, top and bottom between them.
fn strips(outer: PixelRect, inner: PixelRect) -> [PixelRect; 4] {
    if inner.is_empty() {
        return [outer, PixelRect::EMPTY, PixelRect::EMPTY, PixelRect::EMPTY];
    }
    let i = inner.intersect(&outer);
    let keep = |r: PixelRect| if r.is_empty() { PixelRect::EMPTY } else { r };
    [
        keep(PixelRect { x1: i.x0, ..outer }),
        keep(PixelRect { x0: i.x1, ..outer }),
        keep(PixelRect { x0: i.x0, x1: i.x1, y1: i.y0, ..outer }),
        keep(PixelRect { x0: i.x0, x1: i.x1, y0: i.y1, ..outer }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refine_order_takes_every_tile_once_and_spreads_each_run_over_the_view() {
        for grid in [(1, 1), (3, 1), (6, 5), (80, 43), (240, 135)] {
            let order = refine_order(grid);
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..grid.0 * grid.1).collect::<Vec<_>>(), "{grid:?}");
        }
        // 1280×680 in 16-pixel tiles: any run of a sixteenth of the tiles
        // has about its share in every quarter of the view (a row-major
        // run lies in one or two).
        let (cols, rows) = (80u32, 43u32);
        let order = refine_order((cols, rows));
        let run = order.len() / 16;
        for chunk in order.chunks(run).filter(|c| c.len() == run) {
            let mut quarters = [0usize; 4];
            for &i in chunk {
                let (c, r) = (i % cols, i / cols);
                quarters[(c >= cols / 2) as usize + 2 * (r >= rows / 2) as usize] += 1;
            }
            for q in quarters {
                let share = q as f64 / run as f64;
                assert!((0.15..=0.35).contains(&share), "a run's quarters {quarters:?}");
            }
        }
    }

    #[test]
    fn strips_cover_the_outer_rectangle_outside_the_inner_once() {
        let outer = PixelRect { x0: 10, y0: 20, x1: 50, y1: 60 };
        let inner = PixelRect { x0: 15, y0: 30, x1: 40, y1: 55 };
        let s = strips(outer, inner);
        let area: u64 = s.iter().map(|r| r.area()).sum();
        assert_eq!(area, outer.area() - inner.area());
        for (a, r) in s.iter().enumerate() {
            assert!(r.intersect(&inner).is_empty() && outer.contains(r));
            assert!(s[a + 1..].iter().all(|o| o.intersect(r).is_empty()), "{s:?}");
        }
        assert_eq!(strips(outer, PixelRect::EMPTY)[0], outer);
        assert!(strips(outer, outer).iter().all(|r| r.is_empty()));
    }
}
