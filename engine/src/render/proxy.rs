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
    // The context's hulls by vertex budget: selections are built on them,
    // and the context's own proxy is often one of them, so each budget's
    // marching cubes runs once.
    let mut hulls: Vec<(u32, Mesh)> = Vec::new();
    let mut context_hull = |vertices: u32| match hulls.iter().find(|(v, _)| *v == vertices) {
        Some((_, m)) => m.clone(),
        None => {
            let m = hull_for(&scene.volume, &scene.tf, vertices, progress);
            hulls.push((vertices, m.clone()));
            m
        }
    };
    let mut out: Vec<RegionDesc> = Vec::new();
    for s in &scene.selections {
        let mesh = context_hull(s.vertices);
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
        mesh: match scene.proxy {
            Proxy::Box => box_mesh(&scene.volume),
            Proxy::Hull { vertices } => context_hull(vertices),
        },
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

#[cfg(test)]
mod tests {
    use std::cell::Cell;
    use std::path::Path;

    use super::*;
    use crate::scene::parse_scene;

    /// How many marching-cubes runs `region_descs` made: within one hull
    /// build the reported progress never goes back, so each fall starts a
    /// new run.
    fn hull_runs(selection_vertices: u32) -> u32 {
        let text = format!(
            "[dataset]\nphantom = {{ dims = [24, 24, 24] }}\n[transfer]\npreset = \"CT-Bone\"\n\
             [quality]\nhull_vertices = 2000\n\
             [[selection]]\nname = \"s\"\nmode = \"erase\"\nvertices = {selection_vertices}\n"
        );
        let scene = parse_scene(&text, Path::new("."), "test.toml").unwrap();
        let (runs, last) = (Cell::new(0), Cell::new(u64::MAX));
        let descs = region_descs(&scene, &|done, _| {
            if done < last.get() || runs.get() == 0 {
                runs.set(runs.get() + 1);
            }
            last.set(done);
        });
        assert_eq!(descs.len(), 2);
        assert!(!descs[1].mesh.positions.is_empty());
        runs.get()
    }

    #[test]
    fn a_selection_on_the_contexts_hull_shares_its_marching_cubes_run() {
        assert_eq!(hull_runs(2000), 1);
        assert_eq!(hull_runs(1000), 2);
    }
}
