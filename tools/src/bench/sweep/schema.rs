//! The sweep's result file, schema `loupe-sweep/1` (sweep.json): typed
//! with serde like the bench's (`super::super::json`), whose device, host
//! and scene descriptions it shares.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::brush_knob::BrushInfo;
use crate::bench::image_metrics::ErrorInfo;
use crate::bench::json::{DeviceInfo, HostInfo, SceneInfo};
use crate::bench::stats::Summary;

/// The string stored under `schema`.
pub const SCHEMA: &str = "loupe-sweep/1";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingResult {
    pub knob: String,
    pub value: String,
    pub step_voxels: f64,
    /// "hull" or "box".
    pub proxy: String,
    pub vertex_target: Option<u32>,
    pub proxy_vertices: usize,
    pub ert_threshold: f64,
    pub jitter: bool,
    pub width: u32,
    pub height: u32,
    /// Per metric (each pass, gpu_frame, cpu_frame), ms over the timed frames.
    pub times: BTreeMap<String, Summary>,
    pub error: ErrorInfo,
    /// On the Pareto front of its kind: rendering settings by frame time
    /// and RMSE, brush settings by brush time and position error.
    pub pareto: bool,
    /// Brush settings: what the strokes measured; `error` is then the image
    /// against the image of the exactly erased selection.
    #[serde(default)]
    pub brush: Option<BrushInfo>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceInfo {
    pub step_voxels: f64,
    pub ert_threshold: f64,
    pub grid_offset: f64,
    pub truncated_rays: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    pub schema: String,
    pub created_unix_s: u64,
    pub loupe_version: String,
    pub git_commit: String,
    pub device: DeviceInfo,
    pub host: HostInfo,
    pub dataset: String,
    /// The base setting's scene.
    pub scene: SceneInfo,
    pub reference: ReferenceInfo,
    pub frames: u32,
    pub warmup: u32,
    /// "one-at-a-time" or "grid".
    pub mode: String,
    pub settings: Vec<SettingResult>,
}
