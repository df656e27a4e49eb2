//! What `loupe bench` can run: the datasets (the phantom at the
//! dissertation's CT size, the real head CT) and the scenario table. A
//! scenario is one entry in [`SCENARIOS`]: its name, the base scenario it
//! is a variant of (run interleaved with it, reported as `name/base`), and
//! a function that turns the dataset's scene into something that renders
//! frames. Scenarios the issue names whose features do not exist yet are
//! listed in [`PLANNED`] with what they need, so `--help` and the error
//! for an unknown name can say so; adding one is adding its entry to
//! [`SCENARIOS`] and removing it from [`PLANNED`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use loupe_engine::edit::EditMode;
use loupe_engine::gpu::PassTime;
use loupe_engine::gpu::{Context, GpuError};
use loupe_engine::render::{proxy_mesh, EditError, Frame, InsideTest, Method, RegionDesc, Renderer};
use loupe_engine::scene::{
    parse_scene_spec, Camera, DatasetSpec, IntervalSource, Lens, OpacityPoint, Proxy, Quality, Region, Scene,
    SceneError, Selection, Shape, TransferFunction,
};

/// Something that renders a scenario's frames; it owns its GPU resources.
pub trait Workload {
    /// Renders one frame (a scenario that animates advances here).
    fn render(&mut self, ctx: &Context) -> Result<Frame, GpuError>;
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

pub type BuildFn = fn(&Context, Scene, &dyn Fn(u64, u64)) -> Result<Built, GpuError>;

pub struct Scenario {
    pub name: &'static str,
    /// The scenario this one is a variant of.
    pub base: Option<&'static str>,
    pub about: &'static str,
    /// Runs whenever its base runs, so their ratio is in every result
    /// (`plain-box` with `plain`); otherwise only when asked for.
    pub with_base: bool,
    pub build: BuildFn,
}

impl std::fmt::Debug for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

/// Every scenario that can run now.
pub const SCENARIOS: &[Scenario] = &[
    Scenario {
        name: "plain",
        base: None,
        about: "plain raycasting inside the proxy hull (the dataset's scene as it is)",
        with_base: false,
        build: build_plain,
    },
    Scenario {
        name: "plain-box",
        base: Some("plain"),
        about: "plain raycasting with the bounding box as the proxy instead of the hull",
        with_base: true,
        build: build_plain_box,
    },
    Scenario {
        name: "lens",
        base: Some("plain"),
        about: "one spherical Magic Lens (another transfer function inside), segmented raycast: 2 regions",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 1, Method::Segmented),
    },
    Scenario {
        name: "regions-3",
        base: Some("plain"),
        about: "3 regions (2 lenses over the context), segmented raycast",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 2, Method::Segmented),
    },
    Scenario {
        name: "regions-8",
        base: Some("plain"),
        about: "8 regions (7 lenses over the context), segmented raycast",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 7, Method::Segmented),
    },
    Scenario {
        name: "branching-1",
        base: Some("lens"),
        about: "the lens scene, per-sample analytic inside test instead of segments",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 1, Method::Branching),
    },
    Scenario {
        name: "branching-3",
        base: Some("regions-3"),
        about: "the 3-region scene, per-sample analytic inside tests instead of segments",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 2, Method::Branching),
    },
    Scenario {
        name: "branching-8",
        base: Some("regions-8"),
        about: "the 8-region scene, per-sample analytic inside tests instead of segments",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 7, Method::Branching),
    },
    Scenario {
        name: "mask-1",
        base: Some("lens"),
        about: "the lens scene, a 256-voxel label volume looked up per sample instead of segments",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 1, Method::Mask { resolution: MASK_RESOLUTION }),
    },
    Scenario {
        name: "mask-3",
        base: Some("regions-3"),
        about: "the 3-region scene, a 256-voxel label volume looked up per sample",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 2, Method::Mask { resolution: MASK_RESOLUTION }),
    },
    Scenario {
        name: "mask-8",
        base: Some("regions-8"),
        about: "the 8-region scene, a 256-voxel label volume looked up per sample",
        with_base: false,
        build: |c, s, p| build_regions(c, s, p, 7, Method::Mask { resolution: MASK_RESOLUTION }),
    },
    Scenario {
        name: ROOFLINE,
        base: Some("plain"),
        about: "the limit: plain's raycast samples (same rays, step, count), each only a fetch and a transfer-function lookup; roofline/plain raycast time is the efficiency",
        with_base: false,
        build: build_roofline,
    },
    Scenario {
        name: "plain-8k",
        base: None,
        about: "plain raycasting inside a 7800-vertex proxy hull (the base of edit-8k)",
        with_base: false,
        build: |c, s, p| build_plain(c, with_hull(s, 7800), p),
    },
    Scenario {
        name: "plain-30k",
        base: None,
        about: "plain raycasting inside a 30218-vertex proxy hull (the base of edit-30k)",
        with_base: false,
        build: |c, s, p| build_plain(c, with_hull(s, 30218), p),
    },
    Scenario {
        name: "plain-59k",
        base: None,
        about: "plain raycasting inside a 59042-vertex proxy hull (the base of edit-59k)",
        with_base: false,
        build: |c, s, p| build_plain(c, with_hull(s, 59042), p),
    },
    Scenario {
        name: "plain-95k",
        base: None,
        about: "plain raycasting inside a 95000-vertex proxy hull (the base of edit-95k)",
        with_base: false,
        build: |c, s, p| build_plain(c, with_hull(s, 95000), p),
    },
    Scenario {
        name: "edit-8k",
        base: Some("plain-8k"),
        about: "editing on a 7800-vertex proxy hull, as the dissertation measured it: every frame a medium brush at one fixed pose on the front surface is applied to the selection built on the hull, then the frame renders (the selection shows the context's transfer function, so the image is plain-8k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 7800, 0.2, false),
    },
    Scenario {
        name: "stroke-8k",
        base: Some("plain-8k"),
        about: "a stroke in progress on a 7800-vertex proxy hull: every frame the medium brush moves on along a path across the front surface and carves, then the frame renders (the image is plain-8k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 7800, 0.2, true),
    },
    Scenario {
        name: "edit-30k",
        base: Some("plain-30k"),
        about: "editing on a 30218-vertex proxy hull, as the dissertation measured it: every frame a medium brush at one fixed pose on the front surface is applied to the selection built on the hull, then the frame renders (the selection shows the context's transfer function, so the image is plain-30k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 30218, 0.2, false),
    },
    Scenario {
        name: "stroke-30k",
        base: Some("plain-30k"),
        about: "a stroke in progress on a 30218-vertex proxy hull: every frame the medium brush moves on along a path across the front surface and carves, then the frame renders (the image is plain-30k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 30218, 0.2, true),
    },
    Scenario {
        name: "edit-59k",
        base: Some("plain-59k"),
        about: "editing on a 59042-vertex proxy hull, as the dissertation measured it: every frame a medium brush at one fixed pose on the front surface is applied to the selection built on the hull, then the frame renders (the selection shows the context's transfer function, so the image is plain-59k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 59042, 0.2, false),
    },
    Scenario {
        name: "stroke-59k",
        base: Some("plain-59k"),
        about: "a stroke in progress on a 59042-vertex proxy hull: every frame the medium brush moves on along a path across the front surface and carves, then the frame renders (the image is plain-59k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 59042, 0.2, true),
    },
    Scenario {
        name: "edit-95k",
        base: Some("plain-95k"),
        about: "editing on a 95000-vertex proxy hull, as the dissertation measured it: every frame a medium brush at one fixed pose on the front surface is applied to the selection built on the hull, then the frame renders (the selection shows the context's transfer function, so the image is plain-95k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 95000, 0.2, false),
    },
    Scenario {
        name: "stroke-95k",
        base: Some("plain-95k"),
        about: "a stroke in progress on a 95000-vertex proxy hull: every frame the medium brush moves on along a path across the front surface and carves, then the frame renders (the image is plain-95k's)",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 95000, 0.2, true),
    },
    Scenario {
        name: "brush-small",
        base: Some("stroke-30k"),
        about: "a stroke on the 30k-vertex selection with a brush of radius 0.05 × the volume's smallest extent",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 30218, 0.05, true),
    },
    Scenario {
        name: "brush-medium",
        base: Some("stroke-30k"),
        about: "a stroke on the 30k-vertex selection with a brush of radius 0.2 × the volume's smallest extent",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 30218, 0.2, true),
    },
    Scenario {
        name: "brush-large",
        base: Some("stroke-30k"),
        about: "a stroke on the 30k-vertex selection with a brush of radius 0.45 × the volume's smallest extent",
        with_base: false,
        build: |c, s, p| build_edit(c, s, p, 30218, 0.45, true),
    },
];

/// Label volume resolution of the mask baseline (voxels, longest side).
pub const MASK_RESOLUTION: u32 = 256;

/// A scenario the issue names that waits for a feature.
pub struct Planned {
    pub name: &'static str,
    pub needs: &'static str,
}

/// Empty now that every scenario the issue names exists; kept so that a
/// new scenario can be announced before it runs.
pub const PLANNED: &[Planned] = &[];

/// The roofline scenario: a group holding it states the efficiency of its
/// base's raycast (see [`super::json::Group::efficiency`]).
pub const ROOFLINE: &str = "roofline";
/// The metric the efficiency is the ratio of: the raycast pass's GPU time.
pub const EFFICIENCY_METRIC: &str = "raycast";

/// `--builtin dissertation`: the dissertation's experiments, in order.
/// Names not in [`SCENARIOS`] yet are skipped and listed in the result.
pub const DISSERTATION: &[&str] = &[
    "plain",
    "plain-box",
    "lens",
    "edit-8k",
    "edit-30k",
    "edit-59k",
    "edit-95k",
    "stroke-8k",
    "stroke-30k",
    "stroke-59k",
    "stroke-95k",
    "brush-small",
    "brush-medium",
    "brush-large",
    "regions-3",
    "regions-8",
    "branching-1",
    "branching-3",
    "branching-8",
    "mask-1",
    "mask-3",
    "mask-8",
    "roofline",
];

pub const BUILTINS: &[(&str, &[&str])] = &[("dissertation", DISSERTATION)];

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("--scenario {name}: unknown or not yet available scenario ({why}); available: {available}")]
    Unknown { name: String, why: String, available: String },
    #[error("--builtin {name}: unknown builtin; expected one of: {expected}")]
    UnknownBuiltin { name: String, expected: String },
    #[error("--dataset {name}: unknown dataset; expected one of: {expected}")]
    UnknownDataset { name: String, expected: String },
    #[error("dataset {dataset}: {source}")]
    Scene {
        dataset: String,
        #[source]
        source: Box<SceneError>,
    },
    #[error("dataset {dataset}: {path} not found (expected a file; run datasets-scripts/fetch)")]
    Missing { dataset: String, path: String },
}

pub fn available_names() -> String {
    SCENARIOS.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
}

pub fn find(name: &str) -> Result<&'static Scenario, ScenarioError> {
    if let Some(s) = SCENARIOS.iter().find(|s| s.name == name) {
        return Ok(s);
    }
    let why = match PLANNED.iter().find(|p| p.name == name) {
        Some(p) => format!("not yet available: needs {}", p.needs),
        None => "no scenario of that name".into(),
    };
    Err(ScenarioError::Unknown { name: name.into(), why, available: available_names() })
}

/// The text under `loupe bench --help`.
pub fn help_text() -> String {
    let mut s = String::from("Scenarios:\n");
    for sc in SCENARIOS {
        let base = match (sc.base, sc.with_base) {
            (Some(b), true) => format!(" [variant of {b}; runs interleaved with it whenever {b} runs]"),
            (Some(b), false) => format!(" [variant of {b}, run interleaved with it]"),
            (None, _) => String::new(),
        };
        s += &format!("  {:<14} {}{base}\n", sc.name, sc.about);
    }
    if !PLANNED.is_empty() {
        s += "Not yet available:\n";
        for p in PLANNED {
            s += &format!("  {:<14} needs {}\n", p.name, p.needs);
        }
    }
    s += "Datasets:\n";
    for d in DATASETS {
        s += &format!("  {:<14} {}\n", d.name, d.about);
    }
    s += "Builtins:\n  dissertation   every scenario above on phantom and head-ct (those not yet available are skipped and listed)\n";
    s
}

/// A base scenario and its variants, in run order.
pub struct GroupPlan {
    pub members: Vec<&'static Scenario>,
}

/// Groups the requested scenarios: each variant joins its base's group
/// (pulling the base in when it was not asked for), in order of first
/// mention, and every `with_base` variant of a group's base joins too;
/// duplicates are dropped.
pub fn plan(requested: &[&'static Scenario]) -> Vec<GroupPlan> {
    let mut groups: Vec<GroupPlan> = Vec::new();
    for &s in requested {
        let root = root_of(s);
        let gi = match groups.iter().position(|g| g.members[0].name == root.name) {
            Some(i) => i,
            None => {
                groups.push(GroupPlan { members: vec![root] });
                groups.len() - 1
            }
        };
        // The whole chain of bases joins too (branching-8 needs regions-8),
        // each before its variants.
        let mut chain = vec![s];
        while let Some(b) = chain.last().and_then(|c| c.base).and_then(|b| SCENARIOS.iter().find(|x| x.name == b)) {
            chain.push(b);
        }
        for m in chain.into_iter().rev() {
            if !groups[gi].members.iter().any(|x| x.name == m.name) {
                groups[gi].members.push(m);
            }
        }
    }
    for g in &mut groups {
        let mut i = 0;
        while i < g.members.len() {
            let name = g.members[i].name;
            for v in SCENARIOS.iter().filter(|v| v.with_base && v.base == Some(name)) {
                if !g.members.iter().any(|m| m.name == v.name) {
                    g.members.push(v);
                }
            }
            i += 1;
        }
    }
    groups
}

fn root_of(s: &'static Scenario) -> &'static Scenario {
    let mut cur = s;
    // The table is small and acyclic; the bound guards a mistaken entry.
    for _ in 0..SCENARIOS.len() {
        match cur.base.and_then(|b| SCENARIOS.iter().find(|x| x.name == b)) {
            Some(b) => cur = b,
            None => break,
        }
    }
    cur
}

/// Settings that replace the dataset scene's own.
#[derive(Clone, Debug, Default)]
pub struct DatasetOptions {
    /// Phantom voxels per axis; the spacing keeps the dissertation's
    /// physical extent (220 × 220 × 345 mm).
    pub phantom_dims: Option<[u32; 3]>,
    pub size: Option<(u32, u32)>,
    pub step_voxels: Option<f64>,
    pub hull_vertices: Option<u32>,
    pub jitter: Option<bool>,
    pub ert_threshold: Option<f64>,
}

#[derive(Debug)]
pub struct Dataset {
    pub name: &'static str,
    pub about: &'static str,
    /// The scene file it is made from, shipped in tools/scenes.
    pub scene_file: &'static str,
    pub scene_text: &'static str,
}

pub const DATASETS: &[Dataset] = &[
    Dataset {
        name: "phantom",
        about: "Shepp–Logan phantom, 512×512×345 voxels of 0.4297×0.4297×1.0 mm (--phantom-dims scales it)",
        scene_file: "phantom-dissertation.toml",
        scene_text: include_str!("../../scenes/phantom-dissertation.toml"),
    },
    Dataset {
        name: "head-ct",
        about: "the InVesalius head CT (256×256×108, CT-Bone, shaded; datasets-scripts/fetch)",
        scene_file: "head-ct.toml",
        scene_text: include_str!("../../scenes/head-ct.toml"),
    },
];

/// The dissertation's CT grid, the phantom's default.
pub const DISSERTATION_DIMS: [u32; 3] = [512, 512, 345];
pub const DISSERTATION_SPACING: [f64; 3] = [0.4297, 0.4297, 1.0];

pub fn find_dataset(name: &str) -> Result<&'static Dataset, ScenarioError> {
    DATASETS.iter().find(|d| d.name == name).ok_or_else(|| ScenarioError::UnknownDataset {
        name: name.into(),
        expected: DATASETS.iter().map(|d| d.name).collect::<Vec<_>>().join(", "),
    })
}

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

/// Loads a dataset's scene with the overrides applied.
pub fn load_dataset(d: &Dataset, o: &DatasetOptions) -> Result<Scene, ScenarioError> {
    let wrap = |e: SceneError| ScenarioError::Scene { dataset: d.name.into(), source: Box::new(e) };
    let file = scenes_dir().join(d.scene_file);
    let mut spec = parse_scene_spec(d.scene_text, &file.display().to_string()).map_err(wrap)?;
    match &mut spec.dataset {
        DatasetSpec::Phantom { dims, spacing } => {
            if let Some(n) = o.phantom_dims {
                *spacing =
                    std::array::from_fn(|a| DISSERTATION_SPACING[a] * DISSERTATION_DIMS[a] as f64 / n[a].max(1) as f64);
                *dims = n;
            }
        }
        DatasetSpec::Path(p) => {
            let full = scenes_dir().join(&*p);
            if !full.is_file() {
                return Err(ScenarioError::Missing { dataset: d.name.into(), path: full.display().to_string() });
            }
        }
    }
    let mut scene = spec.resolve(&scenes_dir()).map_err(wrap)?;
    if let Some((w, h)) = o.size {
        scene.width = w;
        scene.height = h;
    }
    if let Some(s) = o.step_voxels {
        scene.quality.step_voxels = s;
    }
    if let Some(v) = o.hull_vertices {
        scene.proxy = Proxy::Hull { vertices: v };
    }
    if let Some(j) = o.jitter {
        scene.quality.jitter = j;
    }
    if let Some(t) = o.ert_threshold {
        scene.quality.ert_threshold = t;
    }
    Ok(scene)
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

/// Builds the plain renderer for `scene` as it is.
/// The scene with its proxy hull at a vertex budget.
fn with_hull(mut scene: Scene, vertices: u32) -> Scene {
    scene.proxy = Proxy::Hull { vertices };
    scene
}

pub fn build_plain(ctx: &Context, scene: Scene, progress: &dyn Fn(u64, u64)) -> Result<Built, GpuError> {
    let mesh = proxy_mesh(&scene, progress);
    let renderer =
        Renderer::new(ctx, &scene.volume, &scene.tf, &mesh.positions, &mesh.indices, scene.width, scene.height)?;
    let workload = Box::new(Plain { renderer, camera: scene.camera, quality: scene.quality });
    Ok(Built { proxy_size: (mesh.vertex_count(), mesh.triangle_count()), params: BTreeMap::new(), workload, scene })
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
    params.insert("method".into(), serde_json::json!(format!("{method:?}")));
    let renderer = Renderer::for_scene_with(ctx, &scene, method, progress)?;
    let mem = renderer.region_memory();
    params.insert("mesh_bytes".into(), serde_json::json!(mem.mesh_bytes));
    params.insert("layer_bytes".into(), serde_json::json!(mem.layer_bytes));
    params.insert("mask_bytes".into(), serde_json::json!(mem.mask_bytes));
    let proxy = proxy_mesh(&scene, &|_, _| {});
    let workload = Box::new(Plain { renderer, camera: scene.camera, quality: scene.quality });
    Ok(Built { proxy_size: (proxy.vertex_count(), proxy.triangle_count()), params, workload, scene })
}

/// Editing while rendering, on a proxy hull of `vertices` vertices: a
/// selection built on that hull (its kept copy is the proxy itself, so the
/// pre-pass draws only what the brush changed of the deformable copy)
/// brushed every frame by a sphere of radius `radius_frac` × the volume's
/// smallest extent. The sphere sits on the middle of the front surface or,
/// `moving`, moves along a line across it. The brush pass's GPU time is the
/// frame's `edit`, its wall time part of `cpu_frame`. The selection shows
/// the context's own transfer function, so the image stays plain-N's and
/// the ratio to it is the cost of editing itself (the brush pass, the
/// redrawn part of the deformable mesh, the selection's segments in the
/// raycast), not of what an erase would expose (deeper rays through the
/// interior). A brush held still stops moving vertices after a few frames,
/// and from then on its application is skipped (`Renderer::brush`).
pub fn build_edit(
    ctx: &Context,
    scene: Scene,
    progress: &dyn Fn(u64, u64),
    vertices: u32,
    radius_frac: f64,
    moving: bool,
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
    let renderer = Renderer::for_scene(ctx, &scene, progress)?;
    let hull = renderer.selection_mesh(0).expect("one selection");
    let proxy_size = (hull.vertex_count(), hull.triangle_count());
    let corners = scene.volume.corners();
    let extent = (corners[7] - corners[0]).abs();
    let radius = extent.min_element() * radius_frac;
    let forward = (scene.camera.target - scene.camera.eye).normalize_or_zero();
    // The front surface lies about half an extent before the centre.
    let start = scene.volume.center() - forward * (extent.dot(forward.abs()) * 0.45);
    let mut params = BTreeMap::new();
    params.insert("selection_vertices".into(), serde_json::json!(proxy_size.0));
    params.insert("selection_shares_proxy".into(), serde_json::json!(renderer.selection_shares_proxy(0)));
    params.insert("brush_radius_mm".into(), serde_json::json!(radius));
    params.insert("inside_test".into(), serde_json::json!("analytic"));
    params.insert("brush_moving".into(), serde_json::json!(moving));
    let workload = Box::new(Editing {
        renderer,
        camera: scene.camera,
        quality: scene.quality,
        start,
        step: if moving { DVec3::new(extent.x * 0.02, 0.0, 0.0) } else { DVec3::ZERO },
        radius,
        frame: 0,
    });
    Ok(Built { proxy_size, params, workload, scene })
}

/// Brush, then render, every frame.
struct Editing {
    renderer: Renderer,
    camera: Camera,
    quality: Quality,
    start: DVec3,
    step: DVec3,
    radius: f64,
    frame: u32,
}

impl Workload for Editing {
    fn render(&mut self, ctx: &Context) -> Result<Frame, GpuError> {
        // Back and forth over 20 positions, so long runs stay on the volume.
        let k = (self.frame % 40) as f64;
        let offset = if k < 20.0 { k - 10.0 } else { 30.0 - k };
        self.frame += 1;
        let lens = Lens {
            shape: Shape::Sphere { radius: self.radius },
            center: self.start + self.step * offset,
            rotation: DQuat::IDENTITY,
        };
        let start = std::time::Instant::now();
        self.renderer.brush(ctx, 0, &lens, None, &self.camera, InsideTest::Analytic).map_err(EditError::into_gpu)?;
        let brush_wall_ms = start.elapsed().as_secs_f64() * 1e3;
        // Skipped (held still on what it carved): no GPU time.
        let edit_ms = self.renderer.last_edit_ms().unwrap_or(0.0);
        let mut f = self.renderer.render(ctx, &self.camera, &self.quality)?;
        f.times.insert(0, PassTime { pass: "edit", ms: edit_ms });
        f.cpu_ms += brush_wall_ms;
        Ok(f)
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

fn build_plain_box(ctx: &Context, mut scene: Scene, progress: &dyn Fn(u64, u64)) -> Result<Built, GpuError> {
    scene.proxy = Proxy::Box;
    build_plain(ctx, scene, progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_bases_exist() {
        let mut names: Vec<&str> = SCENARIOS.iter().map(|s| s.name).chain(PLANNED.iter().map(|p| p.name)).collect();
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n, "a name is both available and planned, or listed twice");
        for s in SCENARIOS {
            if let Some(b) = s.base {
                assert!(SCENARIOS.iter().any(|x| x.name == b), "{}: base {b} missing", s.name);
            }
        }
        for d in DISSERTATION {
            assert!(names.contains(d), "dissertation scenario {d} is neither available nor planned");
        }
    }

    #[test]
    fn a_variant_alone_brings_its_base() {
        let g = plan(&[find("plain-box").unwrap()]);
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].members.iter().map(|s| s.name).collect::<Vec<_>>(), ["plain", "plain-box"]);
        let g = plan(&[find("plain").unwrap(), find("plain-box").unwrap(), find("plain").unwrap()]);
        assert_eq!(g[0].members.len(), 2);
        // A base brings the variants that always run with it.
        let g = plan(&[find("plain").unwrap()]);
        assert_eq!(g[0].members.iter().map(|s| s.name).collect::<Vec<_>>(), ["plain", "plain-box"]);
    }

    #[test]
    fn unknown_names_say_why_and_the_roofline_runs_with_plain() {
        let e = find("nope").unwrap_err().to_string();
        assert!(e.contains("unknown or not yet available scenario") && e.contains("no scenario of that name"), "{e}");
        assert!(e.contains("available: plain, plain-box, lens") && e.contains("roofline"), "{e}");
        assert!(help_text().contains("edit-30k") && help_text().contains("roofline"));
        assert!(!help_text().contains("Not yet available"));
        let g = plan(&[find(ROOFLINE).unwrap()]);
        assert_eq!(g[0].members.iter().map(|s| s.name).collect::<Vec<_>>(), ["plain", ROOFLINE, "plain-box"]);
    }

    #[test]
    fn phantom_dims_keep_the_physical_extent() {
        let o = DatasetOptions { phantom_dims: Some([16, 16, 15]), size: Some((8, 6)), ..Default::default() };
        let s = load_dataset(find_dataset("phantom").unwrap(), &o).unwrap();
        assert_eq!(s.volume.dims, [16, 16, 15]);
        let sp = s.volume.spacing();
        assert!((sp[0] * 16.0 - 0.4297 * 512.0).abs() < 1e-9 && (sp[2] * 15.0 - 345.0).abs() < 1e-9, "{sp:?}");
        assert_eq!((s.width, s.height), (8, 6));
        assert!(find_dataset("lung").unwrap_err().to_string().contains("phantom, head-ct"));
    }
}
