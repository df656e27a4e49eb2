//! Where on screen a selection can differ from its kept mesh, so that the
//! pre-pass and the raycast spend nothing on it elsewhere, and which of its
//! pre-pass layer's pixels must be drawn again after the brush moved some
//! vertices. Plain geometry on the CPU: the renderer turns the answers into
//! a scissored draw of a culled index list and a rectangle in the frame's
//! uniforms.
//!
//! A selection's deformable mesh shares its kept mesh's triangles and
//! differs from it only in the triangles with a displaced vertex. A pixel
//! that none of those covers, in either mesh, has the same nearest surface
//! in both, so the selection is empty there: [`Redraw::edited`] bounds the
//! displaced triangles on screen. While the view holds, the layer keeps its
//! pixels from frame to frame, and only the pixels under triangles whose
//! vertices moved since the last draw are cleared and drawn again
//! ([`Redraw::rect`]). The brush moves vertices along view rays, so with a
//! held camera a stroke changes only the pixels under its own footprint.

use crate::mesh::Mesh;

/// A half-open pixel rectangle `[x0, x1) × [y0, y1)`; empty when either
/// side is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl PixelRect {
    pub const EMPTY: PixelRect = PixelRect { x0: 0, y0: 0, x1: 0, y1: 0 };

    pub fn full(width: u32, height: u32) -> PixelRect {
        PixelRect { x0: 0, y0: 0, x1: width, y1: height }
    }

    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    pub fn union(&self, o: &PixelRect) -> PixelRect {
        match (self.is_empty(), o.is_empty()) {
            (true, _) => *o,
            (_, true) => *self,
            _ => {
                PixelRect { x0: self.x0.min(o.x0), y0: self.y0.min(o.y0), x1: self.x1.max(o.x1), y1: self.y1.max(o.y1) }
            }
        }
    }

    pub fn intersect(&self, o: &PixelRect) -> PixelRect {
        let r =
            PixelRect { x0: self.x0.max(o.x0), y0: self.y0.max(o.y0), x1: self.x1.min(o.x1), y1: self.y1.min(o.y1) };
        if r.is_empty() {
            PixelRect::EMPTY
        } else {
            r
        }
    }

    /// Whether every pixel of `o` is in `self` (an empty `o` always is).
    pub fn contains(&self, o: &PixelRect) -> bool {
        o.is_empty() || (!self.is_empty() && self.x0 <= o.x0 && self.y0 <= o.y0 && self.x1 >= o.x1 && self.y1 >= o.y1)
    }

    /// The bounds of the pixels of `self` outside `o`.
    pub fn outside(&self, o: &PixelRect) -> PixelRect {
        let inner = self.intersect(o);
        if inner.is_empty() {
            return *self;
        }
        let strips = [
            PixelRect { x1: inner.x0, ..*self },
            PixelRect { x0: inner.x1, ..*self },
            PixelRect { y1: inner.y0, ..*self },
            PixelRect { y0: inner.y1, ..*self },
        ];
        strips.iter().fold(PixelRect::EMPTY, |acc, s| if s.is_empty() { acc } else { acc.union(s) })
    }

    pub fn area(&self) -> u64 {
        if self.is_empty() {
            0
        } else {
            (self.x1 - self.x0) as u64 * (self.y1 - self.y0) as u64
        }
    }
}

/// How a mesh is drawn: its mesh-to-clip matrix (column-major, as the
/// pre-pass's push constants hold it) and the viewport in pixels. Any
/// change in it (camera, size, far plane) starts the layer afresh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenProjection {
    pub clip: [[f32; 4]; 4],
    pub width: u32,
    pub height: u32,
}

impl ScreenProjection {
    fn same(&self, o: &ScreenProjection) -> bool {
        let bits = |v: &ScreenProjection| v.clip.map(|c| c.map(f32::to_bits));
        self.width == o.width && self.height == o.height && bits(self) == bits(o)
    }

    /// Framebuffer position (pixels, Vulkan's viewport transform) of a
    /// mesh-space point; `None` at or behind the eye plane, where a
    /// triangle's screen bounds are not its vertices' bounds.
    fn project(&self, p: [f32; 3]) -> Option<[f32; 2]> {
        let m = &self.clip;
        let c = |r: usize| {
            m[0][r] as f64 * p[0] as f64 + m[1][r] as f64 * p[1] as f64 + m[2][r] as f64 * p[2] as f64 + m[3][r] as f64
        };
        let w = c(3);
        // (NaN fails this too.)
        if w.is_nan() || w <= 1e-9 {
            return None;
        }
        let x = (c(0) / w + 1.0) * 0.5 * self.width as f64;
        let y = (c(1) / w + 1.0) * 0.5 * self.height as f64;
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        // Clamped far outside the screen so that f32 keeps the order.
        let lim = 4.0 * (self.width.max(self.height) as f64 + 1.0);
        Some([x.clamp(-lim, lim) as f32, y.clamp(-lim, lim) as f32])
    }

    /// The pixels the projections of `points` may cover (the whole
    /// viewport when one is at or behind the eye plane), with a pixel of
    /// margin: a conservative screen footprint of their convex hull.
    pub fn pixels_of(&self, points: impl IntoIterator<Item = [f32; 3]>) -> PixelRect {
        let mut b = Bounds::NONE;
        for p in points {
            b.add(self.project(p));
        }
        b.pixels(self.width, self.height)
    }
}

/// Screen bounds of a set of projected points: min x, min y, max x, max y;
/// unbounded when one is behind the eye.
#[derive(Clone, Copy, Debug)]
struct Bounds([f32; 4]);

impl Bounds {
    const NONE: Bounds = Bounds([f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY]);
    const ALL: Bounds = Bounds([f32::NEG_INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::INFINITY]);

    fn add(&mut self, p: Option<[f32; 2]>) {
        match p {
            None => *self = Bounds::ALL,
            Some([x, y]) => {
                let b = &mut self.0;
                b[0] = b[0].min(x);
                b[1] = b[1].min(y);
                b[2] = b[2].max(x);
                b[3] = b[3].max(y);
            }
        }
    }

    /// The pixels whose centres these bounds may cover, with a pixel of
    /// margin for the rasterizer's own rounding, clipped to the viewport.
    fn pixels(&self, width: u32, height: u32) -> PixelRect {
        let b = self.0;
        if b[0] > b[2] || b[1] > b[3] || b.iter().any(|v| v.is_nan()) {
            return PixelRect::EMPTY;
        }
        let lo = |v: f32, n: u32| (v.floor() - 1.0).clamp(0.0, n as f32) as u32;
        let hi = |v: f32, n: u32| (v.ceil() + 1.0).clamp(0.0, n as f32) as u32;
        PixelRect { x0: lo(b[0], width), y0: lo(b[1], height), x1: hi(b[2], width), y1: hi(b[3], height) }
            .intersect(&PixelRect::full(width, height))
    }

    /// Whether these bounds may cover a pixel centre in `r` (conservative).
    fn overlaps(&self, r: &PixelRect) -> bool {
        let b = self.0;
        b[0] <= r.x1 as f32 + 1.0 && b[2] >= r.x0 as f32 - 1.0 && b[1] <= r.y1 as f32 + 1.0 && b[3] >= r.y0 as f32 - 1.0
    }
}

/// What the next pre-pass draws for a selection, and where the raycast
/// reads it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Redraw {
    /// The pixels of the layer to clear and draw again (often empty).
    pub rect: PixelRect,
    /// Where the selection may be non-empty: outside it, the raycast skips it.
    pub edited: PixelRect,
    /// The deformable mesh's triangles (3 indices each) that may cover
    /// `rect`, in their original order.
    pub deformed: Vec<u32>,
    /// The same for the kept mesh, when asked for.
    pub kept: Vec<u32>,
}

/// What a planned draw leaves a selection's layer holding, for
/// [`Footprint::drawn`] once the draw has run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerContents {
    view: ScreenProjection,
    valid: PixelRect,
    generation: u64,
}

/// One selection's screen bookkeeping.
pub struct Footprint {
    /// The deformable positions as the GPU holds them.
    current: Vec<[f32; 3]>,
    /// Per vertex: its position differs from the kept one.
    displaced: Vec<bool>,
    /// Vertex → its triangles: `tris[start[v]..start[v + 1]]`.
    start: Vec<u32>,
    tris: Vec<u32>,
    /// Vertices changed since the layer was last drawn, with their
    /// positions then (a vertex may appear more than once).
    pending: Vec<(u32, [f32; 3])>,
    /// So many changed that the whole edited rectangle is drawn again.
    pending_all: bool,
    /// The view the projections below are for.
    view: Option<ScreenProjection>,
    /// The layer's pixels that hold this selection's surfaces for
    /// `valid_view`, as the last draw that ran left them.
    valid: PixelRect,
    valid_view: Option<ScreenProjection>,
    /// `current` projected with `view` (`None`: behind the eye).
    screen: Vec<Option<[f32; 2]>>,
    /// The kept positions projected with `view`, once asked for.
    screen_kept: Vec<Option<[f32; 2]>>,
    /// The edited rectangle for `view`, while nothing moves.
    edited: Option<PixelRect>,
    /// Counts the changes of position.
    generation: u64,
}

impl Footprint {
    /// A selection whose deformable mesh starts as `kept`.
    pub fn new(kept: &Mesh) -> Footprint {
        let n = kept.positions.len();
        let mut count = vec![0u32; n + 1];
        for &i in &kept.indices {
            if (i as usize) < n {
                count[i as usize + 1] += 1;
            }
        }
        for v in 0..n {
            count[v + 1] += count[v];
        }
        let start = count.clone();
        let mut fill = count;
        let mut tris = vec![0u32; start[n] as usize];
        for (t, tri) in kept.indices.chunks_exact(3).enumerate() {
            for &i in tri {
                if (i as usize) < n {
                    tris[fill[i as usize] as usize] = t as u32;
                    fill[i as usize] += 1;
                }
            }
        }
        Footprint {
            current: kept.positions.clone(),
            displaced: vec![false; n],
            start,
            tris,
            pending: Vec::new(),
            pending_all: false,
            view: None,
            valid: PixelRect::EMPTY,
            valid_view: None,
            screen: Vec::new(),
            screen_kept: Vec::new(),
            edited: None,
            generation: 0,
        }
    }

    /// Changes with every vertex that moves (and only then).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Vertices whose position differs from the kept mesh's.
    pub fn displaced_count(&self) -> usize {
        self.displaced.iter().filter(|&&d| d).count()
    }

    fn change(&mut self, kept: &Mesh, v: usize, p: [f32; 3]) {
        let old = self.current[v];
        if old.map(f32::to_bits) == p.map(f32::to_bits) {
            return;
        }
        if !self.pending_all {
            self.pending.push((v as u32, old));
            if self.pending.len() > self.current.len() / 4 {
                self.pending.clear();
                self.pending_all = true;
            }
        }
        self.current[v] = p;
        self.generation += 1;
        self.displaced[v] = p.map(f32::to_bits) != kept.positions[v].map(f32::to_bits);
        if let Some(view) = &self.view {
            self.screen[v] = view.project(p);
        }
        self.edited = None;
    }

    /// Vertices the brush moved: index and new position.
    pub fn moved(&mut self, kept: &Mesh, changes: &[(u32, [f32; 3])]) {
        for &(v, p) in changes {
            if (v as usize) < self.current.len() {
                self.change(kept, v as usize, p);
            }
        }
    }

    /// Every position at once (undo, redo, a loaded state); `positions`
    /// has one per vertex.
    pub fn set_positions(&mut self, kept: &Mesh, positions: &[[f32; 3]]) {
        for (v, &p) in positions.iter().enumerate().take(self.current.len()) {
            self.change(kept, v, p);
        }
    }

    fn triangle(&self, kept: &Mesh, t: usize, screen: &[Option<[f32; 2]>]) -> Bounds {
        let mut b = Bounds::NONE;
        for &i in &kept.indices[3 * t..3 * t + 3] {
            b.add(screen.get(i as usize).copied().flatten());
        }
        b
    }

    fn project_kept(&mut self, kept: &Mesh) {
        if self.screen_kept.is_empty() && !self.current.is_empty() {
            let view = self.view.expect("a view");
            self.screen_kept = kept.positions.iter().map(|&p| view.project(p)).collect();
        }
    }

    /// The screen rectangle of every triangle with a displaced vertex, in
    /// the kept mesh and in the deformed one.
    fn edited_rect(&mut self, kept: &Mesh) -> PixelRect {
        if let Some(e) = self.edited {
            return e;
        }
        let view = self.view.expect("a view");
        let mut b = Bounds::NONE;
        for v in (0..self.current.len()).filter(|&v| self.displaced[v]) {
            for &t in &self.tris[self.start[v] as usize..self.start[v + 1] as usize] {
                for &i in &kept.indices[3 * t as usize..3 * t as usize + 3] {
                    b.add(self.screen[i as usize]);
                    b.add(view.project(kept.positions[i as usize]));
                }
            }
        }
        let e = b.pixels(view.width, view.height);
        self.edited = Some(e);
        e
    }

    /// The pixels under the triangles of every vertex changed since the
    /// last draw, as they were and as they are.
    fn dirty_rect(&self, kept: &Mesh) -> PixelRect {
        let view = self.view.expect("a view");
        let mut b = Bounds::NONE;
        for &(v, old) in &self.pending {
            b.add(view.project(old));
            for &t in &self.tris[self.start[v as usize] as usize..self.start[v as usize + 1] as usize] {
                for &i in &kept.indices[3 * t as usize..3 * t as usize + 3] {
                    b.add(self.screen[i as usize]);
                }
            }
        }
        b.pixels(view.width, view.height)
    }

    /// What the pre-pass draws next with `view`, and where the raycast
    /// reads the selection; `with_kept` also culls the kept mesh (a
    /// selection that draws its own). Assumes the draw it plans happens.
    pub fn plan(&mut self, kept: &Mesh, view: ScreenProjection, with_kept: bool) -> Redraw {
        let (redraw, drawn) = self.plan_draw(kept, view, with_kept);
        self.drawn(drawn);
        redraw
    }

    /// As [`Footprint::plan`], but what the layer holds changes only when
    /// the caller says the draw ran ([`Footprint::drawn`]); a plan that
    /// never runs leaves the footprint as it was.
    pub fn plan_draw(&mut self, kept: &Mesh, view: ScreenProjection, with_kept: bool) -> (Redraw, LayerContents) {
        if self.view.is_none_or(|v| !v.same(&view)) {
            self.view = Some(view);
            self.screen = self.current.iter().map(|&p| view.project(p)).collect();
            self.screen_kept.clear();
            self.edited = None;
        }
        let valid = if self.valid_view.is_some_and(|v| v.same(&view)) { self.valid } else { PixelRect::EMPTY };
        let edited = self.edited_rect(kept);
        let changed = self.pending_all || !self.pending.is_empty();
        let (rect, valid) = if edited.is_empty() {
            // Nothing to read; what changed is not drawn, so not valid.
            (PixelRect::EMPTY, if changed { PixelRect::EMPTY } else { valid })
        } else if self.pending_all || valid.intersect(&edited).is_empty() {
            (edited, edited)
        } else if !valid.contains(&edited) {
            // Grown (a stroke moving on): the new part, and what changed.
            let grown = edited.outside(&valid);
            let dirty = if changed { self.dirty_rect(kept).intersect(&edited) } else { PixelRect::EMPTY };
            (grown.union(&dirty), edited)
        } else if changed {
            (self.dirty_rect(kept).intersect(&valid), valid)
        } else {
            (PixelRect::EMPTY, valid)
        };
        let drawn = LayerContents { view, valid, generation: self.generation };
        let redraw = self.culled(kept, Redraw { rect, edited, deformed: Vec::new(), kept: Vec::new() }, with_kept);
        (redraw, drawn)
    }

    /// The draw [`Footprint::plan_draw`] planned has run: the layer holds
    /// what it drew. Changes since the plan stay pending.
    pub fn drawn(&mut self, drawn: LayerContents) {
        self.valid = drawn.valid;
        self.valid_view = Some(drawn.view);
        if drawn.generation == self.generation {
            self.pending.clear();
            self.pending_all = false;
        }
    }

    /// Fills in the triangles that may cover `redraw.rect`.
    fn culled(&mut self, kept: &Mesh, mut redraw: Redraw, with_kept: bool) -> Redraw {
        let rect = redraw.rect;
        if rect.is_empty() {
            return redraw;
        }
        let triangles = kept.indices.len() / 3;
        for t in 0..triangles {
            if self.triangle(kept, t, &self.screen).overlaps(&rect) {
                redraw.deformed.extend_from_slice(&kept.indices[3 * t..3 * t + 3]);
            }
        }
        if with_kept {
            self.project_kept(kept);
            for t in 0..triangles {
                if self.triangle(kept, t, &self.screen_kept).overlaps(&rect) {
                    redraw.kept.extend_from_slice(&kept.indices[3 * t..3 * t + 3]);
                }
            }
        }
        redraw
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of `n`×`n` quads in the plane z = 0, x and y in [-1, 1].
    fn grid(n: u32) -> Mesh {
        let mut positions = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                positions.push([2.0 * i as f32 / n as f32 - 1.0, 2.0 * j as f32 / n as f32 - 1.0, 0.0]);
            }
        }
        let mut indices = Vec::new();
        let at = |i: u32, j: u32| j * (n + 1) + i;
        for j in 0..n {
            for i in 0..n {
                indices.extend([at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        Mesh { positions, indices }
    }

    /// Orthographic: x, y in [-1, 1] fill a 100×100 viewport.
    fn ortho() -> ScreenProjection {
        let mut clip = [[0.0; 4]; 4];
        clip[0][0] = 1.0;
        clip[1][1] = 1.0;
        clip[2][2] = 0.5;
        clip[3][3] = 1.0;
        ScreenProjection { clip, width: 100, height: 100 }
    }

    #[test]
    fn an_unedited_selection_costs_nothing() {
        let mesh = grid(10);
        let mut f = Footprint::new(&mesh);
        let r = f.plan(&mesh, ortho(), true);
        assert!(r.rect.is_empty() && r.edited.is_empty() && r.deformed.is_empty() && r.kept.is_empty());
    }

    #[test]
    fn a_plan_that_never_ran_changes_nothing() {
        let mesh = grid(10);
        let mut f = Footprint::new(&mesh);
        f.plan(&mesh, ortho(), false);
        f.moved(&mesh, &[(60, [0.0, 0.0, 0.5])]);
        let (first, _) = f.plan_draw(&mesh, ortho(), false);
        assert!(!first.rect.is_empty());
        // Not drawn: the next plan draws the same again.
        let (again, contents) = f.plan_draw(&mesh, ortho(), false);
        assert_eq!(again, first);
        f.drawn(contents);
        let (after, _) = f.plan_draw(&mesh, ortho(), false);
        assert!(after.rect.is_empty() && after.edited == first.edited, "{after:?}");
    }

    #[test]
    fn a_moved_vertex_redraws_its_triangles_once_then_nothing() {
        let mesh = grid(10);
        let mut f = Footprint::new(&mesh);
        f.plan(&mesh, ortho(), false);
        // The vertex at (0, 0), index 60, moves along the view direction.
        f.moved(&mesh, &[(60, [0.0, 0.0, 0.5])]);
        assert_eq!(f.displaced_count(), 1);
        let r = f.plan(&mesh, ortho(), false);
        // Its six triangles span x, y in [-0.2, 0.2]: pixels 40..60, plus margins.
        let e = r.edited;
        assert!(e.contains(&PixelRect { x0: 40, y0: 40, x1: 60, y1: 60 }), "{e:?}");
        assert!(PixelRect { x0: 38, y0: 38, x1: 62, y1: 62 }.contains(&e), "{e:?}");
        assert_eq!(r.rect, r.edited);
        let tris = r.deformed.len() / 3;
        assert!((6..=32).contains(&tris), "{tris} triangles");
        for t in r.deformed.chunks(3) {
            let c = t.iter().map(|&i| mesh.positions[i as usize][0]).sum::<f32>() / 3.0;
            assert!(c.abs() < 0.5, "a triangle far from the edit: centre x {c}");
        }
        // Held view, nothing moved: no draw, the same edited rectangle.
        let again = f.plan(&mesh, ortho(), false);
        assert!(again.rect.is_empty() && again.deformed.is_empty());
        assert_eq!(again.edited, r.edited);
    }

    #[test]
    fn a_later_move_inside_redraws_only_its_own_pixels() {
        let mesh = grid(10);
        let mut f = Footprint::new(&mesh);
        f.plan(&mesh, ortho(), false);
        // Two vertices far apart: the edited rectangle spans both.
        f.moved(&mesh, &[(12, [-0.8, -0.8, 0.3]), (108, [0.8, 0.8, 0.3])]);
        let first = f.plan(&mesh, ortho(), false);
        assert_eq!(first.rect, first.edited);
        assert!(first.edited.area() > 60 * 60);
        // Moving one of them again: only its neighbourhood.
        f.moved(&mesh, &[(12, [-0.8, -0.8, 0.6])]);
        let second = f.plan(&mesh, ortho(), false);
        assert_eq!(second.edited, first.edited);
        assert!(second.rect.area() < 25 * 25, "{:?}", second.rect);
        assert!(first.edited.contains(&second.rect));
    }

    #[test]
    fn a_growing_footprint_draws_only_what_is_new() {
        let mesh = grid(10);
        let mut f = Footprint::new(&mesh);
        f.plan(&mesh, ortho(), false);
        f.moved(&mesh, &[(56, [-0.8, 0.0, 0.3])]);
        let first = f.plan(&mesh, ortho(), false);
        // A vertex to the right: the rectangle grows right, and only the new
        // strip and the moved vertex's triangles are drawn.
        f.moved(&mesh, &[(64, [0.8, 0.0, 0.3])]);
        let second = f.plan(&mesh, ortho(), false);
        assert!(second.edited.contains(&first.edited));
        assert!(second.rect.x0 > first.edited.x0, "{:?} {:?}", second.rect, first.edited);
        assert_eq!(second.rect.x1, second.edited.x1);
    }

    #[test]
    fn undoing_everything_empties_the_footprint_and_a_new_view_redraws() {
        let mesh = grid(10);
        let mut f = Footprint::new(&mesh);
        f.plan(&mesh, ortho(), false);
        f.moved(&mesh, &[(60, [0.0, 0.0, 0.5])]);
        let edited = f.plan(&mesh, ortho(), false).edited;
        // Another view: the edited rectangle is drawn again in full.
        let mut v = ortho();
        v.clip[3][0] = 0.1; // shifted 5 pixels right
        let moved = f.plan(&mesh, v, true);
        assert_eq!(moved.rect, moved.edited);
        assert_eq!(moved.edited.x0, edited.x0 + 5);
        assert!(!moved.kept.is_empty());
        f.set_positions(&mesh, &mesh.positions);
        assert_eq!(f.displaced_count(), 0);
        assert!(f.plan(&mesh, v, false).edited.is_empty());
    }

    #[test]
    fn a_vertex_behind_the_eye_covers_the_screen() {
        let mesh = grid(4);
        let mut f = Footprint::new(&mesh);
        // Perspective-like: w = -z + 1, so z = 2 is behind the eye.
        let mut v = ortho();
        v.clip[2][3] = -1.0;
        v.clip[3][3] = 1.0;
        f.plan(&mesh, v, false);
        f.moved(&mesh, &[(12, [0.0, 0.0, 2.0])]);
        let r = f.plan(&mesh, v, false);
        assert_eq!(r.edited, PixelRect::full(100, 100));
    }

    #[test]
    fn many_changes_at_once_redraw_the_whole_edited_rectangle() {
        let mesh = grid(10);
        let mut f = Footprint::new(&mesh);
        f.plan(&mesh, ortho(), false);
        let lifted: Vec<[f32; 3]> = mesh.positions.iter().map(|p| [p[0], p[1], 0.25]).collect();
        f.set_positions(&mesh, &lifted);
        let r = f.plan(&mesh, ortho(), false);
        assert_eq!(r.edited, PixelRect::full(100, 100));
        assert_eq!(r.rect, r.edited);
        assert_eq!(r.deformed.len(), mesh.indices.len());
    }

    #[test]
    fn rectangles() {
        let a = PixelRect { x0: 0, y0: 0, x1: 10, y1: 10 };
        let b = PixelRect { x0: 5, y0: 5, x1: 20, y1: 8 };
        assert_eq!(a.union(&b), PixelRect { x0: 0, y0: 0, x1: 20, y1: 10 });
        assert_eq!(a.intersect(&b), PixelRect { x0: 5, y0: 5, x1: 10, y1: 8 });
        assert!(a.contains(&PixelRect::EMPTY) && !PixelRect::EMPTY.contains(&a) && !a.contains(&b));
        assert_eq!(PixelRect { x0: 3, y0: 0, x1: 3, y1: 9 }.area(), 0);
        // What of a lies outside c: the strip to the right.
        let c = PixelRect { x0: 0, y0: 0, x1: 7, y1: 10 };
        assert_eq!(a.outside(&c), PixelRect { x0: 7, y0: 0, x1: 10, y1: 10 });
        assert_eq!(a.outside(&a), PixelRect::EMPTY);
        assert_eq!(a.outside(&PixelRect::EMPTY), a);
    }
}
