//! What a result says about the scene it measured: every parameter that
//! determines the image ([`SceneInfo`], shared by the bench's and the
//! sweep's files), and the scene hash over it, FNV-1a 64, so that two runs
//! of the same scene from any folder can be told apart from two scenes.

use std::collections::BTreeMap;

use loupe_engine::scene::{Mode, Projection, Proxy, Scene};
use loupe_engine::volume::Voxels;
use serde::{Deserialize, Serialize};

pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a, 64 bits, continuing from `state` (start with [`FNV_OFFSET`]):
/// stable across platforms and versions, which is all a scene hash needs.
pub fn fnv1a64(bytes: &[u8], mut state: u64) -> u64 {
    for &b in bytes {
        state ^= b as u64;
        state = state.wrapping_mul(FNV_PRIME);
    }
    state
}

/// Hash of the voxel values, little-endian at their native type, in
/// storage order.
pub fn voxel_hash(v: &Voxels) -> u64 {
    let mut h = fnv1a64(v.type_name().as_bytes(), FNV_OFFSET);
    match v {
        Voxels::U8(x) => h = fnv1a64(x, h),
        Voxels::I16(x) => x.iter().for_each(|s| h = fnv1a64(&s.to_le_bytes(), h)),
        Voxels::U16(x) => x.iter().for_each(|s| h = fnv1a64(&s.to_le_bytes(), h)),
        Voxels::F32(x) => x.iter().for_each(|s| h = fnv1a64(&s.to_le_bytes(), h)),
    }
    h
}

pub fn hex(h: u64) -> String {
    format!("fnv1a64:{h:016x}")
}

/// The hash of a file's bytes as written (a `--scene` file's).
pub fn file_hash(bytes: &[u8]) -> String {
    hex(fnv1a64(bytes, FNV_OFFSET))
}

/// Every parameter of a scene that determines its image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneInfo {
    /// The scene file or "demo"; not hashed.
    pub source: String,
    pub width: u32,
    pub height: u32,
    pub volume: VolumeInfo,
    pub transfer: TransferInfo,
    pub camera: CameraInfo,
    pub quality: QualityInfo,
    pub proxy: ProxyInfo,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeInfo {
    /// Where the voxels came from; not hashed.
    pub source: String,
    pub dims: [u32; 3],
    pub spacing_mm: [f64; 3],
    /// Column-major 4×4 index-to-patient affine, mm.
    pub index_to_patient: [f64; 16],
    pub voxel_type: String,
    pub slope: f64,
    pub intercept: f64,
    pub voxel_hash: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferInfo {
    /// [x, r, g, b] control points.
    pub color: Vec<[f64; 4]>,
    /// [x, opacity] control points.
    pub opacity: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraInfo {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    pub up: [f64; 3],
    pub projection: Projection,
    pub near: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualityInfo {
    pub step_voxels: f64,
    pub ert_threshold: f64,
    pub jitter: bool,
    /// [ambient, diffuse, specular, shininess], or null when unshaded.
    pub shading: Option<[f64; 4]>,
    /// "composite" or "mip".
    pub mode: String,
    pub opacity_unit_mm: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProxyInfo {
    /// "hull" or "box".
    pub kind: String,
    /// The hull's vertex budget (null for the box).
    pub vertex_target: Option<u32>,
    /// The mesh actually drawn.
    pub vertices: usize,
    pub triangles: usize,
}

/// "hull" or "box", as results name a proxy.
pub fn proxy_kind(p: Proxy) -> &'static str {
    match p {
        Proxy::Hull { .. } => "hull",
        Proxy::Box => "box",
    }
}

/// The hull's vertex budget; none for the box.
pub fn vertex_target(p: Proxy) -> Option<u32> {
    match p {
        Proxy::Hull { vertices } => Some(vertices),
        Proxy::Box => None,
    }
}

impl SceneInfo {
    /// Describes `scene` drawn with a proxy of `vertices` / `triangles`.
    pub fn of(scene: &Scene, vertices: usize, triangles: usize) -> SceneInfo {
        let v = &scene.volume;
        let c = &scene.camera;
        let q = &scene.quality;
        SceneInfo {
            source: scene.source.clone(),
            width: scene.width,
            height: scene.height,
            volume: VolumeInfo {
                source: v.source.clone(),
                dims: v.dims,
                spacing_mm: v.spacing(),
                index_to_patient: v.index_to_patient.to_cols_array(),
                voxel_type: v.voxels.type_name().into(),
                slope: v.slope,
                intercept: v.intercept,
                voxel_hash: hex(voxel_hash(&v.voxels)),
            },
            transfer: TransferInfo {
                color: scene.tf.color.iter().map(|p| [p.x, p.rgb[0], p.rgb[1], p.rgb[2]]).collect(),
                opacity: scene.tf.opacity.iter().map(|p| [p.x, p.a]).collect(),
            },
            camera: CameraInfo {
                eye: c.eye.to_array(),
                target: c.target.to_array(),
                up: c.up.to_array(),
                projection: c.projection,
                near: c.near,
            },
            quality: QualityInfo {
                step_voxels: q.step_voxels,
                ert_threshold: q.ert_threshold,
                jitter: q.jitter,
                shading: q.shading.map(|s| [s.ambient, s.diffuse, s.specular, s.shininess]),
                mode: match q.mode {
                    Mode::Composite => "composite".into(),
                    Mode::Mip => "mip".into(),
                },
                opacity_unit_mm: q.opacity_unit_mm,
            },
            proxy: ProxyInfo {
                kind: proxy_kind(scene.proxy).into(),
                vertex_target: vertex_target(scene.proxy),
                vertices,
                triangles,
            },
        }
    }

    /// The scene hash: FNV-1a 64 over the canonical JSON of everything but
    /// the sources, so the same scene hashes the same from any folder (a
    /// git worktree, another checkout).
    pub fn hash(&self, params: &BTreeMap<String, serde_json::Value>) -> String {
        let mut s = self.clone();
        s.source.clear();
        s.volume.source.clear();
        let mut h = fnv1a64(&serde_json::to_vec(&s).unwrap_or_default(), FNV_OFFSET);
        h = fnv1a64(&serde_json::to_vec(params).unwrap_or_default(), h);
        hex(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_known_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b"", FNV_OFFSET), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a", FNV_OFFSET), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar", FNV_OFFSET), 0x85944171f73967e8);
        assert_eq!(fnv1a64(b"bar", fnv1a64(b"foo", FNV_OFFSET)), fnv1a64(b"foobar", FNV_OFFSET));
    }

    #[test]
    fn voxel_hash_depends_on_type_and_values() {
        let a = voxel_hash(&Voxels::U16(vec![1, 2, 3]));
        assert_ne!(a, voxel_hash(&Voxels::U16(vec![1, 2, 4])));
        assert_ne!(a, voxel_hash(&Voxels::I16(vec![1, 2, 3])));
        assert_eq!(a, voxel_hash(&Voxels::U16(vec![1, 2, 3])));
    }
}
