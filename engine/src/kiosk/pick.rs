//! The mouse's pick on the CPU: the first point along the cursor's ray
//! where the context's transfer function becomes visible, and the surface
//! normal there, from the scene's voxels, skipping what the erase
//! selections took away (the ray between each one's kept surface and its
//! deformed surface, as the raycast leaves it out), so after an erase the
//! lens goes to the depth the surgeon now sees. One ray a mouse event
//! costs well under a millisecond, and the frames in flight never wait
//! for a readback.

use glam::{DMat4, DVec3};

use crate::input::Pick;
use crate::mesh::Mesh;
use crate::scene::{Camera, TransferFunction};
use crate::volume::Volume;

/// Opacity at which a sample counts as the visible surface.
pub const PICK_OPACITY: f64 = 0.05;

fn value_at(v: &Volume, p: DVec3) -> Option<f64> {
    let i = v.patient_to_index().transform_point3(p).round();
    let inside = (0..3).all(|a| i[a] >= 0.0 && i[a] < v.dims[a] as f64);
    inside.then(|| v.value(i.x as u32, i.y as u32, i.z as u32))
}

/// An erase selection as it stands: its kept mesh, the brush's current
/// positions of its deformable copy, and their mesh-to-patient transform.
pub struct Cut<'a> {
    pub mesh: &'a Mesh,
    pub deformed: &'a [[f32; 3]],
    pub to_patient: DMat4,
}

/// The nearest `t` > 0 at which the ray meets the mesh with these positions.
fn nearest_hit(origin: DVec3, dir: DVec3, indices: &[u32], positions: &[[f32; 3]], to_patient: &DMat4) -> Option<f64> {
    let at = |i: u32| {
        let p = positions.get(i as usize)?;
        Some(to_patient.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)))
    };
    let mut best: Option<f64> = None;
    for tri in indices.chunks_exact(3) {
        let (Some(a), Some(b), Some(c)) = (at(tri[0]), at(tri[1]), at(tri[2])) else { continue };
        // Möller–Trumbore, both faces.
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / det;
        let s = origin - a;
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(e1);
        let v = dir.dot(q) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = e2.dot(q) * inv;
        if t > 0.0 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}

impl Cut<'_> {
    /// The stretch of the ray the erase removed: from the kept surface to
    /// the deformed one, where the deformed one lies deeper.
    pub fn erased(&self, origin: DVec3, dir: DVec3) -> Option<(f64, f64)> {
        let kept = nearest_hit(origin, dir, &self.mesh.indices, &self.mesh.positions, &self.to_patient)?;
        let deformed = nearest_hit(origin, dir, &self.mesh.indices, self.deformed, &self.to_patient)?;
        (deformed > kept).then_some((kept, deformed))
    }
}

/// Where the ray through pixel (`x`, `y`) of a `width`×`height` view first
/// meets the visible volume, samples inside what `cuts` erased skipped;
/// `None` over the background.
#[allow(clippy::too_many_arguments)]
pub fn pick(
    volume: &Volume,
    tf: &TransferFunction,
    camera: &Camera,
    x: f64,
    y: f64,
    width: u32,
    height: u32,
    cuts: &[Cut],
) -> Option<Pick> {
    let (origin, dir) = camera.ray(x, y, width, height);
    let erased: Vec<(f64, f64)> = cuts.iter().filter_map(|c| c.erased(origin, dir)).collect();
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
        if let Some(&(_, end)) = erased.iter().find(|(a, b)| (*a..*b).contains(&t)) {
            t = end;
            continue;
        }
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
        let p = pick(&v, &tf, &cam, 31.5, 31.5, 64, 64, &[]).expect("hit");
        assert!((p.t_mm - 90.0).abs() < 1.5, "surface about 90 mm from the eye: {}", p.t_mm);
        let n = p.normal.expect("normal");
        assert!(n.dot(DVec3::Z) > 0.9, "facing the eye: {n}");
        assert!(pick(&v, &tf, &cam, 0.0, 0.0, 64, 64, &[]).is_none(), "the corner ray misses");
    }

    #[test]
    fn after_an_erase_the_pick_lands_on_the_surface_now_visible() {
        let v = ball();
        let tf = TransferFunction::ramp(50.0, 200.0);
        let cam = Camera::looking_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 100.0, 30.0);
        // The selection's kept mesh: a box around the ball (its front face at z = 12);
        // the brush pushed the front face back to z = 2, erasing the ball's front 8 mm.
        let s = 12.0f32;
        let kept = Mesh {
            positions: vec![
                [-s, -s, -s],
                [s, -s, -s],
                [s, s, -s],
                [-s, s, -s],
                [-s, -s, s],
                [s, -s, s],
                [s, s, s],
                [-s, s, s],
            ],
            indices: vec![
                0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 3, 6, 2, 3, 7, 6, 0, 4, 7, 0, 7, 3, 1, 2, 6, 1,
                6, 5,
            ],
        };
        let mut deformed = kept.positions.clone();
        for p in deformed.iter_mut().skip(4) {
            p[2] = 2.0;
        }
        let cut = Cut { mesh: &kept, deformed: &deformed, to_patient: DMat4::IDENTITY };
        let before = pick(&v, &tf, &cam, 31.5, 31.5, 64, 64, &[]).unwrap();
        let after = pick(&v, &tf, &cam, 31.5, 31.5, 64, 64, &[cut]).unwrap();
        assert!((before.t_mm - 90.0).abs() < 1.5, "the skin: {}", before.t_mm);
        // The ball is solid: past the erased stretch it is visible at once, at z = 2.
        assert!((after.t_mm - 98.0).abs() < 1.0, "the erased surface: {}", after.t_mm);
        // An unedited selection (deformed = kept) changes nothing.
        let same = Cut { mesh: &kept, deformed: &kept.positions, to_patient: DMat4::IDENTITY };
        assert_eq!(pick(&v, &tf, &cam, 31.5, 31.5, 64, 64, &[same]), Some(before));
    }
}
