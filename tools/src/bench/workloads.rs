//! The workloads the scenarios build: a renderer for the dataset's scene
//! changed as the scenario asks (another proxy, lenses over the context,
//! a selection brushed every frame, the roofline), owning its GPU
//! resources and rendering one frame per call. Which scenario uses which
//! builder, with what parameters, is [`super::scenarios`]' table.

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};
use loupe_engine::edit::EditMode;
use loupe_engine::gpu::PassTime;
use loupe_engine::gpu::{Context, GpuError};
use loupe_engine::render::{
    proxy_mesh, region_descs, scene_datasets, EditError, Frame, InsideTest, Method, RegionDesc, Renderer, Repeat,
};
use loupe_engine::scene::{
    Camera, IntervalSource, Lens, OpacityPoint, Proxy, Quality, Region, Scene, Selection, Shape, TransferFunction,
};

/// Something that renders a scenario's frames; it owns its GPU resources.
pub trait Workload {
    /// Renders one frame (a scenario that animates advances here).
    fn render(&mut self, ctx: &Context) -> Result<Frame, GpuError>;
    /// Whether the last frame ran the brush pass; `None` where the
    /// scenario has no brush.
    fn brush_ran(&self) -> Option<bool> {
        None
    }
    fn destroy(self: Box<Self>, ctx: &Context);
}

/// A scenario ready to run.
pub struct Built {
    /// The scene as the scenario renders it (for its description and hash).
    pub scene: Scene,
    /// The proxy mesh drawn: vertices, triangles.
    pub proxy_size: (usize, usize),
    /// Parameters beyond the scene (lens pose, brush size, …).
    pub params: BTreeMap<String, serde_json::Value>,
    pub workload: Box<dyn Workload>,
}

/// The plain renderer over the scene's own proxy.
pub struct Plain {
    renderer: Renderer,
    camera: Camera,
    quality: Quality,
}

impl Workload for Plain {
    fn render(&mut self, ctx: &Context) -> Result<Frame, GpuError> {
        self.renderer.render(ctx, &self.camera, &self.quality)
    }

    fn destroy(self: Box<Self>, ctx: &Context) {
        self.renderer.destroy(ctx);
    }
}

/// The scene with its proxy hull at a vertex budget.
pub fn with_hull(mut scene: Scene, vertices: u32) -> Scene {
    scene.proxy = Proxy::Hull { vertices };
    scene
}

/// Builds the plain renderer for `scene` as it is.
pub fn build_plain(ctx: &Context, scene: Scene, progress: &dyn Fn(u64, u64)) -> Result<Built, GpuError> {
    let mesh = proxy_mesh(&scene, progress);
    let mut renderer =
        Renderer::new(ctx, &scene.volume, &scene.tf, &mesh.positions, &mesh.indices, scene.width, scene.height)?;
    let mut params = BTreeMap::new();
    if let Err(e) = gradient_volume(ctx, &mut renderer, &scene.quality, &mut params) {
        renderer.destroy(ctx);
        return Err(e);
    }
    let workload = Box::new(Plain { renderer, camera: scene.camera, quality: scene.quality });
    Ok(Built { proxy_size: (mesh.vertex_count(), mesh.triangle_count()), params, workload, scene })
}

/// Builds the scene's gradient volumes at upload (`Gradient::Volume`,
/// shaded), logs their memory and build time, and records their bytes as
/// `gradient_bytes` (absent without them, so other scenes hash as before).
fn gradient_volume(
    ctx: &Context,
    renderer: &mut Renderer,
    quality: &Quality,
    params: &mut BTreeMap<String, serde_json::Value>,
) -> Result<(), GpuError> {
    renderer.ensure_gradients(ctx, quality)?;
    if let (bytes, Some(ms)) = renderer.gradient_info() {
        eprintln!("gradient volume: {bytes} bytes ({:.1} MiB), built in {ms:.1} ms", bytes as f64 / 1048576.0);
        params.insert("gradient_bytes".into(), serde_json::json!(bytes));
    }
    Ok(())
}

/// The scene with `lenses` spherical lenses over its context, rendered with
/// `method`. The lenses sit on the front half of the volume (where the rays
/// enter), spread along x, each showing the context's dataset through a
/// transfer function of its own (the context's colours, ten times as dense).
pub fn build_regions(
    ctx: &Context,
    mut scene: Scene,
    progress: &dyn Fn(u64, u64),
    lenses: usize,
    method: Method,
) -> Result<Built, GpuError> {
    let c = scene.volume.center();
    let corners = scene.volume.corners();
    let extent = corners[7] - corners[0];
    let radius = extent.abs().min_element() * 0.2;
    let forward = (scene.camera.target - scene.camera.eye).normalize_or_zero();
    let dense = TransferFunction {
        color: scene.tf.color.clone(),
        opacity: scene.tf.opacity.iter().map(|p| OpacityPoint { x: p.x, a: (p.a * 10.0).min(1.0) }).collect(),
    };
    let mut params = BTreeMap::new();
    for i in 0..lenses {
        let spread = if lenses > 1 { i as f64 / (lenses - 1) as f64 - 0.5 } else { 0.0 };
        let center = c - forward * radius + DVec3::new(spread * extent.x.abs() * 0.5, 0.0, 0.0);
        scene.regions.push(Region {
            name: format!("lens{i}"),
            source: IntervalSource::Lens(Lens { shape: Shape::Sphere { radius }, center, rotation: DQuat::IDENTITY }),
            dataset: 0,
            tf: dense.clone(),
            shading: scene.quality.shading,
        });
    }
    params.insert("lenses".into(), serde_json::json!(lenses));
    params.insert("lens_radius_mm".into(), serde_json::json!(radius));
    regions_workload(ctx, scene, progress, method, params)
}

/// The scene with its regions and selections removed.
pub fn stripped(mut scene: Scene) -> Scene {
    scene.regions.clear();
    scene.selections.clear();
    scene
}

/// A scene file's own regions (only its lenses if `lenses_only`), its
/// selections removed, rendered with `method`.
pub fn build_scene_regions(
    ctx: &Context,
    mut scene: Scene,
    progress: &dyn Fn(u64, u64),
    lenses_only: bool,
    method: Method,
) -> Result<Built, GpuError> {
    scene.selections.clear();
    if lenses_only {
        scene.regions.retain(|r| matches!(r.source, IntervalSource::Lens(_)));
    }
    let mut params = BTreeMap::new();
    params.insert("regions_of_scene".into(), serde_json::json!(scene.regions.len()));
    regions_workload(ctx, scene, progress, method, params)
}

/// The region renderer for the scene's regions over its context.
fn regions_workload(
    ctx: &Context,
    scene: Scene,
    progress: &dyn Fn(u64, u64),
    method: Method,
    mut params: BTreeMap<String, serde_json::Value>,
) -> Result<Built, GpuError> {
    params.insert("method".into(), serde_json::json!(format!("{method:?}")));
    let regions = region_descs(&scene, progress);
    // The context comes last, its mesh is the proxy drawn: its size needs
    // no second marching-cubes run.
    let proxy_size = regions.last().map_or((0, 0), |c| (c.mesh.vertex_count(), c.mesh.triangle_count()));
    let mut renderer =
        Renderer::with_regions(ctx, &scene_datasets(&scene), regions, scene.width, scene.height, method)?;
    if let Err(e) = gradient_volume(ctx, &mut renderer, &scene.quality, &mut params) {
        renderer.destroy(ctx);
        return Err(e);
    }
    let mem = renderer.region_memory();
    params.insert("mesh_bytes".into(), serde_json::json!(mem.mesh_bytes));
    params.insert("layer_bytes".into(), serde_json::json!(mem.layer_bytes));
    params.insert("mask_bytes".into(), serde_json::json!(mem.mask_bytes));
    let workload = Box::new(Plain { renderer, camera: scene.camera, quality: scene.quality });
    Ok(Built { proxy_size, params, workload, scene })
}

/// How the edit scenarios' brush goes from frame to frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Along a line across the front surface, carving as it goes
    /// (stroke-N, brush-SIZE).
    Moving,
    /// Held at one pose, its pass run in every frame although it moves
    /// nothing more (edit-N, as the dissertation measured).
    Held,
    /// Held at one pose, its pass skipped, as a user holding the brush
    /// still gets it (held-N).
    HeldSkipped,
}

/// The most applications a held brush gets at setup to stop moving vertices.
const SETTLE_MAX: u32 = 64;

/// Editing while rendering, on a proxy hull of `vertices` vertices: a
/// selection built on that hull (its kept copy is the proxy itself, so the
/// pre-pass draws only what the brush changed of the deformable copy)
/// brushed every frame by a sphere of radius `radius_frac` × the volume's
/// smallest extent. The sphere sits on the middle of the front surface or
/// moves along a line across it ([`Motion`]). The brush pass's GPU time is
/// the frame's `edit`, its wall time part of `cpu_frame`. The selection
/// shows the context's own transfer function, so the image stays plain-N's
/// and the ratio to it is the cost of editing itself (the brush pass, the
/// redrawn part of the deformable mesh, the selection's segments in the
/// raycast), not of what an erase would expose (deeper rays through the
/// interior). A held brush stops moving vertices after a few applications;
/// it is applied at setup until it does, so every timed frame of edit-N
/// runs the same pass (moving nothing, the image held-N's) and every one of
/// held-N skips it (`Renderer::brush_with`).
pub fn build_edit(
    ctx: &Context,
    scene: Scene,
    progress: &dyn Fn(u64, u64),
    vertices: u32,
    radius_frac: f64,
    motion: Motion,
) -> Result<Built, GpuError> {
    // The selection is built on the proxy hull itself (the kept copy is
    // the proxy), as in the dissertation, so plain-N is the fair base.
    let mut scene = with_hull(scene, vertices);
    scene.selections.insert(
        0,
        Selection {
            name: "edited".into(),
            mode: EditMode::Select,
            dataset: 0,
            tf: scene.tf.clone(),
            shading: scene.quality.shading,
            vertices,
        },
    );
    edit_workload(ctx, scene, progress, radius_frac, motion)
}

/// Editing on a scene file's first selection (its regions removed), on a
/// proxy hull of the selection's vertex budget, so that its plain-N is the
/// fair base as for edit-N.
pub fn build_scene_edit(
    ctx: &Context,
    mut scene: Scene,
    progress: &dyn Fn(u64, u64),
    radius_frac: f64,
    motion: Motion,
) -> Result<Built, GpuError> {
    scene.regions.clear();
    let vertices = scene.selections.first().map_or(0, |s| s.vertices);
    edit_workload(ctx, with_hull(scene, vertices), progress, radius_frac, motion)
}

/// Brushes the scene's first selection every frame as `motion` says.
fn edit_workload(
    ctx: &Context,
    scene: Scene,
    progress: &dyn Fn(u64, u64),
    radius_frac: f64,
    motion: Motion,
) -> Result<Built, GpuError> {
    let mut renderer = Renderer::for_scene(ctx, &scene, progress)?;
    let hull = renderer.selection_mesh(0).expect("one selection");
    let proxy_size = (hull.vertex_count(), hull.triangle_count());
    let path = BrushPath::of(&scene, radius_frac);
    let radius = path.radius;
    let mut params = BTreeMap::new();
    params.insert("selection_vertices".into(), serde_json::json!(proxy_size.0));
    params.insert("selection_shares_proxy".into(), serde_json::json!(renderer.selection_shares_proxy(0)));
    params.insert("brush_radius_mm".into(), serde_json::json!(radius));
    params.insert("inside_test".into(), serde_json::json!("analytic"));
    params.insert("brush_moving".into(), serde_json::json!(motion == Motion::Moving));
    if motion == Motion::Held {
        // Only edit-N's parameters change: held-N keeps those of the
        // edit-N of before, which measured what held-N measures.
        params.insert("brush_pass_every_frame".into(), serde_json::json!(true));
    }
    let repeat = if motion == Motion::HeldSkipped { Repeat::Skip } else { Repeat::Run };
    if motion != Motion::Moving {
        if let Err(e) = settle(ctx, &mut renderer, &Editing::lens_at(path.start, radius), &scene.camera) {
            renderer.destroy(ctx);
            return Err(e);
        }
    }
    let workload = Box::new(Editing {
        renderer,
        camera: scene.camera,
        quality: scene.quality,
        start: path.start,
        step: if motion == Motion::Moving { path.step } else { DVec3::ZERO },
        radius,
        repeat,
        frame: 0,
        ran: None,
    });
    Ok(Built { proxy_size, params, workload, scene })
}

/// Applies the held brush until its pass is skipped (it moved nothing), at
/// most [`SETTLE_MAX`] times. Should it not settle, held-N's frames'
/// `brush_ran` says so.
fn settle(ctx: &Context, renderer: &mut Renderer, lens: &Lens, camera: &Camera) -> Result<(), GpuError> {
    for _ in 0..SETTLE_MAX {
        let applied = renderer
            .brush_with(ctx, 0, lens, None, camera, InsideTest::Analytic, Repeat::Skip)
            .map_err(EditError::into_gpu)?;
        if applied.is_none() {
            break;
        }
    }
    Ok(())
}

/// Where the edit scenarios' brush (and the sweep's brush knob) goes: a
/// sphere of `radius_frac` × the volume's smallest extent, starting on the
/// middle of the front surface, stepping along x.
pub struct BrushPath {
    pub radius: f64,
    pub start: DVec3,
    pub step: DVec3,
}

impl BrushPath {
    pub fn of(scene: &Scene, radius_frac: f64) -> BrushPath {
        let corners = scene.volume.corners();
        let extent = (corners[7] - corners[0]).abs();
        let forward = (scene.camera.target - scene.camera.eye).normalize_or_zero();
        BrushPath {
            radius: extent.min_element() * radius_frac,
            // The front surface lies about half an extent before the centre.
            start: scene.volume.center() - forward * (extent.dot(forward.abs()) * 0.45),
            step: DVec3::new(extent.x * 0.02, 0.0, 0.0),
        }
    }
}

/// Brush, then render, every frame.
struct Editing {
    renderer: Renderer,
    camera: Camera,
    quality: Quality,
    start: DVec3,
    step: DVec3,
    radius: f64,
    repeat: Repeat,
    frame: u32,
    /// Whether the last frame ran the brush pass.
    ran: Option<bool>,
}

impl Editing {
    fn lens_at(center: DVec3, radius: f64) -> Lens {
        Lens { shape: Shape::Sphere { radius }, center, rotation: DQuat::IDENTITY }
    }
}

impl Workload for Editing {
    fn render(&mut self, ctx: &Context) -> Result<Frame, GpuError> {
        // Back and forth over 20 positions, so long runs stay on the volume.
        let k = (self.frame % 40) as f64;
        let offset = if k < 20.0 { k - 10.0 } else { 30.0 - k };
        self.frame += 1;
        let lens = Editing::lens_at(self.start + self.step * offset, self.radius);
        let start = std::time::Instant::now();
        let applied = self
            .renderer
            .brush_with(ctx, 0, &lens, None, &self.camera, InsideTest::Analytic, self.repeat)
            .map_err(EditError::into_gpu)?;
        self.ran = Some(applied.is_some());
        let brush_wall_ms = start.elapsed().as_secs_f64() * 1e3;
        // Skipped (held still on what it carved): no GPU time.
        let edit_ms = self.renderer.last_edit_ms().unwrap_or(0.0);
        let mut f = self.renderer.render(ctx, &self.camera, &self.quality)?;
        f.times.insert(0, PassTime { pass: "edit", ms: edit_ms });
        f.cpu_ms += brush_wall_ms;
        Ok(f)
    }

    fn brush_ran(&self) -> Option<bool> {
        self.ran
    }

    fn destroy(self: Box<Self>, ctx: &Context) {
        self.renderer.destroy(ctx);
    }
}

/// The roofline of the plain scene: its proxy and rays, with the raycast
/// replaced by the fetch-and-lookup march, fitted to take per pixel the
/// samples the plain raycast takes (early termination included). Records
/// the samples per frame of both, which must agree.
pub fn build_roofline(ctx: &Context, scene: Scene, progress: &dyn Fn(u64, u64)) -> Result<Built, GpuError> {
    let mesh = proxy_mesh(&scene, progress);
    let context = RegionDesc {
        name: "context".into(),
        mesh: mesh.clone(),
        coarse: None,
        mesh_to_patient: scene.volume.index_to_patient,
        dataset: 0,
        tf: scene.tf.clone(),
        shading: None,
        lens: None,
        deformed: None,
    };
    let mut renderer =
        Renderer::with_regions(ctx, &[&scene.volume], vec![context], scene.width, scene.height, Method::Roofline)?;
    let fitted = renderer
        .fit_roofline(ctx, &scene.camera, &scene.quality)
        .and_then(|raycast| Ok((raycast, renderer.render(ctx, &scene.camera, &scene.quality)?)));
    let (raycast_samples, frame) = match fitted {
        Ok(x) => x,
        Err(e) => {
            renderer.destroy(ctx);
            return Err(e);
        }
    };
    let roofline_samples: u64 = frame.pixels.iter().map(|p| p[3] as u64).sum();
    let mut params = BTreeMap::new();
    params.insert("method".into(), serde_json::json!("Roofline"));
    params.insert("raycast_samples".into(), serde_json::json!(raycast_samples));
    params.insert("roofline_samples".into(), serde_json::json!(roofline_samples));
    let workload = Box::new(Plain { renderer, camera: scene.camera, quality: scene.quality });
    Ok(Built { proxy_size: (mesh.vertex_count(), mesh.triangle_count()), params, workload, scene })
}

pub fn build_plain_box(ctx: &Context, mut scene: Scene, progress: &dyn Fn(u64, u64)) -> Result<Built, GpuError> {
    scene.proxy = Proxy::Box;
    build_plain(ctx, scene, progress)
}
