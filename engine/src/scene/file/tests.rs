//! The scene file's checks and resolution, table by table: what each key
//! gives, and every message a bad value gets (`regions`: the datasets,
//! regions, selections and lenses).

use std::path::Path;

use glam::DVec3;

use super::*;
use crate::scene::camera::Projection;
use crate::scene::presets::preset_info;
use crate::scene::quality::{Gradient, Mode, Quality, Shading};
use crate::scene::transfer::{ColorPoint, OpacityPoint, TransferFunction};
use crate::volume::Volume;

mod dicom_keys;
mod regions;

const MINIMAL: &str = "[dataset]\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";

fn err(text: &str) -> String {
    match parse_scene_spec(text, "head.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// MINIMAL with `extra` appended (which may open new tables).
fn with(extra: &str) -> String {
    format!("{MINIMAL}{extra}\n")
}

fn assert_has(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(message.contains(p), "{message:?} lacks {p:?}");
    }
}

#[test]
fn minimal_scene_gets_the_documented_defaults() {
    let s = parse_scene_spec(MINIMAL, "head.toml").unwrap();
    assert_eq!((s.width, s.height), (512, 512));
    assert_eq!(
        s.dataset,
        DatasetSpec::Phantom { dims: [8; 3], spacing: [1.0; 3], supersampling: crate::volume::DEFAULT_SUPERSAMPLING }
    );
    assert_eq!(s.tf, preset_info("CT-Bone").unwrap().transfer_function());
    assert_eq!(s.camera, CameraSpec::default());
    assert_eq!(s.quality, Quality::default());
    assert_eq!(s.proxy, Proxy::Hull { vertices: 30_000 });
    assert_eq!(s.source, "head.toml");
}

#[test]
fn full_scene_is_read_field_by_field() {
    let text = r#"
        [image]
        width = 320
        height = 200

        [dataset]
        path = "ct/head.nii.gz"

        [transfer]
        color = [[0, 0, 0, 0], [100, 1, 0.5, 0.25]]
        opacity = [[100, 1], [0, 0]]
        shift = -50

        [camera]
        target = [1, 2, 3]
        eye = [1, -500, 3]
        up = [0, 0, 1]
        projection = "orthographic"
        height_mm = 250
        near = 0.5

        [quality]
        step = 0.25
        ert = 0.95
        jitter = false
        shading = { specular = 0.5, shininess = 20 }
        mode = "mip"
        opacity_unit_mm = 2.0
        proxy = "hull"
        hull_vertices = 59042
        skip = false
        gradient = "forward"
        shade_floor = 0.004
    "#;
    let s = parse_scene_spec(text, "full.toml").unwrap();
    assert_eq!((s.width, s.height), (320, 200));
    assert_eq!(s.dataset, DatasetSpec::Path("ct/head.nii.gz".into()));
    // Sorted, then shifted.
    assert_eq!(s.tf.opacity, vec![OpacityPoint { x: -50.0, a: 0.0 }, OpacityPoint { x: 50.0, a: 1.0 }]);
    assert_eq!(s.tf.color[1], ColorPoint { x: 50.0, rgb: [1.0, 0.5, 0.25] });
    assert_eq!(
        s.camera,
        CameraSpec {
            target: Some(DVec3::new(1.0, 2.0, 3.0)),
            placement: Placement::Eye(DVec3::new(1.0, -500.0, 3.0)),
            up: Some(DVec3::Z),
            projection: ProjectionSpec::Orthographic { height_mm: Some(250.0) },
            near: 0.5,
        }
    );
    let d = Shading::default();
    assert_eq!(
        s.quality,
        Quality {
            step_voxels: 0.25,
            ert_threshold: 0.95,
            jitter: false,
            shading: Some(Shading { specular: 0.5, shininess: 20.0, ..d }),
            mode: Mode::Mip,
            opacity_unit_mm: 2.0,
            skip: false,
            gradient: Gradient::Forward,
            shade_floor: 0.004,
        }
    );
    assert_eq!(s.proxy, Proxy::Hull { vertices: 59042 });
}

#[test]
fn shading_true_takes_the_presets_coefficients() {
    let soft = "[dataset]\npath = \"a.nrrd\"\n[transfer]\npreset = \"CT-Soft-Tissue\"\n[quality]\nshading = true\n";
    let s = parse_scene_spec(soft, "s.toml").unwrap();
    assert_eq!(s.quality.shading, Some(preset_info("CT-Soft-Tissue").unwrap().shading));
    let s = parse_scene_spec(&with("[quality]\nshading = false\nproxy = \"box\""), "s.toml").unwrap();
    assert_eq!((s.quality.shading, s.proxy), (None, Proxy::Box));
    let custom = "[dataset]\npath = \"a.nrrd\"\n[transfer]\ncolor = [[0, 1, 1, 1]]\nopacity = [[0, 0.5]]\n\
                  [quality]\nshading = true\n";
    assert_eq!(parse_scene_spec(custom, "s.toml").unwrap().quality.shading, Some(Shading::default()));
}

#[test]
fn unknown_keys_are_rejected_in_every_table() {
    let cases = [
        ("colour = 1", "colour"),
        ("[image]\nwidht = 5", "widht"),
        ("[camera]\nfov = 30", "fov"),
        ("[quality]\nsteps = 1", "steps"),
        ("[quality]\nshading = { ambient = 0.1, glossy = 3 }", "glossy"),
    ];
    for (extra, key) in cases {
        let text = if extra.starts_with('[') { with(extra) } else { format!("{extra}\n{MINIMAL}") };
        assert_has(&err(&text), &["head.toml", "unknown field", key, "line"]);
    }
    let in_dataset = "[dataset]\nphantom = { dims = [8, 8, 8] }\nformat = \"nii\"\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(in_dataset), &["unknown field", "format", "line 3"]);
    let in_phantom = "[dataset]\nphantom = { dims = [8, 8, 8], size = 3 }\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(in_phantom), &["unknown field", "size", "line 2"]);
    let in_transfer = "[dataset]\npath = \"a.nii\"\n[transfer]\npreset = \"CT-Bone\"\nwindow = 400\n";
    assert_has(&err(in_transfer), &["unknown field", "window", "line 5"]);
}

#[test]
fn dataset_needs_exactly_one_source() {
    let both = "[dataset]\npath = \"a.nii\"\nphantom = { dims = [8, 8, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(both), &["head.toml:3: dataset: expected exactly one of `path` or `phantom`, found both"]);
    let neither = "[dataset]\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(neither), &["dataset: expected exactly one of `path` or `phantom`, found neither"]);
    assert_has(&err("[transfer]\npreset = \"CT-Bone\"\n"), &["head.toml: dataset:", "no [dataset] table"]);
    let bad_dims = "[dataset]\nphantom = { dims = [8, 0, 8] }\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(bad_dims), &["head.toml:2: dataset.phantom.dims: expected three integers", "found [8, 0, 8]"]);
    let huge = "[dataset]\nphantom = { dims = [4096, 4096, 4096] }\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(huge), &["dataset.phantom.dims: expected at most 1073741824 voxels"]);
    let bad_spacing = "[dataset]\nphantom = { spacing = [1, -1, 1] }\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(bad_spacing), &["dataset.phantom.spacing: expected three positive numbers (mm), found [1, -1, 1]"]);
    let bad_ss = "[dataset]\nphantom = { supersampling = 33 }\n[transfer]\npreset = \"CT-Bone\"\n";
    assert_has(&err(bad_ss), &["dataset.phantom.supersampling: expected an integer in 0..=32", "found 33"]);
}

#[test]
fn transfer_errors_name_the_point() {
    let base = "[dataset]\npath = \"a.nii\"\n[transfer]\n";
    let e = err(&format!("{base}preset = \"CT-Skin\"\n"));
    assert_has(
        &e,
        &[
            "head.toml:4: transfer.preset: expected one of \"CT-AAA\", \"CT-AAA2\", \"CT-Bone\"",
            "\"uCT-Skull\", found \"CT-Skin\"",
        ],
    );
    let e = err(&format!("{base}color = [\n  [0, 0, 0, 0],\n  [10, 0, 1.5, 0],\n]\nopacity = [[0, 0]]\n"));
    assert_has(
        &e,
        &["head.toml:6: transfer.color[1]: expected [x, r, g, b]", "r, g, b in [0, 1]", "found [10, 0, 1.5, 0]"],
    );
    let e = err(&format!("{base}color = [[0, 0, 0]]\nopacity = [[0, 0]]\n"));
    assert_has(&e, &["transfer.color[0]", "found [0, 0, 0]"]);
    let e = err(&format!("{base}color = [[0, 0, 0, 0]]\nopacity = [[0, -0.1]]\n"));
    assert_has(&e, &["head.toml:5: transfer.opacity[0]: expected [x, a]", "found [0, -0.1]"]);
    assert_has(&err(&format!("{base}color = [[0, 0, 0, 0]]\n")), &["transfer.opacity: expected", "found nothing"]);
    assert_has(&err(&format!("{base}opacity = [[0, 0]]\n")), &["transfer.color: expected", "found nothing"]);
    assert_has(&err(&format!("{base}color = []\nopacity = [[0, 0]]\n")), &["transfer.color: expected at least one"]);
    assert_has(
        &err(&format!("{base}shift = 3\n")),
        &["transfer: expected `preset` or `color` + `opacity`", "found neither"],
    );
    let both = format!("{base}preset = \"MR-Default\"\ncolor = [[0, 0, 0, 0]]\nopacity = [[0, 0]]\n");
    assert_has(&err(&both), &["transfer: expected either `preset` or `color` + `opacity`, found both"]);
    assert_has(&err("[dataset]\npath = \"a.nii\"\n"), &["transfer:", "no [transfer] table"]);
}

#[test]
fn image_and_quality_ranges() {
    assert_has(
        &err(&with("[image]\nwidth = 0")),
        &["head.toml:6: image.width: expected an integer in 1..=16384", "found 0"],
    );
    assert_has(&err(&with("[image]\nheight = 20000")), &["image.height", "found 20000"]);
    assert_has(&err(&with("[image]\nwidth = 1.5")), &["head.toml", "line 6", "expected i64"]);
    assert_has(
        &err(&with("[quality]\nstep = -1")),
        &["head.toml:6: quality.step: expected a positive number, found -1"],
    );
    assert_has(
        &err(&with("[quality]\nstep = 500")),
        &["quality.step: expected a step in [0.0001, 100] voxels, found 500"],
    );
    assert_has(&err(&with("[quality]\nstep = nan")), &["quality.step: expected a positive number, found NaN"]);
    assert_has(&err(&with("[quality]\nert = 0")), &["quality.ert: expected a number in (0, 1]"]);
    assert_has(
        &err(&with("[quality]\nmode = \"max\"")),
        &["quality.mode: expected \"composite\" or \"mip\", found \"max\""],
    );
    assert_has(&err(&with("[quality]\nproxy = \"mesh\"")), &["quality.proxy: expected \"hull\" or \"box\""]);
    assert_has(&err(&with("[quality]\nopacity_unit_mm = 0")), &["quality.opacity_unit_mm: expected a positive number"]);
    assert_has(
        &err(&with("[quality]\nhull_vertices = 3")),
        &["quality.hull_vertices: expected an integer in 8..=50000000"],
    );
    assert_has(
        &err(&with("[quality]\nproxy = \"box\"\nhull_vertices = 1000")),
        &["no hull_vertices with proxy = \"box\""],
    );
    assert_has(
        &err(&with("[quality]\nshading = { diffuse = 2 }")),
        &["quality.shading.diffuse: expected a number in [0, 1], found 2"],
    );
    assert_has(&err(&with("[quality]\nshading = { shininess = -1 }")), &["quality.shading.shininess"]);
    assert_has(&err(&with("[quality]\nshading = \"on\"")), &["head.toml", "true, false or a table"]);
    assert_has(&err(&with("[quality]\njitter = 1")), &["head.toml", "line 6"]);
}

#[test]
fn camera_errors() {
    assert_has(
        &err(&with("[camera]\nprojection = \"fisheye\"")),
        &["head.toml:6: camera.projection: expected \"perspective\" or \"orthographic\", found \"fisheye\""],
    );
    assert_has(
        &err(&with("[camera]\nview = \"front\"")),
        &["camera.view: expected one of \"anterior\", \"posterior\", \"left\", \"right\", \"superior\", \"inferior\""],
    );
    assert_has(
        &err(&with("[camera]\nview = \"left\"\neye = [0, 0, 0]")),
        &["camera: expected either `view` or `eye`, found both"],
    );
    assert_has(&err(&with("[camera]\neye = [0, 0]")), &["camera.eye: expected three finite numbers", "found [0, 0]"]);
    assert_has(
        &err(&with("[camera]\neye = [0, 0, 9]\ndistance = 5")),
        &["camera.distance: expected no distance with `eye`"],
    );
    assert_has(&err(&with("[camera]\nup = [0, 0, 0]")), &["camera.up: expected a non-zero direction"]);
    assert_has(&err(&with("[camera]\ndistance = -3")), &["camera.distance: expected a positive number, found -3"]);
    assert_has(
        &err(&with("[camera]\nfov_y_deg = 180")),
        &["camera.fov_y_deg: expected degrees in (0, 179], found 180"],
    );
    assert_has(&err(&with("[camera]\nprojection = \"orthographic\"\nfov_y_deg = 30")), &["camera.fov_y_deg"]);
    assert_has(&err(&with("[camera]\nheight_mm = 30")), &["camera.height_mm: expected no height_mm"]);
    assert_has(&err(&with("[camera]\nnear = -1")), &["camera.near: expected a number >= 0 (mm), found -1"]);
    assert_has(&err(&with("[camera]\ntarget = [0, \"a\", 0]")), &["head.toml", "line 6"]);
}

#[test]
fn syntax_errors_keep_tomls_line() {
    assert_has(&err("[dataset\npath = 1"), &["head.toml", "line 1"]);
    assert_has(&err(&with("[image]\nwidth = ")), &["head.toml", "line 6"]);
}

fn box_volume() -> Volume {
    Volume::axis_aligned([10, 20, 30], [1.0, 1.0, 2.0], [5.0, 5.0, 5.0], crate::volume::Voxels::U8(vec![0; 6000]))
}

#[test]
fn named_views_look_at_the_centre_from_twice_the_diagonal() {
    let v = box_volume();
    let c = v.center();
    let diag = v.diagonal();
    for view in ViewPreset::ALL {
        let spec = CameraSpec { placement: Placement::View { view, distance: None }, ..CameraSpec::default() };
        let cam = camera_for(&v, &spec);
        let (forward, up) = view.forward_up();
        assert_eq!(cam.target, c);
        assert!((cam.eye - (c - forward * 2.0 * diag)).length() < 1e-9, "{view:?}");
        let b = cam.basis();
        assert!((b.forward - forward).length() < 1e-12 && (b.up - up).length() < 1e-12, "{view:?}");
    }
    // Anterior: the camera is in front of the face (smaller y), and the
    // patient's right (-x) appears on the image's left.
    let cam = camera_for(&v, &CameraSpec::default());
    assert!(cam.eye.y < c.y);
    assert!(cam.basis().right.x > 0.99);
    let ortho = CameraSpec { projection: ProjectionSpec::Orthographic { height_mm: None }, ..CameraSpec::default() };
    assert_eq!(camera_for(&v, &ortho).projection, Projection::Orthographic { height_mm: 1.1 * diag });
    // An eye straight above gets anterior as its up.
    let above = CameraSpec { placement: Placement::Eye(c + DVec3::Z * 100.0), ..CameraSpec::default() };
    assert_eq!(camera_for(&v, &above).up, DVec3::NEG_Y);
}

#[test]
fn full_scene_with_the_phantom_resolves() {
    let text = "[image]\nwidth = 64\nheight = 48\n[dataset]\nphantom = { dims = [16, 12, 10], spacing = [2, 2, 3] }\n\
                [transfer]\npreset = \"MR-Default\"\n[camera]\nview = \"superior\"\ndistance = 300\n\
                [quality]\nshading = true\n";
    let s = parse_scene(text, Path::new("/nowhere"), "p.toml").unwrap();
    assert_eq!(s.volume.dims, [16, 12, 10]);
    assert_eq!(s.volume.spacing(), [2.0, 2.0, 3.0]);
    assert_eq!((s.width, s.height, s.source.as_str()), (64, 48, "p.toml"));
    assert!((s.camera.eye - (s.volume.center() + DVec3::Z * 300.0)).length() < 1e-9);
    assert_eq!(s.camera.up, DVec3::NEG_Y);
    assert_eq!(s.quality.shading, Some(preset_info("MR-Default").unwrap().shading));
}

#[test]
fn resolve_reports_camera_and_dataset_problems() {
    let text = with("[camera]\ntarget = [0, 0, 0]\neye = [0, 0, 0]");
    let e = parse_scene(&text, Path::new("."), "c.toml").unwrap_err().to_string();
    assert_has(&e, &["c.toml: camera.eye: expected a point away from the target"]);
    let text = with("[camera]\nup = [0, 1, 0]");
    let e = parse_scene(&text, Path::new("."), "c.toml").unwrap_err().to_string();
    assert_has(&e, &["camera.up: expected a direction not parallel to the view direction"]);
    let text = "[dataset]\npath = \"missing-volume.nrrd\"\n[transfer]\npreset = \"CT-Bone\"\n";
    let e = parse_scene(text, Path::new("/nonexistent-dir"), "d.toml").unwrap_err();
    assert!(matches!(e, SceneError::Volume { .. }), "{e}");
    assert_has(&e.to_string(), &["d.toml: dataset.path:", "/nonexistent-dir/missing-volume.nrrd"]);
    let e = load_scene(Path::new("/nonexistent-dir/x.toml")).unwrap_err().to_string();
    assert_has(&e, &["/nonexistent-dir/x.toml: cannot read the scene file"]);
}

#[test]
fn demo_scene_shows_the_phantoms_densities() {
    let tf = demo_transfer_function();
    assert_eq!(TransferFunction::new(tf.color.clone(), tf.opacity.clone()).unwrap(), tf);
    // Clear outside and in the ventricles, faint brain, solid structures.
    assert_eq!(tf.eval(0.0)[3], 0.0);
    assert!(tf.eval(0.2)[3] > 0.0 && tf.eval(0.2)[3] < 0.01);
    assert!(tf.eval(0.3)[3] >= 0.1 && tf.eval(0.4)[3] >= 0.1);
    assert!(tf.eval(1.0)[3] > 0.0 && tf.eval(1.0)[3] < tf.eval(0.4)[3]);
    assert_eq!(tf.domain(), (0.0, 1.0));
}

#[test]
fn demo_scene_renders_something_to_see() {
    let scene = default_demo_scene();
    assert_eq!(scene.volume.dims, [160; 3]);
    assert_eq!(scene.volume.spacing(), [1.2; 3]);
    let q = Quality { jitter: false, ..scene.quality };
    let img = crate::reference::render(&scene.volume, &scene.tf, &scene.camera, &q, 16, 16, 0.0);
    let max_alpha = img.pixels.iter().map(|p| p[3]).fold(0.0, f64::max);
    let covered = img.pixels.iter().filter(|p| p[3] > 0.05).count();
    assert!(max_alpha > 0.5 && max_alpha < 1.0, "max alpha {max_alpha}");
    assert!(covered > 20 && covered < 256, "{covered} pixels covered");
}

#[test]
fn the_kiosk_table_is_checked_as_its_flags_are() {
    let ok = with("[kiosk]\ninput = \"synthetic:left-raise\"\nlayout = \"quadrants\"\nbudget_ms = 50\nexit_chord = \"ctrl+alt+x\"");
    let k = parse_scene_spec(&ok, "head.toml").unwrap().kiosk;
    assert_eq!(k.input.as_deref(), Some("synthetic:left-raise"));
    assert_eq!((k.layout.as_deref(), k.budget_ms, k.floor_scale), (Some("quadrants"), Some(50.0), None));
    assert_eq!(parse_scene_spec(MINIMAL, "head.toml").unwrap().kiosk, KioskSpec::default());
    let cases: &[(&str, &str)] = &[
        ("[kiosk]\ninput = \"camera\"", "head.toml:6: kiosk.input: expected"),
        ("[kiosk]\nlayout = \"tiles\"", "head.toml:6: kiosk.layout: expected"),
        ("[kiosk]\nbudget_ms = -3", "head.toml:6: kiosk.budget_ms: expected a positive number, found -3"),
        ("[kiosk]\nexit_chord = \"ctrl+\"", "head.toml:6: kiosk.exit_chord: expected"),
        (
            "[kiosk]\nexit_chord = \"ctrl+alt+x\"\nsave_chord = \"ctrl+alt+x\"",
            "head.toml:7: kiosk.save_chord: expected a chord other than kiosk.exit_chord",
        ),
        ("[kiosk]\nbudget = 3", "unknown field `budget`"),
    ];
    for (extra, part) in cases {
        assert_has(&err(&with(extra)), &[part]);
    }
}

#[test]
fn the_kiosk_controls_are_checked_strictly() {
    use crate::kiosk::controls::{Action, Trigger};
    let ok = with(
        "[kiosk]\nstates = [\"approach\", \"resection\"]\nlens_step = 1.25\nundo_budget_mb = 32\n\
         lens_presets = [{ preset = \"CT-Bone\", shift = 150 }, { color = [[0, 1, 1, 1], [1, 1, 1, 1]], opacity = [[0, 0], [1, 1]] }]\n\
         [kiosk.chords]\nundo = \"ctrl+alt+u\"\n[kiosk.gestures]\nredo = \"none\"\nnext_state = \"left-forward\"\nnext_preset = \"right-forward\"",
    );
    let c = parse_scene_spec(&ok, "head.toml").unwrap().kiosk.controls;
    assert_eq!(c.states, ["approach", "resection"]);
    assert_eq!((c.lens_step, c.undo_budget_mb), (Some(1.25), Some(32.0)));
    assert_eq!(c.presets.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(), ["CT-Bone +150", "preset 2"]);
    assert_eq!(c.chords, vec![(Action::Undo, crate::kiosk::Chord::parse("ctrl+alt+u").unwrap())]);
    assert_eq!(c.gestures[0], (Action::Redo, None));
    assert_eq!(c.gestures[1].1, Trigger::parse("right-forward").unwrap());
    let cases: &[(&str, &[&str])] = &[
        ("[kiosk]\nlens_step = 0.5", &["head.toml:6: kiosk.lens_step: expected a number above 1"]),
        ("[kiosk]\nundo_budget_mb = 0", &["head.toml:6: kiosk.undo_budget_mb: expected"]),
        ("[kiosk]\nstates = [\"a/b\"]", &["head.toml:6: kiosk.states[0]: expected a name", "\"a/b\""]),
        ("[kiosk]\nstates = [\"a\", \"a\"]", &["kiosk.states[1]: expected a name not listed before"]),
        ("[kiosk]\nlens_presets = [{ preset = \"CT-Nothing\" }]", &["head.toml:6: kiosk.lens_presets[0].preset"]),
        ("[kiosk.chords]\nundo = \"z\"", &["head.toml:6: kiosk.chords.undo: ", "modifier"]),
        (
            "[kiosk.chords]\nundo = \"ctrl+q\"\nredo = \"ctrl+q\"",
            &["head.toml:7: kiosk.chords.redo: expected a chord other than kiosk.chords.undo"],
        ),
        ("[kiosk.chords]\nundoo = \"ctrl+q\"", &["unknown field `undoo`", "line 6"]),
        ("[kiosk.gestures]\nundo = \"wave\"", &["head.toml:6: kiosk.gestures.undo: expected one of left-out"]),
        (
            "[kiosk]\nexit_chord = \"ctrl+z\"",
            &["head.toml:6: kiosk.exit_chord: expected a chord that undo does not use"],
        ),
        ("[kiosk]\nstages = []", &["unknown field `stages`"]),
    ];
    for (extra, parts) in cases {
        assert_has(&err(&with(extra)), parts);
    }
}

#[test]
fn scenes_in_tools_parse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/scenes");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            if let Err(e) = parse_scene_spec(&text, &path.display().to_string()) {
                panic!("{e}");
            }
            names.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    for want in ["phantom-lens.toml", "head-ct-lens.toml", "mni152-regions.toml"] {
        assert!(names.iter().any(|n| n == want), "{want} not in {names:?}");
    }
}

#[test]
fn examples_in_the_documentation_parse() {
    let doc = include_str!("../../../../README.md");
    let blocks: Vec<&str> = doc.split("```toml\n").skip(1).map(|b| b.split("```").next().unwrap_or("")).collect();
    assert!(blocks.len() >= 3);
    for b in blocks {
        if let Err(e) = parse_scene_spec(b, "doc.toml") {
            panic!("{e}\n{b}");
        }
    }
}

#[test]
fn transfer_from_a_slicer_vp_file_and_a_paraview_color_map() {
    let dir = std::env::temp_dir().join(format!("loupe-scene-transfer-files-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("presets")).unwrap();
    let vp = "1\n1\n0.42\n0.44\n0.46\n38.5\n8 -17 0 13 0 103 1 235 1\n4 -17 1 235 1\n8 -17 1 0 0 235 0 0 1\n";
    std::fs::write(dir.join("presets/mine.vp"), vp).unwrap();
    std::fs::write(dir.join("bad.vp"), vp.replace("8 -17 0 13", "7 -17 0 13")).unwrap();
    let map =
        r#"[{"Name": "Blue", "RGBPoints": [0, 0, 0, 1, 1, 0, 0.5, 1]}, {"Name": "Red", "RGBPoints": [0, 1, 0, 0]}]"#;
    std::fs::write(dir.join("maps.json"), map).unwrap();
    let spec = |transfer: &str| {
        let text = format!("[dataset]\npath = \"a.nii\"\n[transfer]\n{transfer}\n[quality]\nshading = true\n");
        parse_scene_spec_in(&text, &dir, "s.toml").map_err(|e| e.to_string())
    };

    let s = spec("slicer_vp = \"presets/mine.vp\"\nshift = 10").unwrap();
    let want = crate::scene::load_slicer_vp(&dir.join("presets/mine.vp")).unwrap();
    assert_eq!(s.tf.opacity.iter().map(|p| p.x).collect::<Vec<_>>(), [-7.0, 23.0, 113.0, 245.0]);
    assert_eq!(s.tf.color[1].rgb, want.tf.color[1].rgb);
    assert_eq!(s.quality.shading, Some(Shading { ambient: 0.44, diffuse: 0.42, specular: 0.46, shininess: 38.5 }));

    let s = spec(
        "preset = \"CT-Bone\"\ncolor_map = \"maps.json\"\ncolor_map_name = \"Blue\"\ncolor_map_range = [-1000, 1000]",
    )
    .unwrap();
    assert_eq!(s.tf.opacity, preset_info("CT-Bone").unwrap().transfer_function().opacity);
    assert_eq!(
        s.tf.color,
        [ColorPoint { x: -1000.0, rgb: [0.0, 0.0, 1.0] }, ColorPoint { x: 1000.0, rgb: [0.0, 0.5, 1.0] }]
    );
    let s = spec("color_map = \"maps.json\"\ncolor_map_name = \"Red\"\nopacity = [[0, 0], [100, 1]]").unwrap();
    assert_eq!(s.tf.color, [ColorPoint { x: 0.0, rgb: [1.0, 0.0, 0.0] }]);
    assert_eq!(s.tf.opacity[1], OpacityPoint { x: 100.0, a: 1.0 });

    let missing = dir.join("none.vp").display().to_string();
    for (transfer, want) in [
        ("slicer_vp = \"none.vp\"", vec![missing.as_str(), "file: expected a readable Slicer volume property file"]),
        ("slicer_vp = \"bad.vp\"", vec!["bad.vp:7: scalarOpacity: expected a count N"]),
        (
            "preset = \"CT-Bone\"\nslicer_vp = \"bad.vp\"",
            vec!["s.toml:4: transfer: expected either `preset` or `slicer_vp`, found both"],
        ),
        (
            "slicer_vp = \"presets/mine.vp\"\nopacity = [[0, 0]]",
            vec!["transfer: expected either `slicer_vp` or `color` + `opacity`"],
        ),
        ("color_map = \"maps.json\"\nopacity = [[0, 0]]", vec!["maps.json: Name: expected one map, or color_map_name"]),
        (
            "color_map = \"maps.json\"\ncolor = [[0, 0, 0, 0]]\nopacity = [[0, 0]]",
            vec!["transfer: expected either `color` or `color_map`, found both"],
        ),
        (
            "preset = \"CT-Bone\"\ncolor_map_name = \"Red\"",
            vec!["s.toml:5: transfer.color_map_name: expected a `color_map` file"],
        ),
        (
            "color_map = \"maps.json\"\ncolor_map_name = \"Red\"\ncolor_map_range = [5, 1]\nopacity = [[0, 0]]",
            vec!["transfer.color_map_range: expected [lo, hi], finite, lo < hi, found [5, 1]"],
        ),
        (
            "color_map = \"maps.json\"\ncolor_map_name = \"Red\"",
            vec!["transfer: expected `preset` or `color` + `opacity`", "found neither"],
        ),
    ] {
        let e = spec(transfer).unwrap_err();
        assert_has(&e, &want);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
