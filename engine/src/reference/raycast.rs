//! The f64 raycaster itself: one function per step of the image model in
//! the module doc (slab test, sample grid, region ownership, trilinear
//! value, gradient, shading, compositing), written for clarity over speed.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use glam::{DMat3, DMat4, DVec3};

use crate::scene::{corrected_opacity, Camera, IntervalSource, Lens, Mode, Quality, Scene, Shading, TransferFunction};
use crate::volume::{Volume, Voxels};

/// The most samples one ray takes; the rest of a longer ray is dropped and
/// the ray is counted in [`RefImage::truncated_rays`].
pub const MAX_STEPS_PER_RAY: u64 = 10_000_000;

/// The step (in voxels) is clamped to this range before use, the range the
/// scene file accepts; a step that is not a positive number becomes the
/// smallest.
pub const STEP_VOXELS_LIMITS: (f64, f64) = (1e-4, 100.0);

/// A rendered reference image: straight from the compositing, i.e. colour
/// premultiplied by alpha, every channel in [0, 1], row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RefImage {
    pub width: u32,
    pub height: u32,
    /// `width * height` pixels, row-major from the top-left.
    pub pixels: Vec<[f64; 4]>,
    /// Rays that reached [`MAX_STEPS_PER_RAY`] and were cut short.
    pub truncated_rays: u64,
}

impl RefImage {
    /// The pixel at column `x`, row `y` (row 0 at the top); `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[f64; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.pixels.get(y as usize * self.width as usize + x as usize).copied()
    }

    /// 8-bit RGBA, premultiplied as stored, rounded to nearest.
    pub fn to_rgba8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.map(|c| (clamp01(c) * 255.0).round() as u8)).collect()
    }

    fn background(width: u32, height: u32) -> RefImage {
        RefImage { width, height, pixels: vec![[0.0; 4]; width as usize * height as usize], truncated_rays: 0 }
    }
}

/// Renders `volume` as the image model in the module doc says, in f64: the
/// scene with its context region only. `grid_offset` is the sample grid
/// offset `j` of every ray (its fractional part is used; non-finite means
/// 0). `quality.jitter` is not read: the GPU's per-pixel hash is not part
/// of the model, so comparisons switch it off there and pass the same
/// offset here.
///
/// A volume whose voxel count does not match its dims, with a zero
/// dimension, or with a non-invertible affine, and a transfer function
/// without colour or opacity points, render as background.
pub fn render(
    volume: &Volume,
    tf: &TransferFunction,
    camera: &Camera,
    quality: &Quality,
    width: u32,
    height: u32,
    grid_offset: f64,
) -> RefImage {
    let context = Layer { dataset: 0, tf, shading: quality.shading, owner: Owner::Context };
    render_layers(&[volume], &[context], camera, quality, width, height, grid_offset)
}

/// Renders a scene with its regions and datasets as the image model in the
/// module doc says, in f64, with `scene.camera`. `quality` replaces
/// `scene.quality` (so a comparison can turn jitter off or change the
/// step); its `shading` is the context's, each region has its own. The grid
/// offset is as in [`render`].
///
/// Renders as background if the context volume, or the dataset of any
/// region, is unusable (voxel count not matching the dims, a zero
/// dimension, a non-invertible affine), if a region names a dataset the
/// scene does not have, or if any transfer function has no colour or no
/// opacity points.
pub fn render_scene(scene: &Scene, quality: &Quality, width: u32, height: u32, grid_offset: f64) -> RefImage {
    render_edited(scene, &[], quality, width, height, grid_offset)
}

/// As [`render_scene`], with the scene's selections carved by the brush:
/// `edits[i]` is every lens pose the brush was applied at on selection `i`,
/// in order (a selection without an entry is uncarved, and so empty). The
/// carving is exact, per ray: it starts at the context's front surface and
/// each pose whose lens holds the current carving depth takes it on to the
/// lens's far side, as the module doc's image model says.
pub fn render_edited(
    scene: &Scene,
    edits: &[Vec<Lens>],
    quality: &Quality,
    width: u32,
    height: u32,
    grid_offset: f64,
) -> RefImage {
    let mut volumes = vec![&scene.volume];
    volumes.extend(scene.datasets.iter());
    let surface_iso = scene.tf.transparent_below();
    let mut layers: Vec<Layer> = scene
        .selections
        .iter()
        .enumerate()
        .map(|(i, s)| Layer {
            dataset: s.dataset,
            tf: &s.tf,
            shading: s.shading,
            owner: Owner::Selection { lenses: edits.get(i).map_or(&[][..], |e| e.as_slice()), iso: surface_iso },
        })
        .collect();
    layers.extend(scene.regions.iter().map(|r| Layer {
        dataset: r.dataset,
        tf: &r.tf,
        shading: r.shading,
        owner: match &r.source {
            IntervalSource::Lens(lens) => Owner::Lens(lens),
            IntervalSource::Hull { .. } => Owner::Hull,
        },
    }));
    layers.push(Layer { dataset: 0, tf: &scene.tf, shading: quality.shading, owner: Owner::Context });
    render_layers(&volumes, &layers, &scene.camera, quality, width, height, grid_offset)
}

/// A region as the reference sees it, in priority order, the context last.
struct Layer<'a> {
    /// Index into the datasets, 0 the context's.
    dataset: usize,
    tf: &'a TransferFunction,
    shading: Option<Shading>,
    owner: Owner<'a>,
}

/// Which samples a region owns (when no region before it does).
#[derive(Clone, Copy)]
enum Owner<'a> {
    /// Those inside the lens (exact test).
    Lens(&'a Lens),
    /// Those inside its dataset's box, between the ray's first and last
    /// sample where its dataset's value is at or above the iso value below
    /// which its transfer function is transparent: the span the GPU's
    /// conservative proxy hull gives, with the hull shrunk onto the
    /// iso-surface.
    Hull,
    /// Those inside its dataset's box.
    Context,
    /// Those from the context's front surface (its first cell at or above
    /// `iso`, the value its proxy hull was built at; the box's entry if
    /// every value shows) up to the carving depth `lenses` leave, within
    /// the selection's dataset's box.
    Selection { lenses: &'a [Lens], iso: Option<f64> },
}

fn render_layers(
    volumes: &[&Volume],
    layers: &[Layer],
    camera: &Camera,
    quality: &Quality,
    width: u32,
    height: u32,
    grid_offset: f64,
) -> RefImage {
    let mut image = RefImage::background(width, height);
    if width == 0 || height == 0 {
        return image;
    }
    let Some(setup) = Setup::new(volumes, layers, quality, camera.near, grid_offset) else {
        return image;
    };
    let view = View { camera, width, height };
    image.truncated_rays = render_rows(&setup, &view, &mut image.pixels);
    image
}

struct View<'a> {
    camera: &'a Camera,
    width: u32,
    height: u32,
}

/// Everything per image that the rays share, already sanitized.
struct Setup<'a> {
    datasets: Vec<Sampler<'a>>,
    layers: Vec<LayerSetup<'a>>,
    /// Whether any layer is a hull, whose span needs a first pass per ray.
    any_hull: bool,
    /// Step h in mm.
    step: f64,
    /// Grid offset j in [0, 1).
    offset: f64,
    near: f64,
    ert: f64,
    opacity_unit: f64,
    mode: Mode,
}

/// One dataset, ready to sample.
struct Sampler<'a> {
    grid: AnyGrid<'a>,
    patient_to_index: DMat4,
    /// D^{-T}: turns an index-space gradient into a patient-space one.
    gradient_to_patient: DMat3,
    box_hi: DVec3,
}

struct LayerSetup<'a> {
    dataset: usize,
    tf: &'a TransferFunction,
    owner: Owner<'a>,
    shading: Option<Shading>,
    /// |g| (value per mm) below which a sample is left unshaded.
    gradient_floor: f64,
    domain: (f64, f64),
    /// Hull layers: the value at or above which a sample is inside the
    /// iso-surface; `None` when the function is transparent everywhere.
    iso: Option<f64>,
}

impl<'a> Setup<'a> {
    fn new(
        volumes: &[&'a Volume],
        layers: &[Layer<'a>],
        quality: &Quality,
        near: f64,
        grid_offset: f64,
    ) -> Option<Self> {
        let context = volumes.first()?;
        let mut datasets = Vec::with_capacity(volumes.len());
        for (i, v) in volumes.iter().enumerate() {
            match Sampler::new(v) {
                Some(s) => datasets.push(s),
                // Only the datasets that some layer reads must be usable.
                None if layers.iter().any(|l| l.dataset == i) => return None,
                None => datasets.push(Sampler::unused()),
            }
        }
        let mut out_layers = Vec::with_capacity(layers.len());
        for l in layers {
            // `eval` and `domain` need a point of each kind; the fields are
            // public, so an empty function can reach us.
            if l.tf.color.is_empty() || l.tf.opacity.is_empty() || l.dataset >= volumes.len() {
                return None;
            }
            let domain = l.tf.domain();
            out_layers.push(LayerSetup {
                dataset: l.dataset,
                tf: l.tf,
                owner: l.owner,
                shading: l.shading.map(sanitize_shading),
                gradient_floor: 1e-3 * (domain.1 - domain.0),
                domain,
                iso: l.tf.transparent_below(),
            });
        }
        let step_voxels = if quality.step_voxels > 0.0 { quality.step_voxels } else { STEP_VOXELS_LIMITS.0 };
        let step = step_voxels.clamp(STEP_VOXELS_LIMITS.0, STEP_VOXELS_LIMITS.1) * context.min_spacing();
        if !step.is_finite() || step <= 0.0 {
            return None;
        }
        let offset = if grid_offset.is_finite() { grid_offset - grid_offset.floor() } else { 0.0 };
        // `fract` of a tiny negative number rounds up to exactly 1.0.
        let offset = if offset < 1.0 { offset } else { 0.0 };
        Some(Setup {
            datasets,
            any_hull: out_layers.iter().any(|l| matches!(l.owner, Owner::Hull | Owner::Selection { .. })),
            layers: out_layers,
            step,
            offset,
            near: if near.is_finite() { near } else { 0.0 },
            ert: quality.ert_threshold,
            opacity_unit: quality.opacity_unit_mm,
            mode: quality.mode,
        })
    }

    /// Lower edge of cell k: cell k is [edge(k), edge(k + 1)], so
    /// consecutive pieces meet exactly.
    #[inline]
    fn edge(&self, k: f64) -> f64 {
        (k + self.offset - 0.5) * self.step
    }

    #[inline]
    fn sample_t(&self, k: f64) -> f64 {
        (k + self.offset) * self.step
    }

    /// The cell holding `t`.
    #[inline]
    fn cell(&self, t: f64) -> f64 {
        (t / self.step - self.offset + 0.5).floor()
    }
}

impl<'a> Sampler<'a> {
    /// `None` for a volume the model renders as background.
    fn new(volume: &'a Volume) -> Option<Self> {
        let dims = volume.dims;
        let count = dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d as usize))?;
        if dims.contains(&0) || volume.voxels.len() != count {
            return None;
        }
        let linear = DMat3::from_mat4(volume.index_to_patient);
        let det = linear.determinant();
        let patient_to_index = volume.index_to_patient.inverse();
        if !det.is_finite() || det == 0.0 || !patient_to_index.is_finite() {
            return None;
        }
        let grid = match &volume.voxels {
            Voxels::U8(v) => AnyGrid::U8(Grid::new(volume, v)),
            Voxels::I16(v) => AnyGrid::I16(Grid::new(volume, v)),
            Voxels::U16(v) => AnyGrid::U16(Grid::new(volume, v)),
            Voxels::F32(v) => AnyGrid::F32(Grid::new(volume, v)),
        };
        Some(Sampler {
            grid,
            patient_to_index,
            gradient_to_patient: linear.inverse().transpose(),
            box_hi: DVec3::new(dims[0] as f64 - 0.5, dims[1] as f64 - 0.5, dims[2] as f64 - 0.5),
        })
    }

    /// A placeholder for a dataset no layer reads: one voxel, never sampled.
    fn unused() -> Self {
        const ZERO: [u8; 1] = [0];
        Sampler {
            grid: AnyGrid::U8(Grid { data: &ZERO, n: [1, 1, 1], slope: 1.0, intercept: 0.0 }),
            patient_to_index: DMat4::IDENTITY,
            gradient_to_patient: DMat3::IDENTITY,
            box_hi: DVec3::splat(-1.0),
        }
    }

    /// Central differences at ±1 voxel along each index axis (value per
    /// voxel), then D^{-T} to value per mm in patient space.
    fn gradient(&self, q: DVec3) -> DVec3 {
        let diff = |e: DVec3| (self.grid.value(q + e) - self.grid.value(q - e)) * 0.5;
        self.gradient_to_patient * DVec3::new(diff(DVec3::X), diff(DVec3::Y), diff(DVec3::Z))
    }
}

/// Non-finite parameters would make NaN in the shading sum; a negative
/// shininess would make 0^-s infinite.
fn sanitize_shading(s: Shading) -> Shading {
    let finite_or_zero = |x: f64| if x.is_finite() { x } else { 0.0 };
    Shading {
        ambient: finite_or_zero(s.ambient),
        diffuse: finite_or_zero(s.diffuse),
        specular: finite_or_zero(s.specular),
        shininess: finite_or_zero(s.shininess).max(0.0),
    }
}

/// Like `clamp(0, 1)`, but NaN becomes 0 instead of staying NaN.
#[inline]
fn clamp01(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(0.0, 1.0)
    }
}

/// The voxel grid at its native type, read as physical values.
struct Grid<'a, T> {
    data: &'a [T],
    n: [usize; 3],
    slope: f64,
    intercept: f64,
}

impl<'a, T: Copy + Into<f64>> Grid<'a, T> {
    fn new(volume: &Volume, data: &'a [T]) -> Self {
        let d = volume.dims;
        Grid {
            data,
            n: [d[0] as usize, d[1] as usize, d[2] as usize],
            slope: volume.slope,
            intercept: volume.intercept,
        }
    }

    #[inline]
    fn at(&self, i: usize, j: usize, k: usize) -> f64 {
        self.data[i + self.n[0] * (j + self.n[1] * k)].into() * self.slope + self.intercept
    }

    /// Trilinear value at index-space `q`, clamped to the voxel centres
    /// [0, dims - 1] first (GPU CLAMP_TO_EDGE with texel centres).
    fn value(&self, q: DVec3) -> f64 {
        let (x0, x1, fx) = axis(q.x, self.n[0]);
        let (y0, y1, fy) = axis(q.y, self.n[1]);
        let (z0, z1, fz) = axis(q.z, self.n[2]);
        let lerp = |a: f64, b: f64, f: f64| a + (b - a) * f;
        let c00 = lerp(self.at(x0, y0, z0), self.at(x1, y0, z0), fx);
        let c10 = lerp(self.at(x0, y1, z0), self.at(x1, y1, z0), fx);
        let c01 = lerp(self.at(x0, y0, z1), self.at(x1, y0, z1), fx);
        let c11 = lerp(self.at(x0, y1, z1), self.at(x1, y1, z1), fx);
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }
}

/// A grid of any voxel type: one match per sample keeps the trilinear
/// fetch monomorphic while datasets of different types share a ray.
enum AnyGrid<'a> {
    U8(Grid<'a, u8>),
    I16(Grid<'a, i16>),
    U16(Grid<'a, u16>),
    F32(Grid<'a, f32>),
}

impl AnyGrid<'_> {
    #[inline]
    fn value(&self, q: DVec3) -> f64 {
        match self {
            AnyGrid::U8(g) => g.value(q),
            AnyGrid::I16(g) => g.value(q),
            AnyGrid::U16(g) => g.value(q),
            AnyGrid::F32(g) => g.value(q),
        }
    }
}

/// The two neighbouring voxel indices along one axis and the weight of the
/// upper one, after clamping `q` to [0, n - 1].
#[inline]
fn axis(q: f64, n: usize) -> (usize, usize, f64) {
    let top = (n - 1) as f64;
    // `q` is finite here (rays with non-finite origins are dropped).
    let c = q.clamp(0.0, top);
    let i0 = (c.floor() as usize).min(n.saturating_sub(2));
    let i1 = (i0 + 1).min(n - 1);
    (i0, i1, c - i0 as f64)
}

/// Ray ∩ box [-0.5, dims - 0.5]^3 in index space; `t` is the parameter of
/// `oi + t * di`. `None` if the ray misses. An axis along which the ray does
/// not move constrains nothing if the origin lies within the slab (faces
/// included) and excludes the ray otherwise, so no 0/0 is formed.
fn slab(oi: DVec3, di: DVec3, hi: DVec3) -> Option<(f64, f64)> {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    for a in 0..3 {
        let (o, d, lo, hi) = (oi[a], di[a], -0.5, hi[a]);
        if d == 0.0 {
            if !(o >= lo && o <= hi) {
                return None;
            }
        } else {
            let ta = (lo - o) / d;
            let tb = (hi - o) / d;
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    (t0.is_finite() && t1.is_finite()).then_some((t0, t1))
}

fn render_rows(setup: &Setup, view: &View, pixels: &mut [[f64; 4]]) -> u64 {
    let width = view.width as usize;
    let rows: Vec<(usize, &mut [[f64; 4]])> = pixels.chunks_mut(width).enumerate().collect();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).min(rows.len()).max(1);
    // Rows are handed out one at a time: rays through the middle of the
    // volume cost far more than those at the edges.
    let queue = Mutex::new(rows.into_iter());
    let truncated = AtomicU64::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let next = queue.lock().unwrap_or_else(|e| e.into_inner()).next();
                let Some((y, row)) = next else { break };
                for (x, px) in row.iter_mut().enumerate() {
                    let (o, d) = view.camera.ray(x as f64, y as f64, view.width, view.height);
                    let (rgba, cut) = trace(setup, o, d);
                    *px = rgba;
                    if cut {
                        truncated.fetch_add(1, Ordering::Relaxed);
                    }
                }
            });
        }
    });
    truncated.into_inner()
}

/// One dataset along one ray: the ray in its index space and its box's
/// interval (before the near clamp), `None` if the ray misses it.
struct RayInDataset {
    oi: DVec3,
    di: DVec3,
    span: Option<(f64, f64)>,
}

/// One cell's piece of the ray: its length inside the union of the
/// datasets' intervals, and the point of it nearest the sample (where
/// ownership is decided).
struct Piece {
    len: f64,
    t_own: f64,
}

/// The cell `[e0, e1]` with sample `s` against the union `spans` (sorted,
/// disjoint).
fn piece(e0: f64, e1: f64, s: f64, spans: &[(f64, f64)]) -> Piece {
    let mut len = 0.0;
    let mut t_own = s;
    let mut best = f64::INFINITY;
    for &(a, b) in spans {
        let (lo, hi) = (e0.max(a), e1.min(b));
        let l = hi - lo;
        if l > 0.0 {
            len += l;
            let c = s.clamp(lo, hi);
            if (c - s).abs() < best {
                best = (c - s).abs();
                t_own = c;
            }
        }
    }
    Piece { len, t_own }
}

/// The sorted, disjoint union of the intervals (empty ones dropped).
fn union(mut spans: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    spans.retain(|(a, b)| b > a);
    spans.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(spans.len());
    for (a, b) in spans {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

#[inline]
fn within(t: f64, span: Option<(f64, f64)>) -> bool {
    span.is_some_and(|(a, b)| t >= a && t <= b)
}

/// One ray: its colour and whether it was cut at [`MAX_STEPS_PER_RAY`].
fn trace(setup: &Setup, o: DVec3, d: DVec3) -> ([f64; 4], bool) {
    if !o.is_finite() || !d.is_finite() {
        return ([0.0; 4], false);
    }
    let rays: Vec<RayInDataset> = setup
        .datasets
        .iter()
        .map(|s| {
            let oi = s.patient_to_index.transform_point3(o);
            let di = s.patient_to_index.transform_vector3(d);
            let span = if oi.is_finite() && di.is_finite() { slab(oi, di, s.box_hi) } else { None };
            RayInDataset { oi, di, span }
        })
        .collect();
    let spans = union(
        setup.layers.iter().filter_map(|l| rays[l.dataset].span).map(|(t0, t1)| (t0.max(setup.near), t1)).collect(),
    );
    let (Some(&(t0, _)), Some(&(_, t1))) = (spans.first(), spans.last()) else {
        return ([0.0; 4], false);
    };
    let k_first = setup.cell(t0);
    let k_last = setup.cell(t1);
    let cells = (k_last - k_first + 1.0).max(0.0);
    let truncated = cells > MAX_STEPS_PER_RAY as f64;
    let cells = cells.min(MAX_STEPS_PER_RAY as f64) as u64;
    let pieces = |f: &mut dyn FnMut(f64, Piece) -> bool| {
        for n in 0..cells {
            let k = k_first + n as f64;
            let p = piece(setup.edge(k), setup.edge(k + 1.0), setup.sample_t(k), &spans);
            if p.len.is_nan() || p.len <= 0.0 {
                continue;
            }
            if !f(k, p) {
                break;
            }
        }
    };

    // Hull layers: the first and last cell at or above their iso value;
    // selections: the context's first such cell.
    let mut hull_cells: Vec<Option<(f64, f64)>> = vec![None; setup.layers.len()];
    if setup.any_hull {
        pieces(&mut |k, p| {
            for (l, cells) in setup.layers.iter().zip(hull_cells.iter_mut()) {
                let (dataset, iso) = match l.owner {
                    Owner::Hull => (l.dataset, l.iso),
                    Owner::Selection { iso, .. } => (0, iso),
                    _ => continue,
                };
                let Some(iso) = iso else { continue };
                let ray = &rays[dataset];
                if !within(p.t_own, ray.span) {
                    continue;
                }
                let value = setup.datasets[dataset].grid.value(ray.oi + ray.di * setup.sample_t(k));
                if value >= iso {
                    *cells = Some(cells.map_or((k, k), |(first, _)| (first, k)));
                }
            }
            true
        });
    }
    // Each selection's carving depth along this ray.
    let carved: Vec<f64> = setup
        .layers
        .iter()
        .zip(&hull_cells)
        .map(|(l, cells)| match (l.owner, cells) {
            (Owner::Selection { lenses, iso: Some(iso) }, Some((first, _))) => {
                let ray = &rays[0];
                let value = |t: f64| setup.datasets[0].grid.value(ray.oi + ray.di * t);
                carve(lenses, o, d, crossing(&value, iso, setup.sample_t(*first - 1.0), setup.sample_t(*first)))
            }
            _ => f64::NEG_INFINITY,
        })
        .collect();
    let owner = |k: f64, t: f64| {
        setup.layers.iter().enumerate().find_map(|(i, l)| {
            let owns = match l.owner {
                Owner::Selection { .. } => {
                    within(t, rays[l.dataset].span) && hull_cells[i].is_some_and(|(a, _)| k >= a) && t < carved[i]
                }
                Owner::Lens(lens) => lens.contains(o + d * t),
                Owner::Hull => within(t, rays[l.dataset].span) && hull_cells[i].is_some_and(|(a, b)| k >= a && k <= b),
                Owner::Context => within(t, rays[l.dataset].span),
            };
            owns.then_some(l)
        })
    };

    let mut color = [0.0f64; 3];
    let mut alpha = 0.0f64;
    let mut max_level = 0.0f64;
    let mut any_piece = false;
    pieces(&mut |k, p| {
        let Some(layer) = owner(k, p.t_own) else { return true };
        any_piece = true;
        let ray = &rays[layer.dataset];
        let sampler = &setup.datasets[layer.dataset];
        let q = ray.oi + ray.di * setup.sample_t(k);
        let value = sampler.grid.value(q);
        match setup.mode {
            Mode::Mip => {
                let (lo, hi) = layer.domain;
                max_level = max_level.max(clamp01((value - lo) / (hi - lo)));
            }
            Mode::Composite => {
                let [r, g, b, a] = layer.tf.eval(value);
                let a_step = corrected_opacity(a, p.len, setup.opacity_unit);
                if a_step.is_nan() || a_step <= 0.0 {
                    return true;
                }
                let mut rgb = [r, g, b];
                if let Some(sh) = &layer.shading {
                    rgb = shade(rgb, sampler.gradient(q), d, sh, layer.gradient_floor);
                }
                let w = (1.0 - alpha) * a_step;
                for (c, s) in color.iter_mut().zip(rgb) {
                    *c += w * s;
                }
                alpha += w;
                if alpha >= setup.ert {
                    return false;
                }
            }
        }
        true
    });
    let rgba = match setup.mode {
        Mode::Composite => [color[0], color[1], color[2], alpha],
        Mode::Mip if any_piece => [max_level, max_level, max_level, 1.0],
        Mode::Mip => [0.0; 4],
    };
    (rgba, truncated)
}

/// Where `value` rises to `iso` between `t0` (below it) and `t1` (at or
/// above it), by bisection; `t1` itself if `t0` is not below, or if `iso`
/// is not finite (a box proxy: the surface is where the ray enters).
fn crossing(value: &dyn Fn(f64) -> f64, iso: f64, t0: f64, t1: f64) -> f64 {
    if !iso.is_finite() || value(t0) >= iso {
        return t1;
    }
    let (mut lo, mut hi) = (t0, t1);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if value(mid) >= iso {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// How deep the brush carves along the ray `o + t·d` from the front
/// surface at `t_surface`: each lens, in order, that holds the point at the
/// current depth takes the depth to where the ray leaves it.
fn carve(lenses: &[Lens], o: DVec3, d: DVec3, t_surface: f64) -> f64 {
    let mut depth = t_surface;
    for lens in lenses {
        if lens.contains(o + d * depth) {
            if let Some((_, exit)) = lens.ray_interval(o, d) {
                depth = depth.max(exit);
            }
        }
    }
    depth
}

/// Two-sided headlight Blinn–Phong: light and view both along -d, so the
/// half vector is the view vector and n·h = n·l = |n·d|.
fn shade(rgb: [f64; 3], g: DVec3, d: DVec3, sh: &Shading, floor: f64) -> [f64; 3] {
    let len = g.length();
    if !len.is_finite() || len < floor {
        return rgb;
    }
    let ndl = clamp01((g / len).dot(d).abs());
    let specular = sh.specular * ndl.powf(sh.shininess);
    rgb.map(|c| clamp01(c * (sh.ambient + sh.diffuse * ndl) + specular))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::compare::compare;
    use crate::scene::{ColorPoint, OpacityPoint, Projection};
    use glam::DVec4;

    fn volume_from(dims: [u32; 3], spacing: [f64; 3], origin: [f64; 3], f: impl Fn(u32, u32, u32) -> f32) -> Volume {
        let mut v = Vec::with_capacity(dims.iter().map(|&d| d as usize).product());
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    v.push(f(i, j, k));
                }
            }
        }
        Volume::axis_aligned(dims, spacing, origin, Voxels::F32(v))
    }

    fn constant_tf(rgb: [f64; 3], a: f64) -> TransferFunction {
        TransferFunction::new(vec![ColorPoint { x: 0.0, rgb }], vec![OpacityPoint { x: 0.0, a }]).unwrap()
    }

    fn ortho(target: DVec3, forward: DVec3, up: DVec3, height_mm: f64) -> Camera {
        Camera {
            eye: target - forward.normalize() * 500.0,
            target,
            up,
            projection: Projection::Orthographic { height_mm },
            near: 1e-3,
        }
    }

    fn no_ert(mode: Mode) -> Quality {
        Quality { ert_threshold: 1.0, jitter: false, mode, ..Quality::default() }
    }

    fn assert_sane(img: &RefImage) {
        for (i, p) in img.pixels.iter().enumerate() {
            for c in p {
                assert!(c.is_finite() && (0.0..=1.0).contains(c), "pixel {i} = {p:?}");
            }
            assert!(p[0] <= p[3] + 1e-12 && p[1] <= p[3] + 1e-12 && p[2] <= p[3] + 1e-12, "pixel {i} = {p:?}");
        }
    }

    #[test]
    fn uniform_slab_matches_closed_form_transmittance() {
        // 10 × 12 × 7 voxels of 0.8 × 1.1 × 1.7 mm, seen along +z: every ray
        // inside the footprint crosses the full depth, 7 × 1.7 mm.
        let spacing = [0.8, 1.1, 1.7];
        let vol = volume_from([10, 12, 7], spacing, [3.0, -2.0, 40.0], |_, _, _| 0.5);
        let (rgb, a) = ([0.2, 0.6, 0.9], 0.07);
        let tf = constant_tf(rgb, a);
        let chord = 7.0 * 1.7;
        let unit = 1.3;
        for (step, offset) in [(0.5, 0.0), (0.37, 0.61), (3.0, 0.25)] {
            let q = Quality { step_voxels: step, opacity_unit_mm: unit, ..no_ert(Mode::Composite) };
            // 40 mm tall view, 40 px: pixel centres at half-mm offsets never
            // land on the footprint's edges.
            let cam = ortho(vol.center(), DVec3::Z, DVec3::NEG_Y, 40.0);
            let img = render(&vol, &tf, &cam, &q, 40, 40, offset);
            let expected = 1.0 - (1.0 - a).powf(chord / unit);
            let b = cam.basis();
            let (mut inside, mut outside) = (0, 0);
            for y in 0..40 {
                for x in 0..40 {
                    let (o, _) = cam.ray(x as f64, y as f64, 40, 40);
                    let rel = o - vol.center();
                    let (u, v) = (rel.dot(b.right).abs(), rel.dot(b.up).abs());
                    let p = img.pixel(x, y).unwrap();
                    if u < 5.0 * 0.8 && v < 6.0 * 1.1 {
                        inside += 1;
                        assert!((p[3] - expected).abs() < 1e-12, "step {step}: A = {} vs {expected}", p[3]);
                        for c in 0..3 {
                            assert!((p[c] - rgb[c] * expected).abs() < 1e-12);
                        }
                    } else {
                        outside += 1;
                        assert_eq!(p, [0.0; 4]);
                    }
                }
            }
            assert!(inside > 100 && outside > 100);
        }
    }

    #[test]
    fn ert_stops_right_after_the_threshold() {
        let vol = volume_from([8, 8, 40], [1.0; 3], [0.0; 3], |_, _, _| 1.0);
        let tf = constant_tf([1.0; 3], 0.2);
        let q = Quality { step_voxels: 1.0, ert_threshold: 0.5, ..no_ert(Mode::Composite) };
        let cam = ortho(vol.center(), DVec3::Z, DVec3::Y, 4.0);
        let img = render(&vol, &tf, &cam, &q, 4, 4, 0.5);
        // Cells of 1 mm aligned with the volume's faces: 1 - 0.8^n first
        // reaches 0.5 at n = 4.
        let expected = 1.0 - 0.8f64.powi(4);
        for p in &img.pixels {
            assert!((p[3] - expected).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn mip_finds_one_bright_voxel() {
        let dims = [16, 16, 16];
        let bright = (5, 9, 7);
        let vol = volume_from(dims, [1.0; 3], [0.0; 3], |i, j, k| if (i, j, k) == bright { 3.0 } else { 0.0 });
        let tf = TransferFunction::ramp(0.0, 3.0);
        // One pixel per voxel column: with up = -y, right is +x and pixel
        // (x, y) looks down column (x, y).
        let cam = ortho(vol.center(), DVec3::Z, DVec3::NEG_Y, 16.0);
        for (step, offset) in [(0.5, 0.0), (0.3, 0.37), (1.0, 0.5)] {
            let q = Quality { step_voxels: step, ..no_ert(Mode::Mip) };
            let img = render(&vol, &tf, &cam, &q, 16, 16, offset);
            for y in 0..16u32 {
                for x in 0..16u32 {
                    let p = img.pixel(x, y).unwrap();
                    assert_eq!(p[3], 1.0);
                    assert!(p[0] == p[1] && p[1] == p[2]);
                    if (x, y) == (bright.0, bright.1) {
                        // Some sample lies within h/2 of the peak, where the
                        // field falls off linearly by 1/3 of the ramp per voxel.
                        assert!(p[0] >= 1.0 - step * 0.5 - 1e-12 && p[0] <= 1.0, "{p:?}");
                    } else {
                        assert!(p[0] < 1e-12, "({x}, {y}): {p:?}");
                    }
                }
            }
        }
        // A ray that misses the box is background in MIP too.
        let wide = ortho(vol.center(), DVec3::Z, DVec3::Y, 64.0);
        let img = render(&vol, &tf, &wide, &no_ert(Mode::Mip), 8, 8, 0.0);
        assert_eq!(img.pixel(0, 0).unwrap(), [0.0; 4]);
    }

    /// A soft ball: 1 at the centre falling smoothly to 0 at `r` mm.
    fn soft_ball(dims: [u32; 3], spacing: [f64; 3], r: f64) -> Volume {
        let c = [0, 1, 2].map(|a| (dims[a] as f64 - 1.0) * 0.5 * spacing[a]);
        volume_from(dims, spacing, [0.0; 3], |i, j, k| {
            let p = [i as f64 * spacing[0] - c[0], j as f64 * spacing[1] - c[1], k as f64 * spacing[2] - c[2]];
            let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() / r;
            (1.0 - d * d).max(0.0).powi(2) as f32
        })
    }

    #[test]
    fn image_converges_as_the_step_shrinks() {
        // Structure at the scale of a few voxels, seen through: every part
        // of the ray contributes, so the step error is not hidden.
        let vol = volume_from([20, 20, 20], [1.0; 3], [0.0; 3], |i, j, k| {
            let (x, y, z) = (i as f64, j as f64, k as f64);
            (0.5 + 0.5 * (0.9 * x).sin() * (0.7 * y).cos() * (0.8 * z + 0.3).sin()) as f32
        });
        let tf = TransferFunction::new(
            vec![ColorPoint { x: 0.0, rgb: [0.0, 0.2, 1.0] }, ColorPoint { x: 1.0, rgb: [1.0, 0.8, 0.1] }],
            vec![OpacityPoint { x: 0.3, a: 0.0 }, OpacityPoint { x: 0.6, a: 0.05 }, OpacityPoint { x: 1.0, a: 0.3 }],
        )
        .unwrap();
        let cam = Camera::looking_at(vol.center(), DVec3::new(0.3, 1.0, 0.2), DVec3::Z, 60.0, 30.0);
        let render_at = |step: f64| {
            let q = Quality { step_voxels: step, ..no_ert(Mode::Composite) };
            render(&vol, &tf, &cam, &q, 24, 24, 0.3)
        };
        let finest = render_at(0.03125);
        let mut errors = Vec::new();
        for step in [0.5, 0.25, 0.125, 0.0625] {
            let img = render_at(step);
            assert_sane(&img);
            errors.push(compare(&finest.pixels, &img.pixels).unwrap().mean_abs);
        }
        // Midpoint sampling of a smooth integrand: halving the step should
        // roughly quarter the error; ask for at least halving.
        for w in errors.windows(2) {
            assert!(w[1] < 0.5 * w[0], "errors do not shrink: {errors:?}");
        }
        assert!(errors[0] > 1e-4, "the test volume is too easy: {errors:?}");
    }

    #[test]
    fn no_nan_at_the_extremes() {
        let vol = soft_ball([12, 10, 9], [0.7, 1.0, 1.9], 5.0);
        let tf = TransferFunction::new(
            vec![ColorPoint { x: 0.0, rgb: [1.0, 0.5, 0.0] }],
            vec![OpacityPoint { x: 0.0, a: 0.0 }, OpacityPoint { x: 0.5, a: 1.0 }],
        )
        .unwrap();
        let shaded = |step: f64, mode: Mode| Quality {
            step_voxels: step,
            shading: Some(Shading::default()),
            ert_threshold: 0.99,
            mode,
            ..Quality::default()
        };
        let c = vol.center();
        let inside = Camera::looking_at(c, DVec3::new(1.0, 0.2, 0.1), DVec3::Z, 0.5, 90.0);
        let outside = Camera::looking_at(c, DVec3::new(-0.4, 1.0, -0.3), DVec3::Z, 40.0, 40.0);
        // Orthographic along z with pixel centres exactly on the x = -0.5
        // and y = -0.5 voxel faces (index space = patient space + offsets).
        let lo = vol.corners()[0];
        let on_faces = Camera {
            eye: DVec3::new(lo.x, lo.y, -100.0),
            target: DVec3::new(lo.x, lo.y, 0.0),
            up: DVec3::Y,
            projection: Projection::Orthographic { height_mm: 2.0 },
            near: 0.0,
        };
        let cases = [
            (inside, shaded(1e-3, Mode::Composite), 6),
            (outside, shaded(1e-3, Mode::Mip), 6),
            (outside, shaded(50.0, Mode::Composite), 16),
            (inside, shaded(50.0, Mode::Composite), 16),
            // Odd sizes put the middle ray exactly on the camera's axis.
            (on_faces, shaded(0.5, Mode::Composite), 17),
            (on_faces, shaded(0.5, Mode::Mip), 17),
            (outside, shaded(-1.0, Mode::Composite), 4),
            (outside, shaded(f64::NAN, Mode::Composite), 4),
            (outside, Quality { opacity_unit_mm: 0.0, ..shaded(0.7, Mode::Composite) }, 8),
        ];
        for (i, (cam, q, size)) in cases.iter().enumerate() {
            let img = render(&vol, &tf, cam, q, *size, *size, 0.99999);
            assert_sane(&img);
            if i < 2 {
                assert!(img.pixels.iter().any(|p| p[3] > 0.0), "case {i} saw nothing");
            }
        }
        // A zero-length ray interval: the eye sits on the far face, looking out.
        let hi = vol.corners()[7];
        let edge = Camera::looking_at(hi, DVec3::ONE, DVec3::Z, 0.0, 60.0);
        assert_sane(&render(&vol, &tf, &edge, &shaded(0.5, Mode::Composite), 8, 8, 0.0));
        // Far from the origin, with a rotated, sheared affine.
        let mut far = vol.clone();
        far.index_to_patient = DMat4::from_cols(
            DVec4::new(0.6, 0.3, 0.0, 0.0),
            DVec4::new(-0.2, 0.9, 0.1, 0.0),
            DVec4::new(0.0, 0.4, 1.8, 0.0),
            DVec4::new(1.0e6, -2.0e6, 5.0e5, 1.0),
        );
        let cam = Camera::looking_at(far.center(), DVec3::new(0.2, 1.0, 0.1), DVec3::Z, 50.0, 30.0);
        let img = render(&far, &tf, &cam, &shaded(0.5, Mode::Composite), 12, 12, 0.0);
        assert_sane(&img);
        assert!(img.pixels.iter().any(|p| p[3] > 0.5));
    }

    #[test]
    fn bad_inputs_render_as_background() {
        let tf = constant_tf([1.0; 3], 0.5);
        let cam = Camera::looking_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 20.0, 30.0);
        let q = Quality::default();
        let good = Volume::axis_aligned([4, 4, 4], [1.0; 3], [-1.5; 3], Voxels::U8(vec![9; 64]));
        assert!(render(&good, &tf, &cam, &q, 6, 6, 0.0).pixels.iter().any(|p| p[3] > 0.5));
        let short = Volume { voxels: Voxels::U8(vec![9; 10]), ..good.clone() };
        let flat = Volume::axis_aligned([4, 4, 4], [1.0, 0.0, 1.0], [-1.5; 3], Voxels::U8(vec![9; 64]));
        let empty = Volume { dims: [4, 0, 4], voxels: Voxels::U8(vec![]), ..good.clone() };
        for vol in [short, flat, empty] {
            let img = render(&vol, &tf, &cam, &q, 6, 6, 0.0);
            assert!(img.pixels.iter().all(|p| *p == [0.0; 4]));
        }
        let no_points = TransferFunction { color: vec![], opacity: tf.opacity.clone() };
        assert!(render(&good, &no_points, &cam, &q, 6, 6, 0.0).pixels.iter().all(|p| *p == [0.0; 4]));
        let img = render(&good, &tf, &cam, &q, 0, 5, 0.0);
        assert!(img.pixels.is_empty() && img.to_rgba8().is_empty());
    }

    #[test]
    fn shading_follows_the_patient_space_normal() {
        // Value = index i on a sheared grid: its iso-surfaces are the planes
        // spanned by the j and k axes in patient space, so a view along the
        // j axis grazes them (n·d = 0) and a view along their normal meets
        // them head-on (n·d = 1).
        let dims = [9, 9, 9];
        let mut vol = volume_from(dims, [1.0; 3], [0.0; 3], |i, _, _| i as f32);
        let (ax, ay, az) = (DVec3::new(0.9, 0.1, 0.0), DVec3::new(0.5, 1.4, 0.2), DVec3::new(0.0, -0.3, 2.0));
        vol.index_to_patient = DMat4::from_cols(ax.extend(0.0), ay.extend(0.0), az.extend(0.0), DVec4::W);
        let normal = ay.cross(az).normalize();
        let rgb = [0.3, 0.5, 0.7];
        let sh = Shading { ambient: 0.2, diffuse: 0.6, specular: 0.25, shininess: 8.0 };
        let tf = constant_tf(rgb, 0.3);
        let q = Quality { shading: Some(sh), ..no_ert(Mode::Composite) };
        for (forward, ndl) in [(ay, 0.0), (normal, 1.0), (-normal, 1.0)] {
            let up = if forward.cross(DVec3::Z).length() > 0.1 { DVec3::Z } else { DVec3::X };
            let cam = ortho(vol.center(), forward, up, 2.0);
            let img = render(&vol, &tf, &cam, &q, 2, 2, 0.0);
            for p in &img.pixels {
                assert!(p[3] > 0.5);
                for c in 0..3 {
                    let want = (rgb[c] * (sh.ambient + sh.diffuse * ndl) + sh.specular * f64::powf(ndl, 8.0)).min(1.0);
                    assert!((p[c] / p[3] - want).abs() < 1e-9, "n·d = {ndl}: {p:?}, want {want}");
                }
            }
        }
        // A flat field has no normal: it stays unshaded.
        let flat = volume_from(dims, [1.0; 3], [0.0; 3], |_, _, _| 1.0);
        let cam = ortho(flat.center(), DVec3::Y, DVec3::Z, 2.0);
        let img = render(&flat, &tf, &cam, &q, 2, 2, 0.0);
        for p in &img.pixels {
            assert!((p[0] / p[3] - rgb[0]).abs() < 1e-12);
        }
    }

    #[test]
    fn anisotropic_spacing_keeps_the_silhouette() {
        // A ball of radius 8 mm as a distance ramp (iso 0.5 at 8 mm) on a
        // 20 mm cube, sampled isotropically and on a grid 8 times coarser in z.
        let r = 8.0;
        let ball = |spacing: [f64; 3]| {
            let dims = [0, 1, 2].map(|a| (20.0 / spacing[a]).round() as u32);
            let c = [0, 1, 2].map(|a| (dims[a] as f64 - 1.0) * 0.5 * spacing[a]);
            volume_from(dims, spacing, [0.0; 3], |i, j, k| {
                let p = DVec3::new(
                    i as f64 * spacing[0] - c[0],
                    j as f64 * spacing[1] - c[1],
                    k as f64 * spacing[2] - c[2],
                );
                (0.5 + (r - p.length()) * 0.5).clamp(0.0, 1.0) as f32
            })
        };
        let tf = TransferFunction::new(
            vec![ColorPoint { x: 0.0, rgb: [1.0; 3] }],
            vec![OpacityPoint { x: 0.49, a: 0.0 }, OpacityPoint { x: 0.51, a: 1.0 }],
        )
        .unwrap();
        let q = Quality { step_voxels: 0.5, ..no_ert(Mode::Composite) };
        let size = 64;
        let view_mm = 24.0;
        let pixel_area = (view_mm / size as f64).powi(2);
        let expected = std::f64::consts::PI * r * r;
        // Seen along x the silhouette spans the coarse z axis; the oblique
        // view mixes all three.
        for forward in [DVec3::X, DVec3::new(0.5, 0.7, 0.5)] {
            let mut areas = Vec::new();
            for spacing in [[0.5, 0.5, 0.5], [0.25, 0.25, 2.0]] {
                let vol = ball(spacing);
                let cam = ortho(vol.center(), forward, DVec3::Z, view_mm);
                let img = render(&vol, &tf, &cam, &q, size, size, 0.0);
                let covered = img.pixels.iter().filter(|p| p[3] > 0.5).count();
                areas.push(covered as f64 * pixel_area);
            }
            for a in &areas {
                assert!((a / expected - 1.0).abs() < 0.03, "areas {areas:?} vs {expected}");
            }
            assert!((areas[0] / areas[1] - 1.0).abs() < 0.03, "areas {areas:?}");
        }
    }

    #[test]
    fn overlong_rays_are_cut_and_counted() {
        // 1100 voxels at a step of 1e-4 voxels: 1.1e7 cells, over the cap.
        let vol = volume_from([1100, 1, 1], [1.0; 3], [0.0; 3], |i, _, _| if i == 1099 { 1.0 } else { 0.0 });
        let tf = TransferFunction::ramp(0.0, 1.0);
        let cam = ortho(vol.center(), DVec3::X, DVec3::Z, 1.0);
        let q = Quality { step_voxels: 1e-4, ..no_ert(Mode::Mip) };
        let img = render(&vol, &tf, &cam, &q, 1, 1, 0.0);
        assert_eq!(img.truncated_rays, 1);
        // The bright last voxel lies beyond the cut.
        assert_eq!(img.pixels[0], [0.0, 0.0, 0.0, 1.0]);
        let q = Quality { step_voxels: 1e-3, ..q };
        let img = render(&vol, &tf, &cam, &q, 1, 1, 0.0);
        assert_eq!(img.truncated_rays, 0);
        assert!(img.pixels[0][0] > 0.999, "{:?}", img.pixels[0]);
    }

    #[test]
    fn rgba8_rounds_and_clamps() {
        let img = RefImage {
            width: 2,
            height: 1,
            pixels: vec![[0.0, 0.5, 1.0, 1.0], [1.2, -0.1, 0.002, 0.998]],
            truncated_rays: 0,
        };
        assert_eq!(img.to_rgba8(), vec![0, 128, 255, 255, 255, 0, 1, 254]);
        assert_eq!(img.pixel(2, 0), None);
    }
}
