//! Keyframes and animation: a keyframe is a saved editing state and a camera
//! pose; a sequence of them, each with the time to the next, becomes the
//! list of frames an animation renders at a given frame rate. Between two
//! keyframes, vertex positions and the camera's eye and target move
//! linearly and its up direction turns at a constant rate (slerp); discrete
//! settings (projection, near plane, selection modes) are those of the
//! earlier keyframe. Both endpoints are exact: t = 0 gives the first
//! keyframe's bits, t = 1 the second's.

use glam::DVec3;

use super::state::{State, StateError};
use super::EditMode;
use crate::scene::Camera;

/// Most frames one animation may have (a day at 10 frames per second).
pub const MAX_FRAMES: usize = 1_000_000;

#[derive(Debug, thiserror::Error)]
pub enum KeyframeError {
    #[error("keyframes: expected at least one keyframe, found none")]
    Empty,

    #[error("keyframe {index}: duration: expected a finite number of seconds >= 0, found {found}")]
    Duration { index: usize, found: f64 },

    #[error("keyframe {index}: selections: expected those of keyframe 0 ({expected}), found {found}")]
    Selections { index: usize, expected: String, found: String },

    #[error("frame rate: expected a finite number of frames per second > 0, found {found}")]
    FrameRate { found: f64 },

    #[error(
        "animation: {duration_s} s at {fps} frames per second makes {frames} frames; expected at most {MAX_FRAMES}"
    )]
    TooManyFrames { duration_s: f64, fps: f64, frames: f64 },

    #[error("positions: the two keyframes hold {a} and {b} vertices; expected the same count")]
    Length { a: usize, b: usize },

    #[error("selection {id}: expected its original mesh's positions, found none among the {given} given")]
    NoOriginal { id: u32, given: usize },

    #[error("selection {id}: the later keyframe has no such selection")]
    MissingSelection { id: u32 },

    #[error(transparent)]
    State(#[from] StateError),
}

/// A saved state seen from a camera, and how long the animation takes
/// from it to the next keyframe (for the last: how long it is held).
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframe {
    pub state: State,
    pub camera: Camera,
    pub duration_s: f64,
}

/// One selection of an interpolated frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionFrame {
    pub id: u32,
    pub mode: EditMode,
    pub positions: Vec<[f32; 3]>,
}

/// What to render for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub camera: Camera,
    pub selections: Vec<SelectionFrame>,
}

/// Where frame `index` of an animation lies: at `time_s`, a fraction `t`
/// of the way from keyframe `from` to keyframe `to`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTime {
    pub index: usize,
    pub time_s: f64,
    pub from: usize,
    pub to: usize,
    pub t: f64,
}

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// `a` moved a fraction `t` of the way to `b`, into `out` (replacing what
/// it held). The arithmetic is in f64, so a vertex moves monotonically
/// with `t`; t <= 0 copies `a` and t >= 1 copies `b` bit for bit.
pub fn interpolate_positions(
    a: &[[f32; 3]],
    b: &[[f32; 3]],
    t: f64,
    out: &mut Vec<[f32; 3]>,
) -> Result<(), KeyframeError> {
    if a.len() != b.len() {
        return Err(KeyframeError::Length { a: a.len(), b: b.len() });
    }
    out.clear();
    if t.is_nan() || t <= 0.0 {
        out.extend_from_slice(a);
    } else if t >= 1.0 {
        out.extend_from_slice(b);
    } else {
        out.extend(a.iter().zip(b).map(|(p, q)| [0, 1, 2].map(|c| lerp(p[c] as f64, q[c] as f64, t) as f32)));
    }
    Ok(())
}

/// Turns direction `a` towards `b` at a constant angular rate; the result
/// is a unit vector. Opposite directions turn about `hint` (made
/// perpendicular to `a`), so the path is defined and free of NaN.
fn slerp_direction(a: DVec3, b: DVec3, t: f64, hint: DVec3) -> DVec3 {
    let (Some(ua), Some(ub)) = (a.try_normalize(), b.try_normalize()) else {
        return a.lerp(b, t).try_normalize().unwrap_or(DVec3::Y);
    };
    let cos = ua.dot(ub).clamp(-1.0, 1.0);
    if cos > 1.0 - 1e-12 {
        return ua.lerp(ub, t).normalize();
    }
    if cos < -1.0 + 1e-12 {
        let mut perp = hint - ua * hint.dot(ua);
        if perp.length_squared() < 1e-20 {
            perp = ua.any_orthonormal_vector();
        }
        let perp = perp.normalize();
        let angle = std::f64::consts::PI * t;
        return (ua * angle.cos() + perp * angle.sin()).normalize();
    }
    let theta = cos.acos();
    ((ua * ((1.0 - t) * theta).sin() + ub * (t * theta).sin()) / theta.sin()).normalize()
}

/// The camera a fraction `t` of the way from `a` to `b`: eye and target
/// linear, up turned at a constant rate; projection and near plane are
/// `a`'s. t <= 0 gives `a`; t >= 1 gives `b`'s eye, target and up exactly.
pub fn interpolate_camera(a: &Camera, b: &Camera, t: f64) -> Camera {
    if t.is_nan() || t <= 0.0 {
        return *a;
    }
    if t >= 1.0 {
        return Camera { eye: b.eye, target: b.target, up: b.up, ..*a };
    }
    Camera {
        eye: a.eye.lerp(b.eye, t),
        target: a.target.lerp(b.target, t),
        up: slerp_direction(a.up, b.up, t, a.target - a.eye),
        ..*a
    }
}

/// The frame a fraction `t` of the way from keyframe `a` to `b`.
/// `originals` gives each selection's original mesh positions, on which
/// the saved states are built.
pub fn interpolate(
    a: &Keyframe,
    b: &Keyframe,
    t: f64,
    originals: &[(u32, &[[f32; 3]])],
) -> Result<Frame, KeyframeError> {
    let mut selections = Vec::with_capacity(a.state.selections().len());
    let (mut pa, mut pb) = (Vec::new(), Vec::new());
    for sa in a.state.selections() {
        let id = sa.id();
        let sb = b.state.selection(id).ok_or(KeyframeError::MissingSelection { id })?;
        let original = originals
            .iter()
            .find(|(o, _)| *o == id)
            .map(|(_, p)| *p)
            .ok_or(KeyframeError::NoOriginal { id, given: originals.len() })?;
        sa.write_positions(original, &mut pa)?;
        sb.write_positions(original, &mut pb)?;
        let mut positions = Vec::new();
        interpolate_positions(&pa, &pb, t, &mut positions)?;
        selections.push(SelectionFrame { id, mode: sa.mode(), positions });
    }
    Ok(Frame { camera: interpolate_camera(&a.camera, &b.camera, t), selections })
}

fn describe(state: &State) -> String {
    let mut v: Vec<String> = state
        .selections()
        .iter()
        .map(|s| format!("{} ({} vertices, mesh hash {:#018x})", s.id(), s.vertex_count(), s.mesh_hash()))
        .collect();
    v.sort();
    if v.is_empty() {
        "no selections".into()
    } else {
        format!("selections {}", v.join(", "))
    }
}

/// Keyframes in playing order, checked: at least one, durations finite and
/// >= 0, every state made for the same meshes.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    keyframes: Vec<Keyframe>,
    /// When each keyframe is reached (s); the first at 0.
    starts: Vec<f64>,
    duration_s: f64,
}

impl Sequence {
    pub fn new(keyframes: Vec<Keyframe>) -> Result<Sequence, KeyframeError> {
        let Some(first) = keyframes.first() else { return Err(KeyframeError::Empty) };
        let mut expected = first.state.expected();
        expected.sort_by_key(|e| e.id);
        let mut starts = Vec::with_capacity(keyframes.len());
        let mut clock = 0.0;
        for (index, k) in keyframes.iter().enumerate() {
            if !(k.duration_s.is_finite() && k.duration_s >= 0.0) {
                return Err(KeyframeError::Duration { index, found: k.duration_s });
            }
            let mut found = k.state.expected();
            found.sort_by_key(|e| e.id);
            if found != expected {
                return Err(KeyframeError::Selections {
                    index,
                    expected: describe(&first.state),
                    found: describe(&k.state),
                });
            }
            starts.push(clock);
            clock += k.duration_s;
        }
        if !clock.is_finite() {
            return Err(KeyframeError::Duration { index: keyframes.len() - 1, found: clock });
        }
        Ok(Sequence { keyframes, starts, duration_s: clock })
    }

    pub fn keyframes(&self) -> &[Keyframe] {
        &self.keyframes
    }

    /// The animation's length (s): every keyframe's duration, the last's hold included.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// When keyframe `index` is reached (s).
    pub fn start_s(&self, index: usize) -> Option<f64> {
        self.starts.get(index).copied()
    }

    /// Where the animation is at `time_s` (clamped to its length). A
    /// keyframe of duration 0 is a cut: its time shows the next keyframe.
    pub fn locate(&self, index: usize, time_s: f64) -> FrameTime {
        let time_s = if time_s.is_nan() { 0.0 } else { time_s.clamp(0.0, self.duration_s) };
        let last = self.keyframes.len() - 1;
        let from = self.starts.partition_point(|&s| s <= time_s).saturating_sub(1);
        if from >= last {
            return FrameTime { index, time_s, from: last, to: last, t: 0.0 };
        }
        // `from` is the last keyframe reached, so its duration is > 0.
        let t = ((time_s - self.starts[from]) / self.keyframes[from].duration_s).clamp(0.0, 1.0);
        FrameTime { index, time_s, from, to: from + 1, t }
    }

    /// The frames of the animation at `fps`: frame k at k / fps, and the
    /// last one at the end exactly, so the first frame is the first
    /// keyframe and the last frame is the last keyframe, as they are.
    pub fn frames(&self, fps: f64) -> Result<Vec<FrameTime>, KeyframeError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(KeyframeError::FrameRate { found: fps });
        }
        // The slack keeps a length that is a whole number of frames up to
        // rounding from gaining a frame a rounding error after the last.
        let intervals = (self.duration_s * fps - 1e-9).ceil().max(0.0);
        if intervals.is_nan() || intervals >= MAX_FRAMES as f64 {
            return Err(KeyframeError::TooManyFrames { duration_s: self.duration_s, fps, frames: intervals + 1.0 });
        }
        let n = intervals as usize + 1;
        Ok((0..n)
            .map(|k| {
                let time = if k + 1 == n { self.duration_s } else { k as f64 / fps };
                self.locate(k, time)
            })
            .collect())
    }

    /// The camera of a frame.
    pub fn camera_at(&self, f: &FrameTime) -> Camera {
        interpolate_camera(&self.keyframes[f.from].camera, &self.keyframes[f.to].camera, f.t)
    }

    /// The frame to render at `f` (from [`frames`](Self::frames) or
    /// [`locate`](Self::locate)); `originals` as for [`interpolate`].
    pub fn frame(&self, f: &FrameTime, originals: &[(u32, &[[f32; 3]])]) -> Result<Frame, KeyframeError> {
        let last = self.keyframes.len() - 1;
        interpolate(&self.keyframes[f.from.min(last)], &self.keyframes[f.to.min(last)], f.t, originals)
    }
}

#[cfg(test)]
mod tests {
    use super::super::state::SelectionState;
    use super::super::test_rng::{Rng, TestValues};
    use super::*;
    use crate::scene::Projection;

    fn bits(v: &[[f32; 3]]) -> Vec<[u32; 3]> {
        v.iter().map(|p| p.map(f32::to_bits)).collect()
    }

    fn camera(eye: [f64; 3], target: [f64; 3], up: [f64; 3], fov: f64) -> Camera {
        Camera {
            eye: DVec3::from_array(eye),
            target: DVec3::from_array(target),
            up: DVec3::from_array(up),
            projection: Projection::Perspective { fov_y_deg: fov },
            near: 0.5,
        }
    }

    /// Positions on a sane scale (the brush moves vertices by millimetres).
    fn buffer(rng: &mut Rng, n: usize) -> Vec<[f32; 3]> {
        (0..n).map(|_| [0; 3].map(|_| (rng.next_u64() % 2_000_000) as f32 * 1e-3 - 1000.0)).collect()
    }

    #[test]
    fn position_endpoints_are_exact_and_the_path_monotone() {
        let mut rng = Rng(4);
        // Any finite values, -0.0 and subnormals included, for the endpoints.
        let a = rng.buffer(300);
        let b = rng.buffer(300);
        let mut out = Vec::new();
        interpolate_positions(&a, &b, 0.0, &mut out).unwrap();
        assert_eq!(bits(&out), bits(&a));
        interpolate_positions(&a, &b, 1.0, &mut out).unwrap();
        assert_eq!(bits(&out), bits(&b));
        interpolate_positions(&a, &b, -3.0, &mut out).unwrap();
        assert_eq!(bits(&out), bits(&a));
        interpolate_positions(&a, &b, 7.0, &mut out).unwrap();
        assert_eq!(bits(&out), bits(&b));
        assert!(matches!(
            interpolate_positions(&a, &b[..2], 0.5, &mut out),
            Err(KeyframeError::Length { a: 300, b: 2 })
        ));

        let a = buffer(&mut rng, 300);
        let b = buffer(&mut rng, 300);
        interpolate_positions(&[[0.0, -4.0, 1.0]], &[[2.0, 4.0, 1.0]], 0.5, &mut out).unwrap();
        assert_eq!(out, vec![[1.0, 0.0, 1.0]]);
        let mut prev = a.clone();
        for step in 1..=64 {
            interpolate_positions(&a, &b, step as f64 / 64.0, &mut out).unwrap();
            for ((p, q), (x, y)) in prev.iter().zip(&out).zip(a.iter().zip(&b)) {
                for c in 0..3 {
                    let (lo, hi) = if x[c] <= y[c] { (p[c], q[c]) } else { (q[c], p[c]) };
                    assert!(lo <= hi, "step {step}: {} then {} between {} and {}", p[c], q[c], x[c], y[c]);
                }
            }
            prev = out.clone();
        }
        assert_eq!(bits(&prev), bits(&b));
    }

    #[test]
    fn camera_endpoints_midpoints_and_up() {
        let a = camera([0.0, -100.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 30.0);
        let b = camera([100.0, 0.0, 50.0], [10.0, 10.0, 10.0], [3.0, 0.0, 0.0], 60.0);
        assert_eq!(interpolate_camera(&a, &b, 0.0), a);
        let end = interpolate_camera(&a, &b, 1.0);
        assert_eq!((end.eye, end.target, end.up), (b.eye, b.target, b.up));
        assert_eq!((end.projection, end.near), (a.projection, a.near));
        let mid = interpolate_camera(&a, &b, 0.5);
        assert_eq!(mid.eye, DVec3::new(50.0, -50.0, 25.0));
        assert_eq!(mid.target, DVec3::new(5.0, 5.0, 5.0));
        assert!((mid.up - DVec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-12, "{}", mid.up);
        assert_eq!(mid.projection, Projection::Perspective { fov_y_deg: 30.0 });
        // Constant rate: a quarter of the way turns a quarter of 90°.
        let q = interpolate_camera(&a, &b, 0.25).up;
        assert!((q.angle_between(DVec3::Z).to_degrees() - 22.5).abs() < 1e-9);
        // Opposite ups turn through a direction perpendicular to both, no NaN.
        let c = camera([0.0, -100.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 30.0);
        for k in 1..10 {
            let up = interpolate_camera(&a, &c, k as f64 / 10.0).up;
            assert!(up.is_finite() && (up.length() - 1.0).abs() < 1e-12, "{up}");
            assert!((up.angle_between(DVec3::Z).to_degrees() - 18.0 * k as f64).abs() < 1e-9);
        }
        let half = interpolate_camera(&a, &c, 0.5).up;
        assert!(half.dot(DVec3::Z).abs() < 1e-12, "{half}");
        // A zero up does not produce NaN.
        let z = camera([0.0; 3], [0.0, 1.0, 0.0], [0.0; 3], 30.0);
        assert!(interpolate_camera(&z, &a, 0.5).up.is_finite());
    }

    struct Scene {
        original: Vec<[f32; 3]>,
        indices: Vec<u32>,
    }

    impl Scene {
        fn keyframe(&self, current: &[[f32; 3]], camera: Camera, duration_s: f64) -> Keyframe {
            let s = SelectionState::capture(4, EditMode::Erase, &self.original, &self.indices, current).unwrap();
            Keyframe { state: State::new(vec![s]).unwrap(), camera, duration_s }
        }
    }

    fn scene() -> (Scene, Vec<Vec<[f32; 3]>>) {
        let mut rng = Rng(8);
        let original = buffer(&mut rng, 100);
        let indices = (0..99).collect();
        let mut states = vec![original.clone()];
        for k in 0..3 {
            let mut s = states.last().unwrap().clone();
            for v in s.iter_mut().skip(k * 10).take(30) {
                v[2] -= 5.0;
            }
            states.push(s);
        }
        (Scene { original, indices }, states)
    }

    #[test]
    fn frames_hit_the_keyframes_and_time_is_monotone() {
        let (scene, states) = scene();
        let cams: Vec<Camera> =
            (0..4).map(|k| camera([k as f64 * 10.0, -100.0, 0.0], [0.0; 3], [0.0, 0.0, 1.0], 30.0)).collect();
        let keys = vec![
            scene.keyframe(&states[0], cams[0], 1.0),
            scene.keyframe(&states[1], cams[1], 0.5),
            scene.keyframe(&states[2], cams[2], 0.0),
            scene.keyframe(&states[3], cams[3], 0.25),
        ];
        let seq = Sequence::new(keys).unwrap();
        assert_eq!(seq.duration_s(), 1.75);
        assert_eq!(seq.start_s(2), Some(1.5));
        let frames = seq.frames(10.0).unwrap();
        assert_eq!(frames.len(), 19);
        assert!(frames.windows(2).all(|w| w[1].time_s > w[0].time_s && w[1].index == w[0].index + 1));
        assert_eq!((frames[0].from, frames[0].t), (0, 0.0));
        assert_eq!(frames[18].time_s, 1.75);
        assert_eq!((frames[18].from, frames[18].to), (3, 3));
        // At 1.5 s keyframe 2 has duration 0: a cut to keyframe 3, held.
        assert_eq!((frames[15].from, frames[15].t), (3, 0.0));
        assert_eq!((frames[5].from, frames[5].to, frames[5].t), (0, 1, 0.5));
        assert_eq!((frames[10].from, frames[10].t), (1, 0.0));

        let originals = [(4, scene.original.as_slice())];
        let at = |f: &FrameTime| seq.frame(f, &originals).unwrap();
        assert_eq!(bits(&at(&frames[0]).selections[0].positions), bits(&states[0]));
        assert_eq!(bits(&at(&frames[10]).selections[0].positions), bits(&states[1]));
        assert_eq!(bits(&at(&frames[18]).selections[0].positions), bits(&states[3]));
        assert_eq!(seq.camera_at(&frames[18]), cams[3]);
        assert_eq!(seq.camera_at(&frames[10]), cams[1]);
        let mid = at(&frames[5]);
        assert_eq!(mid.camera.eye, DVec3::new(5.0, -100.0, 0.0));
        for (i, p) in mid.selections[0].positions.iter().enumerate() {
            let expected = if i < 30 { states[0][i][2] - 2.5 } else { states[0][i][2] };
            assert!((p[2] - expected).abs() < 1e-4, "vertex {i}: {} vs {expected}", p[2]);
        }
        assert_eq!(mid.selections[0].mode, EditMode::Erase);
        // A length that is a whole number of frames gains no extra frame.
        let one =
            Sequence::new(vec![scene.keyframe(&states[0], cams[0], 0.3), scene.keyframe(&states[1], cams[1], 0.0)])
                .unwrap();
        let f = one.frames(10.0).unwrap();
        assert_eq!(f.len(), 4);
        assert_eq!((f[3].time_s, f[3].from), (0.3, 1));
        // A lone keyframe with no duration is one frame.
        let still = Sequence::new(vec![scene.keyframe(&states[2], cams[2], 0.0)]).unwrap();
        assert_eq!(still.frames(25.0).unwrap().len(), 1);
    }

    #[test]
    fn bad_sequences_are_refused() {
        let (scene, states) = scene();
        let cam = camera([0.0, -100.0, 0.0], [0.0; 3], [0.0, 0.0, 1.0], 30.0);
        assert!(matches!(Sequence::new(vec![]), Err(KeyframeError::Empty)));
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let keys = vec![scene.keyframe(&states[0], cam, 1.0), scene.keyframe(&states[1], cam, bad)];
            assert!(matches!(Sequence::new(keys), Err(KeyframeError::Duration { index: 1, .. })));
        }
        let keys = vec![scene.keyframe(&states[0], cam, f64::MAX), scene.keyframe(&states[1], cam, f64::MAX)];
        assert!(matches!(Sequence::new(keys), Err(KeyframeError::Duration { .. })));
        // Another mesh in the second keyframe.
        let other = Scene { original: states[1].clone(), indices: scene.indices.clone() };
        let keys = vec![scene.keyframe(&states[0], cam, 1.0), other.keyframe(&states[1], cam, 1.0)];
        let msg = Sequence::new(keys).unwrap_err().to_string();
        assert!(msg.starts_with("keyframe 1: selections: expected those of keyframe 0 (selections 4 (100"), "{msg}");
        let seq = Sequence::new(vec![scene.keyframe(&states[0], cam, 1000.0)]).unwrap();
        for fps in [0.0, -1.0, f64::NAN] {
            assert!(matches!(seq.frames(fps), Err(KeyframeError::FrameRate { .. })));
        }
        assert!(matches!(seq.frames(10_000.0), Err(KeyframeError::TooManyFrames { .. })));
        let f = seq.locate(0, 500.0);
        assert!(matches!(seq.frame(&f, &[]), Err(KeyframeError::NoOriginal { id: 4, given: 0 })));
        let short = [(4, &scene.original[..10])];
        assert!(matches!(seq.frame(&f, &short), Err(KeyframeError::State(StateError::Selection { id: 4, .. }))));
    }
}
