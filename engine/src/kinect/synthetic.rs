//! Synthetic subjects: depth frames of a person built from capsules,
//! spheres and ellipsoids, standing in front of a wall and performing a
//! scripted gesture, with the true joint positions of every frame. The
//! sensor model adds what a Kinect v1 does to depth: disparity noise and
//! quantization (steps of about 12 mm at 2 m), projector shadows beside
//! near objects, dropped pixels on depth edges, and random holes.
//!
//! Coordinates are camera millimetres (x to the image's right, y up, z away
//! from the camera). The person faces the camera, so their right side has
//! the smaller x.

use glam::DVec3;
use thiserror::Error;

use super::fakenect::raw_to_mm;
use super::frame::{CameraModel, CameraOrigin, DepthFrame, DepthSource, Intrinsics, PixelFormat, SourceError};
use super::pose::{Body, Hand};

/// The scripted gestures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gesture {
    /// The right hand sweeps left and right in front of the chest.
    RightSweep,
    /// The right hand stays in front; the left hand is raised above the shoulder twice.
    LeftRaise,
    /// Both hands hold an imaginary object by its sides and turn it.
    TwoHandRotate,
    /// Both hands start in the interaction box and drop to the sides.
    LeaveBox,
}

impl Gesture {
    pub const ALL: [Gesture; 4] = [Gesture::RightSweep, Gesture::LeftRaise, Gesture::TwoHandRotate, Gesture::LeaveBox];

    pub fn name(self) -> &'static str {
        match self {
            Gesture::RightSweep => "right-sweep",
            Gesture::LeftRaise => "left-raise",
            Gesture::TwoHandRotate => "two-hand-rotate",
            Gesture::LeaveBox => "leave-box",
        }
    }

    pub fn parse(name: &str) -> Result<Gesture, SyntheticError> {
        Gesture::ALL
            .into_iter()
            .find(|g| g.name() == name)
            .ok_or_else(|| SyntheticError::UnknownGesture { found: name.to_string() })
    }

    /// Length of the script in seconds.
    pub fn duration_s(self) -> f64 {
        match self {
            Gesture::RightSweep | Gesture::LeaveBox => 3.0,
            Gesture::LeftRaise | Gesture::TwoHandRotate => 4.0,
        }
    }
}

#[derive(Debug, Error)]
pub enum SyntheticError {
    #[error("unknown gesture {found:?}; expected one of right-sweep, left-raise, two-hand-rotate, leave-box")]
    UnknownGesture { found: String },
    #[error("synthetic frame size {width}x{height} is out of range; expected 16..4096 each")]
    Size { width: u32, height: u32 },
}

/// The true joints of one frame (camera mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    pub torso: DVec3,
    pub head: DVec3,
    pub left_shoulder: DVec3,
    pub right_shoulder: DVec3,
    pub left_elbow: DVec3,
    pub right_elbow: DVec3,
    pub left_hand: DVec3,
    pub right_hand: DVec3,
    /// The scripted azimuth and elevation of the left-to-right hand vector
    /// (two-hand-rotate; zero otherwise), degrees: yaw > 0 when the right
    /// hand is nearer the camera, pitch > 0 when it is higher.
    pub held_yaw_deg: f64,
    pub held_pitch_deg: f64,
}

impl Truth {
    pub fn shoulder_width(&self) -> f64 {
        (self.left_shoulder - self.right_shoulder).length()
    }

    /// The truth as a tracked body with full confidence.
    pub fn body(&self) -> Body {
        Body {
            torso: self.torso,
            left_shoulder: self.left_shoulder,
            right_shoulder: self.right_shoulder,
            shoulder_width_mm: self.shoulder_width(),
            torso_confidence: 1.0,
            left: Some(Hand { position: self.left_hand, confidence: 1.0 }),
            right: Some(Hand { position: self.right_hand, confidence: 1.0 }),
        }
    }
}

/// Body dimensions (mm), an adult of average build.
const SHOULDER_HALF: f64 = 190.0;
const SHOULDER_UP: f64 = 230.0;
const UPPER_ARM: f64 = 300.0;
/// Elbow to the centre of the hand.
const FOREARM: f64 = 330.0;
pub const HAND_RADIUS: f64 = 50.0;

/// How a frame is degraded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    /// Standard deviation of the disparity noise, in raw Kinect units.
    pub disparity_sigma: f64,
    /// Quantize depth to the Kinect's 11-bit disparity steps.
    pub quantize: bool,
    /// Projector shadows beside near objects.
    pub shadows: bool,
    /// Probability of dropping a pixel on a depth edge.
    pub edge_dropout: f64,
    /// Probability of dropping any pixel.
    pub hole_rate: f64,
}

impl SensorModel {
    /// What a Kinect v1 does to depth, roughly.
    pub const KINECT_V1: SensorModel =
        SensorModel { disparity_sigma: 0.35, quantize: true, shadows: true, edge_dropout: 0.3, hole_rate: 0.005 };
    /// Exact depth, for tests of geometry.
    pub const IDEAL: SensorModel =
        SensorModel { disparity_sigma: 0.0, quantize: false, shadows: false, edge_dropout: 0.0, hole_rate: 0.0 };
}

/// A scripted subject: frame size, rate, distance and sensor model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubjectConfig {
    pub width: u32,
    pub height: u32,
    pub fps: f64,
    /// Distance of the torso centre from the camera.
    pub distance_mm: f64,
    pub sensor: SensorModel,
    pub seed: u64,
}

impl Default for SubjectConfig {
    fn default() -> Self {
        SubjectConfig {
            width: 320,
            height: 240,
            fps: 30.0,
            distance_mm: 2000.0,
            sensor: SensorModel::KINECT_V1,
            seed: 1,
        }
    }
}

fn smoothstep(a: f64, b: f64, t: f64) -> f64 {
    let x = ((t - a) / (b - a)).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The elbow of a two-bone arm reaching from `s` to `h`, bending towards `pole`.
fn elbow(s: DVec3, h: DVec3, pole: DVec3) -> DVec3 {
    let d = (h - s).length().clamp(1.0, UPPER_ARM + FOREARM - 1e-6);
    let u = (h - s) / (h - s).length().max(1e-9);
    let a = (UPPER_ARM * UPPER_ARM - FOREARM * FOREARM + d * d) / (2.0 * d);
    let r = (UPPER_ARM * UPPER_ARM - a * a).max(0.0).sqrt();
    let mut v = pole - u * pole.dot(u);
    if v.length_squared() < 1e-12 {
        v = DVec3::NEG_Y - u * u.y;
    }
    s + u * a + v.normalize() * r
}

/// The joints at time `t` (seconds) of a gesture, for a torso `distance` mm away.
pub fn truth_at(gesture: Gesture, t: f64, distance: f64) -> Truth {
    use std::f64::consts::TAU;
    // A little sway, so the tracker has to follow the body.
    let torso = DVec3::new(35.0 * (0.7 * t).sin(), -150.0 + 10.0 * (1.3 * t).sin(), distance + 25.0 * (0.5 * t).sin());
    let rs = torso + DVec3::new(-SHOULDER_HALF, SHOULDER_UP, 0.0);
    let ls = torso + DVec3::new(SHOULDER_HALF, SHOULDER_UP, 0.0);
    let rest = |s: DVec3, side: f64| s + DVec3::new(side * 60.0, -560.0, -40.0);
    let front = torso + DVec3::new(0.0, 30.0, -420.0);
    let (mut yaw, mut pitch) = (0.0, 0.0);
    let (rh, lh) = match gesture {
        Gesture::RightSweep => {
            let x = -125.0 - 275.0 * (TAU * t / 3.0).cos();
            (torso + DVec3::new(x, 40.0, -430.0 + 40.0 * (TAU * t / 1.5).sin()), rest(ls, 1.0))
        }
        Gesture::LeftRaise => {
            let up =
                smoothstep(0.5, 1.0, t) - smoothstep(1.5, 2.0, t) + smoothstep(2.5, 3.0, t) - smoothstep(3.5, 4.0, t);
            // Out to the side and up, on an arc about the shoulder, as people raise a hand.
            let (from, to) = (rest(ls, 1.0) - ls, DVec3::new(120.0, 330.0, -80.0));
            let angle = from.angle_between(to) * up;
            let axis = from.cross(to).normalize();
            let dir = glam::DQuat::from_axis_angle(axis, angle) * from.normalize();
            let lh = ls + dir * (from.length() + (to.length() - from.length()) * up);
            (torso + DVec3::new(-150.0 + 60.0 * (TAU * t / 4.0).sin(), 20.0, -420.0), lh)
        }
        Gesture::TwoHandRotate => {
            yaw = 35.0 * (TAU * t / 4.0).sin();
            pitch = 25.0 * (TAU * t / 2.0).sin();
            let (y, p) = (f64::to_radians(yaw), f64::to_radians(pitch));
            // The person's right hand holds the object's side at -x; a positive
            // yaw pushes it towards the camera, a positive pitch raises it.
            let half = DVec3::new(-220.0 * y.cos() * p.cos(), 220.0 * p.sin(), -220.0 * y.sin() * p.cos());
            (front + half, front - half)
        }
        Gesture::LeaveBox => {
            let drop = smoothstep(1.0, 2.0, t);
            let rin = front + DVec3::new(-200.0, 0.0, 0.0);
            let lin = front + DVec3::new(200.0, 0.0, 0.0);
            (rin.lerp(rest(rs, -1.0), drop), lin.lerp(rest(ls, 1.0), drop))
        }
    };
    let re = elbow(rs, rh, DVec3::new(-0.4, -1.0, 0.3));
    let le = elbow(ls, lh, DVec3::new(0.4, -1.0, 0.3));
    Truth {
        torso,
        head: torso + DVec3::new(0.0, 450.0, 0.0),
        left_shoulder: ls,
        right_shoulder: rs,
        left_elbow: le,
        right_elbow: re,
        left_hand: lh,
        right_hand: rh,
        held_yaw_deg: yaw,
        held_pitch_deg: pitch,
    }
}

#[derive(Clone, Copy)]
enum Shape {
    Sphere { c: DVec3, r: f64 },
    Capsule { a: DVec3, b: DVec3, r: f64 },
    Ellipsoid { c: DVec3, axes: DVec3 },
}

impl Shape {
    fn bounds(&self) -> (DVec3, f64) {
        match *self {
            Shape::Sphere { c, r } => (c, r),
            Shape::Capsule { a, b, r } => ((a + b) * 0.5, (a - b).length() * 0.5 + r),
            Shape::Ellipsoid { c, axes } => (c, axes.max_element()),
        }
    }

    /// Nearest positive hit distance along the unit ray from the origin.
    fn hit(&self, d: DVec3) -> Option<f64> {
        match *self {
            Shape::Sphere { c, r } => sphere_hit(DVec3::ZERO, d, c, r),
            Shape::Ellipsoid { c, axes } => {
                // Scale space so the ellipsoid becomes the unit sphere.
                let o = -c / axes;
                let ds = d / axes;
                let len = ds.length();
                sphere_hit(o, ds / len, DVec3::ZERO, 1.0).map(|t| t / len)
            }
            Shape::Capsule { a, b, r } => capsule_hit(d, a, b, r),
        }
    }
}

fn sphere_hit(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<f64> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

/// Ray (origin 0, unit `d`) against a capsule (Quilez's closed form).
fn capsule_hit(d: DVec3, a: DVec3, b: DVec3, r: f64) -> Option<f64> {
    let ba = b - a;
    let oa = -a;
    let baba = ba.dot(ba);
    let bard = ba.dot(d);
    let baoa = ba.dot(oa);
    let rdoa = d.dot(oa);
    let oaoa = oa.dot(oa);
    let qa = baba - bard * bard;
    let qb = baba * rdoa - baoa * bard;
    let qc = baba * oaoa - baoa * baoa - r * r * baba;
    let h = qb * qb - qa * qc;
    if h >= 0.0 && qa > 1e-12 {
        let t = (-qb - h.sqrt()) / qa;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba && t > 0.0 {
            return Some(t);
        }
    }
    // The body was missed: the ray can only meet the rounded ends.
    match (sphere_hit(DVec3::ZERO, d, a, r), sphere_hit(DVec3::ZERO, d, b, r)) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    }
}

fn body_shapes(j: &Truth) -> Vec<Shape> {
    let t = j.torso;
    let mut s = vec![
        Shape::Ellipsoid { c: t, axes: DVec3::new(170.0, 300.0, 110.0) },
        Shape::Capsule {
            a: j.right_shoulder + DVec3::new(20.0, -20.0, 0.0),
            b: j.left_shoulder + DVec3::new(-20.0, -20.0, 0.0),
            r: 65.0,
        },
        Shape::Ellipsoid { c: t + DVec3::new(0.0, -300.0, 0.0), axes: DVec3::new(165.0, 130.0, 105.0) },
        Shape::Capsule { a: t + DVec3::new(0.0, 290.0, 0.0), b: t + DVec3::new(0.0, 370.0, 0.0), r: 55.0 },
        Shape::Sphere { c: j.head, r: 95.0 },
    ];
    for side in [-1.0, 1.0] {
        s.push(Shape::Capsule {
            a: t + DVec3::new(side * 90.0, -380.0, 0.0),
            b: t + DVec3::new(side * 100.0, -1400.0, 0.0),
            r: 75.0,
        });
    }
    for (sh, el, h) in [(j.right_shoulder, j.right_elbow, j.right_hand), (j.left_shoulder, j.left_elbow, j.left_hand)] {
        s.push(Shape::Capsule { a: sh, b: el, r: 50.0 });
        s.push(Shape::Capsule { a: el, b: h, r: 40.0 });
        s.push(Shape::Sphere { c: h, r: HAND_RADIUS });
    }
    s
}

/// SplitMix64: small, deterministic, good enough for sensor noise.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn gaussian(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Wall behind the subject and the floor under it (camera 1.1 m up).
const WALL_Z: f64 = 3300.0;
const FLOOR_Y: f64 = -1100.0;
/// The Kinect's working range.
const RANGE_MM: (f64, f64) = (500.0, 4500.0);

/// Renders the true depth (mm along the optical axis, 0 = nothing) of a pose.
fn render_exact(j: &Truth, k: &Intrinsics, width: u32, height: u32) -> Vec<f64> {
    let (w, h) = (width as usize, height as usize);
    let mut z = vec![f64::INFINITY; w * h];
    // Background: the wall and the floor, analytically.
    for y in 0..h {
        for x in 0..w {
            let d = k.unproject(x as f64, y as f64, 1.0);
            let mut best = WALL_Z;
            if d.y < 0.0 {
                let zf = FLOOR_Y / d.y;
                if zf < best {
                    best = zf;
                }
            }
            z[x + w * y] = best;
        }
    }
    for shape in body_shapes(j) {
        let (c, r) = shape.bounds();
        if c.z - r <= 1.0 {
            continue;
        }
        // Conservative pixel rectangle of the bounding sphere.
        let zn = c.z - r;
        let (x0, x1) = ((c.x - r) / zn.max(1.0), (c.x + r) / zn.max(1.0));
        let (y0, y1) = ((c.y - r) / zn.max(1.0), (c.y + r) / zn.max(1.0));
        let xs = [
            x0 * k.fx + k.cx,
            x1 * k.fx + k.cx,
            (c.x - r) / (c.z + r) * k.fx + k.cx,
            (c.x + r) / (c.z + r) * k.fx + k.cx,
        ];
        let ys = [
            -y1 * k.fy + k.cy,
            -y0 * k.fy + k.cy,
            -(c.y + r) / (c.z + r) * k.fy + k.cy,
            -(c.y - r) / (c.z + r) * k.fy + k.cy,
        ];
        let px0 = xs.iter().cloned().fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
        let px1 = (xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil().max(0.0) as usize).min(w);
        let py0 = ys.iter().cloned().fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
        let py1 = (ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil().max(0.0) as usize).min(h);
        for y in py0..py1 {
            for x in px0..px1 {
                let d = k.ray(x as f64, y as f64);
                if let Some(t) = shape.hit(d) {
                    let depth = t * d.z;
                    let i = x + w * y;
                    if depth < z[i] {
                        z[i] = depth;
                    }
                }
            }
        }
    }
    z
}

/// A gesture script rendered frame by frame, with the truth of each frame.
pub struct Subject {
    pub gesture: Gesture,
    pub config: SubjectConfig,
    pub intrinsics: Intrinsics,
    frame: u32,
    frames: u32,
}

impl Subject {
    pub fn new(gesture: Gesture, config: SubjectConfig) -> Result<Subject, SyntheticError> {
        let (w, h) = (config.width, config.height);
        if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
            return Err(SyntheticError::Size { width: w, height: h });
        }
        let frames = (gesture.duration_s() * config.fps.clamp(1.0, 1000.0)).round() as u32;
        Ok(Subject { gesture, config, intrinsics: Intrinsics::kinect_v1(w, h), frame: 0, frames })
    }

    /// Frames in the script.
    pub fn len(&self) -> u32 {
        self.frames
    }

    pub fn is_empty(&self) -> bool {
        self.frames == 0
    }

    /// Frame `i` of the script and its truth.
    pub fn render(&self, i: u32) -> (DepthFrame, Truth) {
        let c = &self.config;
        let t = i as f64 / c.fps.clamp(1.0, 1000.0);
        let truth = truth_at(self.gesture, t, c.distance_mm);
        let exact = render_exact(&truth, &self.intrinsics, c.width, c.height);
        let mut rng = Rng(c.seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9));
        let depth = degrade(&exact, c.width, c.height, &self.intrinsics, &c.sensor, &mut rng);
        let frame = DepthFrame {
            width: c.width,
            height: c.height,
            timestamp_us: (t * 1e6).round() as u64,
            index: i,
            format: PixelFormat::Depth1Mm,
            depth,
        };
        (frame, truth)
    }
}

impl Iterator for Subject {
    type Item = (DepthFrame, Truth);

    fn next(&mut self) -> Option<Self::Item> {
        if self.frame >= self.frames {
            return None;
        }
        let out = self.render(self.frame);
        self.frame += 1;
        Some(out)
    }
}

/// Applies the sensor model to exact depth.
fn degrade(exact: &[f64], width: u32, height: u32, k: &Intrinsics, s: &SensorModel, rng: &mut Rng) -> Vec<u16> {
    let (w, h) = (width as usize, height as usize);
    let mut out = vec![0u16; w * h];
    // The IR projector sits 75 mm to the camera's right.
    const BASELINE: f64 = 75.0;
    for y in 0..h {
        for x in 0..w {
            let i = x + w * y;
            let z = exact[i];
            if !(RANGE_MM.0..=RANGE_MM.1).contains(&z) {
                continue;
            }
            if s.shadows {
                let shadowed = (1..=12).any(|kx| {
                    x + kx < w && {
                        let zn = exact[i + kx];
                        zn < z - 20.0 && (kx as f64) <= k.fx * BASELINE * (1.0 / zn - 1.0 / z)
                    }
                });
                if shadowed {
                    continue;
                }
            }
            if s.edge_dropout > 0.0 {
                let edge = [
                    (x > 0).then(|| i - 1),
                    (x + 1 < w).then(|| i + 1),
                    (y > 0).then(|| i - w),
                    (y + 1 < h).then(|| i + w),
                ]
                .into_iter()
                .flatten()
                .any(|n| (exact[n] - z).abs() > 60.0);
                if edge && rng.uniform() < s.edge_dropout {
                    continue;
                }
            }
            if s.hole_rate > 0.0 && rng.uniform() < s.hole_rate {
                continue;
            }
            let mm = if s.quantize || s.disparity_sigma > 0.0 {
                let raw = ((z / 1000.0 / 0.1236).atan() - 1.1863) * 2842.5 + s.disparity_sigma * rng.gaussian();
                let raw = if s.quantize { raw.round() } else { raw };
                if s.quantize {
                    raw_to_mm(raw.clamp(0.0, 2046.0) as u16) as f64
                } else {
                    0.1236 * (raw / 2842.5 + 1.1863).tan() * 1000.0
                }
            } else {
                z
            };
            out[i] = mm.round().clamp(0.0, 65535.0) as u16;
        }
    }
    out
}

/// A subject as a `DepthSource` (finite: `Ok(None)` after the last frame),
/// for running the whole ingest on a script.
pub struct SubjectSource {
    subject: Subject,
    open: bool,
}

impl SubjectSource {
    pub fn new(subject: Subject) -> SubjectSource {
        SubjectSource { subject, open: true }
    }
}

impl DepthSource for SubjectSource {
    fn next_frame(&mut self) -> Result<Option<DepthFrame>, SourceError> {
        if !self.open {
            return Err(SourceError::Disconnected { source_name: self.name(), reason: "closed".into() });
        }
        Ok(self.subject.next().map(|(f, _)| f))
    }

    fn close(&mut self) {
        self.open = false;
    }

    fn reopen(&mut self) -> Result<(), SourceError> {
        self.open = true;
        Ok(())
    }

    fn name(&self) -> String {
        format!("synthetic {}", self.subject.gesture.name())
    }

    fn camera(&self, width: u32, height: u32) -> CameraModel {
        let own = (self.subject.config.width, self.subject.config.height);
        CameraModel {
            intrinsics: self.subject.intrinsics.scaled(own, (width, height)),
            origin: CameraOrigin::Source("the synthetic camera".into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arms_keep_their_length_in_every_gesture() {
        for g in Gesture::ALL {
            for i in 0..40 {
                let j = truth_at(g, i as f64 * 0.1, 2000.0);
                for (s, e, h) in
                    [(j.right_shoulder, j.right_elbow, j.right_hand), (j.left_shoulder, j.left_elbow, j.left_hand)]
                {
                    assert!(((e - s).length() - UPPER_ARM).abs() < 1e-6, "{g:?} t {i}: upper arm");
                    assert!(((h - e).length() - FOREARM).abs() < 1e-6, "{g:?} t {i}: forearm, hand out of reach");
                }
                assert!(
                    j.right_hand.x < j.left_hand.x || g == Gesture::RightSweep,
                    "{g:?}: the right hand is at smaller x"
                );
            }
        }
    }

    #[test]
    fn ideal_render_shows_the_torso_at_its_depth() {
        let cfg = SubjectConfig { sensor: SensorModel::IDEAL, ..SubjectConfig::default() };
        let s = Subject::new(Gesture::LeaveBox, cfg).unwrap();
        let (f, truth) = s.render(60);
        // Hands are down: the pixel at the torso centre sees the torso front (110 mm before the centre).
        let (px, py) = s.intrinsics.project(truth.torso);
        let d = f.at(px as u32, py as u32) as f64;
        assert!((d - (truth.torso.z - 110.0)).abs() < 3.0, "torso front at {d}, truth {}", truth.torso.z);
        // A corner sees the wall or the floor, far behind.
        assert!(f.at(2, 2) as f64 > 3000.0);
        // The hand in front of the body at frame 0 is nearer than the torso.
        let (f0, t0) = s.render(0);
        let (hx, hy) = s.intrinsics.project(t0.right_hand);
        let dh = f0.at(hx as u32, hy as u32) as f64;
        assert!((dh - (t0.right_hand.z - HAND_RADIUS)).abs() < 3.0, "hand front {dh}, truth {}", t0.right_hand.z);
    }

    #[test]
    fn sensor_model_quantizes_and_leaves_holes() {
        let s = Subject::new(Gesture::RightSweep, SubjectConfig::default()).unwrap();
        let (f, _) = s.render(3);
        let holes = f.depth.iter().filter(|&&d| d == 0).count();
        assert!(holes > 100 && holes < 10_000, "holes {holes}");
        // Depth values near 2 m fall on disparity steps about 12 mm apart.
        let mut near2m: Vec<u16> = f.depth.iter().cloned().filter(|&d| (1850..2150).contains(&d)).collect();
        near2m.sort();
        near2m.dedup();
        assert!(near2m.len() < 40, "{} distinct values near 2 m", near2m.len());
        // Same seed, same frame.
        assert_eq!(s.render(3).0, f);
    }

    #[test]
    fn capsule_hit_matches_its_sphere_ends() {
        let a = DVec3::new(0.0, 0.0, 1000.0);
        let b = DVec3::new(0.0, 200.0, 1000.0);
        let t = capsule_hit(DVec3::Z, a, b, 50.0).unwrap();
        assert!((t - 950.0).abs() < 1e-9);
        let d = DVec3::new(0.0, 0.1, 1.0).normalize();
        let t = capsule_hit(d, a, b, 50.0).unwrap();
        assert!((t * d.z - 950.0).abs() < 1.0, "cylinder body at 950: {}", t * d.z);
        assert!(capsule_hit(DVec3::new(1.0, 0.0, 1.0).normalize(), a, b, 50.0).is_none());
    }
}
