//! A scene naming a DICOM folder renders like any other volume: the gantry-
//! tilted Cranium series (a sheared index-to-patient affine) on the GPU
//! against the double-precision reference.

use loupe_engine::scene::{camera_for, load_scene, preset, CameraSpec, Quality};
use loupe_tests::{against_reference, crop, dataset, gpu_frame, hull, Bounds, Validated};

#[test]
fn a_scene_naming_a_tilted_dicom_folder_matches_the_reference() {
    let series = dataset("dicom/cranium-tilt");
    assert!(series.is_dir(), "{} is missing (run datasets-scripts/fetch first)", series.display());
    let dir = std::env::temp_dir().join(format!("loupe-dicom-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("tilt.toml");
    let text = format!(
        "[image]\nwidth = 64\nheight = 64\n[dataset]\npath = {:?}\nseries = 1\n[transfer]\npreset = \"CT-Bone\"\n",
        series.display().to_string()
    );
    std::fs::write(&file, text).unwrap();
    let scene = load_scene(&file).unwrap_or_else(|e| panic!("{e}"));
    let ct = &scene.volume;
    // The series keeps its tilt: the k axis is not normal to the slices.
    let m = glam::DMat3::from_mat4(ct.index_to_patient);
    assert!(m.z_axis.normalize().dot(m.x_axis.cross(m.y_axis).normalize()) < 0.99);
    let [x, y, z] = ct.dims;
    let slab = crop(ct, [0, 0, z / 2 - 12], [x, y, z / 2 + 12]);
    let (tf, _) = preset("CT-Bone").expect("CT-Bone preset");
    let cam = camera_for(&slab, &CameraSpec::default());
    let q = Quality { jitter: false, ..Quality::default() };
    let v = Validated::new();
    let f = gpu_frame(v.ctx(), &slab, &tf, &hull(&slab, &tf, 30000), &cam, &q, 64, 64);
    assert_eq!(f.nonfinite_count(), 0);
    let lit = f.pixels.iter().filter(|p| p[3] > 0.05).count();
    assert!(lit > 200, "the slab shows bone in only {lit} pixels");
    let e = against_reference(&f, &slab, &tf, &cam, &q, q.step_voxels);
    println!("tilted DICOM slab: {e:?}");
    // Max per channel: 2x measured on lavapipe (9.15e-5 6.59e-5 3.78e-5
    // 1.26e-4), rounded up; mean and p99 as for the .inv3 slab.
    Bounds { mean: 5e-3, p99: 6e-2, max: [2e-4, 2e-4, 1e-4, 3e-4] }.check(&e, "tilted DICOM slab");
    v.finish();
}
