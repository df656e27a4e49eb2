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
//! and what was expected ([`FieldError`]).
//!
//! One module a table (`image`, `dataset`, `transfer`, `camera`, `quality`,
//! `region` with selections, `lens`, `kiosk`); `raw` is the file as serde
//! reads it and `check` the field checker every table (and the animation and
//! stroke files) writes its errors with. Plain data; no GPU code here.

mod camera;
mod check;
mod dataset;
mod demo;
mod image;
mod kiosk;
mod lens;
mod lens_arg;
mod quality;
mod raw;
mod region;
mod resolve;
#[cfg(test)]
mod tests;
mod transfer;

use std::path::Path;

pub(crate) use camera::camera_at;
pub use camera::{camera_for, CameraSpec, Placement, ProjectionSpec, ViewPreset};
pub use check::FieldError;
pub(crate) use check::{one_of, Checker};
pub use dataset::{DatasetEntry, DatasetSpec, CONTEXT_DATASET_NAME, PHANTOM_SIDE_MAX, PHANTOM_VOXELS_MAX};
pub use demo::{default_demo_scene, demo_transfer_function};
pub use image::IMAGE_SIZE_LIMITS;
pub use kiosk::KioskSpec;
pub(crate) use lens::{lens_shape, LensKeys};
pub use lens::{LensShapeSpec, OBJ_TOLERANCE_MM};
pub use lens_arg::parse_lens_arg;
pub use quality::{Proxy, HULL_VERTEX_LIMITS, STEP_LIMITS};
pub(crate) use raw::{lens_table, Field, RawCamera};
pub use region::{RegionSourceSpec, RegionSpec, MAX_REGION_TABLES};
pub use resolve::{Scene, SceneSpec};

use crate::scene::region::MAX_REGIONS;
use crate::volume::{LoadOptions, VolumeError};
use raw::RawScene;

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

    /// A value out of range, a missing key, a clash between keys.
    #[error(transparent)]
    Invalid(#[from] FieldError),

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

/// Reads, checks and resolves a scene file; relative dataset paths are
/// relative to the file's folder.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    load_scene_with(path, &LoadOptions::default())
}

/// [`load_scene`], loading the datasets under `opts` (the command line's
/// `--allow-outside-data`).
pub fn load_scene_with(path: &Path, opts: &LoadOptions) -> Result<Scene, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read { file: file.clone(), source })?;
    let base = path.parent().unwrap_or(Path::new(""));
    parse_scene_spec_in(&text, base, &file)?.resolve_with(base, opts)
}

/// Checks and resolves scene text; `base_dir` anchors relative dataset
/// paths, `name_for_errors` names the text in messages.
pub fn parse_scene(text: &str, base_dir: &Path, name_for_errors: &str) -> Result<Scene, SceneError> {
    parse_scene_spec_in(text, base_dir, name_for_errors)?.resolve(base_dir)
}

/// Checks scene text without loading its dataset; the transfer tables'
/// files (`slicer_vp`, `color_map`) are read from the folder of
/// `name_for_errors`, the scene file's path.
pub fn parse_scene_spec(text: &str, name_for_errors: &str) -> Result<SceneSpec, SceneError> {
    parse_scene_spec_in(text, Path::new(name_for_errors).parent().unwrap_or(Path::new("")), name_for_errors)
}

/// [`parse_scene_spec`] with the transfer tables' files read from `base_dir`.
pub fn parse_scene_spec_in(text: &str, base_dir: &Path, name_for_errors: &str) -> Result<SceneSpec, SceneError> {
    let raw: RawScene = toml::from_str(text)
        .map_err(|e| SceneError::Toml { file: name_for_errors.to_string(), source: Box::new(e) })?;
    let cx = Checker { file: name_for_errors, text, base: base_dir };

    let (width, height) = image::image(&cx, raw.image)?;
    let context = match raw.dataset {
        Some(d) => dataset::dataset(&cx, d, "dataset")?,
        None => {
            return Err(cx
                .error(None, "dataset", "a [dataset] table with `path` or `phantom`", "no [dataset] table")
                .into())
        }
    };
    let (dataset_name, dataset, registration) =
        (context.name.unwrap_or_else(|| CONTEXT_DATASET_NAME.to_string()), context.source, context.registration);
    let datasets = dataset::further_datasets(&cx, raw.datasets.unwrap_or_default(), &dataset_name)?;
    let (tf, preset_shading) = match raw.transfer {
        Some(t) => transfer::transfer(&cx, t, "transfer")?,
        None => {
            return Err(cx
                .error(
                    None,
                    "transfer",
                    "a [transfer] table with `preset` or `color` + `opacity`",
                    "no [transfer] table",
                )
                .into())
        }
    };
    let camera = camera::camera(&cx, raw.camera)?;
    let (quality, proxy) = quality::quality(&cx, raw.quality, preset_shading)?;
    let mut names = vec![dataset_name.as_str()];
    names.extend(datasets.iter().map(|d| d.name.as_str()));
    let raw_regions = raw.region.unwrap_or_default();
    let raw_selections = raw.selection.unwrap_or_default();
    if let Some(extra) = raw_selections.get(MAX_REGION_TABLES.saturating_sub(raw_regions.len())) {
        return Err(cx
            .at(
                extra,
                "selection",
                format!(
                "at most {MAX_REGION_TABLES} [[region]] and [[selection]] tables together ({MAX_REGIONS} regions with \
                 the context)"
            ),
                format!("{} regions and {} selections", raw_regions.len(), raw_selections.len()),
            )
            .into());
    }
    let regions = region::regions(&cx, raw_regions, &names, quality.shading)?;
    let selections = raw_selections
        .into_iter()
        .enumerate()
        .map(|(i, r)| region::selection(&cx, r, &format!("selection[{i}]"), &names, quality.shading))
        .collect::<Result<Vec<_>, _>>()?;
    let kiosk = kiosk::kiosk(&cx, raw.kiosk)?;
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
