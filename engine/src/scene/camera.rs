//! The camera: eye, target, up, and a perspective or orthographic projection,
//! all in patient millimetres. Ray parameter `t` is the distance along the
//! ray from the eye (perspective) or from the eye plane (orthographic).

use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Projection {
    /// Vertical field of view in degrees.
    Perspective { fov_y_deg: f64 },
    /// Height of the view in millimetres.
    Orthographic { height_mm: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: DVec3,
    pub target: DVec3,
    pub up: DVec3,
    pub projection: Projection,
    /// Near plane distance (mm): rays start no closer than this.
    pub near: f64,
}

/// Orthonormal camera frame: `right`, `up`, and `forward` (towards the target).
#[derive(Clone, Copy, Debug)]
pub struct Basis {
    pub right: DVec3,
    pub up: DVec3,
    pub forward: DVec3,
}

impl Camera {
    /// A camera looking at `target` from `distance` mm along `-forward`.
    pub fn looking_at(target: DVec3, forward: DVec3, up: DVec3, distance: f64, fov_y_deg: f64) -> Self {
        let f = forward.normalize();
        Camera { eye: target - f * distance, target, up, projection: Projection::Perspective { fov_y_deg }, near: 1e-3 }
    }

    /// The camera frame. A degenerate up (parallel to forward) falls back to
    /// another axis instead of producing NaN.
    pub fn basis(&self) -> Basis {
        let mut forward = self.target - self.eye;
        if forward.length_squared().is_nan() || forward.length_squared() <= 0.0 || !forward.is_finite() {
            forward = DVec3::NEG_Z;
        }
        let forward = forward.normalize();
        let mut right = forward.cross(self.up);
        if right.length_squared() < 1e-20 {
            let alt = if forward.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
            right = forward.cross(alt);
        }
        let right = right.normalize();
        let up = right.cross(forward);
        Basis { right, up, forward }
    }

    /// Half extents of the image plane: for perspective, tangents of the
    /// half angles; for orthographic, half sizes in mm.
    pub fn half_extents(&self, width: u32, height: u32) -> (f64, f64) {
        let aspect = width as f64 / height.max(1) as f64;
        let hy = match self.projection {
            Projection::Perspective { fov_y_deg } => (fov_y_deg.clamp(1e-3, 179.0).to_radians() * 0.5).tan(),
            Projection::Orthographic { height_mm } => height_mm.abs().max(1e-9) * 0.5,
        };
        (hy * aspect, hy)
    }

    /// The ray through the centre of pixel (`px`, `py`), row 0 at the top:
    /// origin and unit direction in patient space. `t` along it is in mm.
    pub fn ray(&self, px: f64, py: f64, width: u32, height: u32) -> (DVec3, DVec3) {
        let b = self.basis();
        let (hx, hy) = self.half_extents(width, height);
        let nx = (px + 0.5) / width as f64 * 2.0 - 1.0;
        let ny = 1.0 - (py + 0.5) / height as f64 * 2.0;
        match self.projection {
            Projection::Perspective { .. } => {
                let d = (b.forward + b.right * (nx * hx) + b.up * (ny * hy)).normalize();
                (self.eye, d)
            }
            Projection::Orthographic { .. } => (self.eye + b.right * (nx * hx) + b.up * (ny * hy), b.forward),
        }
    }
}
