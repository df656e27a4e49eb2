//! `[[datasets]]`, registrations, `[[region]]`, `[[selection]]` and lens
//! tables, their resolution, and the command line's lens.

use std::path::Path;

use glam::{DQuat, DVec3};

use super::{assert_has, err, with, MINIMAL};
use crate::edit::EditMode;
use crate::scene::file::lens::rotation_xyz_deg;
use crate::scene::file::quality::DEFAULT_HULL_VERTICES;
use crate::scene::file::*;
use crate::scene::presets::preset_info;
use crate::scene::quality::Shading;
use crate::scene::region::{IntervalSource, Shape};
use crate::scene::transfer::OpacityPoint;

const TWO_DATASETS: &str = "[dataset]\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n\
                            [[datasets]]\nname = \"mr\"\nphantom = { dims = [4, 4, 4] }\n";

/// TWO_DATASETS with one `[[region]]` whose body is `body`.
fn region_with(body: &str) -> String {
    format!("{TWO_DATASETS}[[region]]\n{body}\n")
}

#[test]
fn datasets_and_regions_are_read_field_by_field() {
    let text = r#"
        [dataset]
        name = "ct"
        phantom = { dims = [16, 16, 16], spacing = [2, 2, 2] }
        registration = [[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]

        [[datasets]]
        name = "mr"
        path = "mr.nii.gz"
        registration = [[0, -1, 0, 0], [1, 0, 0, -3], [0, 0, 1, 2.5], [0, 0, 0, 1]]

        [[datasets]]
        name = "pet"
        phantom = { dims = [8, 8, 8], spacing = [4, 4, 4] }

        [transfer]
        preset = "CT-Soft-Tissue"

        [quality]
        shading = { ambient = 0.3 }

        [[region]]
        name = "bone"
        lens = { shape = "sphere", radius = 30, center = [1, 2, 3], rotation_deg = [0, 0, 90] }
        transfer = { preset = "CT-Bone", shift = 10 }
        shading = true

        [[region]]
        dataset = "mr"
        lens = { shape = "box", size = [10, 20, 30] }
        [region.transfer]
        color = [[0, 1, 0, 0]]
        opacity = [[0, 0.5]]

        [[region]]
        dataset = "pet"
        hull = true
        hull_vertices = 500
        transfer = { preset = "MR-Default" }
        shading = false

        [[region]]
        lens = { shape = "cylinder", radius = 4, height = 12 }
        transfer = { preset = "CT-Bone" }

        [[region]]
        lens = { shape = "ellipsoid", semi_axes = [1, 2, 3] }
        transfer = { preset = "CT-Bone" }

        [[region]]
        lens = { shape = "obj", path = "lenses/cone.obj", tolerance = 0.01 }
        transfer = { preset = "CT-Bone" }
    "#;
    let s = parse_scene_spec(text, "multi.toml").unwrap();
    assert_eq!(s.dataset_name, "ct");
    let ct_reg = s.registration.unwrap();
    assert!((ct_reg.transform_point3(DVec3::ZERO) - DVec3::new(5.0, 0.0, 0.0)).length() < 1e-12);
    assert_eq!(s.datasets.len(), 2);
    assert_eq!((s.datasets[0].name.as_str(), &s.datasets[0].source), ("mr", &DatasetSpec::Path("mr.nii.gz".into())));
    // Row-major: the first row maps to x.
    let mr_reg = s.datasets[0].registration.unwrap();
    assert!((mr_reg.transform_point3(DVec3::X) - DVec3::new(0.0, -2.0, 2.5)).length() < 1e-12);
    assert_eq!(s.datasets[1].registration, None);
    assert_eq!(
        s.datasets[1].source,
        DatasetSpec::Phantom { dims: [8; 3], spacing: [4.0; 3], supersampling: crate::volume::DEFAULT_SUPERSAMPLING }
    );

    assert_eq!(s.regions.len(), 6);
    let soft = preset_info("CT-Soft-Tissue").unwrap().shading;
    assert_eq!(s.quality.shading, Some(Shading { ambient: 0.3, ..soft }));
    let bone = &s.regions[0];
    assert_eq!((bone.name.as_str(), bone.dataset), ("bone", 0));
    assert_eq!(bone.shading, Some(preset_info("CT-Bone").unwrap().shading));
    let mut want_tf = preset_info("CT-Bone").unwrap().transfer_function();
    want_tf.opacity.iter_mut().for_each(|p| p.x += 10.0);
    want_tf.color.iter_mut().for_each(|p| p.x += 10.0);
    assert_eq!(bone.tf, want_tf);
    let RegionSourceSpec::Lens { shape, center, rotation } = &bone.source else { panic!("{:?}", bone.source) };
    assert_eq!(shape, &LensShapeSpec::Shape(Shape::Sphere { radius: 30.0 }));
    assert_eq!(*center, Some(DVec3::new(1.0, 2.0, 3.0)));
    assert!((*rotation * DVec3::X - DVec3::Y).length() < 1e-12);

    let mr = &s.regions[1];
    assert_eq!((mr.name.as_str(), mr.dataset), ("region[1]", 1));
    // No `shading`: [quality]'s.
    assert_eq!(mr.shading, s.quality.shading);
    assert_eq!(mr.tf.opacity, vec![OpacityPoint { x: 0.0, a: 0.5 }]);
    let RegionSourceSpec::Lens { shape, center: None, rotation } = &mr.source else { panic!("{:?}", mr.source) };
    assert_eq!(shape, &LensShapeSpec::Shape(Shape::Box { half_size: DVec3::new(5.0, 10.0, 15.0) }));
    assert_eq!(*rotation, DQuat::IDENTITY);

    let pet = &s.regions[2];
    assert_eq!((pet.dataset, &pet.source, pet.shading), (2, &RegionSourceSpec::Hull { vertices: 500 }, None));
    let shape_of = |r: &RegionSpec| match &r.source {
        RegionSourceSpec::Lens { shape, .. } => shape.clone(),
        other => panic!("{other:?}"),
    };
    assert_eq!(shape_of(&s.regions[3]), LensShapeSpec::Shape(Shape::Cylinder { radius: 4.0, half_height: 6.0 }));
    assert_eq!(
        shape_of(&s.regions[4]),
        LensShapeSpec::Shape(Shape::Ellipsoid { semi_axes: DVec3::new(1.0, 2.0, 3.0) })
    );
    assert_eq!(shape_of(&s.regions[5]), LensShapeSpec::Obj { path: "lenses/cone.obj".into(), tolerance: 0.01 });

    // A plain scene has none of them.
    let plain = parse_scene_spec(MINIMAL, "m.toml").unwrap();
    assert_eq!((plain.dataset_name.as_str(), plain.registration), (CONTEXT_DATASET_NAME, None));
    assert!(plain.datasets.is_empty() && plain.regions.is_empty());
}

#[test]
fn dataset_errors() {
    let extra = |n: usize| {
        let mut t = MINIMAL.to_string();
        for i in 0..n {
            t += &format!("[[datasets]]\nname = \"d{i}\"\nphantom = {{ dims = [4, 4, 4] }}\n");
        }
        t
    };
    assert!(parse_scene_spec(&extra(3), "ok.toml").is_ok());
    assert_has(
        &err(&extra(4)),
        &["head.toml:14: datasets: expected at most 3 [[datasets]] tables (4 datasets", "found 4"],
    );
    let unnamed = format!("{MINIMAL}[[datasets]]\nphantom = {{ dims = [4, 4, 4] }}\n");
    assert_has(&err(&unnamed), &["head.toml:5: datasets[0].name: expected a name for regions to use, found none"]);
    let twice = format!("{MINIMAL}[[datasets]]\nname = \"context\"\nphantom = {{ dims = [4, 4, 4] }}\n");
    assert_has(
        &err(&twice),
        &["head.toml:6: datasets[0].name: expected a name no other dataset has", "\"context\" again"],
    );
    let twice = format!("{TWO_DATASETS}[[datasets]]\nname = \"mr\"\npath = \"b.nii\"\n");
    assert_has(&err(&twice), &["head.toml:9: datasets[1].name: expected a name no other dataset has"]);
    let neither = format!("{MINIMAL}[[datasets]]\nname = \"x\"\n");
    assert_has(&err(&neither), &["datasets[0]: expected exactly one of `path` or `phantom`, found neither"]);
    let bad_dims = format!("{MINIMAL}[[datasets]]\nname = \"x\"\nphantom = {{ dims = [0, 4, 4] }}\n");
    assert_has(&err(&bad_dims), &["head.toml:7: datasets[0].phantom.dims: expected three integers"]);
    let empty = "[dataset]\nname = \" \"\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(empty), &["head.toml:2: dataset.name: expected a non-empty name"]);
    let unknown = format!("{MINIMAL}[[datasets]]\nname = \"x\"\npath = \"a.nii\"\nspacing = 1\n");
    assert_has(&err(&unknown), &["unknown field", "spacing", "line 8"]);
    let table = format!("{MINIMAL}[datasets]\nname = \"x\"\n");
    assert_has(&err(&table), &["head.toml", "line 5"]);
}

#[test]
fn registration_errors() {
    let with_reg = |m: &str| {
        format!("[dataset]\nphantom = {{ dims = [8, 8, 8] }}\nregistration = {m}\n[transfer]\npreset = \"CT-Bone\"\n")
    };
    let good = with_reg("[[2, 0, 0, 1], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]");
    assert!(parse_scene_spec(&good, "r.toml").unwrap().registration.is_some());
    assert_has(
        &err(&with_reg("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]")),
        &["head.toml:3: dataset.registration: expected a 4 x 4 affine matrix, row-major", "found 3 rows"],
    );
    assert_has(
        &err(&with_reg("[[1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]")),
        &["head.toml:3: dataset.registration[0]: expected four finite numbers, found [1, 0, 0]"],
    );
    assert_has(
        &err(&with_reg("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, nan], [0, 0, 0, 1]]")),
        &["dataset.registration[2]: expected four finite numbers, found [0, 0, 1, NaN]"],
    );
    assert_has(
        &err(&with_reg("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]")),
        &["dataset.registration[3]: expected [0, 0, 0, 1] (an affine matrix), found [0, 0, 1, 1]"],
    );
    assert_has(
        &err(&with_reg("[[1, 2, 0, 0], [2, 4, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]")),
        &["head.toml:3: dataset.registration: expected an invertible matrix, found determinant 0"],
    );
    let in_datasets = format!(
        "{MINIMAL}[[datasets]]\nname = \"x\"\nphantom = {{ dims = [4, 4, 4] }}\nregistration = [[0, 0, 0, 0], \
         [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]\n"
    );
    assert_has(&err(&in_datasets), &["head.toml:8: datasets[0].registration: expected an invertible matrix"]);
}

#[test]
fn selections_are_read_and_checked() {
    let text = with(
        "[[datasets]]\nname = \"mr\"\nphantom = { dims = [4, 4, 4] }\n\
         [[selection]]\nname = \"vessels\"\nmode = \"select\"\ndataset = \"mr\"\nvertices = 8000\n\
         transfer = { preset = \"MR-Default\" }\n[[selection]]\nmode = \"erase\"",
    );
    let s = parse_scene_spec(&text, "head.toml").unwrap();
    assert_eq!(s.selections.len(), 2);
    let (a, b) = (&s.selections[0], &s.selections[1]);
    assert_eq!((a.name.as_str(), a.mode, a.dataset, a.vertices), ("vessels", EditMode::Select, 1, 8000));
    assert_eq!(a.tf, preset_info("MR-Default").unwrap().transfer_function());
    assert_eq!((b.name.as_str(), b.mode, b.vertices), ("selection[1]", EditMode::Erase, DEFAULT_HULL_VERTICES));
    assert_eq!(b.tf.transparent_below(), None, "an erase selection shows nothing");
    let cases: &[(&str, &[&str])] = &[
        ("[[selection]]\nname = \"x\"", &["selection[0].mode: expected \"erase\" or \"select\", found none"]),
        ("[[selection]]\nmode = \"carve\"", &["head.toml:6: selection[0].mode: expected \"erase\" or \"select\""]),
        (
            "[[selection]]\nmode = \"erase\"\ntransfer = { preset = \"CT-Bone\" }",
            &["head.toml:7: selection[0].transfer: expected no dataset, transfer or shading in an erase selection"],
        ),
        ("[[selection]]\nmode = \"select\"", &["selection[0].transfer: expected a transfer function", "found none"]),
        (
            "[[selection]]\nmode = \"select\"\ndataset = \"pet\"\ntransfer = { preset = \"CT-Bone\" }",
            &["head.toml:7: selection[0].dataset: expected a dataset's name: \"context\", found \"pet\""],
        ),
        (
            "[[selection]]\nmode = \"erase\"\nvertices = 3",
            &["head.toml:7: selection[0].vertices: expected an integer in 8..=50000000, found 3"],
        ),
        ("[[selection]]\nmode = \"erase\"\ncolour = 1", &["unknown field `colour`"]),
    ];
    for (extra, parts) in cases {
        assert_has(&err(&with(extra)), parts);
    }
    // Regions and selections share the pass's region slots.
    let lens = "[[region]]\nlens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }\n";
    let full = with(&format!("{}{}", lens.repeat(4), "[[selection]]\nmode = \"erase\"\n".repeat(4)));
    assert_has(&err(&full), &["selection: expected at most 7 [[region]] and [[selection]] tables together"]);
}

#[test]
fn region_errors() {
    let sphere = "lens = { shape = \"sphere\", radius = 5 }";
    let ok = region_with(&format!("{sphere}\ntransfer = {{ preset = \"CT-Bone\" }}\ndataset = \"mr\""));
    assert_eq!(parse_scene_spec(&ok, "ok.toml").unwrap().regions[0].dataset, 1);
    let cases: &[(&str, &[&str])] = &[
        (
            "lens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }\ndataset = \"pet\"",
            &["head.toml:11: region[0].dataset: expected a dataset's name: \"context\" or \"mr\", found \"pet\""],
        ),
        (sphere, &["head.toml:8: region[0].transfer: expected a transfer function", "found none"]),
        (
            "lens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Skin\" }",
            &["head.toml:10: region[0].transfer.preset: expected one of \"CT-AAA\"", "\"CT-Bone\""],
        ),
        (
            "lens = { shape = \"sphere\", radius = 5 }\n[region.transfer]\ncolor = [[0, 2, 0, 0]]\nopacity = [[0, 1]]",
            &["head.toml:11: region[0].transfer.color[0]: expected [x, r, g, b]"],
        ),
        (
            "lens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }\nshading = { diffuse = 3 }",
            &["head.toml:11: region[0].shading.diffuse: expected a number in [0, 1], found 3"],
        ),
        (
            "hull = true\nlens = { shape = \"sphere\", radius = 5 }\ntransfer = { preset = \"CT-Bone\" }",
            &["head.toml:9: region[0]: expected exactly one of `lens` or `hull = true`, found both"],
        ),
        (
            "transfer = { preset = \"CT-Bone\" }",
            &["region[0]: expected exactly one of `lens` or `hull = true`, found neither"],
        ),
        (
            "hull = false\ntransfer = { preset = \"CT-Bone\" }",
            &["head.toml:9: region[0].hull: expected true (a region shaped like its dataset)", "found false"],
        ),
        (
            "hull = true\nhull_vertices = 2\ntransfer = { preset = \"CT-Bone\" }",
            &["head.toml:10: region[0].hull_vertices: expected an integer in 8..=50000000, found 2"],
        ),
        (
            "lens = { shape = \"sphere\", radius = 5 }\nhull_vertices = 100\ntransfer = { preset = \"CT-Bone\" }",
            &["head.toml:10: region[0].hull_vertices: expected no hull_vertices with a lens"],
        ),
        (
            "name = \"\"\nhull = true\ntransfer = { preset = \"CT-Bone\" }",
            &["region[0].name: expected a non-empty name"],
        ),
        ("hull = true\ntransfer = { preset = \"CT-Bone\" }\nstyle = 1", &["unknown field", "style", "line 11"]),
    ];
    for (body, parts) in cases {
        assert_has(&err(&region_with(body)), parts);
    }
    let mut many = TWO_DATASETS.to_string();
    for _ in 0..8 {
        many += "[[region]]\nhull = true\ntransfer = { preset = \"CT-Bone\" }\n";
    }
    assert_has(
        &err(&many),
        &["head.toml:29: region: expected at most 7 [[region]] tables (8 regions with the context), found 8"],
    );
    let seven = many.rsplit_once("[[region]]").unwrap().0.to_string();
    assert_eq!(parse_scene_spec(&seven, "ok.toml").unwrap().regions.len(), 7);
}

#[test]
fn lens_errors() {
    let lens = |l: &str| region_with(&format!("lens = {{ {l} }}\ntransfer = {{ preset = \"CT-Bone\" }}"));
    let cases: &[(&str, &[&str])] = &[
        ("radius = 5", &["head.toml:9: region[0].lens.shape: expected one of \"sphere\", \"box\", \"cylinder\", \"ellipsoid\", \"obj\", found nothing"]),
        ("shape = \"cone\"", &["head.toml:9: region[0].lens.shape: expected one of \"sphere\"", "found \"cone\""]),
        ("shape = \"sphere\"", &["region[0].lens.radius: expected a positive number (mm) for shape = \"sphere\", found nothing"]),
        ("shape = \"sphere\", radius = -1", &["head.toml:9: region[0].lens.radius: expected a positive number, found -1"]),
        ("shape = \"sphere\", radius = inf", &["region[0].lens.radius: expected a positive number, found inf"]),
        ("shape = \"sphere\", radius = 3, size = [1, 1, 1]", &["region[0].lens.size: expected no `size` for shape = \"sphere\" (it takes radius)"]),
        ("shape = \"box\", size = [1, 0, 1]", &["region[0].lens.size: expected three positive numbers (mm), found [1, 0, 1]"]),
        ("shape = \"box\", radius = 1", &["region[0].lens.radius: expected no `radius` for shape = \"box\" (it takes size)"]),
        ("shape = \"cylinder\", radius = 1", &["region[0].lens.height: expected a positive number (mm) for shape = \"cylinder\""]),
        ("shape = \"ellipsoid\", semi_axes = [1, 2]", &["region[0].lens.semi_axes: expected three positive numbers (mm), found [1, 2]"]),
        ("shape = \"obj\"", &["region[0].lens.path: expected an OBJ file name for shape = \"obj\", found nothing"]),
        ("shape = \"obj\", path = \"\"", &["region[0].lens.path: expected an OBJ file name, found \"\""]),
        ("shape = \"obj\", path = \"a.obj\", tolerance = -1", &["region[0].lens.tolerance: expected a number >= 0 (mm), found -1"]),
        ("shape = \"sphere\", radius = 1, tolerance = 1", &["region[0].lens.tolerance: expected no `tolerance`"]),
        ("shape = \"sphere\", radius = 1, center = [0, 0]", &["region[0].lens.center: expected three finite numbers [x, y, z] (mm), found [0, 0]"]),
        ("shape = \"sphere\", radius = 1, rotation_deg = [0, nan, 0]", &["region[0].lens.rotation_deg: expected three finite angles [rx, ry, rz] (degrees), found [0, NaN, 0]"]),
        ("shape = \"sphere\", radius = 1, scale = 2", &["unknown field", "scale", "line 9"]),
    ];
    for (body, parts) in cases {
        assert_has(&err(&lens(body)), parts);
    }
    // The lens as a sub-table, with a line per key.
    let sub = format!("{TWO_DATASETS}[[region]]\ntransfer = {{ preset = \"CT-Bone\" }}\n[region.lens]\nshape = \"box\"\nsize = [1, 2, -3]\n");
    assert_has(&err(&sub), &["head.toml:12: region[0].lens.size: expected three positive numbers"]);
}

#[test]
fn rotation_is_xyz_about_the_patient_axes() {
    let r = rotation_xyz_deg([90.0, 90.0, 0.0]);
    // x first: y goes to z; then about y: z goes to x.
    assert!((r * DVec3::Y - DVec3::X).length() < 1e-12, "{}", r * DVec3::Y);
    let r = rotation_xyz_deg([0.0, 0.0, 90.0]);
    assert!((r * DVec3::X - DVec3::Y).length() < 1e-12);
    assert_eq!(rotation_xyz_deg([0.0; 3]), DQuat::IDENTITY);
}

#[test]
fn resolve_folds_registrations_and_places_lenses() {
    let text = r#"
        [dataset]
        phantom = { dims = [10, 10, 10], spacing = [2, 2, 2] }
        registration = [[1, 0, 0, 100], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
        [[datasets]]
        name = "small"
        phantom = { dims = [4, 6, 8], spacing = [1, 1.5, 3] }
        registration = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -7], [0, 0, 0, 1]]
        [transfer]
        preset = "CT-Bone"
        [[region]]
        lens = { shape = "sphere", radius = 3 }
        transfer = { preset = "CT-Bone" }
        [[region]]
        name = "small one"
        dataset = "small"
        hull = true
        transfer = { preset = "MR-Default" }
    "#;
    let scene = parse_scene(text, Path::new("/nowhere"), "r.toml").unwrap();
    let plain = crate::volume::shepp_logan([10; 3], [2.0; 3]);
    assert!((scene.volume.center() - (plain.center() + DVec3::X * 100.0)).length() < 1e-9);
    // The default camera looks at the registered volume.
    assert!((scene.camera.target - scene.volume.center()).length() < 1e-9);
    let small = crate::volume::shepp_logan([4, 6, 8], [1.0, 1.5, 3.0]);
    assert_eq!(scene.datasets.len(), 1);
    assert_eq!(scene.datasets[0].dims, [4, 6, 8]);
    assert!((scene.datasets[0].origin() - (small.origin() - DVec3::Z * 7.0)).length() < 1e-9);
    assert_eq!(scene.regions.len(), 2);
    let IntervalSource::Lens(lens) = &scene.regions[0].source else { panic!() };
    assert_eq!(lens.center, scene.volume.center());
    assert!(lens.contains(scene.volume.center() + DVec3::Y * 2.9));
    assert!(!lens.contains(scene.volume.center() + DVec3::Y * 3.1));
    let r = &scene.regions[1];
    assert_eq!((r.name.as_str(), r.dataset, &r.source), ("small one", 1, &IntervalSource::Hull { vertices: 30_000 }));
    assert_eq!(r.tf, preset_info("MR-Default").unwrap().transfer_function());

    let missing = format!("{TWO_DATASETS}[[datasets]]\nname = \"gone\"\npath = \"gone.nii\"\n");
    let e = parse_scene(&missing, Path::new("/nonexistent-dir"), "m.toml").unwrap_err();
    assert!(matches!(e, SceneError::Volume { .. }), "{e}");
    assert_has(&e.to_string(), &["m.toml: datasets[1].path:", "/nonexistent-dir/gone.nii"]);
    // An OBJ lens, relative to the scene's folder: a 2 mm cube, and the
    // same cube with a face missing.
    let dir = std::env::temp_dir().join(format!("loupe-scene-obj-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("lenses")).unwrap();
    let cube = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
                f 1 4 3\nf 1 3 2\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\n\
                f 2 3 7\nf 2 7 6\n";
    std::fs::write(dir.join("lenses/cube.obj"), cube).unwrap();
    std::fs::write(dir.join("lenses/open.obj"), cube.trim_end().rsplit_once('\n').unwrap().0).unwrap();
    let obj_scene = |file: &str| {
        let body = format!(
            "lens = {{ shape = \"obj\", path = \"lenses/{file}\", center = [1, 2, 3] }}\n\
             transfer = {{ preset = \"CT-Bone\" }}"
        );
        parse_scene(&region_with(&body), &dir, "o.toml")
    };
    let s = obj_scene("cube.obj").unwrap();
    let IntervalSource::Lens(lens) = &s.regions[0].source else { panic!() };
    let Shape::Convex { planes, source } = &lens.shape else { panic!("{:?}", lens.shape) };
    assert_eq!(planes.len(), 6);
    assert!(source.ends_with("cube.obj"), "{source}");
    assert!(lens.contains(DVec3::new(1.9, 2.9, 3.9)) && !lens.contains(DVec3::new(2.1, 2.0, 3.0)));
    let e = obj_scene("open.obj").unwrap_err();
    assert!(matches!(e, SceneError::LensMesh { .. }), "{e}");
    assert_has(&e.to_string(), &["o.toml: region[0].lens.path:", "open.obj"]);
    std::fs::remove_dir_all(&dir).unwrap();
    let obj =
        region_with("lens = { shape = \"obj\", path = \"no-such-lens.obj\" }\ntransfer = { preset = \"CT-Bone\" }");
    let e = parse_scene(&obj, Path::new("/nonexistent-dir"), "o.toml").unwrap_err();
    assert!(matches!(e, SceneError::LensMesh { .. }), "{e}");
    assert_has(&e.to_string(), &["o.toml: region[0].lens.path:", "/nonexistent-dir/no-such-lens.obj"]);
}

#[test]
fn lens_arguments() {
    let l = parse_lens_arg("sphere:30@0,0,40").unwrap();
    assert_eq!(
        (l.shape, l.center, l.rotation),
        (Shape::Sphere { radius: 30.0 }, DVec3::new(0.0, 0.0, 40.0), DQuat::IDENTITY)
    );
    let l = parse_lens_arg(" box: 40, 20 ,10 @ -1.5,2e1,3 /0,0,90").unwrap();
    assert_eq!(l.shape, Shape::Box { half_size: DVec3::new(20.0, 10.0, 5.0) });
    assert_eq!(l.center, DVec3::new(-1.5, 20.0, 3.0));
    assert!((l.rotation * DVec3::X - DVec3::Y).length() < 1e-12);
    let l = parse_lens_arg("cylinder:5,12@1,2,3").unwrap();
    assert_eq!(l.shape, Shape::Cylinder { radius: 5.0, half_height: 6.0 });
    let l = parse_lens_arg("ellipsoid:1,2,3@0,0,0/10,20,30").unwrap();
    assert_eq!(l.shape, Shape::Ellipsoid { semi_axes: DVec3::new(1.0, 2.0, 3.0) });
    assert_eq!(l.rotation, rotation_xyz_deg([10.0, 20.0, 30.0]));
    let cases: &[(&str, &str)] = &[
        ("sphere", "lens: expected SHAPE:SIZES@X,Y,Z[/RX,RY,RZ], e.g. sphere:30@0,0,40, found \"sphere\" (no `:`"),
        ("sphere:30", "(no `@` before the centre)"),
        (
            "cone:3@0,0,0",
            "lens shape: expected one of \"sphere\", \"box\", \"cylinder\", \"ellipsoid\", found \"cone\"",
        ),
        ("sphere:-3@0,0,0", "lens sphere sizes: expected R, positive mm, found \"-3\""),
        ("sphere:3,4@0,0,0", "lens sphere sizes: expected R, positive mm, found \"3,4\""),
        ("box:1,2@0,0,0", "lens box sizes: expected SX,SY,SZ, positive mm"),
        ("cylinder:1@0,0,0", "lens cylinder sizes: expected R,H"),
        ("ellipsoid:1,x,2@0,0,0", "lens ellipsoid sizes: expected finite numbers separated by commas, found \"x\""),
        ("sphere:inf@0,0,0", "found \"inf\""),
        ("sphere:3@0,0", "lens centre: expected three numbers X,Y,Z, found \"0,0\""),
        ("sphere:3@0,0,nan", "lens centre: expected finite numbers"),
        ("sphere:3@0,0,0/90", "lens rotation: expected three numbers X,Y,Z, found \"90\""),
        ("sphere:3@0,0,0/", "lens rotation: expected finite numbers"),
    ];
    for (text, part) in cases {
        match parse_lens_arg(text) {
            Ok(l) => panic!("{text} accepted: {l:?}"),
            Err(e) => assert!(e.contains(part), "{text}: {e:?} lacks {part:?}"),
        }
    }
}
