//! The sweep's result file, schema `loupe-sweep/2` (sweep.json): typed
//! with serde like the bench's (`super::super::json`), whose device, host
//! and scene descriptions and ratio statistics it shares. `/2` added the
//! base setting, timed in every round with the others, and each setting's
//! per-round ratio to it (`/1` timed the settings one after another).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::brush_knob::BrushInfo;
use crate::bench::image_metrics::ErrorInfo;
use crate::bench::json::{DeviceInfo, HostInfo, SceneInfo};
use crate::bench::json::{CPU_FRAME, GPU_FRAME};
use crate::bench::stats::{RatioStats, Summary};

/// The string stored under `schema`.
pub const SCHEMA: &str = "loupe-sweep/2";
/// The string stored under `order`: every setting and the base in every
/// round, as listed (base first) in even rounds, reversed in odd ones.
pub const ORDER: &str = "alternating";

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
    /// Per metric it shares with the base: this setting's time / the
    /// base's, round by round, their median and 95 % bootstrap interval
    /// (`{}` for the base itself).
    pub ratio: BTreeMap<String, RatioStats>,
    pub error: ErrorInfo,
    /// On the Pareto front of its kind: rendering settings by frame time
    /// and RMSE, brush settings by brush time and position error.
    pub pareto: bool,
    /// Brush settings: what the strokes measured; `error` is then the image
    /// against the image of the exactly erased selection.
    #[serde(default)]
    pub brush: Option<BrushInfo>,
}

impl SettingResult {
    /// The ratio of the whole frame: GPU time where the device has
    /// timestamps, else CPU time.
    pub fn frame_ratio(&self) -> Option<&RatioStats> {
        self.ratio.get(GPU_FRAME).or_else(|| self.ratio.get(CPU_FRAME))
    }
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
    /// Timed rounds: every setting and the base have this many frames.
    pub rounds: usize,
    /// How they take turns within a round ([`ORDER`]).
    pub order: String,
    /// "one-at-a-time" or "grid".
    pub mode: String,
    /// The dataset's own setting (knob "base"), timed in every round like
    /// the others; the settings' ratios are to it.
    pub base: SettingResult,
    pub settings: Vec<SettingResult>,
}
