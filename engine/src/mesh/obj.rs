//! Wavefront OBJ output (positions and triangles only, written atomically)
//! and input through `tobj` (triangulated, one index per vertex, all
//! objects merged into one mesh).

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use glam::DMat4;

use super::{Mesh, MeshError};

/// Writes `mesh`, mapped by `to_patient` (e.g. the volume's index-to-patient
/// affine), as `v` and `f` lines with 1-based indices. The file appears
/// complete or not at all: it is written beside `path` under a temporary
/// name, then renamed.
pub fn write_obj(path: &Path, mesh: &Mesh, to_patient: DMat4) -> Result<(), MeshError> {
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(MeshError::IndicesNotTriangles { len: mesh.indices.len() });
    }
    if let Some((triangle, &index)) = mesh.indices.iter().enumerate().find(|(_, &i)| i as usize >= mesh.positions.len())
    {
        return Err(MeshError::IndexOutOfRange { triangle: triangle / 3, index, vertex_count: mesh.positions.len() });
    }
    let out = mesh.transformed(to_patient);
    if let Some(vertex) = out.positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(MeshError::ObjNonFinite { path: path.to_path_buf(), vertex });
    }

    crate::files::write_atomic_with(path, |w| {
        writeln!(w, "# loupe mesh: {} vertices, {} triangles", out.vertex_count(), out.triangle_count())?;
        for [x, y, z] in &out.positions {
            writeln!(w, "v {x} {y} {z}")?;
        }
        for t in out.indices.chunks_exact(3) {
            writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
        }
        Ok(())
    })
    .map_err(|source| MeshError::Io { path: path.to_path_buf(), source })
}

/// Reads an OBJ file into one mesh: polygons are triangulated, every object
/// and group is merged, materials, normals and texture coordinates are
/// ignored. Coordinates must be finite.
pub fn load_obj(path: &Path) -> Result<Mesh, MeshError> {
    let file = File::open(path).map_err(|source| MeshError::Io { path: path.to_path_buf(), source })?;
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) = tobj::load_obj_buf(&mut BufReader::new(file), &options, |_| Ok(Default::default()))
        .map_err(|source| MeshError::ObjParse { path: path.to_path_buf(), source })?;

    let mut mesh = Mesh::default();
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len();
        let count = m.positions.len() / 3;
        for (n, p) in m.positions.chunks_exact(3).enumerate() {
            if p.iter().any(|c| !c.is_finite()) {
                return Err(MeshError::ObjNonFinite { path: path.to_path_buf(), vertex: base + n });
            }
            mesh.positions.push([p[0], p[1], p[2]]);
        }
        if mesh.positions.len() > u32::MAX as usize {
            return Err(MeshError::ObjTooLarge { path: path.to_path_buf(), count: mesh.positions.len() });
        }
        for &i in &m.indices {
            if i as usize >= count {
                return Err(MeshError::ObjIndex { path: path.to_path_buf(), index: i as u64, vertex_count: count });
            }
            mesh.indices.push((base + i as usize) as u32);
        }
    }
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(MeshError::IndicesNotTriangles { len: mesh.indices.len() });
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{marching_cubes, ScalarGrid};
    use glam::{DQuat, DVec3};
    use std::path::PathBuf;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("loupe-mesh-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn sphere() -> Mesh {
        let c = DVec3::new(9.5, 8.0, 7.0);
        let grid = ScalarGrid::from_fn([20, 17, 15], [0.0; 3], [1.0; 3], |p| (6.0 - (p - c).length()) as f32);
        marching_cubes(&grid, 0.0)
    }

    #[test]
    fn round_trip_through_patient_space() {
        let mesh = sphere();
        // Anisotropic, rotated, mirrored (LPS-like) and off the origin.
        let to_patient = DMat4::from_translation(DVec3::new(-120.0, 35.5, 410.0))
            * DMat4::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7))
            * DMat4::from_scale(DVec3::new(-0.8, 0.8, 1.5));
        let path = scratch("sphere.obj");
        write_obj(&path, &mesh, to_patient).unwrap();
        let back = load_obj(&path).unwrap().transformed(to_patient.inverse());
        std::fs::remove_file(&path).unwrap();
        assert_eq!(back.triangle_count(), mesh.triangle_count());
        back.check_closed().unwrap();
        assert!(back.is_outward());
        let corners = |m: &Mesh| -> Vec<DVec3> {
            m.indices.iter().map(|&i| DVec3::from_array(m.positions[i as usize].map(f64::from))).collect()
        };
        for (n, (a, b)) in corners(&mesh).iter().zip(corners(&back)).enumerate() {
            assert!((*a - b).abs().max_element() < 1e-4, "corner {n}: {a} vs {b}");
        }
        assert!(!path.with_file_name(format!(".sphere.obj.{}.tmp", std::process::id())).exists());
    }

    #[test]
    fn polygons_are_triangulated_and_objects_merged() {
        let path = scratch("two.obj");
        std::fs::write(
            &path,
            "o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\no tri\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf 5 6 7\n",
        )
        .unwrap();
        let m = load_obj(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!((m.vertex_count(), m.triangle_count()), (7, 3));
        assert_eq!(m.positions[m.indices[6] as usize], [0.0, 0.0, 1.0]);
        assert!(m.indices.iter().all(|&i| (i as usize) < m.vertex_count()));
    }

    #[test]
    fn errors_name_the_file() {
        let missing = scratch("missing.obj");
        let e = load_obj(&missing).unwrap_err();
        assert!(matches!(e, MeshError::Io { .. }) && e.to_string().contains("missing.obj"), "{e}");

        let bad = scratch("bad.obj");
        std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
        let e = load_obj(&bad).unwrap_err();
        assert!(e.to_string().contains("bad.obj"), "{e}");

        std::fs::write(&bad, "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let e = load_obj(&bad).unwrap_err();
        assert!(e.to_string().contains("bad.obj"), "{e}");
        std::fs::remove_file(&bad).unwrap();

        let nowhere = scratch("no-such-dir").join("out.obj");
        let e = write_obj(&nowhere, &sphere(), DMat4::IDENTITY).unwrap_err();
        assert!(matches!(e, MeshError::Io { .. }) && e.to_string().contains("no-such-dir"), "{e}");

        let broken = Mesh { positions: vec![[0.0; 3]; 2], indices: vec![0, 1, 2] };
        let out = scratch("broken.obj");
        assert!(matches!(write_obj(&out, &broken, DMat4::IDENTITY), Err(MeshError::IndexOutOfRange { .. })));
        assert!(!out.exists());
        let huge = Mesh { positions: vec![[1.0; 3]; 3], indices: vec![0, 1, 2] };
        let e = write_obj(&out, &huge, DMat4::from_scale(DVec3::splat(1e300))).unwrap_err();
        assert!(matches!(e, MeshError::ObjNonFinite { vertex: 0, .. }), "{e}");
        assert!(!out.exists());
    }
}
