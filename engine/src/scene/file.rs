//! The TOML scene file: what a `loupe` run renders (image size, dataset,
//! transfer function, camera, quality), parsed strictly and resolved into
//! the engine's types. README.md (Scene files) documents every key.
//!
//! Two steps: [`parse_scene_spec`] checks the text alone (every table denies
//! unknown keys; every value is range-checked) and gives a [`SceneSpec`];
//! [`SceneSpec::resolve`] loads the dataset and places the camera, whose
//! defaults depend on the volume. Errors name the file, the line where it is
//! known, the key path and what was expected.

use std::fmt::Display;
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use super::camera::{Camera, Projection};
use super::presets::{preset_info, PRESET_NAMES};
use super::quality::{Mode, Quality, Shading};
use super::transfer::{ColorPoint, OpacityPoint, TransferFunction};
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

    #[error("{file}: dataset.path: {source}")]
    Volume {
        file: String,
        #[source]
        source: Box<VolumeError>,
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

/// A checked scene file whose dataset is not loaded yet.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    pub width: u32,
    pub height: u32,
    pub dataset: DatasetSpec,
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
    /// Loads the dataset and places the camera.
    pub fn resolve(self, base_dir: &Path) -> Result<Scene, SceneError> {
        let volume = match &self.dataset {
            DatasetSpec::Path(p) => volume::load(&base_dir.join(p))
                .map_err(|e| SceneError::Volume { file: self.source.clone(), source: Box::new(e) })?,
            DatasetSpec::Phantom { dims, spacing } => volume::shepp_logan(*dims, *spacing),
        };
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
        Ok(Scene {
            volume,
            tf: self.tf,
            camera,
            camera_spec: self.camera,
            quality: self.quality,
            width: self.width,
            height: self.height,
            proxy: self.proxy,
            source: self.source,
        })
    }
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
    transfer: Option<Spanned<RawTransfer>>,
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
    path: Field<String>,
    phantom: Field<RawPhantom>,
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
struct RawCamera {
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
struct Ctx<'a> {
    file: &'a str,
    text: &'a str,
}

impl Ctx<'_> {
    fn line(&self, span: Range<usize>) -> usize {
        let end = span.start.min(self.text.len());
        self.text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
    }

    fn error(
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

    fn at<T>(&self, v: &Spanned<T>, key: &str, expected: impl Into<String>, found: impl Display) -> SceneError {
        self.error(Some(v.span()), key, expected, found)
    }

    /// A finite number satisfying `ok`.
    fn number(&self, v: &Spanned<f64>, key: &str, expected: &str, ok: impl Fn(f64) -> bool) -> Result<f64, SceneError> {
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
    let dataset = match raw.dataset {
        Some(d) => dataset(&cx, d)?,
        None => {
            return Err(cx.error(None, "dataset", "a [dataset] table with `path` or `phantom`", "no [dataset] table"))
        }
    };
    let (tf, preset_shading) = match raw.transfer {
        Some(t) => transfer(&cx, t)?,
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
    Ok(SceneSpec { width, height, dataset, tf, camera, quality, proxy, source: name_for_errors.to_string() })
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

fn dataset(cx: &Ctx, raw: Spanned<RawDataset>) -> Result<DatasetSpec, SceneError> {
    let span = raw.span();
    match raw.into_inner() {
        RawDataset { path: Some(_), phantom: Some(p) } => {
            Err(cx.at(&p, "dataset", "exactly one of `path` or `phantom`", "both"))
        }
        RawDataset { path: None, phantom: None } => {
            Err(cx.error(Some(span), "dataset", "exactly one of `path` or `phantom`", "neither"))
        }
        RawDataset { path: Some(p), phantom: None } => {
            if p.get_ref().is_empty() {
                Err(cx.at(&p, "dataset.path", "a volume file name", "\"\""))
            } else {
                Ok(DatasetSpec::Path(PathBuf::from(p.into_inner())))
            }
        }
        RawDataset { path: None, phantom: Some(p) } => {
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
                            "dataset.phantom.dims",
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
                        "dataset.phantom.dims",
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
                        return Err(cx.at(v, "dataset.phantom.spacing", "three positive numbers (mm)", fmt_list(other)))
                    }
                },
            };
            Ok(DatasetSpec::Phantom { dims, spacing })
        }
    }
}

/// The transfer function, and the preset's shading coefficients if a preset
/// was named.
fn transfer(cx: &Ctx, raw: Spanned<RawTransfer>) -> Result<(TransferFunction, Option<Shading>), SceneError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let shift = match &raw.shift {
        None => 0.0,
        Some(v) => cx.number(v, "transfer.shift", "a finite number", |_| true)?,
    };
    let (mut tf, shading) = match (raw.preset, raw.color, raw.opacity) {
        (Some(p), None, None) => match preset_info(p.get_ref()) {
            Some(info) => (info.transfer_function(), Some(info.shading)),
            None => return Err(cx.at(&p, "transfer.preset", one_of(&PRESET_NAMES), format!("{:?}", p.get_ref()))),
        },
        (None, Some(color), Some(opacity)) => (points(cx, &color, &opacity)?, None),
        (None, None, None) => {
            return Err(cx.error(Some(span), "transfer", "`preset` or `color` + `opacity`", "neither"));
        }
        (Some(p), _, _) => {
            return Err(cx.at(&p, "transfer", "either `preset` or `color` + `opacity`", "both"));
        }
        (None, Some(_), None) => {
            return Err(cx.error(Some(span), "transfer.opacity", "[[x, a], ...] to go with `color`", "nothing"));
        }
        (None, None, Some(_)) => {
            return Err(cx.error(Some(span), "transfer.color", "[[x, r, g, b], ...] to go with `opacity`", "nothing"));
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
) -> Result<TransferFunction, SceneError> {
    let in01 = |c: &f64| (0.0..=1.0).contains(c);
    let mut cs = Vec::new();
    for (i, p) in color.get_ref().iter().enumerate() {
        match p.get_ref().as_slice() {
            &[x, r, g, b] if x.is_finite() && [r, g, b].iter().all(in01) => cs.push(ColorPoint { x, rgb: [r, g, b] }),
            other => {
                return Err(cx.at(
                    p,
                    &format!("transfer.color[{i}]"),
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
                    &format!("transfer.opacity[{i}]"),
                    "[x, a] with x finite and a in [0, 1]",
                    fmt_list(other),
                ))
            }
        }
    }
    if cs.is_empty() {
        return Err(cx.at(color, "transfer.color", "at least one [x, r, g, b] point", "[]"));
    }
    if os.is_empty() {
        return Err(cx.at(opacity, "transfer.opacity", "at least one [x, a] point", "[]"));
    }
    TransferFunction::new(cs, os).map_err(|message| cx.at(color, "transfer", "a valid transfer function", message))
}

fn camera(cx: &Ctx, raw: Option<RawCamera>) -> Result<CameraSpec, SceneError> {
    let Some(raw) = raw else { return Ok(CameraSpec::default()) };
    let target = raw.target.as_ref().map(|v| cx.point(v, "camera.target")).transpose()?;
    let up = match &raw.up {
        None => None,
        Some(v) => {
            let u = cx.point(v, "camera.up")?;
            if u.length() == 0.0 {
                return Err(cx.at(v, "camera.up", "a non-zero direction", fmt_vec(u)));
            }
            Some(u)
        }
    };
    let placement = match (&raw.view, &raw.eye) {
        (Some(_), Some(eye)) => return Err(cx.at(eye, "camera", "either `view` or `eye`", "both")),
        (_, Some(eye)) => {
            if let Some(d) = &raw.distance {
                return Err(cx.at(d, "camera.distance", "no distance with `eye` (the eye fixes it)", d.get_ref()));
            }
            Placement::Eye(cx.point(eye, "camera.eye")?)
        }
        (view, None) => {
            let view = match view {
                None => View::Anterior,
                Some(v) => {
                    let names = View::ALL.map(View::name);
                    View::from_name(cx.choice(v, "camera.view", &names)?).unwrap_or(View::Anterior)
                }
            };
            let distance = raw.distance.as_ref().map(|d| cx.positive(d, "camera.distance")).transpose()?;
            Placement::View { view, distance }
        }
    };
    let orthographic = match &raw.projection {
        None => false,
        Some(p) => cx.choice(p, "camera.projection", &["perspective", "orthographic"])? == "orthographic",
    };
    let projection = if orthographic {
        if let Some(f) = &raw.fov_y_deg {
            return Err(cx.at(
                f,
                "camera.fov_y_deg",
                "no field of view with projection = \"orthographic\"",
                f.get_ref(),
            ));
        }
        let height_mm = raw.height_mm.as_ref().map(|h| cx.positive(h, "camera.height_mm")).transpose()?;
        ProjectionSpec::Orthographic { height_mm }
    } else {
        if let Some(h) = &raw.height_mm {
            return Err(cx.at(h, "camera.height_mm", "no height_mm with a perspective projection", h.get_ref()));
        }
        let fov_y_deg = match &raw.fov_y_deg {
            None => DEFAULT_FOV_Y_DEG,
            Some(f) => cx.number(f, "camera.fov_y_deg", "degrees in (0, 179]", |x| x > 0.0 && x <= 179.0)?,
        };
        ProjectionSpec::Perspective { fov_y_deg }
    };
    let near = match &raw.near {
        None => DEFAULT_NEAR,
        Some(n) => cx.number(n, "camera.near", "a number >= 0 (mm)", |x| x >= 0.0)?,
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
    let base = preset_shading.unwrap_or_default();
    let shading = match raw.shading {
        None => None,
        Some(s) => match s.into_inner() {
            RawShading::Flag(false) => None,
            RawShading::Flag(true) => Some(base),
            RawShading::Params(p) => {
                let coeff = |v: &Field<f64>, key: &str, base: f64| {
                    v.as_ref()
                        .map_or(Ok(base), |v| cx.number(v, key, "a number in [0, 1]", |x| (0.0..=1.0).contains(&x)))
                };
                Some(Shading {
                    ambient: coeff(&p.ambient, "quality.shading.ambient", base.ambient)?,
                    diffuse: coeff(&p.diffuse, "quality.shading.diffuse", base.diffuse)?,
                    specular: coeff(&p.specular, "quality.shading.specular", base.specular)?,
                    shininess: match &p.shininess {
                        None => base.shininess,
                        Some(v) => cx.number(v, "quality.shading.shininess", "a number >= 0", |x| x >= 0.0)?,
                    },
                })
            }
        },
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
        (Some(v), false) => {
            let (lo, hi) = HULL_VERTEX_LIMITS;
            let n = *v.get_ref();
            if !(lo as i64..=hi as i64).contains(&n) {
                return Err(cx.at(v, "quality.hull_vertices", format!("an integer in {lo}..={hi}"), n));
            }
            Proxy::Hull { vertices: n as u32 }
        }
    };
    let quality = Quality { step_voxels, ert_threshold, jitter, shading, mode, opacity_unit_mm };
    Ok((quality, proxy))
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
