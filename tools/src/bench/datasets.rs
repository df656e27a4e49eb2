//! The datasets `loupe bench` and `loupe sweep` run on (the phantom at the
//! dissertation's CT size, the real head CT), each a scene file shipped in
//! tools/scenes, and the command-line overrides applied to its scene or to
//! a user's `--scene` file ([`load_scene_file`], which also records the
//! file's path and hash).

use std::path::{Path, PathBuf};

use loupe_engine::scene::{load_scene, parse_scene_spec, DatasetSpec, Proxy, Scene, SceneError};

use super::json::SceneFile;
use super::scenarios::ScenarioError;
use super::scene_info::file_hash;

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
    /// Empty-space skipping on or off (the scene's `quality.skip`).
    pub skip: Option<bool>,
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
        DatasetSpec::Phantom { dims, spacing, .. } => {
            if let Some(n) = o.phantom_dims {
                *spacing =
                    std::array::from_fn(|a| DISSERTATION_SPACING[a] * DISSERTATION_DIMS[a] as f64 / n[a].max(1) as f64);
                *dims = n;
            }
        }
        DatasetSpec::Path(p) | DatasetSpec::Dicom { path: p, .. } => {
            let full = scenes_dir().join(&*p);
            if !full.exists() {
                return Err(ScenarioError::Missing { dataset: d.name.into(), path: full.display().to_string() });
            }
        }
    }
    let scene = spec.resolve(&scenes_dir()).map_err(wrap)?;
    Ok(apply_options(scene, o))
}

/// A `--scene` file loaded with the overrides applied (but
/// `phantom_dims`, which is the built-in phantom's), and its record: the
/// path relative to the working folder, the hash of its bytes.
pub fn load_scene_file(path: &Path, o: &DatasetOptions) -> Result<(Scene, SceneFile), SceneError> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::Read { file: path.display().to_string(), source })?;
    let scene = load_scene(path)?;
    let relative = std::env::current_dir()
        .ok()
        .and_then(|cwd| std::path::absolute(path).ok()?.strip_prefix(cwd).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf());
    let file = SceneFile { path: relative.display().to_string(), hash: file_hash(&bytes) };
    Ok((apply_options(scene, o), file))
}

fn apply_options(mut scene: Scene, o: &DatasetOptions) -> Scene {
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
    if let Some(k) = o.skip {
        scene.quality.skip = k;
    }
    scene
}

#[cfg(test)]
mod tests {
    use super::*;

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
