//! The animation file of `loupe animate`: the scene, a frame rate, and the
//! keyframes, each a saved editing state (none: unedited) seen from a
//! camera, with the time to the next keyframe. Checked as strictly as the
//! scene file, with its field checker and its camera table (unknown keys
//! refused, values range-checked, a [`FieldError`](super::FieldError) naming
//! the file, line and key); README.md (Editing) documents every key. Loading
//! the states is the caller's: only a renderer knows the meshes they are for.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::file::{camera_at, CameraSpec, Checker, RawCamera, SceneError};

/// Frames per second when the file gives none, and the accepted range.
pub const DEFAULT_FPS: f64 = 10.0;
pub const FPS_LIMITS: (f64, f64) = (0.01, 240.0);

#[derive(Clone, Debug, PartialEq)]
pub struct AnimationSpec {
    /// The scene, relative paths already joined to the file's folder.
    pub scene: PathBuf,
    pub fps: f64,
    pub keyframes: Vec<KeyframeSpec>,
    /// The file's name, for messages.
    pub source: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct KeyframeSpec {
    /// A saved editing state; `None`: every selection unedited.
    pub state: Option<PathBuf>,
    /// `None`: the scene's camera.
    pub camera: Option<CameraSpec>,
    /// Seconds to the next keyframe (for the last: how long it is held).
    pub duration_s: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAnimation {
    scene: Option<Spanned<String>>,
    fps: Option<Spanned<f64>>,
    keyframe: Option<Vec<Spanned<RawKeyframe>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKeyframe {
    state: Option<Spanned<String>>,
    duration: Option<Spanned<f64>>,
    camera: Option<RawCamera>,
}

/// Reads and checks an animation file.
pub fn load_animation(path: &Path) -> Result<AnimationSpec, SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read { file: file.clone(), source })?;
    parse_animation(&text, path.parent().unwrap_or(Path::new("")), &file)
}

/// Checks animation text; paths in it are relative to `base_dir`.
pub fn parse_animation(text: &str, base_dir: &Path, name_for_errors: &str) -> Result<AnimationSpec, SceneError> {
    let raw: RawAnimation = toml::from_str(text)
        .map_err(|e| SceneError::Toml { file: name_for_errors.to_string(), source: Box::new(e) })?;
    let cx = Checker { file: name_for_errors, text, base: base_dir };
    let scene = match raw.scene {
        Some(s) if !s.get_ref().trim().is_empty() => base_dir.join(s.get_ref()),
        Some(s) => return Err(cx.at(&s, "scene", "a scene file name", "\"\"").into()),
        None => {
            return Err(cx.error(None, "scene", "the scene file to animate (scene = \"head.toml\")", "none").into())
        }
    };
    let fps = match &raw.fps {
        None => DEFAULT_FPS,
        Some(f) => {
            let (lo, hi) = FPS_LIMITS;
            cx.number(f, "fps", &format!("frames per second in [{lo}, {hi}]"), |x| (lo..=hi).contains(&x))?
        }
    };
    let raw_keys = raw.keyframe.unwrap_or_default();
    if raw_keys.is_empty() {
        return Err(cx.error(None, "keyframe", "at least one [[keyframe]] table", "none").into());
    }
    let mut keyframes = Vec::with_capacity(raw_keys.len());
    for (i, k) in raw_keys.into_iter().enumerate() {
        let key = format!("keyframe[{i}]");
        let k = k.into_inner();
        let state = match k.state {
            None => None,
            Some(s) if s.get_ref().trim().is_empty() => {
                return Err(cx.at(&s, &format!("{key}.state"), "a saved state's file name", "\"\"").into())
            }
            Some(s) => Some(base_dir.join(s.get_ref())),
        };
        let duration_s = match &k.duration {
            None => 1.0,
            Some(d) => cx.number(d, &format!("{key}.duration"), "seconds >= 0", |x| x >= 0.0)?,
        };
        let camera = k.camera.map(|c| camera_at(&cx, Some(c), &format!("{key}.camera"))).transpose()?;
        keyframes.push(KeyframeSpec { state, camera, duration_s });
    }
    Ok(AnimationSpec { scene, fps, keyframes, source: name_for_errors.to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Placement, ViewPreset};

    #[test]
    fn keyframes_are_read_with_their_defaults() {
        let text =
            "scene = \"head.toml\"\nfps = 24\n[[keyframe]]\n[[keyframe]]\nstate = \"cut.lstate\"\nduration = 2.5\n\
                    camera = { view = \"left\", distance = 400 }\n";
        let a = parse_animation(text, Path::new("plans"), "plan.toml").unwrap();
        assert_eq!((a.scene.as_path(), a.fps), (Path::new("plans/head.toml"), 24.0));
        assert_eq!(a.keyframes[0], KeyframeSpec { state: None, camera: None, duration_s: 1.0 });
        assert_eq!(a.keyframes[1].state.as_deref(), Some(Path::new("plans/cut.lstate")));
        assert_eq!(a.keyframes[1].duration_s, 2.5);
        let cam = a.keyframes[1].camera.as_ref().unwrap();
        assert_eq!(cam.placement, Placement::View { view: ViewPreset::Left, distance: Some(400.0) });
    }

    #[test]
    fn bad_files_name_the_key() {
        let cases: &[(&str, &str)] = &[
            ("[[keyframe]]\n", "plan.toml: scene: expected the scene file to animate"),
            ("scene = \"a.toml\"\n", "plan.toml: keyframe: expected at least one [[keyframe]] table"),
            ("scene = \"a.toml\"\nfps = 0\n[[keyframe]]\n", "plan.toml:2: fps: expected frames per second"),
            (
                "scene = \"a.toml\"\n[[keyframe]]\nduration = -1\n",
                "plan.toml:3: keyframe[0].duration: expected seconds >= 0, found -1",
            ),
            (
                "scene = \"a.toml\"\n[[keyframe]]\ncamera = { view = \"up\" }\n",
                "plan.toml:3: keyframe[0].camera.view: expected one of",
            ),
            ("scene = \"a.toml\"\n[[keyframe]]\nstat = \"x\"\n", "unknown field `stat`"),
        ];
        for (text, part) in cases {
            let e = parse_animation(text, Path::new(""), "plan.toml").unwrap_err().to_string();
            assert!(e.contains(part), "{e:?} lacks {part:?}");
        }
    }
}
