//! The stroke file: scripted editing, so the brush can run headless for tests
//! and benchmarks (`loupe render --strokes FILE`). A TOML list of
//! `[[stroke]]` tables; each names its mode, target selection, inside test
//! and lens shape once, then the lens's timestamped poses. The lens table is
//! spelled as in the scene file (`shape`, `radius`, `size`, `height`,
//! `semi_axes`, `path`, `tolerance`), without the placement, which the poses
//! give. README.md (Editing) documents every key.
//!
//! Every table denies unknown keys; every value is checked with the scene
//! file's field checker, and the lens table by the scene file's own lens
//! checker (`scene::lens_shape`), so errors read alike: the file, the line,
//! the key path (`stroke[1].poses[0].t`), what was expected, what was found.

use std::path::Path;

use glam::{DQuat, DVec3};
use serde::Deserialize;
use toml::Spanned;

use super::{EditMode, InsideTest};
use crate::scene::{lens_shape, lens_table, one_of, Checker, Field, FieldError, Lens, Shape};

#[derive(Debug, thiserror::Error)]
pub enum StrokeError {
    #[error("{file}: cannot read the stroke file: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },

    /// Syntax errors, unknown keys and wrong value types: toml's message
    /// gives the line and column and shows the text.
    #[error("{file}: {source}")]
    Toml {
        file: String,
        #[source]
        source: Box<toml::de::Error>,
    },

    /// A value out of range, a missing key, a clash between keys.
    #[error(transparent)]
    Invalid(#[from] FieldError),

    /// A lens OBJ that does not load or is not a closed convex mesh.
    #[error("{file}: {key}: {source}")]
    LensMesh {
        file: String,
        key: String,
        #[source]
        source: Box<crate::mesh::MeshError>,
    },
}

/// Where the lens is at one moment of a stroke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensPose {
    /// Seconds since the stroke began.
    pub t_s: f64,
    /// Patient mm.
    pub center: DVec3,
    pub rotation: DQuat,
}

/// One scripted stroke: the brush applied at each pose in turn.
#[derive(Clone, Debug, PartialEq)]
pub struct Stroke {
    pub mode: EditMode,
    /// The selection whose deformable mesh the brush moves.
    pub selection: u32,
    pub inside_test: InsideTest,
    pub shape: Shape,
    /// At least one; times strictly increasing.
    pub poses: Vec<LensPose>,
}

impl Stroke {
    /// The lens at pose `i`.
    pub fn lens(&self, i: usize) -> Option<Lens> {
        self.poses.get(i).map(|p| Lens { shape: self.shape.clone(), center: p.center, rotation: p.rotation })
    }

    /// The lens at every pose, in order.
    pub fn lenses(&self) -> impl Iterator<Item = Lens> + '_ {
        self.poses.iter().map(|p| Lens { shape: self.shape.clone(), center: p.center, rotation: p.rotation })
    }

    /// The lens at `t_s` seconds: the centre moves linearly between poses
    /// and the rotation turns at a constant rate (slerp); before the first
    /// pose and after the last, the lens stays there. For a brush that is
    /// applied more densely than the poses are written.
    pub fn lens_at(&self, t_s: f64) -> Lens {
        let pose = |p: &LensPose| Lens { shape: self.shape.clone(), center: p.center, rotation: p.rotation };
        let next = self.poses.partition_point(|p| p.t_s <= t_s);
        match (next.checked_sub(1).and_then(|i| self.poses.get(i)), self.poses.get(next)) {
            (Some(a), Some(b)) => {
                let u = ((t_s - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0);
                Lens {
                    shape: self.shape.clone(),
                    center: a.center.lerp(b.center, u),
                    rotation: a.rotation.slerp(b.rotation, u),
                }
            }
            (Some(a), None) => pose(a),
            (None, Some(b)) => pose(b),
            // Unreachable for a parsed stroke, which has a pose.
            (None, None) => Lens { shape: self.shape.clone(), center: DVec3::ZERO, rotation: DQuat::IDENTITY },
        }
    }

    /// From the stroke's start to its last pose (s).
    pub fn duration_s(&self) -> f64 {
        self.poses.last().map_or(0.0, |p| p.t_s)
    }
}

/// Reads and checks a stroke file; OBJ lens paths are relative to its folder.
pub fn load_strokes(path: &Path) -> Result<Vec<Stroke>, StrokeError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| StrokeError::Read { file: file.clone(), source })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_strokes(&text, &base, &file)
}

/// Checks stroke-file text; OBJ lens paths are relative to `base_dir`, and
/// `name_for_errors` names the text in messages.
pub fn parse_strokes(text: &str, base_dir: &Path, name_for_errors: &str) -> Result<Vec<Stroke>, StrokeError> {
    let raw: RawFile = toml::from_str(text)
        .map_err(|e| StrokeError::Toml { file: name_for_errors.to_string(), source: Box::new(e) })?;
    let cx = Checker { file: name_for_errors, text, base: base_dir };
    let strokes = raw.stroke.unwrap_or_default();
    if strokes.is_empty() {
        return Err(cx.error(None, "stroke", "at least one [[stroke]] table", "none").into());
    }
    strokes.into_iter().enumerate().map(|(i, s)| stroke(&cx, base_dir, s, &format!("stroke[{i}]"))).collect()
}

// ---------------------------------------------------------------------------
// The file as serde reads it. Every scalar is `Spanned`, so a range error
// can name its line.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    stroke: Option<Vec<Spanned<RawStroke>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStroke {
    mode: Field<String>,
    selection: Field<i64>,
    inside_test: Field<String>,
    lens: Option<Spanned<RawLens>>,
    poses: Field<Vec<Spanned<RawPose>>>,
}

lens_table! {
    /// A stroke's lens: its shape alone (the poses place it).
    RawLens {}
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPose {
    t: Field<f64>,
    center: Field<Vec<f64>>,
    rotation_deg: Field<Vec<f64>>,
}

// ---------------------------------------------------------------------------
// Checking.

const MODES: [&str; 2] = ["erase", "select"];
const INSIDE_TESTS: [&str; 2] = ["analytic", "depth"];

fn stroke(cx: &Checker, base_dir: &Path, raw: Spanned<RawStroke>, key: &str) -> Result<Stroke, StrokeError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let missing = |name: &str, what: &str| cx.error(Some(span.clone()), &format!("{key}.{name}"), what, "nothing");
    let mode = match &raw.mode {
        None => return Err(missing("mode", &one_of(&MODES)).into()),
        Some(m) => match cx.choice(m, &format!("{key}.mode"), &MODES)? {
            "erase" => EditMode::Erase,
            _ => EditMode::Select,
        },
    };
    let selection = match &raw.selection {
        None => return Err(missing("selection", "a selection id, an integer in 0..=4294967295").into()),
        Some(s) => u32::try_from(*s.get_ref()).map_err(|_| {
            cx.at(s, &format!("{key}.selection"), "a selection id, an integer in 0..=4294967295", s.get_ref())
        })?,
    };
    let inside_test = match &raw.inside_test {
        None => InsideTest::default(),
        Some(m) => match cx.choice(m, &format!("{key}.inside_test"), &INSIDE_TESTS)? {
            "depth" => InsideTest::Depth,
            _ => InsideTest::Analytic,
        },
    };
    let shape = match raw.lens {
        None => return Err(missing("lens", "a lens table, e.g. lens = { shape = \"sphere\", radius = 20 }").into()),
        Some(l) => lens(cx, base_dir, l, &format!("{key}.lens"))?,
    };
    let Some(raw_poses) = raw.poses else {
        return Err(missing("poses", "a list of poses, e.g. poses = [ { t = 0, center = [0, 0, 0] } ]").into());
    };
    if raw_poses.get_ref().is_empty() {
        return Err(cx.at(&raw_poses, &format!("{key}.poses"), "at least one pose", "an empty list").into());
    }
    let mut poses: Vec<LensPose> = Vec::with_capacity(raw_poses.get_ref().len());
    for (i, p) in raw_poses.into_inner().into_iter().enumerate() {
        let pose = pose(cx, p, &format!("{key}.poses[{i}]"), poses.last().map(|q| q.t_s))?;
        poses.push(pose);
    }
    Ok(Stroke { mode, selection, inside_test, shape, poses })
}

fn pose(cx: &Checker, raw: Spanned<RawPose>, key: &str, previous_t: Option<f64>) -> Result<LensPose, FieldError> {
    let span = raw.span();
    let raw = raw.into_inner();
    let t_s = match &raw.t {
        None => return Err(cx.error(Some(span.clone()), &format!("{key}.t"), "a time in seconds", "nothing")),
        Some(t) => {
            let x = *t.get_ref();
            match previous_t {
                _ if !x.is_finite() || x < 0.0 => {
                    return Err(cx.at(t, &format!("{key}.t"), "a finite time in seconds >= 0", x))
                }
                Some(p) if x <= p => {
                    return Err(cx.at(t, &format!("{key}.t"), format!("a time after the previous pose's {p} s"), x))
                }
                _ => x,
            }
        }
    };
    let center = match &raw.center {
        None => {
            return Err(cx.error(
                Some(span),
                &format!("{key}.center"),
                "three finite numbers [x, y, z] (mm)",
                "nothing",
            ))
        }
        Some(c) => cx.point(c, &format!("{key}.center"))?,
    };
    let rotation = match &raw.rotation_deg {
        None => DQuat::IDENTITY,
        Some(r) => cx.rotation_deg(r, &format!("{key}.rotation_deg"))?,
    };
    Ok(LensPose { t_s, center, rotation })
}

fn lens(cx: &Checker, base_dir: &Path, raw: Spanned<RawLens>, key: &str) -> Result<Shape, StrokeError> {
    let spec = lens_shape(cx, &raw.get_ref().shape_keys(), raw.span(), key)?;
    spec.load(base_dir).map_err(|e| StrokeError::LensMesh {
        file: cx.file.to_string(),
        key: format!("{key}.path"),
        source: Box::new(e),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stroke_files_in_tools_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/strokes");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let strokes = load_strokes(&path).unwrap_or_else(|e| panic!("{e}"));
                assert!(!strokes.is_empty(), "{}", path.display());
                n += 1;
            }
        }
        assert!(n >= 1, "no stroke files in {}", dir.display());
    }

    const SAMPLE: &str = r#"
# Dig into the skull from the front, then mark the vessels.
[[stroke]]
mode = "erase"
selection = 0
lens = { shape = "sphere", radius = 20 }
poses = [
  { t = 0, center = [0, -80, 10] },
  { t = 0.5, center = [0, -70, 10] },
  { t = 1.0, center = [10, -70, 10], rotation_deg = [0, 0, 90] },
]

[[stroke]]
mode = "select"
selection = 2
inside_test = "depth"
poses = [{ t = 0.25, center = [1.5, 2, 3], rotation_deg = [90, 0, 0] }]

[stroke.lens]
shape = "box"
size = [10, 20, 30]
"#;

    fn parse(text: &str) -> Result<Vec<Stroke>, StrokeError> {
        parse_strokes(text, Path::new("."), "cut.toml")
    }

    fn err(text: &str) -> String {
        match parse(text) {
            Ok(s) => panic!("expected an error for\n{text}\ngot {s:?}"),
            Err(e) => e.to_string(),
        }
    }

    fn assert_has(msg: &str, parts: &[&str]) {
        for p in parts {
            assert!(msg.contains(p), "message\n  {msg}\nlacks\n  {p}");
        }
    }

    #[test]
    fn a_stroke_file_parses() {
        let s = parse(SAMPLE).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].mode, s[0].selection, s[0].inside_test), (EditMode::Erase, 0, InsideTest::Analytic));
        assert_eq!(s[0].shape, Shape::Sphere { radius: 20.0 });
        assert_eq!(s[0].poses.len(), 3);
        assert_eq!(
            s[0].poses[1],
            LensPose { t_s: 0.5, center: DVec3::new(0.0, -70.0, 10.0), rotation: DQuat::IDENTITY }
        );
        assert!((s[0].poses[2].rotation * DVec3::X - DVec3::Y).length() < 1e-12);
        assert_eq!(s[0].duration_s(), 1.0);
        assert_eq!((s[1].mode, s[1].selection, s[1].inside_test), (EditMode::Select, 2, InsideTest::Depth));
        assert_eq!(s[1].shape, Shape::Box { half_size: DVec3::new(5.0, 10.0, 15.0) });
        assert_eq!(s[1].poses[0].center, DVec3::new(1.5, 2.0, 3.0));
        // Angles mean what they mean on the command line.
        let cli = crate::scene::parse_lens_arg("box:10,20,30@1.5,2,3/90,0,0").unwrap();
        assert_eq!(s[1].lens(0).unwrap(), cli);
        assert_eq!(s[1].lenses().count(), 1);
        assert!(s[1].lens(1).is_none());
        let cyl = parse(
            "[[stroke]]\nmode = \"erase\"\nselection = 4294967295\nlens = { shape = \"cylinder\", radius = 2, height = 6 }\n\
             poses = [{ t = 0, center = [0, 0, 0] }]\n[[stroke]]\nmode = \"erase\"\nselection = 1\n\
             lens = { shape = \"ellipsoid\", semi_axes = [1, 2, 3] }\nposes = [{ t = 0, center = [0, 0, 0] }]\n",
        )
        .unwrap();
        assert_eq!(cyl[0].selection, u32::MAX);
        assert_eq!(cyl[0].shape, Shape::Cylinder { radius: 2.0, half_height: 3.0 });
        assert_eq!(cyl[1].shape, Shape::Ellipsoid { semi_axes: DVec3::new(1.0, 2.0, 3.0) });
    }

    #[test]
    fn the_lens_moves_between_poses() {
        let s = &parse(SAMPLE).unwrap()[0];
        assert_eq!(s.lens_at(-1.0).center, DVec3::new(0.0, -80.0, 10.0));
        assert_eq!(s.lens_at(0.25).center, DVec3::new(0.0, -75.0, 10.0));
        assert_eq!(s.lens_at(0.5), s.lens(1).unwrap());
        let r = s.lens_at(0.75).rotation * DVec3::X;
        assert!((r - DVec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-12, "{r}");
        assert_eq!(s.lens_at(9.0), s.lens(2).unwrap());
    }

    #[test]
    fn an_obj_lens_loads_relative_to_the_file() {
        let dir = std::env::temp_dir().join(format!("loupe-strokes-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("lenses")).unwrap();
        let cube = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
                    f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
        std::fs::write(dir.join("lenses/cube.obj"), cube).unwrap();
        let text =
            "[[stroke]]\nmode = \"erase\"\nselection = 0\nlens = { shape = \"obj\", path = \"lenses/cube.obj\" }\n\
                    poses = [{ t = 0, center = [0, 0, 0] }]\n";
        let file = dir.join("s.toml");
        std::fs::write(&file, text).unwrap();
        let s = load_strokes(&file).unwrap();
        let Shape::Convex { planes, .. } = &s[0].shape else { panic!("expected a convex lens, got {:?}", s[0].shape) };
        assert_eq!(planes.len(), 6);
        assert!(s[0].shape.contains_local(DVec3::splat(0.9)) && !s[0].shape.contains_local(DVec3::splat(1.1)));
        std::fs::write(&file, text.replace("cube.obj", "none.obj")).unwrap();
        let msg = load_strokes(&file).unwrap_err().to_string();
        assert_has(&msg, &[&file.display().to_string(), "stroke[0].lens.path", "none.obj"]);
        let msg = load_strokes(&dir.join("missing.toml")).unwrap_err().to_string();
        assert_has(&msg, &["missing.toml: cannot read the stroke file"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    const HEAD: &str = "[[stroke]]\nmode = \"erase\"\nselection = 0\n";
    const SPHERE: &str = "lens = { shape = \"sphere\", radius = 5 }\n";
    const POSES: &str = "poses = [{ t = 0, center = [0, 0, 0] }]\n";

    #[test]
    fn stroke_errors() {
        let cases: &[(String, &[&str])] = &[
            (String::new(), &["cut.toml: stroke: expected at least one [[stroke]] table, found none"]),
            ("title = \"x\"\n".into(), &["cut.toml: ", "unknown field", "title"]),
            (format!("{HEAD}{SPHERE}{POSES}speed = 2\n"), &["unknown field", "speed", "line 6"]),
            (
                format!("[[stroke]]\nselection = 0\n{SPHERE}{POSES}"),
                &["cut.toml:1: stroke[0].mode: expected \"erase\" or \"select\", found nothing"],
            ),
            (
                format!("[[stroke]]\nmode = \"paint\"\nselection = 0\n{SPHERE}{POSES}"),
                &["cut.toml:2: stroke[0].mode: expected \"erase\" or \"select\", found \"paint\""],
            ),
            (
                format!("[[stroke]]\nmode = \"erase\"\n{SPHERE}{POSES}"),
                &["cut.toml:1: stroke[0].selection: expected a selection id, an integer in 0..=4294967295, found nothing"],
            ),
            (
                format!("[[stroke]]\nmode = \"erase\"\nselection = -1\n{SPHERE}{POSES}"),
                &["cut.toml:3: stroke[0].selection: expected a selection id", "found -1"],
            ),
            (
                format!("[[stroke]]\nmode = \"erase\"\nselection = 4294967296\n{SPHERE}{POSES}"),
                &["cut.toml:3: stroke[0].selection", "found 4294967296"],
            ),
            (format!("[[stroke]]\nmode = \"erase\"\nselection = 1.5\n{SPHERE}{POSES}"), &["line 3", "expected i64"]),
            (
                format!("{HEAD}inside_test = \"exact\"\n{SPHERE}{POSES}"),
                &["cut.toml:4: stroke[0].inside_test: expected \"analytic\" or \"depth\", found \"exact\""],
            ),
            (format!("{HEAD}{POSES}"), &["cut.toml:1: stroke[0].lens: expected a lens table", "found nothing"]),
            (format!("{HEAD}{SPHERE}"), &["cut.toml:1: stroke[0].poses: expected a list of poses", "found nothing"]),
            (format!("{HEAD}{SPHERE}poses = []\n"), &["cut.toml:5: stroke[0].poses: expected at least one pose, found an empty list"]),
            (
                format!("{HEAD}{SPHERE}poses = [{{ center = [0, 0, 0] }}]\n"),
                &["cut.toml:5: stroke[0].poses[0].t: expected a time in seconds, found nothing"],
            ),
            (
                format!("{HEAD}{SPHERE}poses = [{{ t = -1, center = [0, 0, 0] }}]\n"),
                &["cut.toml:5: stroke[0].poses[0].t: expected a finite time in seconds >= 0, found -1"],
            ),
            (
                format!("{HEAD}{SPHERE}poses = [{{ t = nan, center = [0, 0, 0] }}]\n"),
                &["stroke[0].poses[0].t: expected a finite time in seconds >= 0, found NaN"],
            ),
            (
                format!("{HEAD}{SPHERE}poses = [\n  {{ t = 1, center = [0, 0, 0] }},\n  {{ t = 1, center = [0, 0, 1] }},\n]\n"),
                &["cut.toml:7: stroke[0].poses[1].t: expected a time after the previous pose's 1 s, found 1"],
            ),
            (
                format!("{HEAD}{SPHERE}poses = [{{ t = 0 }}]\n"),
                &["cut.toml:5: stroke[0].poses[0].center: expected three finite numbers [x, y, z] (mm), found nothing"],
            ),
            (
                format!("{HEAD}{SPHERE}poses = [{{ t = 0, center = [0, inf, 0] }}]\n"),
                &["stroke[0].poses[0].center: expected three finite numbers [x, y, z] (mm), found [0, inf, 0]"],
            ),
            (
                format!("{HEAD}{SPHERE}poses = [{{ t = 0, center = [0, 0, 0], rotation_deg = [1, 2] }}]\n"),
                &["cut.toml:5: stroke[0].poses[0].rotation_deg: expected three finite angles [rx, ry, rz] (degrees), found [1, 2]"],
            ),
            (
                format!("{HEAD}{SPHERE}poses = [{{ t = 0, center = [0, 0, 0], radius = 3 }}]\n"),
                &["unknown field", "radius", "line 5"],
            ),
            (
                format!("{HEAD}{SPHERE}{POSES}[[stroke]]\nmode = \"select\"\nselection = 1\n{SPHERE}poses = [{{ t = 0, center = [0, 0] }}]\n"),
                &["cut.toml:10: stroke[1].poses[0].center", "found [0, 0]"],
            ),
        ];
        for (text, parts) in cases {
            assert_has(&err(text), parts);
        }
    }

    #[test]
    fn lens_errors() {
        let lens = |l: &str| err(&format!("{HEAD}lens = {{ {l} }}\n{POSES}"));
        let cases: &[(&str, &[&str])] = &[
            ("radius = 5", &["cut.toml:4: stroke[0].lens.shape: expected one of \"sphere\", \"box\", \"cylinder\", \"ellipsoid\", \"obj\", found nothing"]),
            ("shape = \"cone\"", &["cut.toml:4: stroke[0].lens.shape: expected one of \"sphere\"", "found \"cone\""]),
            ("shape = \"sphere\"", &["stroke[0].lens.radius: expected a positive number (mm) for shape = \"sphere\", found nothing"]),
            ("shape = \"sphere\", radius = -1", &["cut.toml:4: stroke[0].lens.radius: expected a positive number, found -1"]),
            ("shape = \"sphere\", radius = inf", &["stroke[0].lens.radius: expected a positive number, found inf"]),
            ("shape = \"sphere\", radius = 3, size = [1, 1, 1]", &["stroke[0].lens.size: expected no `size` for shape = \"sphere\" (it takes radius)"]),
            ("shape = \"box\", size = [1, 0, 1]", &["stroke[0].lens.size: expected three positive numbers (mm), found [1, 0, 1]"]),
            ("shape = \"box\"", &["stroke[0].lens.size: expected three positive numbers (mm) for shape = \"box\", found nothing"]),
            ("shape = \"box\", radius = 1", &["stroke[0].lens.radius: expected no `radius` for shape = \"box\" (it takes size)"]),
            ("shape = \"cylinder\", radius = 1", &["stroke[0].lens.height: expected a positive number (mm) for shape = \"cylinder\""]),
            ("shape = \"cylinder\", radius = 1, height = 0", &["stroke[0].lens.height: expected a positive number, found 0"]),
            ("shape = \"ellipsoid\", semi_axes = [1, 2]", &["stroke[0].lens.semi_axes: expected three positive numbers (mm), found [1, 2]"]),
            ("shape = \"obj\"", &["stroke[0].lens.path: expected an OBJ file name for shape = \"obj\", found nothing"]),
            ("shape = \"obj\", path = \"\"", &["stroke[0].lens.path: expected an OBJ file name, found \"\""]),
            ("shape = \"obj\", path = \"a.obj\", tolerance = -1", &["stroke[0].lens.tolerance: expected a number >= 0 (mm), found -1"]),
            ("shape = \"sphere\", radius = 1, tolerance = 1", &["stroke[0].lens.tolerance: expected no `tolerance`"]),
            ("shape = \"sphere\", radius = 1, center = [0, 0, 0]", &["unknown field", "center", "line 4"]),
            ("shape = \"sphere\", radius = \"big\"", &["line 4", "invalid type"]),
        ];
        for (body, parts) in cases {
            assert_has(&lens(body), parts);
        }
        // The lens as a sub-table, with a line per key.
        let sub = format!("{HEAD}{POSES}[stroke.lens]\nshape = \"box\"\nsize = [1, 2, -3]\n");
        assert_has(&err(&sub), &["cut.toml:7: stroke[0].lens.size: expected three positive numbers"]);
    }
}
