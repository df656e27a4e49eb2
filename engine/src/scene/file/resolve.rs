//! The checked scene file ([`SceneSpec`]) and the scene it resolves to
//! ([`Scene`]): resolving loads the datasets and lens meshes and places the
//! camera and the lenses, whose defaults depend on the volume.

use std::path::Path;

use glam::DMat4;

use super::camera::{camera_for, CameraSpec};
use super::check::{fmt_vec, FieldError};
use super::dataset::{DatasetEntry, DatasetSpec};
use super::kiosk::KioskSpec;
use super::quality::Proxy;
use super::region::{RegionSourceSpec, RegionSpec};
use super::SceneError;
use crate::scene::camera::Camera;
use crate::scene::quality::Quality;
use crate::scene::region::{IntervalSource, Lens, Region, Selection};
use crate::scene::transfer::TransferFunction;
use crate::volume::{self, DicomOptions, LoadOptions, Volume};

/// A checked scene file whose datasets are not loaded yet.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    pub width: u32,
    pub height: u32,
    /// The context's dataset (dataset 0).
    pub dataset: DatasetSpec,
    /// Its name (`[dataset] name`, default [`CONTEXT_DATASET_NAME`](super::CONTEXT_DATASET_NAME)).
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

impl SceneSpec {
    /// Loads the datasets (folding each registration into its
    /// `index_to_patient`) and the lens meshes, and places the camera and
    /// the lenses.
    pub fn resolve(self, base_dir: &Path) -> Result<Scene, SceneError> {
        self.resolve_with(base_dir, &LoadOptions::default())
    }

    /// [`Self::resolve`], loading the datasets under `opts`.
    pub fn resolve_with(self, base_dir: &Path, opts: &LoadOptions) -> Result<Scene, SceneError> {
        let load = |spec: &DatasetSpec, registration: Option<DMat4>, key: &str| {
            let mut volume =
                match spec {
                    DatasetSpec::Path(p) => volume::load_with(&base_dir.join(p), opts).map_err(|e| {
                        SceneError::Volume { file: self.source.clone(), key: key.into(), source: Box::new(e) }
                    })?,
                    DatasetSpec::Dicom { path, options } => {
                        volume::load_dicom_with(&base_dir.join(path), &DicomOptions { load: *opts, ..options.clone() })
                            .map_err(|e| SceneError::Volume {
                                file: self.source.clone(),
                                key: key.into(),
                                source: Box::new(e),
                            })?
                    }
                    DatasetSpec::Phantom { dims, spacing, supersampling: 0 } => volume::shepp_logan(*dims, *spacing),
                    DatasetSpec::Phantom { dims, spacing, supersampling } => {
                        volume::shepp_logan_smooth(*dims, *spacing, volume::Contrast::Modified, *supersampling)
                    }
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
        let invalid = |key: &str, expected: &str, found: String| {
            SceneError::from(FieldError {
                file: self.source.clone(),
                line: None,
                key: key.into(),
                expected: expected.into(),
                found,
            })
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
                    let shape = shape.load(base_dir).map_err(|e| SceneError::LensMesh {
                        file: self.source.clone(),
                        key: format!("region[{i}].lens.path"),
                        source: Box::new(e),
                    })?;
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
