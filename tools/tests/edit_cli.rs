//! End-to-end tests of editing from the command line: `loupe render
//! --strokes` with undo and saved states, and `loupe animate`, on a small
//! phantom scene with the validation layer on; and the errors for strokes
//! that do not fit the scene.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn loupe(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_loupe"))
        .args(args)
        .env("LOUPE_VALIDATION", "1")
        .output()
        .expect("running the loupe binary");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    println!("$ loupe {}\n{stdout}{stderr}", args.join(" "));
    assert!(!stderr.contains("validation:"), "the validation layer reported messages");
    out
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-edit-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

const SCENE: &str = r#"
[image]
width = 48
height = 48

[dataset]
phantom = { dims = [48, 48, 48], spacing = [4, 4, 4] }

[transfer]
color = [[0, 0, 0, 0], [0.2, 0.85, 0.55, 0.5], [1, 0.95, 0.93, 0.88]]
opacity = [[0, 0], [0.12, 0], [0.19, 0.01], [1, 0.05]]

[[selection]]
name = "cut"
mode = "erase"
vertices = 8000

[[region]]
name = "brush"
lens = { shape = "sphere", radius = 30, center = [0, -75, 0] }
transfer = { color = [[0, 0, 0, 0], [0.2, 0.85, 0.55, 0.5], [1, 0.95, 0.93, 0.88]], opacity = [[0, 0], [0.12, 0], [0.19, 0.01], [1, 0.05]] }
"#;

const STROKES: &str = r#"
[[stroke]]
mode = "erase"
selection = 0
lens = { shape = "sphere", radius = 30 }
poses = [{ t = 0.0, center = [-20, -80, 0] }, { t = 0.5, center = [0, -75, 10] }]

[[stroke]]
mode = "erase"
selection = 0
inside_test = "depth"
lens = { shape = "sphere", radius = 30 }
poses = [{ t = 0, center = [20, -75, 0] }]
"#;

fn write(d: &Path, name: &str, text: &str) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn strokes_undo_saved_states_and_animation() {
    let d = dir("strokes");
    let scene = write(&d, "scene.toml", SCENE);
    let strokes = write(&d, "strokes.toml", STROKES);
    let (plain, cut, undone, loaded) = (d.join("plain.png"), d.join("cut.png"), d.join("undone.png"), d.join("l.png"));
    let state = d.join("cut.lstate");
    assert!(loupe(&["render", s(&scene), "-o", s(&plain), "--frames", "1"]).status.success());
    let out = loupe(&[
        "render",
        s(&scene),
        "-o",
        s(&cut),
        "--frames",
        "1",
        "--strokes",
        s(&strokes),
        "--save-state",
        s(&state),
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("stroke[0] (erase on selection 0, analytic test, 2 poses)"), "{text}");
    assert!(text.contains("stroke[1] (erase on selection 0, depth test, 1 poses)"), "{text}");
    assert!(std::fs::metadata(&state).unwrap().len() > 24);
    let args = ["--frames", "1", "--strokes", s(&strokes), "--undo", "2"];
    assert!(loupe(&[&["render", s(&scene), "-o", s(&undone)][..], &args[..]].concat()).status.success());
    assert!(loupe(&["render", s(&scene), "-o", s(&loaded), "--frames", "1", "--load-state", s(&state)])
        .status
        .success());
    let bytes = |p: &Path| std::fs::read(p).unwrap();
    assert_ne!(bytes(&plain), bytes(&cut), "the strokes changed nothing");
    assert_eq!(bytes(&plain), bytes(&undone), "undoing every stroke did not restore the image");
    assert_eq!(bytes(&cut), bytes(&loaded), "the saved state does not render as the strokes did");

    // The animation from the unedited phantom to the saved cut.
    let anim = write(
        &d,
        "anim.toml",
        "scene = \"scene.toml\"\nfps = 4\n[[keyframe]]\nduration = 0.5\n[[keyframe]]\nstate = \"cut.lstate\"\nduration = 0\n",
    );
    let frames = d.join("frames");
    let out = loupe(&["animate", s(&anim), "-o", s(&frames)]);
    assert!(out.status.success());
    let names: Vec<String> = {
        let mut v: Vec<String> =
            std::fs::read_dir(&frames).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        v.sort();
        v
    };
    assert_eq!(names, ["frame-00000.png", "frame-00001.png", "frame-00002.png"]);
    assert_eq!(bytes(&frames.join("frame-00000.png")), bytes(&plain), "the first frame is the first keyframe");
    assert_eq!(bytes(&frames.join("frame-00002.png")), bytes(&cut), "the last frame is the last keyframe");
    let middle = bytes(&frames.join("frame-00001.png"));
    assert!(middle != bytes(&plain) && middle != bytes(&cut), "the middle frame is a transition");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn strokes_that_do_not_fit_the_scene_are_refused() {
    let d = dir("errors");
    let scene = write(&d, "scene.toml", SCENE);
    let out = d.join("x.png");
    let cases = [
        (
            STROKES.replace("selection = 0\ninside_test", "selection = 3\ninside_test"),
            "stroke[1].selection: expected a selection of the scene (0..1), found 3",
        ),
        (
            STROKES.replacen("mode = \"erase\"", "mode = \"select\"", 1),
            "stroke[0].mode: expected erase (selection 0 \"cut\" is an erase selection), found select",
        ),
        (
            STROKES.replace("radius = 30 }\nposes = [{ t = 0, center", "radius = 10 }\nposes = [{ t = 0, center"),
            "stroke[1]: the depth inside test reads the brush's depth from the pre-pass",
        ),
    ];
    for (i, (text, expected)) in cases.iter().enumerate() {
        let strokes = write(&d, &format!("strokes{i}.toml"), text);
        let o = loupe(&["render", s(&scene), "-o", s(&out), "--strokes", s(&strokes)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(expected) && err.contains(s(&strokes)), "{err:?} lacks {expected:?}");
        assert!(!out.exists(), "a failed run wrote an image");
    }
    // Editing flags on a scene without selections.
    let bare = write(
        &d,
        "bare.toml",
        &SCENE.replace("[[selection]]\nname = \"cut\"\nmode = \"erase\"\nvertices = 8000\n", ""),
    );
    let strokes = write(&d, "ok.toml", STROKES);
    let o = loupe(&["render", s(&bare), "-o", s(&out), "--strokes", s(&strokes)]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("has no [[selection]] to edit"));
    std::fs::remove_dir_all(&d).ok();
}
