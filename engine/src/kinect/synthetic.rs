//! Synthetic subjects: depth frames of a person built from capsules,
//! spheres and ellipsoids, standing in front of a wall on a floor and
//! performing a scripted gesture, with the true joint positions of every
//! frame. The person's build (`Physique`), where they stand and how the
//! camera sees them (`Placement`), an object beside them (`Prop`), the
//! camera's calibration and the sensor model all come from the config, so
//! `population` can draw subjects from ranges. The sensor model adds what a
//! Kinect v1 does to depth: disparity noise and quantization (steps of about
//! 12 mm at 2 m), projector shadows beside near objects, dropped pixels on
//! depth edges, and random holes.
//!
//! Coordinates are camera millimetres (x to the image's right, y up, z away
//! from the camera). A person facing the camera has their right side at the
//! smaller x.

use glam::{DMat3, DVec3};
use thiserror::Error;

use super::calibration::ZeroPlane;
use super::frame::{CameraModel, CameraOrigin, DepthFrame, DepthSource, Intrinsics, PixelFormat, SourceError};
use super::pose::{Body, Hand};
use super::sensor::degrade;
pub use super::sensor::SensorModel;
use super::shapes::{Rng, Shape};

/// The scripted gestures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gesture {
    /// The right hand sweeps left and right in front of the chest; the left rests by the thigh.
    RightSweep,
    /// The right hand stays in front; the left hand is raised above the shoulder twice.
    LeftRaise,
    /// Both hands hold an imaginary object by its sides and turn it.
    TwoHandRotate,
    /// Both hands start in the interaction box and drop to the sides.
    LeaveBox,
    /// The left hand rests against the thigh all along; the right comes up from rest and works.
    RestThigh,
    /// Both hands in front cross over each other and back.
    HandsCross,
    /// The right hand moves close in front of the chest; the left rests.
    FrontTorso,
    /// The kiosk's dead man's switch, once: the right hand strokes at its
    /// own side (spot B), crosses to the other side of the chest (spot A),
    /// the left hand goes up, the right strokes at A, the left comes down,
    /// and the right goes back to B and strokes there until the end. One of
    /// [`Gesture::SCRIPTS`], not of the tracker's accuracy sets.
    RaiseThenLower,
    /// The right hand rises and falls in front of the chest (the slice
    /// layout's slice follows its height); the left rests. One of
    /// [`Gesture::SCRIPTS`].
    RightLift,
}

impl Gesture {
    pub const ALL: [Gesture; 7] = [
        Gesture::RightSweep,
        Gesture::LeftRaise,
        Gesture::TwoHandRotate,
        Gesture::LeaveBox,
        Gesture::RestThigh,
        Gesture::HandsCross,
        Gesture::FrontTorso,
    ];

    /// Scripts for the kiosk's controls (its tests drive it with them);
    /// not in [`Gesture::ALL`], the tracker's accuracy sets.
    pub const SCRIPTS: [Gesture; 2] = [Gesture::RaiseThenLower, Gesture::RightLift];

    pub fn name(self) -> &'static str {
        match self {
            Gesture::RightSweep => "right-sweep",
            Gesture::LeftRaise => "left-raise",
            Gesture::TwoHandRotate => "two-hand-rotate",
            Gesture::LeaveBox => "leave-box",
            Gesture::RestThigh => "rest-thigh",
            Gesture::HandsCross => "hands-cross",
            Gesture::FrontTorso => "front-torso",
            Gesture::RaiseThenLower => "raise-then-lower",
            Gesture::RightLift => "right-lift",
        }
    }

    pub fn parse(name: &str) -> Result<Gesture, SyntheticError> {
        Gesture::ALL
            .into_iter()
            .chain(Gesture::SCRIPTS)
            .find(|g| g.name() == name)
            .ok_or_else(|| SyntheticError::UnknownGesture { found: name.to_string() })
    }

    /// Length of the script in seconds.
    pub fn duration_s(self) -> f64 {
        match self {
            Gesture::RightSweep | Gesture::LeaveBox | Gesture::FrontTorso => 3.0,
            Gesture::LeftRaise
            | Gesture::TwoHandRotate
            | Gesture::RestThigh
            | Gesture::HandsCross
            | Gesture::RightLift => 4.0,
            Gesture::RaiseThenLower => 10.0,
        }
    }
}

#[derive(Debug, Error)]
pub enum SyntheticError {
    #[error(
        "unknown gesture {found:?}; expected one of right-sweep, left-raise, two-hand-rotate, leave-box, rest-thigh, hands-cross, front-torso, raise-then-lower, right-lift"
    )]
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

/// A person's build (mm). Offsets are from the torso centre (mid-chest),
/// in the person's own frame: x to their left, y up, z to their back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physique {
    /// Standing height (top of the head).
    pub height: f64,
    /// Torso centre above the floor.
    pub torso_up: f64,
    /// Shoulder joints: half the distance between them, and their height above the torso centre.
    pub shoulder_half: f64,
    pub shoulder_up: f64,
    /// Shoulder to elbow, and elbow to the centre of the hand: [right, left].
    pub upper_arm: [f64; 2],
    pub forearm: [f64; 2],
    pub hand_radius: f64,
    /// Semi-axes of the chest ellipsoid.
    pub chest: DVec3,
    /// Radius of the capsule across the shoulders.
    pub shoulder_radius: f64,
    /// Pelvis centre below the torso centre, and its semi-axes.
    pub pelvis_drop: f64,
    pub pelvis: DVec3,
    /// Head centre above the torso centre, and its semi-axes (half its breadth, height, length).
    pub head_up: f64,
    pub head: DVec3,
    pub neck_radius: f64,
    pub leg_radius: f64,
    /// Hip joints' half distance.
    pub hip_half: f64,
    pub upper_arm_radius: f64,
    pub forearm_radius: f64,
}

impl Physique {
    /// The project's original subject (about 1.5 m), kept for the old tests.
    pub const REFERENCE: Physique = Physique {
        height: 1495.0,
        torso_up: 950.0,
        shoulder_half: 190.0,
        shoulder_up: 230.0,
        upper_arm: [300.0, 300.0],
        forearm: [330.0, 330.0],
        hand_radius: 50.0,
        chest: DVec3::new(170.0, 300.0, 110.0),
        shoulder_radius: 65.0,
        pelvis_drop: 300.0,
        pelvis: DVec3::new(165.0, 130.0, 105.0),
        head_up: 450.0,
        head: DVec3::new(95.0, 95.0, 95.0),
        neck_radius: 55.0,
        leg_radius: 75.0,
        hip_half: 95.0,
        upper_arm_radius: 50.0,
        forearm_radius: 40.0,
    };

    /// Shoulder-to-hand-centre length of an arm (0 right, 1 left).
    pub fn reach(&self, side: usize) -> f64 {
        self.upper_arm[side] + self.forearm[side]
    }
}

/// Where the person stands and how the camera looks at them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Horizontal distance from the camera to the torso centre.
    pub distance: f64,
    /// Sideways offset of the torso centre (camera x).
    pub offset: f64,
    /// Turn of the person about the vertical, degrees (> 0: their left shoulder goes back).
    pub yaw_deg: f64,
    /// Camera height above the floor, and its downward tilt in degrees.
    pub camera_height: f64,
    pub tilt_deg: f64,
    /// Horizontal distance from the camera to the wall behind.
    pub wall: f64,
}

impl Placement {
    /// The original setup: 2 m away, camera 1.1 m up and level, a wall at 3.3 m.
    pub const REFERENCE: Placement =
        Placement { distance: 2000.0, offset: 0.0, yaw_deg: 0.0, camera_height: 1100.0, tilt_deg: 0.0, wall: 3300.0 };

    /// The person's frame (x to their left, y up, z to their back) in world axes.
    fn body_rot(&self) -> DMat3 {
        DMat3::from_rotation_y(-self.yaw_deg.to_radians())
    }

    /// World (x right, y up from the floor, z away horizontally) to camera axes.
    fn camera_rot(&self) -> DMat3 {
        // Camera to world is a turn about x by the tilt (forward goes to
        // (0, -sin t, cos t)); world to camera is its inverse.
        DMat3::from_rotation_x(self.tilt_deg.to_radians()).transpose()
    }

    fn world_to_camera(&self, w: DVec3) -> DVec3 {
        self.camera_rot() * (w - DVec3::new(0.0, self.camera_height, 0.0))
    }
}

/// Something else in the room, beside the person.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Prop {
    None,
    /// A cabinet standing on the floor: centre x and z (world, mm), width, height, depth, turn.
    Cabinet {
        x: f64,
        z: f64,
        size: DVec3,
        yaw_deg: f64,
    },
    /// A second person standing still, arms down.
    Person {
        x: f64,
        z: f64,
        physique: Physique,
    },
}

impl Prop {
    pub fn name(&self) -> &'static str {
        match self {
            Prop::None => "none",
            Prop::Cabinet { .. } => "cabinet",
            Prop::Person { .. } => "second person",
        }
    }
}

/// A scripted subject: frame size, rate, the person, the room, the camera and the sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubjectConfig {
    pub width: u32,
    pub height: u32,
    pub fps: f64,
    /// Distance of the torso centre from the camera (overrides `placement.distance`).
    pub distance_mm: f64,
    pub sensor: SensorModel,
    pub seed: u64,
    pub physique: Physique,
    pub placement: Placement,
    pub prop: Prop,
    /// The camera's calibration; `None`: the Kinect v1's published field of view
    /// and zero plane.
    pub zero_plane: Option<ZeroPlane>,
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
            physique: Physique::REFERENCE,
            placement: Placement::REFERENCE,
            prop: Prop::None,
            zero_plane: None,
        }
    }
}

fn smoothstep(a: f64, b: f64, t: f64) -> f64 {
    let x = ((t - a) / (b - a)).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The elbow of a two-bone arm reaching from `s` to `h`, bending towards `pole`.
fn elbow(s: DVec3, h: DVec3, pole: DVec3, upper: f64, fore: f64) -> DVec3 {
    let d = (h - s).length().clamp(1.0, upper + fore - 1e-6);
    let u = (h - s) / (h - s).length().max(1e-9);
    let a = (upper * upper - fore * fore + d * d) / (2.0 * d);
    let r = (upper * upper - a * a).max(0.0).sqrt();
    let mut v = pole - u * pole.dot(u);
    if v.length_squared() < 1e-12 {
        v = DVec3::NEG_Y - u * u.y;
    }
    s + u * a + v.normalize() * r
}

/// Keeps a hand target within reach of its shoulder.
fn reachable(s: DVec3, h: DVec3, reach: f64) -> DVec3 {
    let d = h - s;
    if d.length() > reach * 0.995 {
        s + d.normalize() * reach * 0.995
    } else {
        h
    }
}

/// The joints at time `t` (seconds) of a gesture, in the person's frame
/// (torso centre at the origin; x to the camera's right when facing it,
/// y up, z away from the camera), for a build `p`.
fn local_pose(gesture: Gesture, t: f64, p: &Physique) -> Truth {
    use std::f64::consts::TAU;
    // Gesture sizes scale with the arms; the original subject's are 630 mm.
    let k = (p.reach(0) + p.reach(1)) / 2.0 / 630.0;
    let torso = DVec3::ZERO;
    let rs = DVec3::new(-p.shoulder_half, p.shoulder_up, 0.0);
    let ls = DVec3::new(p.shoulder_half, p.shoulder_up, 0.0);
    // Hanging beside the thigh: out past the hips and the hand's own width, the arm nearly straight.
    let rest = |side: usize| {
        let sign = if side == 0 { -1.0 } else { 1.0 };
        let s = if side == 0 { rs } else { ls };
        let out = (p.pelvis.x + p.hand_radius + 35.0 - p.shoulder_half).max(40.0 * k);
        s + DVec3::new(sign * out, -0.89 * p.reach(side), -40.0 * k)
    };
    let front = DVec3::new(0.0, 30.0 * k, -420.0 * k);
    // The left hand `up` of the way (0: by the thigh, 1: raised), out to
    // the side and up on an arc about the shoulder, as people raise a hand.
    let raised_left = |up: f64| {
        let (from, to) = (rest(1) - ls, DVec3::new(120.0, 330.0, -80.0) * k);
        let angle = from.angle_between(to) * up;
        let axis = from.cross(to).normalize();
        let dir = glam::DQuat::from_axis_angle(axis, angle) * from.normalize();
        ls + dir * (from.length() + (to.length() - from.length()) * up)
    };
    let (mut yaw, mut pitch) = (0.0, 0.0);
    let (rh, lh) = match gesture {
        Gesture::RightSweep => {
            let x = -125.0 * k - 275.0 * k * (TAU * t / 3.0).cos();
            (DVec3::new(x, 40.0 * k, -430.0 * k + 40.0 * k * (TAU * t / 1.5).sin()), rest(1))
        }
        Gesture::LeftRaise => {
            let up =
                smoothstep(0.5, 1.0, t) - smoothstep(1.5, 2.0, t) + smoothstep(2.5, 3.0, t) - smoothstep(3.5, 4.0, t);
            (DVec3::new(-150.0 * k + 60.0 * k * (TAU * t / 4.0).sin(), 20.0 * k, -420.0 * k), raised_left(up))
        }
        Gesture::RaiseThenLower => {
            // In shoulder widths from the front of the chest, as the
            // interaction space measures the hands: A a third to the left, B
            // half to the right, both within where the right sweep goes.
            let sw = 2.0 * p.shoulder_half;
            let a = front + DVec3::new(0.35, 0.05, 0.05) * sw;
            let b = front + DVec3::new(-0.5, 0.05, 0.05) * sw;
            let at_a = smoothstep(1.0, 1.5, t) - smoothstep(4.5, 5.0, t);
            let up = smoothstep(1.5, 2.0, t) - smoothstep(3.5, 4.0, t);
            let stroke = DVec3::new((TAU * t).sin(), (TAU * t).cos(), 0.0) * 15.0 * k;
            (b.lerp(a, at_a) + stroke, raised_left(up))
        }
        Gesture::RightLift => {
            let sw = 2.0 * p.shoulder_half;
            (front + DVec3::new(-150.0 * k, 0.5 * sw * (TAU * t / 4.0).sin(), 0.0), rest(1))
        }
        Gesture::TwoHandRotate => {
            yaw = 35.0 * (TAU * t / 4.0).sin();
            pitch = 25.0 * (TAU * t / 2.0).sin();
            let (y, q) = (f64::to_radians(yaw), f64::to_radians(pitch));
            // The person's right hand holds the object's side at -x; a positive
            // yaw pushes it towards the camera, a positive pitch raises it.
            let half = DVec3::new(-y.cos() * q.cos(), q.sin(), -y.sin() * q.cos()) * 220.0 * k;
            (front + half, front - half)
        }
        Gesture::LeaveBox => {
            let drop = smoothstep(1.0, 2.0, t);
            let rin = front + DVec3::new(-200.0 * k, 0.0, 0.0);
            let lin = front + DVec3::new(200.0 * k, 0.0, 0.0);
            (rin.lerp(rest(0), drop), lin.lerp(rest(1), drop))
        }
        Gesture::RestThigh => {
            let up = smoothstep(0.6, 1.6, t);
            let work = front
                + DVec3::new(-150.0 * k + 90.0 * k * (TAU * t / 2.0).sin(), 60.0 * k * (TAU * t / 2.0).cos(), 0.0);
            (rest(0).lerp(work, up), rest(1))
        }
        Gesture::HandsCross => {
            // Out, across each other and back; the right hand passes nearer the camera.
            let c = (1.0 - (TAU * t / 4.0).cos()) * 0.5;
            let r = front + DVec3::new(-200.0 * k + 420.0 * k * c, -20.0 * k, -60.0 * k);
            let l = front + DVec3::new(200.0 * k - 420.0 * k * c, 20.0 * k, 60.0 * k);
            (r, l)
        }
        Gesture::FrontTorso => {
            // The hand's surface 150-250 mm before the chest's, moving across it.
            let gap = p.chest.z + p.hand_radius + 200.0 * k + 50.0 * k * (TAU * t / 1.5).sin();
            (DVec3::new(-80.0 * k + 110.0 * k * (TAU * t / 3.0).sin(), 0.0, -gap), rest(1))
        }
    };
    let rh = reachable(rs, rh, p.reach(0));
    let lh = reachable(ls, lh, p.reach(1));
    let re = elbow(rs, rh, DVec3::new(-0.4, -1.0, 0.3), p.upper_arm[0], p.forearm[0]);
    let le = elbow(ls, lh, DVec3::new(0.4, -1.0, 0.3), p.upper_arm[1], p.forearm[1]);
    Truth {
        torso,
        head: DVec3::new(0.0, p.head_up, 0.0),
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

/// A subject's pose and shapes in camera space.
struct Posed {
    truth: Truth,
    shapes: Vec<(Shape, Owner)>,
}

/// Which part of the scene a pixel sees, for the hands' visibility.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Owner {
    Other,
    RightHand,
    LeftHand,
    /// The forearms: their end inside the hand counts as hand.
    RightForearm,
    LeftForearm,
}

/// Places a local pose: yaw about the torso, the torso at its place (with a little sway), into camera space.
fn place(local: &Truth, p: &Physique, at: &Placement, t: f64, sway: bool) -> (Truth, impl Fn(DVec3) -> DVec3) {
    let s = if sway { 1.0 } else { 0.0 };
    let centre = DVec3::new(
        at.offset + s * 35.0 * (0.7 * t).sin(),
        p.torso_up + s * 10.0 * (1.3 * t).sin(),
        at.distance + s * 25.0 * (0.5 * t).sin(),
    );
    let (body, cam) = (at.body_rot(), at.camera_rot());
    let cam_pos = DVec3::new(0.0, at.camera_height, 0.0);
    let to_cam = move |q: DVec3| cam * (centre + body * q - cam_pos);
    let out = Truth {
        torso: to_cam(local.torso),
        head: to_cam(local.head),
        left_shoulder: to_cam(local.left_shoulder),
        right_shoulder: to_cam(local.right_shoulder),
        left_elbow: to_cam(local.left_elbow),
        right_elbow: to_cam(local.right_elbow),
        left_hand: to_cam(local.left_hand),
        right_hand: to_cam(local.right_hand),
        held_yaw_deg: local.held_yaw_deg,
        held_pitch_deg: local.held_pitch_deg,
    };
    (out, to_cam)
}

/// The shapes of a person in local pose `j` (build `p`), mapped to camera space by `to_cam` with rotation `rot`.
fn body_shapes(j: &Truth, p: &Physique, to_cam: &dyn Fn(DVec3) -> DVec3, rot: DMat3, out: &mut Vec<(Shape, Owner)>) {
    let o = Owner::Other;
    let ell = |c: DVec3, axes: DVec3| Shape::Ellipsoid { c: to_cam(c), axes, rot };
    let cap = |a: DVec3, b: DVec3, r: f64| Shape::Capsule { a: to_cam(a), b: to_cam(b), r };
    let floor_y = -p.torso_up;
    out.push((ell(j.torso, p.chest), o));
    out.push((
        cap(
            j.right_shoulder + DVec3::new(20.0, -20.0, 0.0),
            j.left_shoulder + DVec3::new(-20.0, -20.0, 0.0),
            p.shoulder_radius,
        ),
        o,
    ));
    out.push((ell(DVec3::new(0.0, -p.pelvis_drop, 0.0), p.pelvis), o));
    let neck_top = p.head_up - 0.85 * p.head.y;
    out.push((cap(DVec3::new(0.0, neck_top - 80.0, 0.0), DVec3::new(0.0, neck_top, 0.0), p.neck_radius), o));
    out.push((ell(j.head, p.head), o));
    for side in [-1.0, 1.0] {
        let hip = DVec3::new(side * p.hip_half, -p.pelvis_drop - 0.6 * p.pelvis.y, 0.0);
        let foot = DVec3::new(side * (p.hip_half + 10.0), floor_y + p.leg_radius * 0.5, 0.0);
        out.push((cap(hip, foot, p.leg_radius), o));
    }
    for (sh, el, h, owner, arm) in [
        (j.right_shoulder, j.right_elbow, j.right_hand, Owner::RightHand, Owner::RightForearm),
        (j.left_shoulder, j.left_elbow, j.left_hand, Owner::LeftHand, Owner::LeftForearm),
    ] {
        out.push((cap(sh, el, p.upper_arm_radius), o));
        out.push((cap(el, h, p.forearm_radius), arm));
        out.push((Shape::Sphere { c: to_cam(h), r: p.hand_radius }, owner));
    }
}

/// The truth and shapes of a config's scene at time `t`.
fn pose_scene(gesture: Gesture, t: f64, c: &SubjectConfig) -> Posed {
    let at = Placement { distance: c.distance_mm, ..c.placement };
    let local = local_pose(gesture, t, &c.physique);
    let (truth, to_cam) = place(&local, &c.physique, &at, t, true);
    let mut shapes = Vec::with_capacity(24);
    let rot = at.camera_rot() * at.body_rot();
    body_shapes(&local, &c.physique, &to_cam, rot, &mut shapes);
    match c.prop {
        Prop::None => {}
        Prop::Cabinet { x, z, size, yaw_deg } => {
            let centre = at.world_to_camera(DVec3::new(x, size.y * 0.5, z));
            let rot = at.camera_rot() * DMat3::from_rotation_y(yaw_deg.to_radians());
            shapes.push((Shape::Cuboid { c: centre, half: size * 0.5, rot }, Owner::Other));
        }
        Prop::Person { x, z, physique } => {
            let still = Placement { distance: z, offset: x, yaw_deg: 0.0, ..at };
            let local = local_pose(Gesture::LeaveBox, 3.0, &physique);
            let (_, to_cam) = place(&local, &physique, &still, 0.0, false);
            body_shapes(&local, &physique, &to_cam, at.camera_rot(), &mut shapes);
        }
    }
    Posed { truth, shapes }
}

/// The joints at time `t` (seconds) of a gesture of the original subject, for a torso `distance` mm away.
pub fn truth_at(gesture: Gesture, t: f64, distance: f64) -> Truth {
    let c = SubjectConfig { distance_mm: distance, ..SubjectConfig::default() };
    pose_scene(gesture, t, &c).truth
}

/// The exact depth of each pixel (mm along the optical axis) and what it sees.
fn render_exact(scene: &Posed, at: &Placement, k: &Intrinsics, width: u32, height: u32) -> (Vec<f64>, Vec<Owner>) {
    let (w, h) = (width as usize, height as usize);
    let mut z = vec![f64::INFINITY; w * h];
    let mut owner = vec![Owner::Other; w * h];
    // Background: the wall and the floor, analytically (planes in camera space).
    let rot = at.camera_rot();
    let (floor_n, wall_n) = (rot * DVec3::Y, rot * DVec3::Z);
    let floor_d = at.camera_height;
    for y in 0..h {
        for x in 0..w {
            let d = k.unproject(x as f64, y as f64, 1.0);
            let mut best = at.wall / wall_n.dot(d).max(1e-9);
            let down = floor_n.dot(d);
            if down < 0.0 {
                best = best.min(floor_d / -down);
            }
            z[x + w * y] = best * d.z;
        }
    }
    for &(shape, who) in &scene.shapes {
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
                        owner[i] = who;
                    }
                }
            }
        }
    }
    (z, owner)
}

/// Whether each hand (right, left) can be seen in a frame: enough of its
/// disc shows, unhidden, inside the image and with a depth reading, for a
/// tracker to find it. A pixel in the projector's shadow (of the other hand
/// passing before it, say) or dropped on an edge has no reading, so the
/// sensor does not see it; `right_exact` and `left_exact` count those too
/// (the hand is in line of sight, whatever the sensor returns), for reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HandsSeen {
    pub right: bool,
    pub left: bool,
    pub right_exact: bool,
    pub left_exact: bool,
}

#[allow(clippy::too_many_arguments)]
fn hands_seen(
    truth: &Truth,
    exact: &[f64],
    depth: &[u16],
    owner: &[Owner],
    k: &Intrinsics,
    width: u32,
    radius: f64,
) -> HandsSeen {
    let w = width as usize;
    // The forearm's capsule ends at the hand's centre: its pixels within the
    // hand are the hand's. Counted in line of sight, and with a reading.
    let count = |who: Owner, arm: Owner, c: DVec3| {
        let (mut sight, mut read) = (0usize, 0usize);
        for (i, &o) in owner.iter().enumerate() {
            let hand = o == who
                || (o == arm && {
                    let q = k.unproject((i % w) as f64, (i / w) as f64, exact[i]);
                    (q - c).length() < radius * 1.2
                });
            if hand {
                sight += 1;
                read += (depth[i] != 0) as usize;
            }
        }
        (sight as f64, read as f64)
    };
    // A third of the disc a hand shows when nothing hides it.
    let expect = |p: DVec3| std::f64::consts::PI * (radius * k.fx / p.z.max(1.0)).powi(2) / 3.0;
    let (rs, rr) = count(Owner::RightHand, Owner::RightForearm, truth.right_hand);
    let (ls, lr) = count(Owner::LeftHand, Owner::LeftForearm, truth.left_hand);
    let (er, el) = (expect(truth.right_hand), expect(truth.left_hand));
    HandsSeen { right: rr >= er, left: lr >= el, right_exact: rs >= er, left_exact: ls >= el }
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
        let intrinsics = match config.zero_plane {
            Some(z) => z.intrinsics(w, h),
            None => Intrinsics::kinect_v1(w, h),
        };
        Ok(Subject { gesture, config, intrinsics, frame: 0, frames })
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
        let (f, t, _) = self.render_seen(i);
        (f, t)
    }

    /// Frame `i`, its truth, and which hands can be seen in it.
    pub fn render_seen(&self, i: u32) -> (DepthFrame, Truth, HandsSeen) {
        let c = &self.config;
        let t = i as f64 / c.fps.clamp(1.0, 1000.0);
        let scene = pose_scene(self.gesture, t, c);
        let at = Placement { distance: c.distance_mm, ..c.placement };
        let (exact, owner) = render_exact(&scene, &at, &self.intrinsics, c.width, c.height);
        let mut rng = Rng(c.seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9));
        let plane = c.zero_plane.unwrap_or(ZeroPlane::KINECT_V1_DEFAULT);
        let depth = degrade(&exact, c.width, c.height, &self.intrinsics, &plane, &c.sensor, &mut rng);
        let seen = hands_seen(&scene.truth, &exact, &depth, &owner, &self.intrinsics, c.width, c.physique.hand_radius);
        let frame = DepthFrame {
            width: c.width,
            height: c.height,
            timestamp_us: (t * 1e6).round() as u64,
            index: i,
            format: PixelFormat::Depth1Mm,
            depth,
        };
        (frame, scene.truth, seen)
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
mod tests;
