//! The interval geometry a scene asks for (what `Renderer::for_scene`
//! builds): lens meshes at their poses, hulls of region datasets, and the
//! context's proxy hull (or bounding box) last, with its coarse proxy.

use crate::mesh::lens::lens_mesh;
use crate::mesh::{box_mesh, enclosing_hull_for_vertex_target, hull_for_vertex_target, Mesh};
use crate::scene::{IntervalSource, Proxy, Scene, TransferFunction};
use crate::volume::Volume;

use super::regions::{Deformable, RegionDesc};

/// Segments around a lens mesh: an inscribed sphere of radius r is then
/// within r·(1 - cos(π/96)) ≈ 5e-4 r of the true surface, far below a voxel.
pub const LENS_TESSELLATION: u32 = 96;

/// The coarse proxy's vertex budget: a context hull of more vertices gets
/// one (`RegionDesc::coarse`). The kiosk's turning frames are drawn at an
/// eighth of the resolution, where a hull of 30 000 vertices cost the
/// pre-pass about 12 ms on lavapipe and one of 2 000 about 3.
pub const COARSE_HULL_VERTICES: u32 = 2000;

/// The hull of the voxels `tf` shows (index space), the box if it shows
/// every value, nothing if it shows none.
pub fn hull_for(volume: &Volume, tf: &TransferFunction, vertices: u32, progress: &dyn Fn(u64, u64)) -> Mesh {
    hull_and_cell(volume, tf, vertices, progress).0
}

/// A marching-cubes hull's iso value and cell size (`None`: the box or nothing).
type HullCell = Option<(f64, u32)>;

/// `hull_for`, with the iso value and cell size of a marching-cubes hull.
fn hull_and_cell(
    volume: &Volume,
    tf: &TransferFunction,
    vertices: u32,
    progress: &dyn Fn(u64, u64),
) -> (Mesh, HullCell) {
    match tf.transparent_below() {
        Some(iso) if iso.is_finite() => {
            let (mesh, cell) = hull_for_vertex_target(volume, iso, vertices as usize, progress);
            (mesh, Some((iso, cell)))
        }
        Some(_) => (box_mesh(volume), None),
        None => (Mesh { positions: Vec::new(), indices: Vec::new() }, None),
    }
}

/// The coarse proxy of a hull built at `iso` with cells of `cell`, when it
/// has more than [`COARSE_HULL_VERTICES`] vertices.
fn coarse_proxy(volume: &Volume, hull: &Mesh, fine: HullCell, progress: &dyn Fn(u64, u64)) -> Option<Mesh> {
    let (iso, cell) = fine?;
    if hull.vertex_count() <= COARSE_HULL_VERTICES as usize {
        return None;
    }
    let (coarse, _) = enclosing_hull_for_vertex_target(volume, iso, cell, COARSE_HULL_VERTICES as usize, progress);
    Some(coarse).filter(|c| !c.is_empty() && c.vertex_count() < hull.vertex_count())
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
    let mut hulls: Vec<(u32, Mesh, HullCell)> = Vec::new();
    let mut context_hull = |vertices: u32| match hulls.iter().find(|(v, _, _)| *v == vertices) {
        Some((_, m, fine)) => (m.clone(), *fine),
        None => {
            let (m, fine) = hull_and_cell(&scene.volume, &scene.tf, vertices, progress);
            hulls.push((vertices, m.clone(), fine));
            (m, fine)
        }
    };
    let mut out: Vec<RegionDesc> = Vec::new();
    for s in &scene.selections {
        let (mesh, _) = context_hull(s.vertices);
        out.push(RegionDesc {
            name: s.name.clone(),
            deformed: Deformable::of(&mesh, s.mode),
            mesh,
            coarse: None,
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
            coarse: None,
            mesh_to_patient,
            dataset: r.dataset,
            tf: r.tf.clone(),
            shading: r.shading,
            lens,
            deformed: None,
        }
    }));
    let (mesh, coarse) = match scene.proxy {
        Proxy::Box => (box_mesh(&scene.volume), None),
        // A selection on the context's own hull reads its kept surface
        // from the context's layer, which must then hold that hull.
        Proxy::Hull { vertices } if scene.selections.iter().any(|s| s.vertices == vertices) => {
            (context_hull(vertices).0, None)
        }
        Proxy::Hull { vertices } => {
            let (mesh, fine) = context_hull(vertices);
            let coarse = coarse_proxy(&scene.volume, &mesh, fine, progress);
            (mesh, coarse)
        }
    };
    out.push(RegionDesc {
        name: "context".into(),
        mesh,
        coarse,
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
        // The context's coarse proxy is a search of its own.
        runs.get() - descs[1].coarse.is_some() as u32
    }

    fn context_of(text: &str) -> RegionDesc {
        let scene = parse_scene(text, Path::new("."), "test.toml").unwrap();
        region_descs(&scene, &|_, _| {}).pop().unwrap()
    }

    #[test]
    fn only_a_large_context_hull_gets_a_coarse_proxy() {
        let scene = |quality: &str| {
            format!(
                "[dataset]\nphantom = {{ dims = [64, 64, 64] }}\n[transfer]\npreset = \"CT-Bone\"\n\
                 [quality]\n{quality}\n"
            )
        };
        let big = context_of(&scene("hull_vertices = 12000"));
        let coarse = big.coarse.expect("a coarse proxy");
        coarse.check_closed().unwrap();
        let n = coarse.vertex_count() as f64;
        assert!(n < 0.5 * big.mesh.vertex_count() as f64 && n < 2.0 * COARSE_HULL_VERTICES as f64, "{n}");
        // Small already, the bounding box, or a selection on the same hull: one mesh.
        let small = context_of(&scene(&format!("hull_vertices = {}", COARSE_HULL_VERTICES / 2)));
        assert!(small.mesh.vertex_count() <= COARSE_HULL_VERTICES as usize && small.coarse.is_none());
        assert!(context_of(&scene("proxy = \"box\"")).coarse.is_none());
        let shared = "hull_vertices = 12000\n[[selection]]\nname = \"s\"\nmode = \"erase\"\nvertices = 12000";
        assert!(context_of(&scene(shared)).coarse.is_none());
    }

    #[test]
    fn a_selection_on_the_contexts_hull_shares_its_marching_cubes_run() {
        assert_eq!(hull_runs(2000), 1);
        assert_eq!(hull_runs(1000), 2);
    }
}
