//! Planning a frame (the planning half of `Renderer`): from the camera,
//! the quality and the view's size, what each pass draws — each region's
//! pre-pass draw (its mesh, or the context's coarse proxy for a frame at a
//! lower resolution; for a selection only what of its layer changed), the
//! raycast's variants and pieces, the uniforms — and what the selections'
//! layers hold once it has run. Planning builds the pipelines the frame
//! needs and changes nothing else: the caller commits the plan
//! ([`Renderer::commit`]) only after its submit succeeded, so a frame that
//! never ran leaves nothing to undo.

use ash::vk;
use glam::DMat3;

use crate::edit::{LayerContents, PixelRect, Redraw, ScreenProjection};
use crate::gpu::{Context, GpuError};
use crate::scene::{Camera, Projection, Quality};

use super::prepass::{PartialDraw, PrepassDraw};
use super::regions::RegionGpu;
use super::renderer::Renderer;
use super::uniforms::{
    far_distance, frame_uniforms, prepass_push, variant, DatasetParams, PrepassPush, RegionParams, Route, Uniforms,
    Variant,
};
use crate::codes::{PrepassRole, RaycastMode, SelectionKind};

/// What one submit draws, planned before anything is recorded.
pub(super) struct FramePlan {
    /// The pixels drawn: the top-left part of the targets.
    pub(super) area: vk::Extent2D,
    pub(super) orthographic: bool,
    /// Each region's pre-pass draw, in region order.
    pub(super) regions: Vec<RegionDraw>,
    /// The raycast's part; `None` for a pre-pass alone.
    pub(super) raycast: Option<RaycastPlan>,
    /// Only these pixels are drawn (a kept view's changed part): the
    /// regions' layers are cleared and drawn only there, and the raycast
    /// pieces are clipped to [`FramePlan::clip`]'s rectangles.
    pub(super) bounds: Option<vk::Rect2D>,
    /// Where the raycast draws.
    pub(super) target: Target,
    /// What the pre-pass does with the layers.
    pub(super) layers: Layers,
}

/// What a plan's pre-pass does with the interval layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Layers {
    /// Clears and draws them within the plan's bounds.
    Draw,
    /// Clears and draws them within this rectangle, which holds the
    /// plan's bounds (a kept view's rest frame, over every pixel left to
    /// refine: the rest frames after it reuse them).
    DrawWithin(vk::Rect2D),
    /// Draws nothing: they already hold this plan's pre-pass (drawn by an
    /// earlier frame of the same view, nothing drawn into them since).
    Reuse,
}

/// Which of the context's proxies the pre-pass draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ProxyDetail {
    /// The proxy hull.
    Fine,
    /// Its coarse proxy, where it has one (`RegionDesc::coarse`): a frame
    /// at a fraction of the resolution, whose pre-pass would otherwise
    /// spend its time on the fine hull's vertices. Both enclose every
    /// sample the transfer function shows, and rays sample the same global
    /// grid, so the picture is the same.
    Coarse,
}

impl ProxyDetail {
    /// The coarse proxy for a frame of `size` smaller than the view's `full`.
    pub(super) fn for_size(size: (u32, u32), full: (u32, u32)) -> ProxyDetail {
        if size.0 < full.0 || size.1 < full.1 {
            ProxyDetail::Coarse
        } else {
            ProxyDetail::Fine
        }
    }
}

/// The image a plan's raycast draws into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Target {
    /// The frame's output.
    Output,
    /// The kept view, keeping its other pixels.
    Kept,
    /// The kept view's backdrop (the view without its lenses), keeping its
    /// other pixels.
    Backdrop,
}

pub(super) struct RaycastPlan {
    /// The raycast's draws: a variant and the pixels it draws.
    pub(super) pieces: Vec<(Variant, vk::Rect2D)>,
    pub(super) uniforms: Uniforms,
}

/// One region's pre-pass draw this frame: its push constants, whether its
/// mesh is reflected (its winding flips), and for a selection what of its
/// layer to draw again and what the layer holds once that has run.
pub(super) struct RegionDraw {
    push: PrepassPush,
    reflected: bool,
    pub(super) redraw: Option<Redraw>,
    contents: Option<LayerContents>,
    /// Left out of this frame: its layer is cleared and nothing drawn, so
    /// no ray enters it (a kept view's backdrop).
    omitted: bool,
    /// Draws the region's coarse proxy instead of its mesh.
    coarse: bool,
}

pub(super) fn vk_rect(r: PixelRect) -> vk::Rect2D {
    vk::Rect2D {
        offset: vk::Offset2D { x: r.x0 as i32, y: r.y0 as i32 },
        extent: vk::Extent2D { width: r.x1.saturating_sub(r.x0), height: r.y1.saturating_sub(r.y0) },
    }
}

impl Renderer {
    /// Plans a frame of `width`×`height` pixels (at most the renderer's
    /// size) with this camera: the pre-pass alone without `quality`, else
    /// pre-pass and raycast.
    pub(super) fn plan(
        &mut self,
        ctx: &Context,
        camera: &Camera,
        quality: Option<&Quality>,
        size: (u32, u32),
    ) -> Result<FramePlan, GpuError> {
        self.plan_with(ctx, camera, quality, size, ProxyDetail::Fine)
    }

    /// As [`Renderer::plan`], drawing the context's `proxy`.
    pub(super) fn plan_with(
        &mut self,
        ctx: &Context,
        camera: &Camera,
        quality: Option<&Quality>,
        (width, height): (u32, u32),
        proxy: ProxyDetail,
    ) -> Result<FramePlan, GpuError> {
        if let Some(q) = quality {
            self.ensure_gradients(ctx, q)?;
        }
        let (w, h) = self.size();
        if width == 0 || height == 0 || width > w || height > h {
            return Err(GpuError::Limit(format!(
                "a view of {width}×{height} pixels does not fit this renderer's {w}×{h}"
            )));
        }
        let orthographic = matches!(camera.projection, Projection::Orthographic { .. });
        let regions = self.plan_prepass(ctx, camera, orthographic, width, height, proxy)?;
        let raycast = match quality {
            Some(q) => Some(self.plan_raycast(ctx, camera, q, &regions, width, height)?),
            None => None,
        };
        Ok(FramePlan {
            area: vk::Extent2D { width, height },
            orthographic,
            regions,
            raycast,
            bounds: None,
            target: Target::Output,
            layers: Layers::Draw,
        })
    }

    /// The plan's draws have run: the selections' layers hold what it drew.
    pub(super) fn commit(&mut self, plan: FramePlan) {
        for (r, draw) in self.regions.iter_mut().zip(plan.regions) {
            if let (Some(f), Some(c)) = (r.footprint.as_mut(), draw.contents) {
                f.drawn(c);
            }
        }
    }

    fn plan_raycast(
        &mut self,
        ctx: &Context,
        camera: &Camera,
        quality: &Quality,
        draws: &[RegionDraw],
        width: u32,
        height: u32,
    ) -> Result<RaycastPlan, GpuError> {
        let last = self.regions.len() - 1;
        let params: Vec<RegionParams> = self
            .regions
            .iter()
            .enumerate()
            .map(|(i, r)| RegionParams {
                dataset: r.desc.dataset,
                tf: &r.desc.tf,
                shading: if i == last { quality.shading } else { r.desc.shading },
                lens: r.desc.lens.as_ref(),
                planes: r.planes,
                selection: match (&r.deformed, r.kept_shared) {
                    (None, _) => SelectionKind::None,
                    (Some(_), false) => SelectionKind::Own,
                    (Some(_), true) => SelectionKind::SharedKept,
                },
                rect: draws[i].redraw.as_ref().map_or([0; 4], |d| {
                    let e = d.edited;
                    [e.x0 as i32, e.y0 as i32, e.x1 as i32, e.y1 as i32]
                }),
            })
            .collect();
        let datasets = &self.scene.datasets;
        let scales = self.scene.gradient_scales();
        let dparams: Vec<DatasetParams> = datasets
            .iter()
            .zip(scales)
            .map(|((v, t), gradient_scale)| DatasetParams { volume: v, map: t.map, gradient_scale })
            .collect();
        let full = variant(camera, quality, &params, datasets.len(), self.method.mode());
        let uniforms = frame_uniforms(&dparams, &params, camera, quality, width, height);
        drop(params);
        let pieces = self.raycast_pieces(full, draws, width, height);
        for &(v, _) in &pieces {
            self.raycast.prepare(ctx, v)?;
        }
        Ok(RaycastPlan { pieces, uniforms })
    }

    /// The raycast's draws. Where no selection's edited rectangle reaches,
    /// no selection is open; inside the bounds of those rectangles a first
    /// draw marks the pixels where one is. The full variant draws the
    /// marked pixels, a variant that skips the selections (they come
    /// first) all others, so a selection costs only the pixels it covers.
    /// The baselines draw in one piece.
    fn raycast_pieces(
        &self,
        full: Variant,
        plans: &[RegionDraw],
        width: u32,
        height: u32,
    ) -> Vec<(Variant, vk::Rect2D)> {
        let whole = PixelRect::full(width, height);
        let leading = self.regions.iter().take_while(|r| r.deformed.is_some()).count();
        let routed = self.routing && self.targets.stencil.is_some();
        if leading == 0 || leading != self.selection_count() || leading >= self.regions.len() || !routed {
            return vec![(full, vk_rect(whole))];
        }
        let union =
            plans[..leading].iter().filter_map(|p| p.redraw.as_ref()).fold(PixelRect::EMPTY, |u, d| u.union(&d.edited));
        let outside = Variant { first: leading as u32, ..full };
        let u = union.intersect(&whole);
        if u.is_empty() {
            return vec![(outside, vk_rect(whole))];
        }
        vec![
            (Variant { mode: RaycastMode::Mark, route: Route::Mark, ..full }, vk_rect(u)),
            (Variant { route: Route::Marked, ..full }, vk_rect(u)),
            (Variant { route: Route::Unmarked, ..outside }, vk_rect(whole)),
        ]
    }

    /// Builds the pre-pass pipelines the regions need and plans each
    /// region's draw: its push constants and winding, its mesh, and for a
    /// selection what of its layer to draw again.
    fn plan_prepass(
        &mut self,
        ctx: &Context,
        camera: &Camera,
        ortho: bool,
        width: u32,
        height: u32,
        proxy: ProxyDetail,
    ) -> Result<Vec<RegionDraw>, GpuError> {
        let far = self.far_distance(camera);
        // A selection whose kept mesh is the context's reads that surface
        // from the context's layer (`region_descs` gives no coarse proxy
        // then, but a caller's own regions may).
        let coarse = proxy == ProxyDetail::Coarse && !self.regions.iter().any(|r| r.kept_shared);
        let mut plans = Vec::new();
        for r in &mut self.regions {
            let reflected = DMat3::from_mat4(r.desc.mesh_to_patient).determinant() < 0.0;
            let roles: &[PrepassRole] =
                if r.deformed.is_some() { &[PrepassRole::Kept, PrepassRole::Deformed] } else { &[PrepassRole::Mesh] };
            for &role in roles {
                self.prepass.prepare(ctx, ortho, reflected, role)?;
            }
            let push = prepass_push(r.desc.mesh_to_patient, camera, width, height, far);
            let view = ScreenProjection { clip: push.index_to_clip, width, height };
            let planned = r.footprint.as_mut().map(|f| f.plan_draw(&r.desc.mesh, view, !r.kept_shared));
            let (redraw, contents) = planned.map_or((None, None), |(r, c)| (Some(r), Some(c)));
            let coarse = coarse && r.coarse.is_some() && r.deformed.is_none();
            plans.push(RegionDraw { push, reflected, redraw, contents, omitted: false, coarse });
        }
        Ok(plans)
    }

    /// Farthest distance the pre-pass must keep (orthographic depth range).
    pub(super) fn far_distance(&self, camera: &Camera) -> f64 {
        let mut far: f64 = 1.0;
        for (v, _) in &self.scene.datasets {
            far = far.max(far_distance(v, camera));
        }
        for r in &self.regions {
            for c in r.corners {
                far = far.max((r.desc.mesh_to_patient.transform_point3(c) - camera.eye).length());
            }
        }
        far * 1.01 + 1.0
    }
}

/// The pre-pass draws, in region order: one per region; per selection,
/// none when nothing of its layer changes, else its kept mesh (unless it
/// is the context's proxy) and its deformed mesh, in part.
pub(super) fn prepass_draws<'a>(
    regions: &'a [RegionGpu],
    layer_views: &[vk::ImageView],
    plans: &'a [RegionDraw],
) -> Vec<PrepassDraw<'a>> {
    let mut draws: Vec<PrepassDraw> = Vec::new();
    for ((r, plan), &layer_view) in regions.iter().zip(plans).zip(layer_views) {
        let mesh = match (&r.coarse, plan.coarse) {
            (Some(c), true) => c,
            _ => &r.buffers,
        };
        let draw = |role, vertices, partial| PrepassDraw {
            mesh,
            push: plan.push,
            reflected: plan.reflected,
            layer_view,
            role,
            vertices,
            partial,
            empty: plan.omitted,
        };
        match (&r.deformed, &plan.redraw, &r.culled) {
            (Some(b), Some(redraw), Some(culled)) => {
                if redraw.rect.is_empty() {
                    continue;
                }
                let rect = vk_rect(redraw.rect);
                let part = |indices: &'a [u32], offset| PartialDraw { rect, indices, buffer: culled.raw, offset };
                if !r.kept_shared {
                    let half = 4 * r.desc.mesh.indices.len() as u64;
                    draws.push(draw(PrepassRole::Kept, None, Some(part(&redraw.kept, half))));
                }
                draws.push(draw(PrepassRole::Deformed, Some(b.raw), Some(part(&redraw.deformed, 0))));
            }
            _ => draws.push(draw(PrepassRole::Mesh, None, None)),
        }
    }
    draws
}

impl FramePlan {
    /// Leaves out the regions `omit` marks (a plain mesh region's layer is
    /// only cleared); a selection cannot be left out (its layer keeps what
    /// earlier frames drew), so one marked is drawn.
    pub(super) fn omit(&mut self, omit: &[bool]) {
        for (d, &o) in self.regions.iter_mut().zip(omit) {
            d.omitted = o && d.redraw.is_none();
        }
    }

    /// Draws only the pixels of `rects` (which may be none): each raycast
    /// piece is cut to each rectangle, in the rectangles' order, so a
    /// routed frame still marks before it draws.
    pub(super) fn clip(&mut self, rects: &[PixelRect]) {
        let whole = PixelRect::full(self.area.width, self.area.height);
        let rects: Vec<PixelRect> = rects.iter().map(|r| r.intersect(&whole)).filter(|r| !r.is_empty()).collect();
        let bounds = rects.iter().fold(PixelRect::EMPTY, |u, r| u.union(r));
        self.bounds = Some(vk_rect(bounds));
        if let Some(r) = &mut self.raycast {
            let pieces = std::mem::take(&mut r.pieces);
            for c in &rects {
                for &(v, p) in &pieces {
                    let p = PixelRect {
                        x0: p.offset.x as u32,
                        y0: p.offset.y as u32,
                        x1: p.offset.x as u32 + p.extent.width,
                        y1: p.offset.y as u32 + p.extent.height,
                    };
                    let cut = p.intersect(c);
                    if !cut.is_empty() {
                        r.pieces.push((v, vk_rect(cut)));
                    }
                }
            }
        }
    }
}
