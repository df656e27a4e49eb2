//! The mouse's pick on the CPU: the first point along the cursor's ray
//! where the context's transfer function becomes visible, and the surface
//! normal there, from the scene's voxels. One ray a mouse event costs
//! microseconds, and the frames in flight never wait for a readback.

use glam::DVec3;

use crate::input::Pick;
use crate::scene::{Camera, TransferFunction};
use crate::volume::Volume;

/// Opacity at which a sample counts as the visible surface.
pub const PICK_OPACITY: f64 = 0.05;

fn value_at(v: &Volume, p: DVec3) -> Option<f64> {
    let i = v.patient_to_index().transform_point3(p).round();
    let inside = (0..3).all(|a| i[a] >= 0.0 && i[a] < v.dims[a] as f64);
    inside.then(|| v.value(i.x as u32, i.y as u32, i.z as u32))
}

/// Where the ray through pixel (`x`, `y`) of a `width`×`height` view first
/// meets the visible volume; `None` over the background.
pub fn pick(
    volume: &Volume,
    tf: &TransferFunction,
    camera: &Camera,
    x: f64,
    y: f64,
    width: u32,
    height: u32,
) -> Option<Pick> {
    let (origin, dir) = camera.ray(x, y, width, height);
    let centre = volume.center();
    let radius = volume.diagonal() * 0.5;
    // The ray's stretch through the volume's bounding sphere.
    let oc = origin - centre;
    let b = oc.dot(dir);
    let disc = b * b - (oc.length_squared() - radius * radius);
    if disc < 0.0 {
        return None;
    }
    let (t0, t1) = ((-b - disc.sqrt()).max(camera.near), -b + disc.sqrt());
    let step = volume.min_spacing() * 0.5;
    let mut t = t0;
    while t <= t1 {
        let p = origin + dir * t;
        if let Some(v) = value_at(volume, p) {
            if tf.eval(v)[3] >= PICK_OPACITY {
                let h = volume.min_spacing();
                let d = |a: DVec3| value_at(volume, p + a * h).unwrap_or(v) - value_at(volume, p - a * h).unwrap_or(v);
                let g = DVec3::new(d(DVec3::X), d(DVec3::Y), d(DVec3::Z));
                // Values rise into the object: the outward normal points down the gradient.
                let normal = (g.length_squared() > 1e-24).then(|| -g.normalize());
                return Some(Pick { t_mm: t, normal });
            }
        }
        t += step;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::Voxels;

    /// A ball of value 200 and radius 10 mm, 1 mm voxels, centred at the origin.
    fn ball() -> Volume {
        let n = 32u32;
        let c = (n as f64 - 1.0) * 0.5;
        let mut v = vec![0u8; (n * n * n) as usize];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let p = DVec3::new(i as f64 - c, j as f64 - c, k as f64 - c);
                    if p.length() <= 10.0 {
                        v[(i + n * (j + n * k)) as usize] = 200;
                    }
                }
            }
        }
        Volume::axis_aligned([n, n, n], [1.0; 3], [-c; 3], Voxels::U8(v))
    }

    #[test]
    fn picks_the_ball_surface_and_its_normal_and_misses_beside_it() {
        let v = ball();
        let tf = TransferFunction::ramp(50.0, 200.0);
        let cam = Camera::looking_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 100.0, 30.0);
        let p = pick(&v, &tf, &cam, 31.5, 31.5, 64, 64).expect("hit");
        assert!((p.t_mm - 90.0).abs() < 1.5, "surface about 90 mm from the eye: {}", p.t_mm);
        let n = p.normal.expect("normal");
        assert!(n.dot(DVec3::Z) > 0.9, "facing the eye: {n}");
        assert!(pick(&v, &tf, &cam, 0.0, 0.0, 64, 64).is_none(), "the corner ray misses");
    }
}
