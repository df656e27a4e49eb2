//! The TOML scene file: what a `loupe` run renders (image size, datasets,
//! transfer functions, regions and lenses, camera, quality), parsed strictly
//! and resolved into the engine's types. README.md (Scene files) documents
//! every key. Also the command line's lens syntax, [`parse_lens_arg`].
//!
//! Two steps: [`parse_scene_spec`] checks the text alone (every table denies
//! unknown keys; every value is range-checked; dataset names are resolved)
//! and gives a [`SceneSpec`]; [`SceneSpec::resolve`] loads the datasets and
//! lens meshes and places the camera and the lenses, whose defaults depend on
//! the volume. Errors name the file, the line where it is known, the key path
//! and what was expected.

use std::fmt::Display;
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{DMat3, DMat4, DQuat, DVec3};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use super::camera::{Camera, Projection};
use super::presets::{preset_info, PRESET_NAMES};
use super::quality::{Mode, Quality, Shading};
use super::region::{IntervalSource, Lens, Region, Selection, Shape, MAX_DATASETS, MAX_REGIONS};
use super::transfer::{ColorPoint, OpacityPoint, TransferFunction};
use crate::edit::EditMode;
use crate::volume::{self, Volume, VolumeError};

/// Image sizes the scene file accepts, per side.
pub const IMAGE_SIZE_LIMITS: (u32, u32) = (1, 16384);
/// Sample steps (voxels) the scene file accepts.
pub const STEP_LIMITS: (f64, f64) = (1e-4, 100.0);
/// Largest phantom side, and most phantom voxels in all (2 GiB of u16).
pub const PHANTOM_SIDE_MAX: u32 = 4096;
pub const PHANTOM_VOXELS_MAX: u64 = 1 << 30;
/// Proxy hull vertex budgets the scene file accepts.
pub const HULL_VERTEX_LIMITS: (u32, u32) = (8, 50_000_000);

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read the scene file: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },

    /// Syntax errors, unknown keys and wrong value types: toml's message
    /// gives the line and column and shows the text.
    #[error("{file}: {source}")]
    Toml {
        file: String,
        #[source]
        source: Box<toml::de::Error>,
    },

    #[error("{file}{}: {key}: expected {expected}, found {found}", line_suffix(.line))]
    Invalid { file: String, line: Option<usize>, key: String, expected: String, found: String },

    /// A dataset that does not load; `key` is `dataset.path` or `datasets[i].path`.
    #[error("{file}: {key}: {source}")]
    Volume {
        file: String,
        key: String,
        #[source]
        source: Box<VolumeError>,
    },

    /// A lens OBJ that does not load or is not a closed convex mesh.
    #[error("{file}: {key}: {source}")]
    LensMesh {
        file: String,
        key: String,
        #[source]
        source: Box<crate::mesh::MeshError>,
    },
}

fn line_suffix(line: &Option<usize>) -> String {
    line.map(|l| format!(":{l}")).unwrap_or_default()
}

/// How the raycast's ray intervals are bounded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Proxy {
    /// A marching-cubes hull of the visible voxels with about this many vertices.
    Hull { vertices: u32 },
    /// The volume's bounding box.
    Box,
}

/// Where the dataset comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum DatasetSpec {
    /// A volume file, as written in the scene (relative to the scene file's folder).
    Path(PathBuf),
    /// The built-in Shepp–Logan phantom.
    Phantom { dims: [u32; 3], spacing: [f64; 3] },
}

/// A further dataset of a scene (dataset 1, 2, …), before it is loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetEntry {
    /// What regions call it by (`region.dataset`).
    pub name: String,
    pub source: DatasetSpec,
    /// patient = registration × index_to_patient; `None`: the identity.
    pub registration: Option<DMat4>,
}

/// The name the context's `[dataset]` goes by when it has no `name`.
pub const CONTEXT_DATASET_NAME: &str = "context";

/// Most `[[region]]` tables: the context is a region too.
pub const MAX_REGION_TABLES: usize = MAX_REGIONS - 1;

/// The scene's `[kiosk]` table: what `loupe kiosk` uses where its flags
/// say nothing (`None`: the flag's default). Checked as the flags are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KioskSpec {
    pub input: Option<String>,
    pub layout: Option<String>,
    pub budget_ms: Option<f64>,
    pub floor_scale: Option<f64>,
    pub floor_step: Option<f64>,
    pub exit_chord: Option<String>,
    pub save_chord: Option<String>,
}

/// A region of the scene file, before its lens is placed.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionSpec {
    pub name: String,
    /// 0: the context's dataset; i ≥ 1: `SceneSpec::datasets[i - 1]`.
    pub dataset: usize,
    pub tf: TransferFunction,
    pub shading: Option<Shading>,
    pub source: RegionSourceSpec,
}

#[derive(Clone, Debug, PartialEq)]
pub enum RegionSourceSpec {
    Lens {
        shape: LensShapeSpec,
        /// `None`: the context volume's centre (after its registration).
        center: Option<DVec3>,
        rotation: DQuat,
    },
    /// The region's dataset's proxy hull with about this many vertices.
    Hull { vertices: u32 },
}

#[derive(Clone, Debug, PartialEq)]
pub enum LensShapeSpec {
    /// An analytic shape, already checked.
    Shape(Shape),
    /// A closed convex OBJ, as written in the scene (relative to the scene
    /// file's folder), loaded with this convexity tolerance.
    Obj { path: PathBuf, tolerance: f64 },
}

/// Default convexity tolerance of an OBJ lens (mm): how far a vertex may
/// lie outside a face plane. OBJ files written with 6 decimals are exact to
/// about 1e-6 of their size.
pub const OBJ_TOLERANCE_MM: f64 = 1e-3;

/// Named views in LPS patient space (+x left, +y posterior, +z superior).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// In front of the face (at -y), looking towards +y; up is superior.
    Anterior,
    /// Behind the head (at +y), looking towards -y; up is superior.
    Posterior,
    /// At the patient's left (+x), looking towards -x; up is superior.
    Left,
    /// At the patient's right (-x), looking towards +x; up is superior.
    Right,
    /// Above the head (+z), looking down (-z); up is anterior (-y).
    Superior,
    /// Below the feet (-z), looking up (+z); up is anterior (-y).
    Inferior,
}

impl View {
    pub const ALL: [View; 6] =
        [View::Anterior, View::Posterior, View::Left, View::Right, View::Superior, View::Inferior];

    pub fn name(self) -> &'static str {
        match self {
            View::Anterior => "anterior",
            View::Posterior => "posterior",
            View::Left => "left",
            View::Right => "right",
            View::Superior => "superior",
            View::Inferior => "inferior",
        }
    }

    pub fn from_name(name: &str) -> Option<View> {
        View::ALL.into_iter().find(|v| v.name() == name)
    }

    /// Viewing direction (eye towards target) and up, unit vectors.
    pub fn forward_up(self) -> (DVec3, DVec3) {
        match self {
            View::Anterior => (DVec3::Y, DVec3::Z),
            View::Posterior => (DVec3::NEG_Y, DVec3::Z),
            View::Left => (DVec3::NEG_X, DVec3::Z),
            View::Right => (DVec3::X, DVec3::Z),
            View::Superior => (DVec3::NEG_Z, DVec3::NEG_Y),
            View::Inferior => (DVec3::Z, DVec3::NEG_Y),
        }
    }
}

/// Where the eye is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// A named view, `distance` mm from the target (default: twice the
    /// volume's diagonal).
    View { view: View, distance: Option<f64> },
    /// An explicit eye position (patient mm).
    Eye(DVec3),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProjectionSpec {
    Perspective {
        fov_y_deg: f64,
    },
    /// `None`: 1.1 × the volume's diagonal.
    Orthographic {
        height_mm: Option<f64>,
    },
}

/// A camera before it meets a volume: whatever is left out defaults to
/// something that frames the volume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    /// `None`: the volume's centre.
    pub target: Option<DVec3>,
    pub placement: Placement,
    /// `None`: the view's own up; for an explicit eye, superior (+z), or
    /// anterior (-y) when the eye looks along z.
    pub up: Option<DVec3>,
    pub projection: ProjectionSpec,
    pub near: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            target: None,
            placement: Placement::View { view: View::Anterior, distance: None },
            up: None,
            projection: ProjectionSpec::Perspective { fov_y_deg: DEFAULT_FOV_Y_DEG },
            near: DEFAULT_NEAR,
        }
    }
}

const DEFAULT_FOV_Y_DEG: f64 = 30.0;
const DEFAULT_NEAR: f64 = 1e-3;
const DEFAULT_SIZE: u32 = 512;
const DEFAULT_HULL_VERTICES: u32 = 30_000;

/// Places a camera for `volume` as `spec` says, filling the defaults from
/// the volume's centre and diagonal. Never fails: a degenerate up falls back
/// to another axis (see [`Camera::basis`]).
pub fn camera_for(volume: &Volume, spec: &CameraSpec) -> Camera {
    let diagonal = volume.diagonal();
    let diagonal = if diagonal.is_finite() && diagonal > 0.0 { diagonal } else { 1.0 };
    let target = spec.target.unwrap_or_else(|| volume.center());
    let (eye, view_up) = match spec.placement {
        Placement::View { view, distance } => {
            let (forward, up) = view.forward_up();
            (target - forward * distance.unwrap_or(2.0 * diagonal), up)
        }
        Placement::Eye(eye) => {
            let along_z = (target - eye).normalize_or_zero().z.abs() > 0.99;
            (eye, if along_z { DVec3::NEG_Y } else { DVec3::Z })
        }
    };
    let projection = match spec.projection {
        ProjectionSpec::Perspective { fov_y_deg } => Projection::Perspective { fov_y_deg },
        ProjectionSpec::Orthographic { height_mm } => {
            Projection::Orthographic { height_mm: height_mm.unwrap_or(1.1 * diagonal) }
        }
    };
    Camera { eye, target, up: spec.up.unwrap_or(view_up), projection, near: spec.near }
}

/// A checked scene file whose datasets are not loaded yet.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    pub width: u32,
    pub height: u32,
    /// The context's dataset (dataset 0).
    pub dataset: DatasetSpec,
    /// Its name (`[dataset] name`, default [`CONTEXT_DATASET_NAME`]).
    pub dataset_name: String,
    /// Its registration (`[dataset] registration`); `None`: the identity.
    pub registration: Option<DMat4>,
    /// `[[datasets]]`, in file order: dataset 1, 2, …
    pub datasets: Vec<DatasetEntry>,
    /// `[[region]]`, in file order: highest priority first.
    pub regions: Vec<RegionSpec>,
    /// `[[selection]]`, in file order, above every region.
    pub selections: Vec<Selection>,
    pub kiosk: KioskSpec,
    pub tf: TransferFunction,
    pub camera: CameraSpec,
    pub quality: Quality,
    pub proxy: Proxy,
    /// The name errors use for the file.
    pub source: String,
}

/// A scene ready to render.
#[derive(Clone, Debug)]
pub struct Scene {
    pub volume: Volume,
    pub tf: TransferFunction,
    pub camera: Camera,
    /// What the camera was made from, to place it again (e.g. on resize).
    pub camera_spec: CameraSpec,
    pub quality: Quality,
    pub width: u32,
    pub height: u32,
    pub proxy: Proxy,
    /// Further co-registered datasets (dataset 1, 2, …; the context's
    /// `volume` is dataset 0), each with its registration already folded
    /// into its `index_to_patient`.
    pub datasets: Vec<Volume>,
    /// Regions above the context, highest priority first.
    pub regions: Vec<Region>,
    /// Editing selections, above every region, highest priority first.
    pub selections: Vec<Selection>,
    /// How `loupe kiosk` shows the scene (its flags override these).
    pub kiosk: KioskSpec,
    /// The scene file's name, or "demo".
    pub source: String,
}

/// Reads, checks and resolves a scene file; relative dataset paths are
/// relative to the file's folder.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read { file: file.clone(), source })?;
    let base = path.parent().unwrap_or(Path::new(""));
    parse_scene(&text, base, &file)
}

/// Checks and resolves scene text; `base_dir` anchors relative dataset
/// paths, `name_for_errors` names the text in messages.
pub fn parse_scene(text: &str, base_dir: &Path, name_for_errors: &str) -> Result<Scene, SceneError> {
    parse_scene_spec(text, name_for_errors)?.resolve(base_dir)
}

impl SceneSpec {
    /// Loads the datasets (folding each registration into its
    /// `index_to_patient`) and the lens meshes, and places the camera and
    /// the lenses.
    pub fn resolve(self, base_dir: &Path) -> Result<Scene, SceneError> {
        let load = |spec: &DatasetSpec, registration: Option<DMat4>, key: &str| {
            let mut volume = match spec {
                DatasetSpec::Path(p) => volume::load(&base_dir.join(p)).map_err(|e| SceneError::Volume {
                    file: self.source.clone(),
                    key: key.into(),
                    source: Box::new(e),
                })?,
                DatasetSpec::Phantom { dims, spacing } => volume::shepp_logan(*dims, *spacing),
            };
            if let Some(r) = registration {
                volume.index_to_patient = r * volume.index_to_patient;
            }
            Ok::<Volume, SceneError>(volume)
        };
        let volume = load(&self.dataset, self.registration, "dataset.path")?;
        let mut datasets = Vec::with_capacity(self.datasets.len());
        for (i, d) in self.datasets.iter().enumerate() {
            datasets.push(load(&d.source, d.registration, &format!("datasets[{i}].path"))?);
        }
        let camera = camera_for(&volume, &self.camera);
        let invalid = |key: &str, expected: &str, found: String| SceneError::Invalid {
            file: self.source.clone(),
            line: None,
            key: key.into(),
            expected: expected.into(),
            found,
        };
        let forward = camera.target - camera.eye;
        if forward.length().is_nan() || forward.length() <= 1e-9 {
            return Err(invalid("camera.eye", "a point away from the target", fmt_vec(camera.eye)));
        }
        if forward.normalize().cross(camera.up.normalize_or_zero()).length() < 1e-6 {
            return Err(invalid("camera.up", "a direction not parallel to the view direction", fmt_vec(camera.up)));
        }
        let mut regions = Vec::with_capacity(self.regions.len());
        for (i, r) in self.regions.into_iter().enumerate() {
            let source = match r.source {
                RegionSourceSpec::Hull { vertices } => IntervalSource::Hull { vertices },
                RegionSourceSpec::Lens { shape, center, rotation } => {
                    let shape = match shape {
                        LensShapeSpec::Shape(s) => s,
                        LensShapeSpec::Obj { path, tolerance } => load_obj_lens(&base_dir.join(path), tolerance)
                            .map_err(|e| SceneError::LensMesh {
                                file: self.source.clone(),
                                key: format!("region[{i}].lens.path"),
                                source: Box::new(e),
                            })?,
                    };
                    IntervalSource::Lens(Lens { shape, center: center.unwrap_or_else(|| volume.center()), rotation })
                }
            };
            regions.push(Region { name: r.name, source, dataset: r.dataset, tf: r.tf, shading: r.shading });
        }
        Ok(Scene {
            volume,
            tf: self.tf,
            camera,
            camera_spec: self.camera,
            quality: self.quality,
            width: self.width,
            height: self.height,
            proxy: self.proxy,
            datasets,
            regions,
            selections: self.selections,
            kiosk: self.kiosk,
            source: self.source,
        })
    }
}

/// A convex OBJ lens as its face planes; `mesh::lens_mesh` rebuilds its
/// mesh from them.
fn load_obj_lens(path: &Path, tolerance: f64) -> Result<Shape, crate::mesh::MeshError> {
    crate::mesh::load_convex_obj(path, tolerance).map(|(_, shape)| shape)
}

/// The built-in demo: the modified Shepp–Logan phantom (160³ voxels of
/// 1.2 mm) seen from the front, with a transfer function that shows its
/// densities apart: brain (0.2) as a faint haze, the small structures (0.3
/// and 0.4) green and orange, the skull shell (1.0) as a thin bone-white
/// veil, the ventricles (0) clear. Shading is on, with Slicer's defaults.
pub fn default_demo_scene() -> Scene {
    let volume = volume::shepp_logan([160; 3], [1.2; 3]);
    let spec = CameraSpec::default();
    let camera = camera_for(&volume, &spec);
    Scene {
        volume,
        tf: demo_transfer_function(),
        camera,
        camera_spec: spec,
        quality: Quality { shading: Some(Shading::default()), ..Quality::default() },
        width: DEFAULT_SIZE,
        height: DEFAULT_SIZE,
        proxy: Proxy::Hull { vertices: DEFAULT_HULL_VERTICES },
        datasets: Vec::new(),
        regions: Vec::new(),
        selections: Vec::new(),
        kiosk: KioskSpec::default(),
        source: "demo".into(),
    }
}

/// The demo's transfer function over the phantom's densities. Its bands
/// are narrow so that the jumps between densities (skull to brain, brain to
/// structure) cross them in a sliver of a voxel and leave little shell; what
/// is left shows the phantom's voxel terraces as faint rings.
pub fn demo_transfer_function() -> TransferFunction {
    let c = |x, rgb| ColorPoint { x, rgb };
    let o = |x, a| OpacityPoint { x, a };
    TransferFunction {
        color: vec![
            c(0.0, [0.0, 0.0, 0.0]),
            c(0.2, [0.85, 0.55, 0.5]),
            c(0.3, [0.3, 0.8, 0.4]),
            c(0.4, [1.0, 0.7, 0.2]),
            c(0.6, [1.0, 0.85, 0.6]),
            c(1.0, [0.95, 0.93, 0.88]),
        ],
        opacity: vec![
            o(0.0, 0.0),
            o(0.12, 0.0),
            o(0.19, 0.002),
            o(0.21, 0.002),
            o(0.28, 0.0),
            o(0.29, 0.12),
            o(0.31, 0.12),
            o(0.32, 0.0),
            o(0.38, 0.0),
            o(0.39, 0.15),
            o(0.41, 0.15),
            o(0.42, 0.0),
            o(0.9, 0.0),
            o(0.97, 0.03),
            o(1.0, 0.03),
        ],
    }
}

// ---------------------------------------------------------------------------
// The file as serde reads it. Every scalar is `Spanned`, so a range error
// can name its line.

type Field<T> = Option<Spanned<T>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    image: Option<RawImage>,
    dataset: Option<Spanned<RawDataset>>,
    datasets: Option<Vec<Spanned<RawDataset>>>,
    transfer: Option<Spanned<RawTransfer>>,
    region: Option<Vec<Spanned<RawRegion>>>,
    selection: Option<Vec<Spanned<RawSelection>>>,
    kiosk: Option<RawKiosk>,
    camera: Option<RawCamera>,
    quality: Option<RawQuality>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImage {
    width: Field<i64>,
    height: Field<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDataset {
    name: Field<String>,
    path: Field<String>,
    phantom: Field<RawPhantom>,
    registration: Field<Vec<Spanned<Vec<f64>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRegion {
    name: Field<String>,
    dataset: Field<String>,
    transfer: Option<Spanned<RawTransfer>>,
    shading: Field<RawShading>,
    lens: Option<Spanned<RawLens>>,
    hull: Field<bool>,
    hull_vertices: Field<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKiosk {
    input: Field<String>,
    layout: Field<String>,
    budget_ms: Field<f64>,
    floor_scale: Field<f64>,
    floor_step: Field<f64>,
    exit_chord: Field<String>,
    save_chord: Field<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSelection {
    name: Field<String>,
    mode: Field<String>,
    dataset: Field<String>,
    transfer: Option<Spanned<RawTransfer>>,
    shading: Field<RawShading>,
    vertices: Field<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLens {
    shape: Field<String>,
    radius: Field<f64>,
    size: Field<Vec<f64>>,
    height: Field<f64>,
    semi_axes: Field<Vec<f64>>,
    path: Field<String>,
    tolerance: Field<f64>,
    center: Field<Vec<f64>>,
    rotation_deg: Field<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPhantom {
    dims: Field<Vec<i64>>,
    spacing: Field<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTransfer {
    preset: Field<String>,
    color: Field<Vec<Spanned<Vec<f64>>>>,
    opacity: Field<Vec<Spanned<Vec<f64>>>>,
    shift: Field<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    target: Field<Vec<f64>>,
    view: Field<String>,
    eye: Field<Vec<f64>>,
    up: Field<Vec<f64>>,
    distance: Field<f64>,
    projection: Field<String>,
    fov_y_deg: Field<f64>,
    height_mm: Field<f64>,
    near: Field<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawQuality {
    step: Field<f64>,
    ert: Field<f64>,
    jitter: Field<bool>,
    shading: Field<RawShading>,
    mode: Field<String>,
    opacity_unit_mm: Field<f64>,
    proxy: Field<String>,
    hull_vertices: Field<i64>,
}

/// `shading = true | false | { ambient, diffuse, specular, shininess }`.
enum RawShading {
    Flag(bool),
    Params(RawShadingParams),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShadingParams {
    ambient: Field<f64>,
    diffuse: Field<f64>,
    specular: Field<f64>,
    shininess: Field<f64>,
}

impl<'de> Deserialize<'de> for RawShading {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawShading;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("true, false or a table { ambient, diffuse, specular, shininess }")
            }
            fn visit_bool<E: de::Error>(self, b: bool) -> Result<RawShading, E> {
                Ok(RawShading::Flag(b))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RawShading, A::Error> {
                RawShadingParams::deserialize(de::value::MapAccessDeserializer::new(map)).map(RawShading::Params)
            }
        }
        d.deserialize_any(V)
    }
}

// ---------------------------------------------------------------------------
// Checking.

/// The text being checked, for messages.
pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a str,
    pub(crate) text: &'a str,
}

impl Ctx<'_> {
    pub(super) fn line(&self, span: Range<usize>) -> usize {
        let end = span.start.min(self.text.len());
        self.text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
    }

    pub(super) fn error(
        &self,
        span: Option<Range<usize>>,
        key: &str,
        expected: impl Into<String>,
        found: impl Display,
    ) -> SceneError {
        SceneError::Invalid {
            file: self.file.to_string(),
            line: span.map(|s| self.line(s)),
            key: key.to_string(),
            expected: expected.into(),
            found: found.to_string(),
        }
    }

    pub(super) fn at<T>(
        &self,
        v: &Spanned<T>,
        key: &str,
        expected: impl Into<String>,
        found: impl Display,
    ) -> SceneError {
        self.error(Some(v.span()), key, expected, found)
    }

    /// A finite number satisfying `ok`.
    pub(super) fn number(
        &self,
        v: &Spanned<f64>,
        key: &str,
        expected: &str,
        ok: impl Fn(f64) -> bool,
    ) -> Result<f64, SceneError> {
        let x = *v.get_ref();
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.at(v, key, expected, x))
        }
    }

    fn positive(&self, v: &Spanned<f64>, key: &str) -> Result<f64, SceneError> {
        self.number(v, key, "a positive number", |x| x > 0.0)
    }

    fn point(&self, v: &Spanned<Vec<f64>>, key: &str) -> Result<DVec3, SceneError> {
        match v.get_ref().as_slice() {
            &[x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(DVec3::new(x, y, z)),
            other => Err(self.at(v, key, "three finite numbers [x, y, z] (mm)", fmt_list(other))),
        }
    }

    /// One of `names`, as written.
    fn choice<'n>(&self, v: &Spanned<String>, key: &str, names: &[&'n str]) -> Result<&'n str, SceneError> {
        let s = v.get_ref();
        names.iter().find(|n| **n == s).copied().ok_or_else(|| self.at(v, key, one_of(names), format!("{s:?}")))
    }
}

fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    match quoted.as_slice() {
        [one] => one.clone(),
        [a, b] => format!("{a} or {b}"),
        _ => format!("one of {}", quoted.join(", ")),
    }
}

fn fmt_list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(", "))
}

fn fmt_vec(v: DVec3) -> String {
    fmt_list(&v.to_array())
}

/// Checks scene text without loading its dataset.
pub fn parse_scene_spec(text: &str, name_for_errors: &str) -> Result<SceneSpec, SceneError> {
    let raw: RawScene = toml::from_str(text)
        .map_err(|e| SceneError::Toml { file: name_for_errors.to_string(), source: Box::new(e) })?;
    let cx = Ctx { file: name_for_errors, text };

    let (width, height) = image(&cx, raw.image)?;
    let context = match raw.dataset {
        Some(d) => dataset(&cx, d, "dataset")?,
        None => {
            return Err(cx.error(None, "dataset", "a [dataset] table with `path` or `phantom`", "no [dataset] table"))
        }
    };
    let (dataset_name, dataset, registration) =
        (context.name.unwrap_or_else(|| CONTEXT_DATASET_NAME.to_string()), context.source, context.registration);
    let datasets = further_datasets(&cx, raw.datasets.unwrap_or_default(), &dataset_name)?;
    let (tf, preset_shading) = match raw.transfer {
        Some(t) => transfer(&cx, t, "transfer")?,
        None => {
            return Err(cx.error(
                None,
                "transfer",
                "a [transfer] table with `preset` or `color` + `opacity`",
                "no [transfer] table",
            ))
        }
    };
    let camera = camera(&cx, raw.camera)?;
    let (quality, proxy) = quality(&cx, raw.quality, preset_shading)?;
    let mut names = vec![dataset_name.as_str()];
    names.extend(datasets.iter().map(|d| d.name.as_str()));
    let raw_regions = raw.region.unwrap_or_default();
    let raw_selections = raw.selection.unwrap_or_default();
    if let Some(extra) = raw_selections.get(MAX_REGION_TABLES.saturating_sub(raw_regions.len())) {
        return Err(cx.at(
            extra,
            "selection",
            format!(
                "at most {MAX_REGION_TABLES} [[region]] and [[selection]] tables together ({MAX_REGIONS} regions with \
                 the context)"
            ),
            format!("{} regions and {} selections", raw_regions.len(), raw_selections.len()),
        ));
    }
    let regions = regions(&cx, raw_regions, &names, quality.shading)?;
    let selections = raw_selections
        .into_iter()
        .enumerate()
        .map(|(i, r)| selection(&cx, r, &format!("selection[{i}]"), &names, quality.shading))
        .collect::<Result<Vec<_>, _>>()?;
    let kiosk = kiosk(&cx, raw.kiosk)?;
    Ok(SceneSpec {
        kiosk,
        width,
        height,
        dataset,
        dataset_name,
        registration,
        datasets,
        regions,
        selections,
        tf,
        camera,
        quality,
        proxy,
        source: name_for_errors.to_string(),
    })
}

fn image(cx: &Ctx, raw: Option<RawImage>) -> Result<(u32, u32), SceneError> {
    let Some(raw) = raw else { return Ok((DEFAULT_SIZE, DEFAULT_SIZE)) };
    let (lo, hi) = IMAGE_SIZE_LIMITS;
    let side = |v: Field<i64>, key: &str| match v {
        None => Ok(DEFAULT_SIZE),
        Some(v) => {
            let n = *v.get_ref();
            if (lo as i64..=hi as i64).contains(&n) {
                Ok(n as u32)
            } else {
                Err(cx.at(&v, key, format!("an integer in {lo}..={hi} (pixels)"), n))
            }
        }
    };
    Ok((side(raw.width, "image.width")?, side(raw.height, "image.height")?))
}

/// A `[dataset]` or `[[datasets]]` table, checked.
struct CheckedDataset {
    name: Option<String>,
    source: DatasetSpec,
    registration: Option<DMat4>,
}

/// `key` is how messages name the table (`dataset`, `datasets[1]`).
fn dataset(cx: &Ctx, raw: Spanned<RawDataset>, key: &str) -> Result<CheckedDataset, SceneError> {
    let span = raw.span();
    let RawDataset { name, path, phantom, registration: reg } = raw.into_inner();
    let name = match name {
        None => None,
        Some(n) if n.get_ref().trim().is_empty() => {
            return Err(cx.at(&n, &format!("{key}.name"), "a non-empty name", format!("{:?}", n.get_ref())))
        }
        Some(n) => Some(n.into_inner()),
    };
    let registration = reg.as_ref().map(|r| registration(cx, r, &format!("{key}.registration"))).transpose()?;
    let source = dataset_source(cx, span, path, phantom, key)?;
    Ok(CheckedDataset { name, source, registration })
}

fn dataset_source(
    cx: &Ctx,
    span: Range<usize>,
    path: Field<String>,
    phantom: Field<RawPhantom>,
    key: &str,
) -> Result<DatasetSpec, SceneError> {
    match (path, phantom) {
        (Some(_), Some(p)) => Err(cx.at(&p, key, "exactly one of `path` or `phantom`", "both")),
        (None, None) => Err(cx.error(Some(span), key, "exactly one of `path` or `phantom`", "neither")),
        (Some(p), None) => {
            if p.get_ref().is_empty() {
                Err(cx.at(&p, &format!("{key}.path"), "a volume file name", "\"\""))
            } else {
                Ok(DatasetSpec::Path(PathBuf::from(p.into_inner())))
            }
        }
        (None, Some(p)) => {
            let p = p.into_inner();
            let dims = match &p.dims {
                None => [128; 3],
                Some(v) => match v.get_ref().as_slice() {
                    &[x, y, z] if [x, y, z].iter().all(|&n| (1..=PHANTOM_SIDE_MAX as i64).contains(&n)) => {
                        [x as u32, y as u32, z as u32]
                    }
                    other => {
                        let found: Vec<String> = other.iter().map(i64::to_string).collect();
                        return Err(cx.at(
                            v,
                            &format!("{key}.phantom.dims"),
                            format!("three integers in 1..={PHANTOM_SIDE_MAX}"),
                            format!("[{}]", found.join(", ")),
                        ));
                    }
                },
            };
            if let Some(v) = &p.dims {
                let count: u64 = dims.iter().map(|&d| d as u64).product();
                if count > PHANTOM_VOXELS_MAX {
                    return Err(cx.at(
                        v,
                        &format!("{key}.phantom.dims"),
                        format!("at most {PHANTOM_VOXELS_MAX} voxels in all"),
                        count,
                    ));
                }
            }
            let spacing = match &p.spacing {
                None => [1.0; 3],
                Some(v) => match v.get_ref().as_slice() {
                    &[x, y, z] if [x, y, z].iter().all(|s| s.is_finite() && *s > 0.0) => [x, y, z],
                    other => {
                        return Err(cx.at(
                            v,
                            &format!("{key}.phantom.spacing"),
                            "three positive numbers (mm)",
                            fmt_list(other),
                        ))
                    }
                },
            };
            Ok(DatasetSpec::Phantom { dims, spacing })
        }
    }
}

/// `[[datasets]]`: at most `MAX_DATASETS - 1`, each named, no two names alike.
fn further_datasets(
    cx: &Ctx,
    raw: Vec<Spanned<RawDataset>>,
    context_name: &str,
) -> Result<Vec<DatasetEntry>, SceneError> {
    if let Some(extra) = raw.get(MAX_DATASETS - 1) {
        return Err(cx.at(
            extra,
            "datasets",
            format!("at most {} [[datasets]] tables ({MAX_DATASETS} datasets with [dataset])", MAX_DATASETS - 1),
            raw.len(),
        ));
    }
    let mut out: Vec<DatasetEntry> = Vec::with_capacity(raw.len());
    for (i, d) in raw.into_iter().enumerate() {
        let key = format!("datasets[{i}]");
        let span = d.span();
        let name_span = d.get_ref().name.as_ref().map(|n| n.span());
        let checked = dataset(cx, d, &key)?;
        let Some(name) = checked.name else {
            return Err(cx.error(Some(span), &format!("{key}.name"), "a name for regions to use", "none"));
        };
        if name == context_name || out.iter().any(|o| o.name == name) {
            return Err(cx.error(
                name_span,
                &format!("{key}.name"),
                "a name no other dataset has",
                format!("{name:?} again"),
            ));
        }
        out.push(DatasetEntry { name, source: checked.source, registration: checked.registration });
    }
    Ok(out)
}

/// A 4 × 4 affine, row-major: four rows of four finite numbers, the last
/// `[0, 0, 0, 1]`, invertible.
fn registration(cx: &Ctx, v: &Spanned<Vec<Spanned<Vec<f64>>>>, key: &str) -> Result<DMat4, SceneError> {
    let expected = "a 4 x 4 affine matrix, row-major: [[a, b, c, tx], [d, e, f, ty], [g, h, i, tz], [0, 0, 0, 1]]";
    let rows = v.get_ref();
    if rows.len() != 4 {
        return Err(cx.at(v, key, expected, format!("{} rows", rows.len())));
    }
    let mut m = [[0.0; 4]; 4];
    for (r, row) in rows.iter().enumerate() {
        match row.get_ref().as_slice() {
            &[a, b, c, d] if [a, b, c, d].iter().all(|x| x.is_finite()) => m[r] = [a, b, c, d],
            other => return Err(cx.at(row, &format!("{key}[{r}]"), "four finite numbers", fmt_list(other))),
        }
    }
    if m[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(cx.at(&rows[3], &format!("{key}[3]"), "[0, 0, 0, 1] (an affine matrix)", fmt_list(&m[3])));
    }
    // Columns of the transpose are the rows as written.
    let matrix = DMat4::from_cols_array_2d(&m).transpose();
    let linear = DMat3::from_mat4(matrix);
    let scale = linear.to_cols_array().iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    let det = linear.determinant();
    if det.is_nan() || det.abs() <= 1e-12 * scale.powi(3) || !matrix.inverse().is_finite() {
        return Err(cx.at(v, key, "an invertible matrix", format!("determinant {det}")));
    }
    Ok(matrix)
}

/// The transfer function, and the preset's shading coefficients if a preset
/// was named. `key` names the table in messages (`transfer`,
/// `region[0].transfer`).
fn transfer(cx: &Ctx, raw: Spanned<RawTransfer>, key: &str) -> Result<(TransferFunction, Option<Shading>), SceneError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let shift = match &raw.shift {
        None => 0.0,
        Some(v) => cx.number(v, &format!("{key}.shift"), "a finite number", |_| true)?,
    };
    let (mut tf, shading) = match (raw.preset, raw.color, raw.opacity) {
        (Some(p), None, None) => match preset_info(p.get_ref()) {
            Some(info) => (info.transfer_function(), Some(info.shading)),
            None => {
                return Err(cx.at(&p, &format!("{key}.preset"), one_of(&PRESET_NAMES), format!("{:?}", p.get_ref())))
            }
        },
        (None, Some(color), Some(opacity)) => (points(cx, &color, &opacity, key)?, None),
        (None, None, None) => {
            return Err(cx.error(Some(span), key, "`preset` or `color` + `opacity`", "neither"));
        }
        (Some(p), _, _) => {
            return Err(cx.at(&p, key, "either `preset` or `color` + `opacity`", "both"));
        }
        (None, Some(_), None) => {
            return Err(cx.error(Some(span), &format!("{key}.opacity"), "[[x, a], ...] to go with `color`", "nothing"));
        }
        (None, None, Some(_)) => {
            return Err(cx.error(
                Some(span),
                &format!("{key}.color"),
                "[[x, r, g, b], ...] to go with `opacity`",
                "nothing",
            ));
        }
    };
    for p in &mut tf.color {
        p.x += shift;
    }
    for p in &mut tf.opacity {
        p.x += shift;
    }
    Ok((tf, shading))
}

fn points(
    cx: &Ctx,
    color: &Spanned<Vec<Spanned<Vec<f64>>>>,
    opacity: &Spanned<Vec<Spanned<Vec<f64>>>>,
    key: &str,
) -> Result<TransferFunction, SceneError> {
    let in01 = |c: &f64| (0.0..=1.0).contains(c);
    let mut cs = Vec::new();
    for (i, p) in color.get_ref().iter().enumerate() {
        match p.get_ref().as_slice() {
            &[x, r, g, b] if x.is_finite() && [r, g, b].iter().all(in01) => cs.push(ColorPoint { x, rgb: [r, g, b] }),
            other => {
                return Err(cx.at(
                    p,
                    &format!("{key}.color[{i}]"),
                    "[x, r, g, b] with x finite and r, g, b in [0, 1]",
                    fmt_list(other),
                ))
            }
        }
    }
    let mut os = Vec::new();
    for (i, p) in opacity.get_ref().iter().enumerate() {
        match p.get_ref().as_slice() {
            &[x, a] if x.is_finite() && in01(&a) => os.push(OpacityPoint { x, a }),
            other => {
                return Err(cx.at(
                    p,
                    &format!("{key}.opacity[{i}]"),
                    "[x, a] with x finite and a in [0, 1]",
                    fmt_list(other),
                ))
            }
        }
    }
    if cs.is_empty() {
        return Err(cx.at(color, &format!("{key}.color"), "at least one [x, r, g, b] point", "[]"));
    }
    if os.is_empty() {
        return Err(cx.at(opacity, &format!("{key}.opacity"), "at least one [x, a] point", "[]"));
    }
    TransferFunction::new(cs, os).map_err(|message| cx.at(color, key, "a valid transfer function", message))
}

fn camera(cx: &Ctx, raw: Option<RawCamera>) -> Result<CameraSpec, SceneError> {
    camera_at(cx, raw, "camera")
}

/// A camera table; `key` names it in messages (`camera`, `keyframe[2].camera`).
pub(super) fn camera_at(cx: &Ctx, raw: Option<RawCamera>, key: &str) -> Result<CameraSpec, SceneError> {
    let Some(raw) = raw else { return Ok(CameraSpec::default()) };
    let target = raw.target.as_ref().map(|v| cx.point(v, &format!("{key}.target"))).transpose()?;
    let up = match &raw.up {
        None => None,
        Some(v) => {
            let u = cx.point(v, &format!("{key}.up"))?;
            if u.length() == 0.0 {
                return Err(cx.at(v, &format!("{key}.up"), "a non-zero direction", fmt_vec(u)));
            }
            Some(u)
        }
    };
    let placement = match (&raw.view, &raw.eye) {
        (Some(_), Some(eye)) => return Err(cx.at(eye, key, "either `view` or `eye`", "both")),
        (_, Some(eye)) => {
            if let Some(d) = &raw.distance {
                return Err(cx.at(
                    d,
                    &format!("{key}.distance"),
                    "no distance with `eye` (the eye fixes it)",
                    d.get_ref(),
                ));
            }
            Placement::Eye(cx.point(eye, &format!("{key}.eye"))?)
        }
        (view, None) => {
            let view = match view {
                None => View::Anterior,
                Some(v) => {
                    let names = View::ALL.map(View::name);
                    View::from_name(cx.choice(v, &format!("{key}.view"), &names)?).unwrap_or(View::Anterior)
                }
            };
            let distance = raw.distance.as_ref().map(|d| cx.positive(d, &format!("{key}.distance"))).transpose()?;
            Placement::View { view, distance }
        }
    };
    let orthographic = match &raw.projection {
        None => false,
        Some(p) => cx.choice(p, &format!("{key}.projection"), &["perspective", "orthographic"])? == "orthographic",
    };
    let projection = if orthographic {
        if let Some(f) = &raw.fov_y_deg {
            return Err(cx.at(
                f,
                &format!("{key}.fov_y_deg"),
                "no field of view with projection = \"orthographic\"",
                f.get_ref(),
            ));
        }
        let height_mm = raw.height_mm.as_ref().map(|h| cx.positive(h, &format!("{key}.height_mm"))).transpose()?;
        ProjectionSpec::Orthographic { height_mm }
    } else {
        if let Some(h) = &raw.height_mm {
            return Err(cx.at(
                h,
                &format!("{key}.height_mm"),
                "no height_mm with a perspective projection",
                h.get_ref(),
            ));
        }
        let fov_y_deg = match &raw.fov_y_deg {
            None => DEFAULT_FOV_Y_DEG,
            Some(f) => cx.number(f, &format!("{key}.fov_y_deg"), "degrees in (0, 179]", |x| x > 0.0 && x <= 179.0)?,
        };
        ProjectionSpec::Perspective { fov_y_deg }
    };
    let near = match &raw.near {
        None => DEFAULT_NEAR,
        Some(n) => cx.number(n, &format!("{key}.near"), "a number >= 0 (mm)", |x| x >= 0.0)?,
    };
    Ok(CameraSpec { target, placement, up, projection, near })
}

fn quality(cx: &Ctx, raw: Option<RawQuality>, preset_shading: Option<Shading>) -> Result<(Quality, Proxy), SceneError> {
    let defaults = Quality::default();
    let Some(raw) = raw else { return Ok((defaults, Proxy::Hull { vertices: DEFAULT_HULL_VERTICES })) };
    let step_voxels = match &raw.step {
        None => defaults.step_voxels,
        Some(v) => {
            let s = cx.positive(v, "quality.step")?;
            let (lo, hi) = STEP_LIMITS;
            cx.number(v, "quality.step", &format!("a step in [{lo}, {hi}] voxels"), |_| (lo..=hi).contains(&s))?
        }
    };
    let ert_threshold = match &raw.ert {
        None => defaults.ert_threshold,
        Some(v) => {
            cx.number(v, "quality.ert", "a number in (0, 1] (1 turns early termination off)", |x| x > 0.0 && x <= 1.0)?
        }
    };
    let jitter = raw.jitter.map_or(defaults.jitter, Spanned::into_inner);
    let shading = match raw.shading {
        None => None,
        Some(s) => shading(cx, s.into_inner(), preset_shading.unwrap_or_default(), "quality.shading")?,
    };
    let mode = match &raw.mode {
        None => defaults.mode,
        Some(m) => match cx.choice(m, "quality.mode", &["composite", "mip"])? {
            "mip" => Mode::Mip,
            _ => Mode::Composite,
        },
    };
    let opacity_unit_mm = match &raw.opacity_unit_mm {
        None => defaults.opacity_unit_mm,
        Some(v) => cx.positive(v, "quality.opacity_unit_mm")?,
    };
    let is_box = match &raw.proxy {
        None => false,
        Some(p) => cx.choice(p, "quality.proxy", &["hull", "box"])? == "box",
    };
    let proxy = match (&raw.hull_vertices, is_box) {
        (Some(v), true) => {
            return Err(cx.at(v, "quality.hull_vertices", "no hull_vertices with proxy = \"box\"", v.get_ref()))
        }
        (None, true) => Proxy::Box,
        (None, false) => Proxy::Hull { vertices: DEFAULT_HULL_VERTICES },
        (Some(v), false) => Proxy::Hull { vertices: hull_vertices(cx, v, "quality.hull_vertices")? },
    };
    let quality = Quality { step_voxels, ert_threshold, jitter, shading, mode, opacity_unit_mm };
    Ok((quality, proxy))
}

/// `shading = true | false | { ambient, diffuse, specular, shininess }`;
/// `true` and the table's missing keys take `base`.
fn shading(cx: &Ctx, raw: RawShading, base: Shading, key: &str) -> Result<Option<Shading>, SceneError> {
    Ok(match raw {
        RawShading::Flag(false) => None,
        RawShading::Flag(true) => Some(base),
        RawShading::Params(p) => {
            let coeff = |v: &Field<f64>, name: &str, base: f64| {
                v.as_ref().map_or(Ok(base), |v| {
                    cx.number(v, &format!("{key}.{name}"), "a number in [0, 1]", |x| (0.0..=1.0).contains(&x))
                })
            };
            Some(Shading {
                ambient: coeff(&p.ambient, "ambient", base.ambient)?,
                diffuse: coeff(&p.diffuse, "diffuse", base.diffuse)?,
                specular: coeff(&p.specular, "specular", base.specular)?,
                shininess: match &p.shininess {
                    None => base.shininess,
                    Some(v) => cx.number(v, &format!("{key}.shininess"), "a number >= 0", |x| x >= 0.0)?,
                },
            })
        }
    })
}

/// `[[region]]`, highest priority first. `names` are the datasets' names,
/// the context's first; `default_shading` is `[quality]`'s.
fn regions(
    cx: &Ctx,
    raw: Vec<Spanned<RawRegion>>,
    names: &[&str],
    default_shading: Option<Shading>,
) -> Result<Vec<RegionSpec>, SceneError> {
    if let Some(extra) = raw.get(MAX_REGION_TABLES) {
        return Err(cx.at(
            extra,
            "region",
            format!("at most {MAX_REGION_TABLES} [[region]] tables ({MAX_REGIONS} regions with the context)"),
            raw.len(),
        ));
    }
    raw.into_iter().enumerate().map(|(i, r)| region(cx, r, &format!("region[{i}]"), names, default_shading)).collect()
}

/// A region's or selection's `name`; `key` (`region[2]`) when it has none.
fn table_name(cx: &Ctx, name: Field<String>, key: &str) -> Result<String, SceneError> {
    match name {
        None => Ok(key.to_string()),
        Some(n) if n.get_ref().trim().is_empty() => {
            Err(cx.at(&n, &format!("{key}.name"), "a non-empty name", format!("{:?}", n.get_ref())))
        }
        Some(n) => Ok(n.into_inner()),
    }
}

/// A region's or selection's `dataset`, by name; the context's when none.
fn dataset_index(cx: &Ctx, dataset: &Field<String>, key: &str, names: &[&str]) -> Result<usize, SceneError> {
    match dataset {
        None => Ok(0),
        Some(d) => names.iter().position(|n| *n == d.get_ref()).ok_or_else(|| {
            let expected = format!("a dataset's name: {}", one_of(names));
            cx.at(d, &format!("{key}.dataset"), expected, format!("{:?}", d.get_ref()))
        }),
    }
}

fn region(
    cx: &Ctx,
    raw: Spanned<RawRegion>,
    key: &str,
    names: &[&str],
    default_shading: Option<Shading>,
) -> Result<RegionSpec, SceneError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let name = table_name(cx, raw.name, key)?;
    let dataset = dataset_index(cx, &raw.dataset, key, names)?;
    let (tf, preset_shading) = match raw.transfer {
        Some(t) => transfer(cx, t, &format!("{key}.transfer"))?,
        None => {
            return Err(cx.error(
                Some(span),
                &format!("{key}.transfer"),
                "a transfer function: `transfer = { preset = ... }` or a [region.transfer] table",
                "none",
            ))
        }
    };
    let shading = match raw.shading {
        None => default_shading,
        Some(s) => shading(cx, s.into_inner(), preset_shading.unwrap_or_default(), &format!("{key}.shading"))?,
    };
    let source = match (raw.lens, raw.hull) {
        (Some(_), Some(h)) => {
            return Err(cx.at(&h, key, "exactly one of `lens` or `hull = true`", "both"));
        }
        (None, None) => {
            return Err(cx.error(Some(span), key, "exactly one of `lens` or `hull = true`", "neither"));
        }
        (None, Some(h)) if !*h.get_ref() => {
            return Err(cx.at(
                &h,
                &format!("{key}.hull"),
                "true (a region shaped like its dataset), or a `lens` instead",
                "false",
            ));
        }
        (None, Some(_)) => {
            let vertices = match &raw.hull_vertices {
                None => DEFAULT_HULL_VERTICES,
                Some(v) => hull_vertices(cx, v, &format!("{key}.hull_vertices"))?,
            };
            RegionSourceSpec::Hull { vertices }
        }
        (Some(lens), None) => {
            if let Some(v) = &raw.hull_vertices {
                return Err(cx.at(v, &format!("{key}.hull_vertices"), "no hull_vertices with a lens", v.get_ref()));
            }
            lens_spec(cx, lens, &format!("{key}.lens"))?
        }
    };
    Ok(RegionSpec { name, dataset, tf, shading, source })
}

/// The `[kiosk]` table, each key checked as its `loupe kiosk` flag is.
fn kiosk(cx: &Ctx, raw: Option<RawKiosk>) -> Result<KioskSpec, SceneError> {
    let Some(raw) = raw else { return Ok(KioskSpec::default()) };
    let text = |v: &Field<String>, key: &str, parse: &dyn Fn(&str) -> Result<(), String>| match v {
        None => Ok(None),
        Some(s) => match parse(s.get_ref()) {
            Ok(()) => Ok(Some(s.get_ref().clone())),
            Err(e) => Err(cx.at(s, key, e, format!("{:?}", s.get_ref()))),
        },
    };
    let positive = |v: &Field<f64>, key: &str| v.as_ref().map(|x| cx.positive(x, key)).transpose();
    let spec = KioskSpec {
        input: text(&raw.input, "kiosk.input", &|s| crate::kiosk::InputSpec::parse(s).map(drop))?,
        layout: text(&raw.layout, "kiosk.layout", &|s| crate::kiosk::Arrangement::parse(s).map(drop))?,
        budget_ms: positive(&raw.budget_ms, "kiosk.budget_ms")?,
        floor_scale: positive(&raw.floor_scale, "kiosk.floor_scale")?,
        floor_step: positive(&raw.floor_step, "kiosk.floor_step")?,
        exit_chord: text(&raw.exit_chord, "kiosk.exit_chord", &|s| crate::kiosk::Chord::parse(s).map(drop))?,
        save_chord: text(&raw.save_chord, "kiosk.save_chord", &|s| crate::kiosk::Chord::parse(s).map(drop))?,
    };
    if spec.exit_chord.is_some() && spec.exit_chord == spec.save_chord {
        let at = raw.save_chord.as_ref().expect("set");
        return Err(cx.at(
            at,
            "kiosk.save_chord",
            "a chord other than kiosk.exit_chord",
            format!("{:?}", at.get_ref()),
        ));
    }
    Ok(spec)
}

/// A `[[selection]]` table: `mode` erase (nothing else but `name` and
/// `vertices`) or select (with `transfer`, and optionally `dataset` and
/// `shading`, as a region's).
fn selection(
    cx: &Ctx,
    raw: Spanned<RawSelection>,
    key: &str,
    names: &[&str],
    default_shading: Option<Shading>,
) -> Result<Selection, SceneError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let name = table_name(cx, raw.name, key)?;
    let vertices = match &raw.vertices {
        None => DEFAULT_HULL_VERTICES,
        Some(v) => hull_vertices(cx, v, &format!("{key}.vertices"))?,
    };
    let Some(mode) = &raw.mode else {
        return Err(cx.error(Some(span), &format!("{key}.mode"), one_of(&["erase", "select"]), "none"));
    };
    match cx.choice(mode, &format!("{key}.mode"), &["erase", "select"])? {
        "erase" => {
            let extra = [
                raw.dataset.as_ref().map(|d| ("dataset", d.span())),
                raw.transfer.as_ref().map(|t| ("transfer", t.span())),
                raw.shading.as_ref().map(|s| ("shading", s.span())),
            ];
            if let Some((field, at)) = extra.into_iter().flatten().next() {
                return Err(cx.error(
                    Some(at),
                    &format!("{key}.{field}"),
                    "no dataset, transfer or shading in an erase selection (it shows nothing)",
                    field,
                ));
            }
            Ok(Selection::erase(&name, vertices))
        }
        _ => {
            let dataset = dataset_index(cx, &raw.dataset, key, names)?;
            let Some(t) = raw.transfer else {
                return Err(cx.error(
                    Some(span),
                    &format!("{key}.transfer"),
                    "a transfer function for what the selection shows",
                    "none",
                ));
            };
            let (tf, preset_shading) = transfer(cx, t, &format!("{key}.transfer"))?;
            let shading = match raw.shading {
                None => default_shading,
                Some(s) => shading(cx, s.into_inner(), preset_shading.unwrap_or_default(), &format!("{key}.shading"))?,
            };
            Ok(Selection { name, mode: EditMode::Select, dataset, tf, shading, vertices })
        }
    }
}

fn hull_vertices(cx: &Ctx, v: &Spanned<i64>, key: &str) -> Result<u32, SceneError> {
    let (lo, hi) = HULL_VERTEX_LIMITS;
    let n = *v.get_ref();
    if (lo as i64..=hi as i64).contains(&n) {
        Ok(n as u32)
    } else {
        Err(cx.at(v, key, format!("an integer in {lo}..={hi}"), n))
    }
}

const LENS_SHAPES: [&str; 5] = ["sphere", "box", "cylinder", "ellipsoid", "obj"];

fn lens_spec(cx: &Ctx, raw: Spanned<RawLens>, key: &str) -> Result<RegionSourceSpec, SceneError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let keys = LensKeys {
        shape: &raw.shape,
        radius: &raw.radius,
        size: &raw.size,
        height: &raw.height,
        semi_axes: &raw.semi_axes,
        path: &raw.path,
        tolerance: &raw.tolerance,
    };
    let shape = lens_shape(cx, &keys, span, key)?;
    let center = raw.center.as_ref().map(|c| cx.point(c, &format!("{key}.center"))).transpose()?;
    let rotation = match &raw.rotation_deg {
        None => DQuat::IDENTITY,
        Some(r) => match r.get_ref().as_slice() {
            &[x, y, z] if [x, y, z].iter().all(|a| a.is_finite()) => rotation_xyz_deg([x, y, z]),
            other => {
                return Err(cx.at(
                    r,
                    &format!("{key}.rotation_deg"),
                    "three finite angles [rx, ry, rz] (degrees)",
                    fmt_list(other),
                ))
            }
        },
    };
    Ok(RegionSourceSpec::Lens { shape, center, rotation })
}

/// A lens table's shape keys, as serde read them: what scene files and
/// stroke files spell alike.
pub(crate) struct LensKeys<'r> {
    pub shape: &'r Field<String>,
    pub radius: &'r Field<f64>,
    pub size: &'r Field<Vec<f64>>,
    pub height: &'r Field<f64>,
    pub semi_axes: &'r Field<Vec<f64>>,
    pub path: &'r Field<String>,
    pub tolerance: &'r Field<f64>,
}

/// Checks a lens table's shape (`span` is the table's, `key` its path):
/// the shape's own size keys, and no others.
pub(crate) fn lens_shape(cx: &Ctx, raw: &LensKeys, span: Range<usize>, key: &str) -> Result<LensShapeSpec, SceneError> {
    let Some(shape_name) = raw.shape else {
        return Err(cx.error(Some(span), &format!("{key}.shape"), one_of(&LENS_SHAPES), "nothing"));
    };
    let kind = cx.choice(shape_name, &format!("{key}.shape"), &LENS_SHAPES)?;
    // Each shape takes its own size keys and refuses the others, so a
    // `size` left on a sphere is not silently ignored.
    let given: [(&str, Option<Range<usize>>); 6] = [
        ("radius", raw.radius.as_ref().map(Spanned::span)),
        ("size", raw.size.as_ref().map(Spanned::span)),
        ("height", raw.height.as_ref().map(Spanned::span)),
        ("semi_axes", raw.semi_axes.as_ref().map(Spanned::span)),
        ("path", raw.path.as_ref().map(Spanned::span)),
        ("tolerance", raw.tolerance.as_ref().map(Spanned::span)),
    ];
    let takes: &[&str] = match kind {
        "sphere" => &["radius"],
        "box" => &["size"],
        "cylinder" => &["radius", "height"],
        "ellipsoid" => &["semi_axes"],
        _ => &["path", "tolerance"],
    };
    for (name, at) in &given {
        if let (Some(at), false) = (at, takes.contains(name)) {
            let expected = format!("no `{name}` for shape = {kind:?} (it takes {})", takes.join(", "));
            return Err(cx.error(Some(at.clone()), &format!("{key}.{name}"), expected, "one"));
        }
    }
    let missing = |name: &str, what: &str| {
        cx.error(Some(span.clone()), &format!("{key}.{name}"), format!("{what} for shape = {kind:?}"), "nothing")
    };
    let length = |v: &Field<f64>, name: &str| match v {
        None => Err(missing(name, "a positive number (mm)")),
        Some(v) => cx.positive(v, &format!("{key}.{name}")),
    };
    let three = |v: &Field<Vec<f64>>, name: &str| match v {
        None => Err(missing(name, "three positive numbers (mm)")),
        Some(v) => match v.get_ref().as_slice() {
            &[x, y, z] if [x, y, z].iter().all(|s| s.is_finite() && *s > 0.0) => Ok(DVec3::new(x, y, z)),
            other => Err(cx.at(v, &format!("{key}.{name}"), "three positive numbers (mm)", fmt_list(other))),
        },
    };
    Ok(match kind {
        "sphere" => LensShapeSpec::Shape(Shape::Sphere { radius: length(raw.radius, "radius")? }),
        "box" => LensShapeSpec::Shape(Shape::Box { half_size: three(raw.size, "size")? * 0.5 }),
        "cylinder" => LensShapeSpec::Shape(Shape::Cylinder {
            radius: length(raw.radius, "radius")?,
            half_height: length(raw.height, "height")? * 0.5,
        }),
        "ellipsoid" => LensShapeSpec::Shape(Shape::Ellipsoid { semi_axes: three(raw.semi_axes, "semi_axes")? }),
        _ => {
            let path = match raw.path {
                None => return Err(missing("path", "an OBJ file name")),
                Some(p) if p.get_ref().is_empty() => {
                    return Err(cx.at(p, &format!("{key}.path"), "an OBJ file name", "\"\""))
                }
                Some(p) => PathBuf::from(p.get_ref()),
            };
            let tolerance = match raw.tolerance {
                None => OBJ_TOLERANCE_MM,
                Some(t) => cx.number(t, &format!("{key}.tolerance"), "a number >= 0 (mm)", |x| x >= 0.0)?,
            };
            LensShapeSpec::Obj { path, tolerance }
        }
    })
}

/// XYZ Euler angles in degrees, extrinsic: about the patient's x first,
/// then y, then z (R = Rz · Ry · Rx).
pub(crate) fn rotation_xyz_deg(deg: [f64; 3]) -> DQuat {
    let [x, y, z] = deg.map(f64::to_radians);
    DQuat::from_rotation_z(z) * DQuat::from_rotation_y(y) * DQuat::from_rotation_x(x)
}

// ---------------------------------------------------------------------------
// The command line's lens.

/// Parses a lens written on the command line (`loupe render --lens ...`):
///
/// ```text
/// LENS     = SHAPE ":" SIZES "@" X "," Y "," Z [ "/" RX "," RY "," RZ ]
/// sphere:R               radius R
/// box:SX,SY,SZ           edge lengths along the lens's x, y, z
/// cylinder:R,H           radius and height; the axis is the lens's z
/// ellipsoid:A,B,C        semi-axes along the lens's x, y, z
/// ```
///
/// Sizes are positive millimetres; `@X,Y,Z` is the centre in patient mm
/// (LPS); the optional `/RX,RY,RZ` rotates the lens by XYZ Euler angles in
/// degrees, about the patient's x, then y, then z (as `rotation_deg` in a
/// scene file). Spaces around the numbers are allowed. Examples:
/// `sphere:30@0,0,40`, `box:40,20,10@0,-50,0/0,0,45`.
///
/// The message of an error says which part is wrong and what was expected.
pub fn parse_lens_arg(text: &str) -> Result<Lens, String> {
    const GRAMMAR: &str = "SHAPE:SIZES@X,Y,Z[/RX,RY,RZ], e.g. sphere:30@0,0,40";
    let (kind, rest) = text
        .split_once(':')
        .ok_or_else(|| format!("lens: expected {GRAMMAR}, found {text:?} (no `:` after the shape)"))?;
    let kind = kind.trim();
    let (sizes, placement) = rest
        .split_once('@')
        .ok_or_else(|| format!("lens: expected {GRAMMAR}, found {text:?} (no `@` before the centre)"))?;
    let (center, rotation) = match placement.split_once('/') {
        Some((c, r)) => (c, Some(r)),
        None => (placement, None),
    };
    let numbers = |part: &str, what: &str| -> Result<Vec<f64>, String> {
        part.split(',')
            .map(|n| {
                let n = n.trim();
                n.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                    format!("lens {what}: expected finite numbers separated by commas, found {n:?} in {part:?}")
                })
            })
            .collect()
    };
    let sizes_of = |count: usize, names: &str| -> Result<Vec<f64>, String> {
        let v = numbers(sizes, &format!("{kind} sizes"))?;
        if v.len() != count || v.iter().any(|s| *s <= 0.0) {
            return Err(format!("lens {kind} sizes: expected {names}, positive mm, found {:?}", sizes.trim()));
        }
        Ok(v)
    };
    let shape = match kind {
        "sphere" => Shape::Sphere { radius: sizes_of(1, "R")?[0] },
        "box" => Shape::Box { half_size: DVec3::from_slice(&sizes_of(3, "SX,SY,SZ")?) * 0.5 },
        "cylinder" => {
            let v = sizes_of(2, "R,H")?;
            Shape::Cylinder { radius: v[0], half_height: v[1] * 0.5 }
        }
        "ellipsoid" => Shape::Ellipsoid { semi_axes: DVec3::from_slice(&sizes_of(3, "A,B,C")?) },
        other => {
            return Err(format!(
                "lens shape: expected one of \"sphere\", \"box\", \"cylinder\", \"ellipsoid\", found {other:?}"
            ))
        }
    };
    let three = |part: &str, what: &str| -> Result<[f64; 3], String> {
        match numbers(part, what)?.as_slice() {
            &[x, y, z] => Ok([x, y, z]),
            _ => Err(format!("lens {what}: expected three numbers X,Y,Z, found {:?}", part.trim())),
        }
    };
    let center = DVec3::from_array(three(center, "centre")?);
    let rotation = match rotation {
        None => DQuat::IDENTITY,
        Some(r) => rotation_xyz_deg(three(r, "rotation")?),
    };
    Ok(Lens { shape, center, rotation })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[dataset]\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";

    fn err(text: &str) -> String {
        match parse_scene_spec(text, "head.toml") {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    /// MINIMAL with `extra` appended (which may open new tables).
    fn with(extra: &str) -> String {
        format!("{MINIMAL}{extra}\n")
    }

    fn assert_has(message: &str, parts: &[&str]) {
        for p in parts {
            assert!(message.contains(p), "{message:?} lacks {p:?}");
        }
    }

    #[test]
    fn minimal_scene_gets_the_documented_defaults() {
        let s = parse_scene_spec(MINIMAL, "head.toml").unwrap();
        assert_eq!((s.width, s.height), (512, 512));
        assert_eq!(s.dataset, DatasetSpec::Phantom { dims: [8; 3], spacing: [1.0; 3] });
        assert_eq!(s.tf, preset_info("CT-Bone").unwrap().transfer_function());
        assert_eq!(s.camera, CameraSpec::default());
        assert_eq!(s.quality, Quality::default());
        assert_eq!(s.proxy, Proxy::Hull { vertices: 30_000 });
        assert_eq!(s.source, "head.toml");
    }

    #[test]
    fn full_scene_is_read_field_by_field() {
        let text = r#"
            [image]
            width = 320
            height = 200

            [dataset]
            path = "ct/head.nii.gz"

            [transfer]
            color = [[0, 0, 0, 0], [100, 1, 0.5, 0.25]]
            opacity = [[100, 1], [0, 0]]
            shift = -50

            [camera]
            target = [1, 2, 3]
            eye = [1, -500, 3]
            up = [0, 0, 1]
            projection = "orthographic"
            height_mm = 250
            near = 0.5

            [quality]
            step = 0.25
            ert = 0.95
            jitter = false
            shading = { specular = 0.5, shininess = 20 }
            mode = "mip"
            opacity_unit_mm = 2.0
            proxy = "hull"
            hull_vertices = 59042
        "#;
        let s = parse_scene_spec(text, "full.toml").unwrap();
        assert_eq!((s.width, s.height), (320, 200));
        assert_eq!(s.dataset, DatasetSpec::Path("ct/head.nii.gz".into()));
        // Sorted, then shifted.
        assert_eq!(s.tf.opacity, vec![OpacityPoint { x: -50.0, a: 0.0 }, OpacityPoint { x: 50.0, a: 1.0 }]);
        assert_eq!(s.tf.color[1], ColorPoint { x: 50.0, rgb: [1.0, 0.5, 0.25] });
        assert_eq!(
            s.camera,
            CameraSpec {
                target: Some(DVec3::new(1.0, 2.0, 3.0)),
                placement: Placement::Eye(DVec3::new(1.0, -500.0, 3.0)),
                up: Some(DVec3::Z),
                projection: ProjectionSpec::Orthographic { height_mm: Some(250.0) },
                near: 0.5,
            }
        );
        let d = Shading::default();
        assert_eq!(
            s.quality,
            Quality {
                step_voxels: 0.25,
                ert_threshold: 0.95,
                jitter: false,
                shading: Some(Shading { specular: 0.5, shininess: 20.0, ..d }),
                mode: Mode::Mip,
                opacity_unit_mm: 2.0,
            }
        );
        assert_eq!(s.proxy, Proxy::Hull { vertices: 59042 });
    }

    #[test]
    fn shading_true_takes_the_presets_coefficients() {
        let soft = "[dataset]\npath = \"a.nrrd\"\n[transfer]\npreset = \"CT-Soft-Tissue\"\n[quality]\nshading = true\n";
        let s = parse_scene_spec(soft, "s.toml").unwrap();
        assert_eq!(s.quality.shading, Some(preset_info("CT-Soft-Tissue").unwrap().shading));
        let s = parse_scene_spec(&with("[quality]\nshading = false\nproxy = \"box\""), "s.toml").unwrap();
        assert_eq!((s.quality.shading, s.proxy), (None, Proxy::Box));
        let custom = "[dataset]\npath = \"a.nrrd\"\n[transfer]\ncolor = [[0, 1, 1, 1]]\nopacity = [[0, 0.5]]\n\
                      [quality]\nshading = true\n";
        assert_eq!(parse_scene_spec(custom, "s.toml").unwrap().quality.shading, Some(Shading::default()));
    }

    #[test]
    fn unknown_keys_are_rejected_in_every_table() {
        let cases = [
            ("colour = 1", "colour"),
            ("[image]\nwidht = 5", "widht"),
            ("[camera]\nfov = 30", "fov"),
            ("[quality]\nsteps = 1", "steps"),
            ("[quality]\nshading = { ambient = 0.1, glossy = 3 }", "glossy"),
        ];
        for (extra, key) in cases {
            let text = if extra.starts_with('[') { with(extra) } else { format!("{extra}\n{MINIMAL}") };
            assert_has(&err(&text), &["head.toml", "unknown field", key, "line"]);
        }
        let in_dataset =
            "[dataset]\nphantom = { dims = [8, 8, 8] }\nformat = \"nii\"\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(&err(in_dataset), &["unknown field", "format", "line 3"]);
        let in_phantom = "[dataset]\nphantom = { dims = [8, 8, 8], size = 3 }\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(&err(in_phantom), &["unknown field", "size", "line 2"]);
        let in_transfer = "[dataset]\npath = \"a.nii\"\n[transfer]\npreset = \"CT-Bone\"\nwindow = 400\n";
        assert_has(&err(in_transfer), &["unknown field", "window", "line 5"]);
    }

    #[test]
    fn dataset_needs_exactly_one_source() {
        let both = "[dataset]\npath = \"a.nii\"\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(&err(both), &["head.toml:3: dataset: expected exactly one of `path` or `phantom`, found both"]);
        let neither = "[dataset]\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(&err(neither), &["dataset: expected exactly one of `path` or `phantom`, found neither"]);
        assert_has(&err("[transfer]\npreset = \"CT-Bone\"\n"), &["head.toml: dataset:", "no [dataset] table"]);
        let bad_dims = "[dataset]\nphantom = { dims = [8, 0, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(&err(bad_dims), &["head.toml:2: dataset.phantom.dims: expected three integers", "found [8, 0, 8]"]);
        let huge = "[dataset]\nphantom = { dims = [4096, 4096, 4096] }\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(&err(huge), &["dataset.phantom.dims: expected at most 1073741824 voxels"]);
        let bad_spacing = "[dataset]\nphantom = { spacing = [1, -1, 1] }\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(
            &err(bad_spacing),
            &["dataset.phantom.spacing: expected three positive numbers (mm), found [1, -1, 1]"],
        );
    }

    #[test]
    fn transfer_errors_name_the_point() {
        let base = "[dataset]\npath = \"a.nii\"\n[transfer]\n";
        let e = err(&format!("{base}preset = \"CT-Skin\"\n"));
        assert_has(
            &e,
            &["head.toml:4: transfer.preset: expected one of \"CT-Bone\", \"CT-Soft-Tissue\", \"MR-Default\", found \"CT-Skin\""],
        );
        let e = err(&format!("{base}color = [\n  [0, 0, 0, 0],\n  [10, 0, 1.5, 0],\n]\nopacity = [[0, 0]]\n"));
        assert_has(
            &e,
            &["head.toml:6: transfer.color[1]: expected [x, r, g, b]", "r, g, b in [0, 1]", "found [10, 0, 1.5, 0]"],
        );
        let e = err(&format!("{base}color = [[0, 0, 0]]\nopacity = [[0, 0]]\n"));
        assert_has(&e, &["transfer.color[0]", "found [0, 0, 0]"]);
        let e = err(&format!("{base}color = [[0, 0, 0, 0]]\nopacity = [[0, -0.1]]\n"));
        assert_has(&e, &["head.toml:5: transfer.opacity[0]: expected [x, a]", "found [0, -0.1]"]);
        assert_has(&err(&format!("{base}color = [[0, 0, 0, 0]]\n")), &["transfer.opacity: expected", "found nothing"]);
        assert_has(&err(&format!("{base}opacity = [[0, 0]]\n")), &["transfer.color: expected", "found nothing"]);
        assert_has(
            &err(&format!("{base}color = []\nopacity = [[0, 0]]\n")),
            &["transfer.color: expected at least one"],
        );
        assert_has(
            &err(&format!("{base}shift = 3\n")),
            &["transfer: expected `preset` or `color` + `opacity`, found neither"],
        );
        let both = format!("{base}preset = \"MR-Default\"\ncolor = [[0, 0, 0, 0]]\nopacity = [[0, 0]]\n");
        assert_has(&err(&both), &["transfer: expected either `preset` or `color` + `opacity`, found both"]);
        assert_has(&err("[dataset]\npath = \"a.nii\"\n"), &["transfer:", "no [transfer] table"]);
    }

    #[test]
    fn image_and_quality_ranges() {
        assert_has(
            &err(&with("[image]\nwidth = 0")),
            &["head.toml:6: image.width: expected an integer in 1..=16384", "found 0"],
        );
        assert_has(&err(&with("[image]\nheight = 20000")), &["image.height", "found 20000"]);
        assert_has(&err(&with("[image]\nwidth = 1.5")), &["head.toml", "line 6", "expected i64"]);
        assert_has(
            &err(&with("[quality]\nstep = -1")),
            &["head.toml:6: quality.step: expected a positive number, found -1"],
        );
        assert_has(
            &err(&with("[quality]\nstep = 500")),
            &["quality.step: expected a step in [0.0001, 100] voxels, found 500"],
        );
        assert_has(&err(&with("[quality]\nstep = nan")), &["quality.step: expected a positive number, found NaN"]);
        assert_has(&err(&with("[quality]\nert = 0")), &["quality.ert: expected a number in (0, 1]"]);
        assert_has(
            &err(&with("[quality]\nmode = \"max\"")),
            &["quality.mode: expected \"composite\" or \"mip\", found \"max\""],
        );
        assert_has(&err(&with("[quality]\nproxy = \"mesh\"")), &["quality.proxy: expected \"hull\" or \"box\""]);
        assert_has(
            &err(&with("[quality]\nopacity_unit_mm = 0")),
            &["quality.opacity_unit_mm: expected a positive number"],
        );
        assert_has(
            &err(&with("[quality]\nhull_vertices = 3")),
            &["quality.hull_vertices: expected an integer in 8..=50000000"],
        );
        assert_has(
            &err(&with("[quality]\nproxy = \"box\"\nhull_vertices = 1000")),
            &["no hull_vertices with proxy = \"box\""],
        );
        assert_has(
            &err(&with("[quality]\nshading = { diffuse = 2 }")),
            &["quality.shading.diffuse: expected a number in [0, 1], found 2"],
        );
        assert_has(&err(&with("[quality]\nshading = { shininess = -1 }")), &["quality.shading.shininess"]);
        assert_has(&err(&with("[quality]\nshading = \"on\"")), &["head.toml", "true, false or a table"]);
        assert_has(&err(&with("[quality]\njitter = 1")), &["head.toml", "line 6"]);
    }

    #[test]
    fn camera_errors() {
        assert_has(
            &err(&with("[camera]\nprojection = \"fisheye\"")),
            &["head.toml:6: camera.projection: expected \"perspective\" or \"orthographic\", found \"fisheye\""],
        );
        assert_has(&err(&with("[camera]\nview = \"front\"")), &[
            "camera.view: expected one of \"anterior\", \"posterior\", \"left\", \"right\", \"superior\", \"inferior\"",
        ]);
        assert_has(
            &err(&with("[camera]\nview = \"left\"\neye = [0, 0, 0]")),
            &["camera: expected either `view` or `eye`, found both"],
        );
        assert_has(
            &err(&with("[camera]\neye = [0, 0]")),
            &["camera.eye: expected three finite numbers", "found [0, 0]"],
        );
        assert_has(
            &err(&with("[camera]\neye = [0, 0, 9]\ndistance = 5")),
            &["camera.distance: expected no distance with `eye`"],
        );
        assert_has(&err(&with("[camera]\nup = [0, 0, 0]")), &["camera.up: expected a non-zero direction"]);
        assert_has(&err(&with("[camera]\ndistance = -3")), &["camera.distance: expected a positive number, found -3"]);
        assert_has(
            &err(&with("[camera]\nfov_y_deg = 180")),
            &["camera.fov_y_deg: expected degrees in (0, 179], found 180"],
        );
        assert_has(&err(&with("[camera]\nprojection = \"orthographic\"\nfov_y_deg = 30")), &["camera.fov_y_deg"]);
        assert_has(&err(&with("[camera]\nheight_mm = 30")), &["camera.height_mm: expected no height_mm"]);
        assert_has(&err(&with("[camera]\nnear = -1")), &["camera.near: expected a number >= 0 (mm), found -1"]);
        assert_has(&err(&with("[camera]\ntarget = [0, \"a\", 0]")), &["head.toml", "line 6"]);
    }

    #[test]
    fn syntax_errors_keep_tomls_line() {
        assert_has(&err("[dataset\npath = 1"), &["head.toml", "line 1"]);
        assert_has(&err(&with("[image]\nwidth = ")), &["head.toml", "line 6"]);
    }

    fn box_volume() -> Volume {
        Volume::axis_aligned([10, 20, 30], [1.0, 1.0, 2.0], [5.0, 5.0, 5.0], crate::volume::Voxels::U8(vec![0; 6000]))
    }

    #[test]
    fn named_views_look_at_the_centre_from_twice_the_diagonal() {
        let v = box_volume();
        let c = v.center();
        let diag = v.diagonal();
        for view in View::ALL {
            let spec = CameraSpec { placement: Placement::View { view, distance: None }, ..CameraSpec::default() };
            let cam = camera_for(&v, &spec);
            let (forward, up) = view.forward_up();
            assert_eq!(cam.target, c);
            assert!((cam.eye - (c - forward * 2.0 * diag)).length() < 1e-9, "{view:?}");
            let b = cam.basis();
            assert!((b.forward - forward).length() < 1e-12 && (b.up - up).length() < 1e-12, "{view:?}");
        }
        // Anterior: the camera is in front of the face (smaller y), and the
        // patient's right (-x) appears on the image's left.
        let cam = camera_for(&v, &CameraSpec::default());
        assert!(cam.eye.y < c.y);
        assert!(cam.basis().right.x > 0.99);
        let ortho =
            CameraSpec { projection: ProjectionSpec::Orthographic { height_mm: None }, ..CameraSpec::default() };
        assert_eq!(camera_for(&v, &ortho).projection, Projection::Orthographic { height_mm: 1.1 * diag });
        // An eye straight above gets anterior as its up.
        let above = CameraSpec { placement: Placement::Eye(c + DVec3::Z * 100.0), ..CameraSpec::default() };
        assert_eq!(camera_for(&v, &above).up, DVec3::NEG_Y);
    }

    #[test]
    fn full_scene_with_the_phantom_resolves() {
        let text =
            "[image]\nwidth = 64\nheight = 48\n[dataset]\nphantom = { dims = [16, 12, 10], spacing = [2, 2, 3] }\n\
                    [transfer]\npreset = \"MR-Default\"\n[camera]\nview = \"superior\"\ndistance = 300\n\
                    [quality]\nshading = true\n";
        let s = parse_scene(text, Path::new("/nowhere"), "p.toml").unwrap();
        assert_eq!(s.volume.dims, [16, 12, 10]);
        assert_eq!(s.volume.spacing(), [2.0, 2.0, 3.0]);
        assert_eq!((s.width, s.height, s.source.as_str()), (64, 48, "p.toml"));
        assert!((s.camera.eye - (s.volume.center() + DVec3::Z * 300.0)).length() < 1e-9);
        assert_eq!(s.camera.up, DVec3::NEG_Y);
        assert_eq!(s.quality.shading, Some(preset_info("MR-Default").unwrap().shading));
    }

    #[test]
    fn resolve_reports_camera_and_dataset_problems() {
        let text = with("[camera]\ntarget = [0, 0, 0]\neye = [0, 0, 0]");
        let e = parse_scene(&text, Path::new("."), "c.toml").unwrap_err().to_string();
        assert_has(&e, &["c.toml: camera.eye: expected a point away from the target"]);
        let text = with("[camera]\nup = [0, 1, 0]");
        let e = parse_scene(&text, Path::new("."), "c.toml").unwrap_err().to_string();
        assert_has(&e, &["camera.up: expected a direction not parallel to the view direction"]);
        let text = "[dataset]\npath = \"missing-volume.nrrd\"\n[transfer]\npreset = \"CT-Bone\"\n";
        let e = parse_scene(text, Path::new("/nonexistent-dir"), "d.toml").unwrap_err();
        assert!(matches!(e, SceneError::Volume { .. }), "{e}");
        assert_has(&e.to_string(), &["d.toml: dataset.path:", "/nonexistent-dir/missing-volume.nrrd"]);
        let e = load_scene(Path::new("/nonexistent-dir/x.toml")).unwrap_err().to_string();
        assert_has(&e, &["/nonexistent-dir/x.toml: cannot read the scene file"]);
    }

    #[test]
    fn demo_scene_shows_the_phantoms_densities() {
        let tf = demo_transfer_function();
        assert_eq!(TransferFunction::new(tf.color.clone(), tf.opacity.clone()).unwrap(), tf);
        // Clear outside and in the ventricles, faint brain, solid structures.
        assert_eq!(tf.eval(0.0)[3], 0.0);
        assert!(tf.eval(0.2)[3] > 0.0 && tf.eval(0.2)[3] < 0.01);
        assert!(tf.eval(0.3)[3] >= 0.1 && tf.eval(0.4)[3] >= 0.1);
        assert!(tf.eval(1.0)[3] > 0.0 && tf.eval(1.0)[3] < tf.eval(0.4)[3]);
        assert_eq!(tf.domain(), (0.0, 1.0));
    }

    #[test]
    fn demo_scene_renders_something_to_see() {
        let scene = default_demo_scene();
        assert_eq!(scene.volume.dims, [160; 3]);
        assert_eq!(scene.volume.spacing(), [1.2; 3]);
        let q = Quality { jitter: false, ..scene.quality };
        let img = crate::reference::render(&scene.volume, &scene.tf, &scene.camera, &q, 16, 16, 0.0);
        let max_alpha = img.pixels.iter().map(|p| p[3]).fold(0.0, f64::max);
        let covered = img.pixels.iter().filter(|p| p[3] > 0.05).count();
        assert!(max_alpha > 0.5 && max_alpha < 1.0, "max alpha {max_alpha}");
        assert!(covered > 20 && covered < 256, "{covered} pixels covered");
    }

    const TWO_DATASETS: &str = "[dataset]\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n\
                                [[datasets]]\nname = \"mr\"\nphantom = { dims = [4, 4, 4] }\n";

    /// TWO_DATASETS with one `[[region]]` whose body is `body`.
    fn region_with(body: &str) -> String {
        format!("{TWO_DATASETS}[[region]]\n{body}\n")
    }

    #[test]
    fn datasets_and_regions_are_read_field_by_field() {
        let text = r#"
            [dataset]
            name = "ct"
            phantom = { dims = [16, 16, 16], spacing = [2, 2, 2] }
            registration = [[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]

            [[datasets]]
            name = "mr"
            path = "mr.nii.gz"
            registration = [[0, -1, 0, 0], [1, 0, 0, -3], [0, 0, 1, 2.5], [0, 0, 0, 1]]

            [[datasets]]
            name = "pet"
            phantom = { dims = [8, 8, 8], spacing = [4, 4, 4] }

            [transfer]
            preset = "CT-Soft-Tissue"

            [quality]
            shading = { ambient = 0.3 }

            [[region]]
            name = "bone"
            lens = { shape = "sphere", radius = 30, center = [1, 2, 3], rotation_deg = [0, 0, 90] }
            transfer = { preset = "CT-Bone", shift = 10 }
            shading = true

            [[region]]
            dataset = "mr"
            lens = { shape = "box", size = [10, 20, 30] }
            [region.transfer]
            color = [[0, 1, 0, 0]]
            opacity = [[0, 0.5]]

            [[region]]
            dataset = "pet"
            hull = true
            hull_vertices = 500
            transfer = { preset = "MR-Default" }
            shading = false

            [[region]]
            lens = { shape = "cylinder", radius = 4, height = 12 }
            transfer = { preset = "CT-Bone" }

            [[region]]
            lens = { shape = "ellipsoid", semi_axes = [1, 2, 3] }
            transfer = { preset = "CT-Bone" }

            [[region]]
            lens = { shape = "obj", path = "lenses/cone.obj", tolerance = 0.01 }
            transfer = { preset = "CT-Bone" }
        "#;
        let s = parse_scene_spec(text, "multi.toml").unwrap();
        assert_eq!(s.dataset_name, "ct");
        let ct_reg = s.registration.unwrap();
        assert!((ct_reg.transform_point3(DVec3::ZERO) - DVec3::new(5.0, 0.0, 0.0)).length() < 1e-12);
        assert_eq!(s.datasets.len(), 2);
        assert_eq!(
            (s.datasets[0].name.as_str(), &s.datasets[0].source),
            ("mr", &DatasetSpec::Path("mr.nii.gz".into()))
        );
        // Row-major: the first row maps to x.
        let mr_reg = s.datasets[0].registration.unwrap();
        assert!((mr_reg.transform_point3(DVec3::X) - DVec3::new(0.0, -2.0, 2.5)).length() < 1e-12);
        assert_eq!(s.datasets[1].registration, None);
        assert_eq!(s.datasets[1].source, DatasetSpec::Phantom { dims: [8; 3], spacing: [4.0; 3] });

        assert_eq!(s.regions.len(), 6);
        let soft = preset_info("CT-Soft-Tissue").unwrap().shading;
        assert_eq!(s.quality.shading, Some(Shading { ambient: 0.3, ..soft }));
        let bone = &s.regions[0];
        assert_eq!((bone.name.as_str(), bone.dataset), ("bone", 0));
        assert_eq!(bone.shading, Some(preset_info("CT-Bone").unwrap().shading));
        let mut want_tf = preset_info("CT-Bone").unwrap().transfer_function();
        want_tf.opacity.iter_mut().for_each(|p| p.x += 10.0);
        want_tf.color.iter_mut().for_each(|p| p.x += 10.0);
        assert_eq!(bone.tf, want_tf);
        let RegionSourceSpec::Lens { shape, center, rotation } = &bone.source else { panic!("{:?}", bone.source) };
        assert_eq!(shape, &LensShapeSpec::Shape(Shape::Sphere { radius: 30.0 }));
        assert_eq!(*center, Some(DVec3::new(1.0, 2.0, 3.0)));
        assert!((*rotation * DVec3::X - DVec3::Y).length() < 1e-12);

        let mr = &s.regions[1];
        assert_eq!((mr.name.as_str(), mr.dataset), ("region[1]", 1));
        // No `shading`: [quality]'s.
        assert_eq!(mr.shading, s.quality.shading);
        assert_eq!(mr.tf.opacity, vec![OpacityPoint { x: 0.0, a: 0.5 }]);
        let RegionSourceSpec::Lens { shape, center: None, rotation } = &mr.source else { panic!("{:?}", mr.source) };
        assert_eq!(shape, &LensShapeSpec::Shape(Shape::Box { half_size: DVec3::new(5.0, 10.0, 15.0) }));
        assert_eq!(*rotation, DQuat::IDENTITY);

        let pet = &s.regions[2];
        assert_eq!((pet.dataset, &pet.source, pet.shading), (2, &RegionSourceSpec::Hull { vertices: 500 }, None));
        let shape_of = |r: &RegionSpec| match &r.source {
            RegionSourceSpec::Lens { shape, .. } => shape.clone(),
            other => panic!("{other:?}"),
        };
        assert_eq!(shape_of(&s.regions[3]), LensShapeSpec::Shape(Shape::Cylinder { radius: 4.0, half_height: 6.0 }));
        assert_eq!(
            shape_of(&s.regions[4]),
            LensShapeSpec::Shape(Shape::Ellipsoid { semi_axes: DVec3::new(1.0, 2.0, 3.0) })
        );
        assert_eq!(shape_of(&s.regions[5]), LensShapeSpec::Obj { path: "lenses/cone.obj".into(), tolerance: 0.01 });

        // A plain scene has none of them.
        let plain = parse_scene_spec(MINIMAL, "m.toml").unwrap();
        assert_eq!((plain.dataset_name.as_str(), plain.registration), (CONTEXT_DATASET_NAME, None));
        assert!(plain.datasets.is_empty() && plain.regions.is_empty());
    }

    #[test]
    fn dataset_errors() {
        let extra = |n: usize| {
            let mut t = MINIMAL.to_string();
            for i in 0..n {
                t += &format!("[[datasets]]\nname = \"d{i}\"\nphantom = {{ dims = [4, 4, 4] }}\n");
            }
            t
        };
        assert!(parse_scene_spec(&extra(3), "ok.toml").is_ok());
        assert_has(
            &err(&extra(4)),
            &["head.toml:14: datasets: expected at most 3 [[datasets]] tables (4 datasets", "found 4"],
        );
        let unnamed = format!("{MINIMAL}[[datasets]]\nphantom = {{ dims = [4, 4, 4] }}\n");
        assert_has(&err(&unnamed), &["head.toml:5: datasets[0].name: expected a name for regions to use, found none"]);
        let twice = format!("{MINIMAL}[[datasets]]\nname = \"context\"\nphantom = {{ dims = [4, 4, 4] }}\n");
        assert_has(
            &err(&twice),
            &["head.toml:6: datasets[0].name: expected a name no other dataset has", "\"context\" again"],
        );
        let twice = format!("{TWO_DATASETS}[[datasets]]\nname = \"mr\"\npath = \"b.nii\"\n");
        assert_has(&err(&twice), &["head.toml:9: datasets[1].name: expected a name no other dataset has"]);
        let neither = format!("{MINIMAL}[[datasets]]\nname = \"x\"\n");
        assert_has(&err(&neither), &["datasets[0]: expected exactly one of `path` or `phantom`, found neither"]);
        let bad_dims = format!("{MINIMAL}[[datasets]]\nname = \"x\"\nphantom = {{ dims = [0, 4, 4] }}\n");
        assert_has(&err(&bad_dims), &["head.toml:7: datasets[0].phantom.dims: expected three integers"]);
        let empty = "[dataset]\nname = \" \"\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";
        assert_has(&err(empty), &["head.toml:2: dataset.name: expected a non-empty name"]);
        let unknown = format!("{MINIMAL}[[datasets]]\nname = \"x\"\npath = \"a.nii\"\nspacing = 1\n");
        assert_has(&err(&unknown), &["unknown field", "spacing", "line 8"]);
        let table = format!("{MINIMAL}[datasets]\nname = \"x\"\n");
        assert_has(&err(&table), &["head.toml", "line 5"]);
    }

    #[test]
    fn registration_errors() {
        let with_reg = |m: &str| {
            format!(
                "[dataset]\nphantom = {{ dims = [8, 8, 8] }}\nregistration = {m}\n[transfer]\npreset = \"CT-Bone\"\n"
            )
        };
        let good = with_reg("[[2, 0, 0, 1], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]");
        assert!(parse_scene_spec(&good, "r.toml").unwrap().registration.is_some());
        assert_has(
            &err(&with_reg("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]")),
            &["head.toml:3: dataset.registration: expected a 4 x 4 affine matrix, row-major", "found 3 rows"],
        );
        assert_has(
            &err(&with_reg("[[1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]")),
            &["head.toml:3: dataset.registration[0]: expected four finite numbers, found [1, 0, 0]"],
        );
        assert_has(
            &err(&with_reg("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, nan], [0, 0, 0, 1]]")),
            &["dataset.registration[2]: expected four finite numbers, found [0, 0, 1, NaN]"],
        );
        assert_has(
            &err(&with_reg("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]")),
            &["dataset.registration[3]: expected [0, 0, 0, 1] (an affine matrix), found [0, 0, 1, 1]"],
        );
        assert_has(
            &err(&with_reg("[[1, 2, 0, 0], [2, 4, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]")),
            &["head.toml:3: dataset.registration: expected an invertible matrix, found determinant 0"],
        );
        let in_datasets = format!(
            "{MINIMAL}[[datasets]]\nname = \"x\"\nphantom = {{ dims = [4, 4, 4] }}\nregistration = [[0, 0, 0, 0], \
             [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]\n"
        );
        assert_has(&err(&in_datasets), &["head.toml:8: datasets[0].registration: expected an invertible matrix"]);
    }

    #[test]
    fn the_kiosk_table_is_checked_as_its_flags_are() {
        let ok = with("[kiosk]\ninput = \"synthetic:left-raise\"\nlayout = \"quadrants\"\nbudget_ms = 50\nexit_chord = \"ctrl+alt+x\"");
        let k = parse_scene_spec(&ok, "head.toml").unwrap().kiosk;
        assert_eq!(k.input.as_deref(), Some("synthetic:left-raise"));
        assert_eq!((k.layout.as_deref(), k.budget_ms, k.floor_scale), (Some("quadrants"), Some(50.0), None));
        assert_eq!(parse_scene_spec(MINIMAL, "head.toml").unwrap().kiosk, KioskSpec::default());
        let cases: &[(&str, &str)] = &[
            ("[kiosk]\ninput = \"camera\"", "head.toml:6: kiosk.input: expected"),
            ("[kiosk]\nlayout = \"tiles\"", "head.toml:6: kiosk.layout: expected"),
            ("[kiosk]\nbudget_ms = -3", "head.toml:6: kiosk.budget_ms: expected a positive number, found -3"),
            ("[kiosk]\nexit_chord = \"ctrl+\"", "head.toml:6: kiosk.exit_chord: expected"),
            (
                "[kiosk]\nexit_chord = \"ctrl+alt+x\"\nsave_chord = \"ctrl+alt+x\"",
                "head.toml:7: kiosk.save_chord: expected a chord other than kiosk.exit_chord",
            ),
            ("[kiosk]\nbudget = 3", "unknown field `budget`"),
        ];
        for (extra, part) in cases {
            assert_has(&err(&with(extra)), &[part]);
        }
    }

    #[test]
    fn selections_are_read_and_checked() {
        let text = with(
            "[[datasets]]\nname = \"mr\"\nphantom = { dims = [4, 4, 4] }\n\
             [[selection]]\nname = \"vessels\"\nmode = \"select\"\ndataset = \"mr\"\nvertices = 8000\n\
             transfer = { preset = \"MR-Default\" }\n[[selection]]\nmode = \"erase\"",
        );
        let s = parse_scene_spec(&text, "head.toml").unwrap();
        assert_eq!(s.selections.len(), 2);
        let (a, b) = (&s.selections[0], &s.selections[1]);
        assert_eq!((a.name.as_str(), a.mode, a.dataset, a.vertices), ("vessels", EditMode::Select, 1, 8000));
        assert_eq!(a.tf, preset_info("MR-Default").unwrap().transfer_function());
        assert_eq!((b.name.as_str(), b.mode, b.vertices), ("selection[1]", EditMode::Erase, DEFAULT_HULL_VERTICES));
        assert_eq!(b.tf.transparent_below(), None, "an erase selection shows nothing");
        let cases: &[(&str, &[&str])] = &[
            ("[[selection]]\nname = \"x\"", &["selection[0].mode: expected \"erase\" or \"select\", found none"]),
            ("[[selection]]\nmode = \"carve\"", &["head.toml:6: selection[0].mode: expected \"erase\" or \"select\""]),
            (
                "[[selection]]\nmode = \"erase\"\ntransfer = { preset = \"CT-Bone\" }",
                &["head.toml:7: selection[0].transfer: expected no dataset, transfer or shading in an erase selection"],
            ),
            (
                "[[selection]]\nmode = \"select\"",
                &["selection[0].transfer: expected a transfer function", "found none"],
            ),
            (
                "[[selection]]\nmode = \"select\"\ndataset = \"pet\"\ntransfer = { preset = \"CT-Bone\" }",
                &["head.toml:7: selection[0].dataset: expected a dataset's name: \"context\", found \"pet\""],
            ),
            (
                "[[selection]]\nmode = \"erase\"\nvertices = 3",
                &["head.toml:7: selection[0].vertices: expected an integer in 8..=50000000, found 3"],
            ),
            ("[[selection]]\nmode = \"erase\"\ncolour = 1", &["unknown field `colour`"]),
        ];
        for (extra, parts) in cases {
            assert_has(&err(&with(extra)), parts);
        }
        // Regions and selections share the pass's region slots.
        let lens = "[[region]]\nlens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }\n";
        let full = with(&format!("{}{}", lens.repeat(4), "[[selection]]\nmode = \"erase\"\n".repeat(4)));
        assert_has(&err(&full), &["selection: expected at most 7 [[region]] and [[selection]] tables together"]);
    }

    #[test]
    fn region_errors() {
        let sphere = "lens = { shape = \"sphere\", radius = 5 }";
        let ok = region_with(&format!("{sphere}\ntransfer = {{ preset = \"CT-Bone\" }}\ndataset = \"mr\""));
        assert_eq!(parse_scene_spec(&ok, "ok.toml").unwrap().regions[0].dataset, 1);
        let cases: &[(&str, &[&str])] = &[
            (
                "lens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }\ndataset = \"pet\"",
                &["head.toml:11: region[0].dataset: expected a dataset's name: \"context\" or \"mr\", found \"pet\""],
            ),
            (sphere, &["head.toml:8: region[0].transfer: expected a transfer function", "found none"]),
            (
                "lens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Skin\" }",
                &["head.toml:10: region[0].transfer.preset: expected one of \"CT-Bone\""],
            ),
            (
                "lens = { shape = \"sphere\", radius = 5 }\n[region.transfer]\ncolor = [[0, 2, 0, 0]]\nopacity = [[0, 1]]",
                &["head.toml:11: region[0].transfer.color[0]: expected [x, r, g, b]"],
            ),
            (
                "lens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }\nshading = { diffuse = 3 }",
                &["head.toml:11: region[0].shading.diffuse: expected a number in [0, 1], found 3"],
            ),
            (
                "hull = true\nlens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }",
                &["head.toml:9: region[0]: expected exactly one of `lens` or `hull = true`, found both"],
            ),
            ("transfer = { preset = \"CT-Bone\" }", &["region[0]: expected exactly one of `lens` or `hull = true`, found neither"]),
            (
                "hull = false\ntransfer = { preset = \"CT-Bone\" }",
                &["head.toml:9: region[0].hull: expected true (a region shaped like its dataset)", "found false"],
            ),
            (
                "hull = true\nhull_vertices = 2\ntransfer = { preset = \"CT-Bone\" }",
                &["head.toml:10: region[0].hull_vertices: expected an integer in 8..=50000000, found 2"],
            ),
            (
                "lens = { shape = \"sphere\", radius = 5 }\nhull_vertices = 100\ntransfer = { preset = \"CT-Bone\" }",
                &["head.toml:10: region[0].hull_vertices: expected no hull_vertices with a lens"],
            ),
            ("name = \"\"\nhull = true\ntransfer = { preset = \"CT-Bone\" }", &["region[0].name: expected a non-empty name"]),
            ("hull = true\ntransfer = { preset = \"CT-Bone\" }\nstyle = 1", &["unknown field", "style", "line 11"]),
        ];
        for (body, parts) in cases {
            assert_has(&err(&region_with(body)), parts);
        }
        let mut many = TWO_DATASETS.to_string();
        for _ in 0..8 {
            many += "[[region]]\nhull = true\ntransfer = { preset = \"CT-Bone\" }\n";
        }
        assert_has(
            &err(&many),
            &["head.toml:29: region: expected at most 7 [[region]] tables (8 regions with the context), found 8"],
        );
        let seven = many.rsplit_once("[[region]]").unwrap().0.to_string();
        assert_eq!(parse_scene_spec(&seven, "ok.toml").unwrap().regions.len(), 7);
    }

    #[test]
    fn lens_errors() {
        let lens = |l: &str| region_with(&format!("lens = {{ {l} }}\ntransfer = {{ preset = \"CT-Bone\" }}"));
        let cases: &[(&str, &[&str])] = &[
            ("radius = 5", &["head.toml:9: region[0].lens.shape: expected one of \"sphere\", \"box\", \"cylinder\", \"ellipsoid\", \"obj\", found nothing"]),
            ("shape = \"cone\"", &["head.toml:9: region[0].lens.shape: expected one of \"sphere\"", "found \"cone\""]),
            ("shape = \"sphere\"", &["region[0].lens.radius: expected a positive number (mm) for shape = \"sphere\", found nothing"]),
            ("shape = \"sphere\", radius = -1", &["head.toml:9: region[0].lens.radius: expected a positive number, found -1"]),
            ("shape = \"sphere\", radius = inf", &["region[0].lens.radius: expected a positive number, found inf"]),
            ("shape = \"sphere\", radius = 3, size = [1, 1, 1]", &["region[0].lens.size: expected no `size` for shape = \"sphere\" (it takes radius)"]),
            ("shape = \"box\", size = [1, 0, 1]", &["region[0].lens.size: expected three positive numbers (mm), found [1, 0, 1]"]),
            ("shape = \"box\", radius = 1", &["region[0].lens.radius: expected no `radius` for shape = \"box\" (it takes size)"]),
            ("shape = \"cylinder\", radius = 1", &["region[0].lens.height: expected a positive number (mm) for shape = \"cylinder\""]),
            ("shape = \"ellipsoid\", semi_axes = [1, 2]", &["region[0].lens.semi_axes: expected three positive numbers (mm), found [1, 2]"]),
            ("shape = \"obj\"", &["region[0].lens.path: expected an OBJ file name for shape = \"obj\", found nothing"]),
            ("shape = \"obj\", path = \"\"", &["region[0].lens.path: expected an OBJ file name, found \"\""]),
            ("shape = \"obj\", path = \"a.obj\", tolerance = -1", &["region[0].lens.tolerance: expected a number >= 0 (mm), found -1"]),
            ("shape = \"sphere\", radius = 1, tolerance = 1", &["region[0].lens.tolerance: expected no `tolerance`"]),
            ("shape = \"sphere\", radius = 1, center = [0, 0]", &["region[0].lens.center: expected three finite numbers [x, y, z] (mm), found [0, 0]"]),
            ("shape = \"sphere\", radius = 1, rotation_deg = [0, nan, 0]", &["region[0].lens.rotation_deg: expected three finite angles [rx, ry, rz] (degrees), found [0, NaN, 0]"]),
            ("shape = \"sphere\", radius = 1, scale = 2", &["unknown field", "scale", "line 9"]),
        ];
        for (body, parts) in cases {
            assert_has(&err(&lens(body)), parts);
        }
        // The lens as a sub-table, with a line per key.
        let sub = format!("{TWO_DATASETS}[[region]]\ntransfer = {{ preset = \"CT-Bone\" }}\n[region.lens]\nshape = \"box\"\nsize = [1, 2, -3]\n");
        assert_has(&err(&sub), &["head.toml:12: region[0].lens.size: expected three positive numbers"]);
    }

    #[test]
    fn rotation_is_xyz_about_the_patient_axes() {
        let r = rotation_xyz_deg([90.0, 90.0, 0.0]);
        // x first: y goes to z; then about y: z goes to x.
        assert!((r * DVec3::Y - DVec3::X).length() < 1e-12, "{}", r * DVec3::Y);
        let r = rotation_xyz_deg([0.0, 0.0, 90.0]);
        assert!((r * DVec3::X - DVec3::Y).length() < 1e-12);
        assert_eq!(rotation_xyz_deg([0.0; 3]), DQuat::IDENTITY);
    }

    #[test]
    fn resolve_folds_registrations_and_places_lenses() {
        let text = r#"
            [dataset]
            phantom = { dims = [10, 10, 10], spacing = [2, 2, 2] }
            registration = [[1, 0, 0, 100], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
            [[datasets]]
            name = "small"
            phantom = { dims = [4, 6, 8], spacing = [1, 1.5, 3] }
            registration = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -7], [0, 0, 0, 1]]
            [transfer]
            preset = "CT-Bone"
            [[region]]
            lens = { shape = "sphere", radius = 3 }
            transfer = { preset = "CT-Bone" }
            [[region]]
            name = "small one"
            dataset = "small"
            hull = true
            transfer = { preset = "MR-Default" }
        "#;
        let scene = parse_scene(text, Path::new("/nowhere"), "r.toml").unwrap();
        let plain = crate::volume::shepp_logan([10; 3], [2.0; 3]);
        assert!((scene.volume.center() - (plain.center() + DVec3::X * 100.0)).length() < 1e-9);
        // The default camera looks at the registered volume.
        assert!((scene.camera.target - scene.volume.center()).length() < 1e-9);
        let small = crate::volume::shepp_logan([4, 6, 8], [1.0, 1.5, 3.0]);
        assert_eq!(scene.datasets.len(), 1);
        assert_eq!(scene.datasets[0].dims, [4, 6, 8]);
        assert!((scene.datasets[0].origin() - (small.origin() - DVec3::Z * 7.0)).length() < 1e-9);
        assert_eq!(scene.regions.len(), 2);
        let IntervalSource::Lens(lens) = &scene.regions[0].source else { panic!() };
        assert_eq!(lens.center, scene.volume.center());
        assert!(lens.contains(scene.volume.center() + DVec3::Y * 2.9));
        assert!(!lens.contains(scene.volume.center() + DVec3::Y * 3.1));
        let r = &scene.regions[1];
        assert_eq!(
            (r.name.as_str(), r.dataset, &r.source),
            ("small one", 1, &IntervalSource::Hull { vertices: 30_000 })
        );
        assert_eq!(r.tf, preset_info("MR-Default").unwrap().transfer_function());

        let missing = format!("{TWO_DATASETS}[[datasets]]\nname = \"gone\"\npath = \"gone.nii\"\n");
        let e = parse_scene(&missing, Path::new("/nonexistent-dir"), "m.toml").unwrap_err();
        assert!(matches!(e, SceneError::Volume { .. }), "{e}");
        assert_has(&e.to_string(), &["m.toml: datasets[1].path:", "/nonexistent-dir/gone.nii"]);
        // An OBJ lens, relative to the scene's folder: a 2 mm cube, and the
        // same cube with a face missing.
        let dir = std::env::temp_dir().join(format!("loupe-scene-obj-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("lenses")).unwrap();
        let cube = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
                    f 1 4 3\nf 1 3 2\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\n\
                    f 2 3 7\nf 2 7 6\n";
        std::fs::write(dir.join("lenses/cube.obj"), cube).unwrap();
        std::fs::write(dir.join("lenses/open.obj"), cube.trim_end().rsplit_once('\n').unwrap().0).unwrap();
        let obj_scene = |file: &str| {
            let body = format!(
                "lens = {{ shape = \"obj\", path = \"lenses/{file}\", center = [1, 2, 3] }}\n\
                 transfer = {{ preset = \"CT-Bone\" }}"
            );
            parse_scene(&region_with(&body), &dir, "o.toml")
        };
        let s = obj_scene("cube.obj").unwrap();
        let IntervalSource::Lens(lens) = &s.regions[0].source else { panic!() };
        let Shape::Convex { planes, source } = &lens.shape else { panic!("{:?}", lens.shape) };
        assert_eq!(planes.len(), 6);
        assert!(source.ends_with("cube.obj"), "{source}");
        assert!(lens.contains(DVec3::new(1.9, 2.9, 3.9)) && !lens.contains(DVec3::new(2.1, 2.0, 3.0)));
        let e = obj_scene("open.obj").unwrap_err();
        assert!(matches!(e, SceneError::LensMesh { .. }), "{e}");
        assert_has(&e.to_string(), &["o.toml: region[0].lens.path:", "open.obj"]);
        std::fs::remove_dir_all(&dir).unwrap();
        let obj =
            region_with("lens = { shape = \"obj\", path = \"no-such-lens.obj\" }\ntransfer = { preset = \"CT-Bone\" }");
        let e = parse_scene(&obj, Path::new("/nonexistent-dir"), "o.toml").unwrap_err();
        assert!(matches!(e, SceneError::LensMesh { .. }), "{e}");
        assert_has(&e.to_string(), &["o.toml: region[0].lens.path:", "/nonexistent-dir/no-such-lens.obj"]);
    }

    #[test]
    fn lens_arguments() {
        let l = parse_lens_arg("sphere:30@0,0,40").unwrap();
        assert_eq!(
            (l.shape, l.center, l.rotation),
            (Shape::Sphere { radius: 30.0 }, DVec3::new(0.0, 0.0, 40.0), DQuat::IDENTITY)
        );
        let l = parse_lens_arg(" box: 40, 20 ,10 @ -1.5,2e1,3 /0,0,90").unwrap();
        assert_eq!(l.shape, Shape::Box { half_size: DVec3::new(20.0, 10.0, 5.0) });
        assert_eq!(l.center, DVec3::new(-1.5, 20.0, 3.0));
        assert!((l.rotation * DVec3::X - DVec3::Y).length() < 1e-12);
        let l = parse_lens_arg("cylinder:5,12@1,2,3").unwrap();
        assert_eq!(l.shape, Shape::Cylinder { radius: 5.0, half_height: 6.0 });
        let l = parse_lens_arg("ellipsoid:1,2,3@0,0,0/10,20,30").unwrap();
        assert_eq!(l.shape, Shape::Ellipsoid { semi_axes: DVec3::new(1.0, 2.0, 3.0) });
        assert_eq!(l.rotation, rotation_xyz_deg([10.0, 20.0, 30.0]));
        let cases: &[(&str, &str)] = &[
            ("sphere", "lens: expected SHAPE:SIZES@X,Y,Z[/RX,RY,RZ], e.g. sphere:30@0,0,40, found \"sphere\" (no `:`"),
            ("sphere:30", "(no `@` before the centre)"),
            (
                "cone:3@0,0,0",
                "lens shape: expected one of \"sphere\", \"box\", \"cylinder\", \"ellipsoid\", found \"cone\"",
            ),
            ("sphere:-3@0,0,0", "lens sphere sizes: expected R, positive mm, found \"-3\""),
            ("sphere:3,4@0,0,0", "lens sphere sizes: expected R, positive mm, found \"3,4\""),
            ("box:1,2@0,0,0", "lens box sizes: expected SX,SY,SZ, positive mm"),
            ("cylinder:1@0,0,0", "lens cylinder sizes: expected R,H"),
            ("ellipsoid:1,x,2@0,0,0", "lens ellipsoid sizes: expected finite numbers separated by commas, found \"x\""),
            ("sphere:inf@0,0,0", "found \"inf\""),
            ("sphere:3@0,0", "lens centre: expected three numbers X,Y,Z, found \"0,0\""),
            ("sphere:3@0,0,nan", "lens centre: expected finite numbers"),
            ("sphere:3@0,0,0/90", "lens rotation: expected three numbers X,Y,Z, found \"90\""),
            ("sphere:3@0,0,0/", "lens rotation: expected finite numbers"),
        ];
        for (text, part) in cases {
            match parse_lens_arg(text) {
                Ok(l) => panic!("{text} accepted: {l:?}"),
                Err(e) => assert!(e.contains(part), "{text}: {e:?} lacks {part:?}"),
            }
        }
    }

    #[test]
    fn scenes_in_tools_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/scenes");
        let mut names = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let text = std::fs::read_to_string(&path).unwrap();
                if let Err(e) = parse_scene_spec(&text, &path.display().to_string()) {
                    panic!("{e}");
                }
                names.push(path.file_name().unwrap().to_string_lossy().into_owned());
            }
        }
        for want in ["phantom-lens.toml", "head-ct-lens.toml", "mni152-regions.toml"] {
            assert!(names.iter().any(|n| n == want), "{want} not in {names:?}");
        }
    }

    #[test]
    fn examples_in_the_documentation_parse() {
        let doc = include_str!("../../../README.md");
        let blocks: Vec<&str> = doc.split("```toml\n").skip(1).map(|b| b.split("```").next().unwrap_or("")).collect();
        assert!(blocks.len() >= 3);
        for b in blocks {
            if let Err(e) = parse_scene_spec(b, "doc.toml") {
                panic!("{e}\n{b}");
            }
        }
    }
}
