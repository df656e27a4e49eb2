//! The reference's own camera model: one ray per pixel from the scene
//! camera's raw fields (eye, target, up, vertical field of view or view
//! height, near), written independently of `scene::Camera`'s derived
//! functions (`basis`, `half_extents`, `ray`), which also build the GPU's
//! matrices; sharing them would let a wrong field of view pass every
//! GPU-vs-reference test. Plain f64 maths; no GPU code.

use glam::DVec3;

use crate::scene::{Camera, Projection};

/// How the rays fan out from the eye's frame.
#[derive(Clone, Copy, Debug)]
enum Lens {
    /// All rays start at the eye; the image plane at distance 1 along the
    /// view axis is `2 · tan(fov_y / 2)` high.
    Pinhole { tan_half_fov: f64 },
    /// All rays are parallel to the view axis and start on the plane
    /// through the eye; the image is `height` mm high.
    Parallel { height: f64 },
}

/// The rays of a `width × height` image, pixels square, row 0 at the top.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ViewRays {
    eye: DVec3,
    /// Unit vector from the eye towards the target.
    axis: DVec3,
    /// Unit vectors along the image's columns (left to right) and rows
    /// (bottom to top), both perpendicular to `axis`.
    across: DVec3,
    upward: DVec3,
    lens: Lens,
    width: u32,
    height: u32,
}

impl ViewRays {
    /// From the camera's raw fields. The same conventions as the scene
    /// file's camera (the contract, not its code): an eye on its target
    /// looks along -z; an `up` along the view axis (or not finite) is
    /// replaced by the one that puts `axis × x` (`axis × y` where the axis is
    /// mostly along x) on the right; the field of view is clamped to
    /// [1e-3°, 179°] and a view height to at least 1e-9 mm.
    pub(crate) fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let to_target = camera.target - camera.eye;
        let axis =
            if to_target.is_finite() && to_target.length() > 0.0 { to_target / to_target.length() } else { -DVec3::Z };
        // Gram-Schmidt: the part of `up` perpendicular to the view axis.
        let mut upward = camera.up - axis * camera.up.dot(axis);
        if !upward.is_finite() || upward.length() < 1e-10 {
            let fallback = if axis.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
            // Right is then along axis × fallback, and up = right × axis.
            upward = axis.cross(fallback).cross(axis);
        }
        let upward = upward / upward.length();
        let across = axis.cross(upward);
        let lens = match camera.projection {
            Projection::Perspective { fov_y_deg } => {
                let half_angle = fov_y_deg.clamp(1e-3, 179.0) * std::f64::consts::PI / 360.0;
                Lens::Pinhole { tan_half_fov: half_angle.sin() / half_angle.cos() }
            }
            Projection::Orthographic { height_mm } => Lens::Parallel { height: height_mm.abs().max(1e-9) },
        };
        ViewRays { eye: camera.eye, axis, across, upward, lens, width, height }
    }

    /// The ray through the centre of pixel (`px`, `py`): origin and unit
    /// direction. Pixel (`px`, `py`) spans `[px, px + 1] × [py, py + 1]` of
    /// the image, whose centre `(w / 2, h / 2)` is on the view axis.
    pub(crate) fn ray(&self, px: f64, py: f64) -> (DVec3, DVec3) {
        let rows = self.height.max(1) as f64;
        // Offsets from the image centre in pixels, rightwards and upwards.
        let right_px = px + 0.5 - self.width as f64 / 2.0;
        let up_px = rows / 2.0 - (py + 0.5);
        match self.lens {
            Lens::Pinhole { tan_half_fov } => {
                // One pixel on the plane at distance 1 is 2·tan(fov/2)/h.
                let pixel = 2.0 * tan_half_fov / rows;
                let d = self.axis + self.across * (right_px * pixel) + self.upward * (up_px * pixel);
                (self.eye, d / d.length())
            }
            Lens::Parallel { height } => {
                let pixel = height / rows;
                (self.eye + self.across * (right_px * pixel) + self.upward * (up_px * pixel), self.axis)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance from `p` to the ray's line.
    fn miss(ray: (DVec3, DVec3), p: DVec3) -> f64 {
        let v = p - ray.0;
        (v - ray.1 * v.dot(ray.1)).length()
    }

    #[test]
    fn known_points_land_on_hand_computed_pixels() {
        // Eye at the origin looking along +y, z up: right is +x. 60° field
        // of view, so tan(30°) = 1/√3 = 0.577350; a 200 × 100 image.
        let cam = Camera {
            eye: DVec3::ZERO,
            target: DVec3::new(0.0, 10.0, 0.0),
            up: DVec3::Z,
            projection: Projection::Perspective { fov_y_deg: 60.0 },
            near: 1.0,
        };
        let rays = ViewRays::new(&cam, 200, 100);
        // Image positions (x, y) in pixels: the ray at continuous position
        // (x, y) is `ray(x - 0.5, y - 0.5)`.
        let at = |x: f64, y: f64| rays.ray(x - 0.5, y - 0.5);
        let t = 1.0 / 3f64.sqrt();
        // (0, 10, 0) is on the optical axis: the image centre (100, 50).
        assert!(miss(at(100.0, 50.0), DVec3::new(0.0, 10.0, 0.0)) < 1e-12);
        // tan(30°)·10 = 5.773503 mm above the axis at depth 10: the middle
        // of the top edge (100, 0); as far below: the bottom edge (100, 100).
        assert!(miss(at(100.0, 0.0), DVec3::new(0.0, 10.0, 10.0 * t)) < 1e-12);
        assert!(miss(at(100.0, 100.0), DVec3::new(0.0, 10.0, -10.0 * t)) < 1e-12);
        // Square pixels, aspect 2: the right edge (200, 50) is 2·tan(30°)·10
        // = 11.547005 mm to the right at depth 10.
        assert!(miss(at(200.0, 50.0), DVec3::new(20.0 * t, 10.0, 0.0)) < 1e-12);
        // (3, 20, 2): x/y = 0.15 and z/y = 0.1 on the plane at depth 1,
        // where one pixel is 2·tan(30°)/100 = 0.0115470: 0.15/0.011547 =
        // 12.990381 px right and 0.1/0.011547 = 8.660254 px up of the
        // centre, i.e. (112.990381, 41.339746).
        assert!(miss(at(112.990381, 41.339746), DVec3::new(3.0, 20.0, 2.0)) < 1e-5);
        // The pixel containing it is (112, 41): its centre ray passes
        // within half a pixel (0.5 · 0.011547 · 20 mm ≈ 0.115 mm) per axis.
        assert!(miss(rays.ray(112.0, 41.0), DVec3::new(3.0, 20.0, 2.0)) < 0.115 * 2f64.sqrt());
        // Every ray starts at the eye and has unit length.
        let (o, d) = rays.ray(17.0, 83.0);
        assert_eq!(o, DVec3::ZERO);
        assert!((d.length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn orthographic_rays_are_parallel_on_the_eye_plane() {
        // Looking along -x from (50, 0, 0), up z: right is (-x) × z = +y. A 40 mm
        // high view on 80 × 40 pixels: 1 mm per pixel.
        let cam = Camera {
            eye: DVec3::new(50.0, 0.0, 0.0),
            target: DVec3::ZERO,
            up: DVec3::Z,
            projection: Projection::Orthographic { height_mm: 40.0 },
            near: 1.0,
        };
        let rays = ViewRays::new(&cam, 80, 40);
        let (o, d) = rays.ray(0.0, 0.0);
        // Pixel (0, 0)'s centre is 39.5 px left and 19.5 px up of the centre.
        assert!((o - DVec3::new(50.0, -39.5, 19.5)).length() < 1e-12, "{o}");
        assert!((d - DVec3::NEG_X).length() < 1e-12);
    }

    #[test]
    fn degenerate_cameras_give_unit_rays() {
        for (eye, up) in [(DVec3::ZERO, DVec3::Z), (DVec3::new(0.0, 0.0, -5.0), DVec3::Z), (DVec3::X, DVec3::X)] {
            let cam = Camera {
                eye,
                target: DVec3::ZERO,
                up,
                projection: Projection::Perspective { fov_y_deg: 400.0 },
                near: 1.0,
            };
            let (_, d) = ViewRays::new(&cam, 3, 0).ray(1.0, 1.0);
            assert!(d.is_finite() && (d.length() - 1.0).abs() < 1e-12, "{eye} {up}: {d}");
        }
    }
}
