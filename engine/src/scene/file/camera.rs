//! The `[camera]` table (also a keyframe's `camera` in animation files):
//! a named view or an explicit eye, the projection, and how a camera is
//! placed for a volume once the scene's volume is known ([`camera_for`]).

use glam::DVec3;

use super::check::{fmt_vec, Checker, FieldError};
use super::raw::RawCamera;
use crate::scene::camera::{Camera, Projection};
use crate::volume::Volume;

/// The named camera views of `[camera] view = "..."`, in LPS patient
/// space (+x left, +y posterior, +z superior).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewPreset {
    /// In front of the face (at -y), looking towards +y; up is superior.
    Anterior,
    /// Behind the head (at +y), looking towards -y; up is superior.
    Posterior,
    /// At the patient's left (+x), looking towards -x; up is superior.
    Left,
    /// At the patient's right (-x), looking towards +x; up is superior.
    Right,
    /// Above the head (+z), looking down (-z); up is anterior (-y).
    Superior,
    /// Below the feet (-z), looking up (+z); up is anterior (-y).
    Inferior,
}

impl ViewPreset {
    pub const ALL: [ViewPreset; 6] = [
        ViewPreset::Anterior,
        ViewPreset::Posterior,
        ViewPreset::Left,
        ViewPreset::Right,
        ViewPreset::Superior,
        ViewPreset::Inferior,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ViewPreset::Anterior => "anterior",
            ViewPreset::Posterior => "posterior",
            ViewPreset::Left => "left",
            ViewPreset::Right => "right",
            ViewPreset::Superior => "superior",
            ViewPreset::Inferior => "inferior",
        }
    }

    pub fn from_name(name: &str) -> Option<ViewPreset> {
        ViewPreset::ALL.into_iter().find(|v| v.name() == name)
    }

    /// Viewing direction (eye towards target) and up, unit vectors.
    pub fn forward_up(self) -> (DVec3, DVec3) {
        match self {
            ViewPreset::Anterior => (DVec3::Y, DVec3::Z),
            ViewPreset::Posterior => (DVec3::NEG_Y, DVec3::Z),
            ViewPreset::Left => (DVec3::NEG_X, DVec3::Z),
            ViewPreset::Right => (DVec3::X, DVec3::Z),
            ViewPreset::Superior => (DVec3::NEG_Z, DVec3::NEG_Y),
            ViewPreset::Inferior => (DVec3::Z, DVec3::NEG_Y),
        }
    }
}

/// Where the eye is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// A named view, `distance` mm from the target (default: twice the
    /// volume's diagonal).
    View { view: ViewPreset, distance: Option<f64> },
    /// An explicit eye position (patient mm).
    Eye(DVec3),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProjectionSpec {
    Perspective {
        fov_y_deg: f64,
    },
    /// `None`: 1.1 × the volume's diagonal.
    Orthographic {
        height_mm: Option<f64>,
    },
}

/// A camera before it meets a volume: whatever is left out defaults to
/// something that frames the volume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    /// `None`: the volume's centre.
    pub target: Option<DVec3>,
    pub placement: Placement,
    /// `None`: the view's own up; for an explicit eye, superior (+z), or
    /// anterior (-y) when the eye looks along z.
    pub up: Option<DVec3>,
    pub projection: ProjectionSpec,
    pub near: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            target: None,
            placement: Placement::View { view: ViewPreset::Anterior, distance: None },
            up: None,
            projection: ProjectionSpec::Perspective { fov_y_deg: DEFAULT_FOV_Y_DEG },
            near: DEFAULT_NEAR,
        }
    }
}

const DEFAULT_FOV_Y_DEG: f64 = 30.0;
const DEFAULT_NEAR: f64 = 1e-3;

/// Places a camera for `volume` as `spec` says, filling the defaults from
/// the volume's centre and diagonal. Never fails: a degenerate up falls back
/// to another axis (see [`Camera::basis`]).
pub fn camera_for(volume: &Volume, spec: &CameraSpec) -> Camera {
    let diagonal = volume.diagonal();
    let diagonal = if diagonal.is_finite() && diagonal > 0.0 { diagonal } else { 1.0 };
    let target = spec.target.unwrap_or_else(|| volume.center());
    let (eye, view_up) = match spec.placement {
        Placement::View { view, distance } => {
            let (forward, up) = view.forward_up();
            (target - forward * distance.unwrap_or(2.0 * diagonal), up)
        }
        Placement::Eye(eye) => {
            let along_z = (target - eye).normalize_or_zero().z.abs() > 0.99;
            (eye, if along_z { DVec3::NEG_Y } else { DVec3::Z })
        }
    };
    let projection = match spec.projection {
        ProjectionSpec::Perspective { fov_y_deg } => Projection::Perspective { fov_y_deg },
        ProjectionSpec::Orthographic { height_mm } => {
            Projection::Orthographic { height_mm: height_mm.unwrap_or(1.1 * diagonal) }
        }
    };
    Camera { eye, target, up: spec.up.unwrap_or(view_up), projection, near: spec.near }
}

pub(super) fn camera(cx: &Checker, raw: Option<RawCamera>) -> Result<CameraSpec, FieldError> {
    camera_at(cx, raw, "camera")
}

/// A camera table; `key` names it in messages (`camera`, `keyframe[2].camera`).
pub(crate) fn camera_at(cx: &Checker, raw: Option<RawCamera>, key: &str) -> Result<CameraSpec, FieldError> {
    let Some(raw) = raw else { return Ok(CameraSpec::default()) };
    let target = raw.target.as_ref().map(|v| cx.point(v, &format!("{key}.target"))).transpose()?;
    let up = match &raw.up {
        None => None,
        Some(v) => {
            let u = cx.point(v, &format!("{key}.up"))?;
            if u.length() == 0.0 {
                return Err(cx.at(v, &format!("{key}.up"), "a non-zero direction", fmt_vec(u)));
            }
            Some(u)
        }
    };
    let placement = match (&raw.view, &raw.eye) {
        (Some(_), Some(eye)) => return Err(cx.at(eye, key, "either `view` or `eye`", "both")),
        (_, Some(eye)) => {
            if let Some(d) = &raw.distance {
                return Err(cx.at(
                    d,
                    &format!("{key}.distance"),
                    "no distance with `eye` (the eye fixes it)",
                    d.get_ref(),
                ));
            }
            Placement::Eye(cx.point(eye, &format!("{key}.eye"))?)
        }
        (view, None) => {
            let view = match view {
                None => ViewPreset::Anterior,
                Some(v) => {
                    let names = ViewPreset::ALL.map(ViewPreset::name);
                    ViewPreset::from_name(cx.choice(v, &format!("{key}.view"), &names)?).unwrap_or(ViewPreset::Anterior)
                }
            };
            let distance = raw.distance.as_ref().map(|d| cx.positive(d, &format!("{key}.distance"))).transpose()?;
            Placement::View { view, distance }
        }
    };
    let orthographic = match &raw.projection {
        None => false,
        Some(p) => cx.choice(p, &format!("{key}.projection"), &["perspective", "orthographic"])? == "orthographic",
    };
    let projection = if orthographic {
        if let Some(f) = &raw.fov_y_deg {
            return Err(cx.at(
                f,
                &format!("{key}.fov_y_deg"),
                "no field of view with projection = \"orthographic\"",
                f.get_ref(),
            ));
        }
        let height_mm = raw.height_mm.as_ref().map(|h| cx.positive(h, &format!("{key}.height_mm"))).transpose()?;
        ProjectionSpec::Orthographic { height_mm }
    } else {
        if let Some(h) = &raw.height_mm {
            return Err(cx.at(
                h,
                &format!("{key}.height_mm"),
                "no height_mm with a perspective projection",
                h.get_ref(),
            ));
        }
        let fov_y_deg = match &raw.fov_y_deg {
            None => DEFAULT_FOV_Y_DEG,
            Some(f) => cx.number(f, &format!("{key}.fov_y_deg"), "degrees in (0, 179]", |x| x > 0.0 && x <= 179.0)?,
        };
        ProjectionSpec::Perspective { fov_y_deg }
    };
    let near = match &raw.near {
        None => DEFAULT_NEAR,
        Some(n) => cx.number(n, &format!("{key}.near"), "a number >= 0 (mm)", |x| x >= 0.0)?,
    };
    Ok(CameraSpec { target, placement, up, projection, near })
}
