//! The error measures as the dissertation defines them (section 5.3.1):
//! Experiment I, the norm of the difference of the target's and the user's
//! rotation quaternions; Experiment II, for the slices the slice's distance
//! to the target's centre (voxels), for the Magic Lens the distance along
//! the screen's y axis between the projected lens centre and the projected
//! target centre (pixels). Plain maths; no GPU code.

use glam::{DMat3, DQuat, DVec3};
use loupe_engine::scene::{Camera, Projection};

/// The target rotation: `x_deg` about x, then `y_deg` about y (world axes).
pub fn target_rotation(x_deg: f64, y_deg: f64) -> DQuat {
    DQuat::from_rotation_y(y_deg.to_radians()) * DQuat::from_rotation_x(x_deg.to_radians())
}

/// ‖q_target − q_user‖, with the user's quaternion taken in the target's
/// hemisphere (q and −q are the same rotation). 0 for a match, 2·sin(θ/4)
/// for a residual rotation θ, at most √2.
pub fn rotation_error(target: DQuat, user: DQuat) -> f64 {
    let (t, u) = (target.normalize(), user.normalize());
    let u = if t.dot(u) < 0.0 { -u } else { u };
    (t - u).length()
}

/// The object's rotation that a camera orbiting the volume shows, relative
/// to the `base` camera: the camera turned by R⁻¹ shows the object turned by R.
pub fn object_rotation(base: &Camera, current: &Camera) -> DQuat {
    let m = |c: &Camera| {
        let b = c.basis();
        DMat3::from_cols(b.right, b.up, b.forward)
    };
    // R⁻¹ takes the base frame to the current one.
    let inv = m(current) * m(base).transpose();
    DQuat::from_mat3(&inv.transpose()).normalize()
}

/// Experiment II with a slice: |slice − target centre|, in voxels along z.
pub fn slice_error(slice_index: f64, target_index_z: f64) -> f64 {
    (slice_index - target_index_z).abs()
}

/// Where a point lands in a `width`×`height` view (pixel centres at +0.5,
/// row 0 at the top); `None` behind the eye.
pub fn project(camera: &Camera, p: DVec3, width: u32, height: u32) -> Option<(f64, f64)> {
    let b = camera.basis();
    let (hx, hy) = camera.half_extents(width, height);
    let d = p - camera.eye;
    let (nx, ny) = match camera.projection {
        Projection::Perspective { .. } => {
            let z = d.dot(b.forward);
            if z <= 1e-9 {
                return None;
            }
            (d.dot(b.right) / z / hx, d.dot(b.up) / z / hy)
        }
        Projection::Orthographic { .. } => (d.dot(b.right) / hx, d.dot(b.up) / hy),
    };
    Some(((nx + 1.0) * 0.5 * width as f64 - 0.5, (1.0 - ny) * 0.5 * height as f64 - 0.5))
}

/// Experiment II with the Magic Lens: the screen-y distance (pixels)
/// between the projected lens centre and the projected target centre.
pub fn lens_error(camera: &Camera, lens: DVec3, target: DVec3, width: u32, height: u32) -> f64 {
    match (project(camera, lens, width, height), project(camera, target, width, height)) {
        (Some(a), Some(b)) => (a.1 - b.1).abs(),
        _ => f64::from(height),
    }
}
