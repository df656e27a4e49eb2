//! The interval geometry a scene asks for (what `Renderer::for_scene`
//! builds): lens meshes at their poses, hulls of region datasets, and the
//! context's proxy hull (or bounding box) last.

use crate::mesh::lens::lens_mesh;
use crate::mesh::{box_mesh, hull_for_vertex_target, Mesh};
use crate::scene::{IntervalSource, Proxy, Scene, TransferFunction};
use crate::volume::Volume;

use super::regions::{Deformable, RegionDesc};

/// Segments around a lens mesh: an inscribed sphere of radius r is then
/// within r·(1 - cos(π/96)) ≈ 5e-4 r of the true surface, far below a voxel.
pub const LENS_TESSELLATION: u32 = 96;

/// The hull of the voxels `tf` shows (index space), the box if it shows
/// every value, nothing if it shows none.
pub fn hull_for(volume: &Volume, tf: &TransferFunction, vertices: u32, progress: &dyn Fn(u64, u64)) -> Mesh {
    match tf.transparent_below() {
        Some(iso) if iso.is_finite() => hull_for_vertex_target(volume, iso, vertices as usize, progress).0,
        Some(_) => box_mesh(volume),
        None => Mesh { positions: Vec::new(), indices: Vec::new() },
    }
}

/// The scene's context proxy mesh in the volume's index space.
pub fn proxy_mesh(scene: &Scene, progress: &dyn Fn(u64, u64)) -> Mesh {
    match scene.proxy {
        Proxy::Box => box_mesh(&scene.volume),
        Proxy::Hull { vertices } => hull_for(&scene.volume, &scene.tf, vertices, progress),
    }
}

/// The scene's regions in priority order: its selections (each a pair of
/// context hulls, the deformable copy starting as the kept one), its
/// regions, the context last.
pub fn region_descs(scene: &Scene, progress: &dyn Fn(u64, u64)) -> Vec<RegionDesc> {
    let datasets = scene_datasets(scene);
    let mut hulls: Vec<(u32, Mesh)> = Vec::new();
    let mut out: Vec<RegionDesc> = Vec::new();
    for s in &scene.selections {
        let mesh = match hulls.iter().find(|(v, _)| *v == s.vertices) {
            Some((_, m)) => m.clone(),
            None => {
                let m = hull_for(&scene.volume, &scene.tf, s.vertices, progress);
                hulls.push((s.vertices, m.clone()));
                m
            }
        };
        out.push(RegionDesc {
            name: s.name.clone(),
            deformed: Deformable::of(&mesh, s.mode),
            mesh,
            mesh_to_patient: scene.volume.index_to_patient,
            dataset: s.dataset,
            tf: s.tf.clone(),
            shading: s.shading,
            lens: None,
        });
    }
    out.extend(scene.regions.iter().map(|r| {
        let (mesh, mesh_to_patient, lens) = match &r.source {
            IntervalSource::Lens(lens) => {
                (lens_mesh(&lens.shape, LENS_TESSELLATION), lens.to_patient(), Some(lens.clone()))
            }
            IntervalSource::Hull { vertices } => {
                let v = datasets[r.dataset.min(datasets.len() - 1)];
                (hull_for(v, &r.tf, *vertices, progress), v.index_to_patient, None)
            }
        };
        RegionDesc {
            name: r.name.clone(),
            mesh,
            mesh_to_patient,
            dataset: r.dataset,
            tf: r.tf.clone(),
            shading: r.shading,
            lens,
            deformed: None,
        }
    }));
    out.push(RegionDesc {
        name: "context".into(),
        mesh: proxy_mesh(scene, progress),
        mesh_to_patient: scene.volume.index_to_patient,
        dataset: 0,
        tf: scene.tf.clone(),
        shading: scene.quality.shading,
        lens: None,
        deformed: None,
    });
    out
}

/// Dataset 0 (the context's volume), then the scene's further datasets.
pub fn scene_datasets(scene: &Scene) -> Vec<&Volume> {
    std::iter::once(&scene.volume).chain(scene.datasets.iter()).collect()
}
