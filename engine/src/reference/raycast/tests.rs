//! Tests of the raycaster against closed forms: transmittance through a
//! uniform slab, early termination, MIP, convergence as the step shrinks,
//! shading in patient space, anisotropic and sheared volumes, and inputs
//! that must render as background or be cut short.

use glam::{DMat4, DVec3, DVec4};

use super::*;
use crate::reference::compare::compare;
use crate::scene::{ColorPoint, Mode, OpacityPoint, Projection};
use crate::volume::Voxels;

fn volume_from(dims: [u32; 3], spacing: [f64; 3], origin: [f64; 3], f: impl Fn(u32, u32, u32) -> f32) -> Volume {
    let mut v = Vec::with_capacity(dims.iter().map(|&d| d as usize).product());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                v.push(f(i, j, k));
            }
        }
    }
    Volume::axis_aligned(dims, spacing, origin, Voxels::F32(v))
}

fn constant_tf(rgb: [f64; 3], a: f64) -> TransferFunction {
    TransferFunction::new(vec![ColorPoint { x: 0.0, rgb }], vec![OpacityPoint { x: 0.0, a }]).unwrap()
}

fn ortho(target: DVec3, forward: DVec3, up: DVec3, height_mm: f64) -> Camera {
    Camera {
        eye: target - forward.normalize() * 500.0,
        target,
        up,
        projection: Projection::Orthographic { height_mm },
        near: 1e-3,
    }
}

fn no_ert(mode: Mode) -> Quality {
    Quality { ert_threshold: 1.0, jitter: false, mode, ..Quality::default() }
}

fn assert_sane(img: &RefImage) {
    for (i, p) in img.pixels.iter().enumerate() {
        for c in p {
            assert!(c.is_finite() && (0.0..=1.0).contains(c), "pixel {i} = {p:?}");
        }
        assert!(p[0] <= p[3] + 1e-12 && p[1] <= p[3] + 1e-12 && p[2] <= p[3] + 1e-12, "pixel {i} = {p:?}");
    }
}

#[test]
fn uniform_slab_matches_closed_form_transmittance() {
    // 10 × 12 × 7 voxels of 0.8 × 1.1 × 1.7 mm, seen along +z: every ray
    // inside the footprint crosses the full depth, 7 × 1.7 mm.
    let spacing = [0.8, 1.1, 1.7];
    let vol = volume_from([10, 12, 7], spacing, [3.0, -2.0, 40.0], |_, _, _| 0.5);
    let (rgb, a) = ([0.2, 0.6, 0.9], 0.07);
    let tf = constant_tf(rgb, a);
    let chord = 7.0 * 1.7;
    let unit = 1.3;
    for (step, offset) in [(0.5, 0.0), (0.37, 0.61), (3.0, 0.25)] {
        let q = Quality { step_voxels: step, opacity_unit_mm: unit, ..no_ert(Mode::Composite) };
        // 40 mm tall view, 40 px: pixel centres at half-mm offsets never
        // land on the footprint's edges.
        let cam = ortho(vol.center(), DVec3::Z, DVec3::NEG_Y, 40.0);
        let img = render(&vol, &tf, &cam, &q, 40, 40, offset);
        let expected = 1.0 - (1.0 - a).powf(chord / unit);
        let b = cam.basis();
        let (mut inside, mut outside) = (0, 0);
        for y in 0..40 {
            for x in 0..40 {
                let (o, _) = cam.ray(x as f64, y as f64, 40, 40);
                let rel = o - vol.center();
                let (u, v) = (rel.dot(b.right).abs(), rel.dot(b.up).abs());
                let p = img.pixel(x, y).unwrap();
                if u < 5.0 * 0.8 && v < 6.0 * 1.1 {
                    inside += 1;
                    assert!((p[3] - expected).abs() < 1e-12, "step {step}: A = {} vs {expected}", p[3]);
                    for c in 0..3 {
                        assert!((p[c] - rgb[c] * expected).abs() < 1e-12);
                    }
                } else {
                    outside += 1;
                    assert_eq!(p, [0.0; 4]);
                }
            }
        }
        assert!(inside > 100 && outside > 100);
    }
}

#[test]
fn ert_stops_right_after_the_threshold() {
    let vol = volume_from([8, 8, 40], [1.0; 3], [0.0; 3], |_, _, _| 1.0);
    let tf = constant_tf([1.0; 3], 0.2);
    let q = Quality { step_voxels: 1.0, ert_threshold: 0.5, ..no_ert(Mode::Composite) };
    let cam = ortho(vol.center(), DVec3::Z, DVec3::Y, 4.0);
    let img = render(&vol, &tf, &cam, &q, 4, 4, 0.5);
    // Cells of 1 mm aligned with the volume's faces: 1 - 0.8^n first
    // reaches 0.5 at n = 4.
    let expected = 1.0 - 0.8f64.powi(4);
    for p in &img.pixels {
        assert!((p[3] - expected).abs() < 1e-12, "{p:?}");
    }
}

#[test]
fn mip_finds_one_bright_voxel() {
    let dims = [16, 16, 16];
    let bright = (5, 9, 7);
    let vol = volume_from(dims, [1.0; 3], [0.0; 3], |i, j, k| if (i, j, k) == bright { 3.0 } else { 0.0 });
    let tf = TransferFunction::ramp(0.0, 3.0);
    // One pixel per voxel column: with up = -y, right is +x and pixel
    // (x, y) looks down column (x, y).
    let cam = ortho(vol.center(), DVec3::Z, DVec3::NEG_Y, 16.0);
    for (step, offset) in [(0.5, 0.0), (0.3, 0.37), (1.0, 0.5)] {
        let q = Quality { step_voxels: step, ..no_ert(Mode::Mip) };
        let img = render(&vol, &tf, &cam, &q, 16, 16, offset);
        for y in 0..16u32 {
            for x in 0..16u32 {
                let p = img.pixel(x, y).unwrap();
                assert_eq!(p[3], 1.0);
                assert!(p[0] == p[1] && p[1] == p[2]);
                if (x, y) == (bright.0, bright.1) {
                    // Some sample lies within h/2 of the peak, where the
                    // field falls off linearly by 1/3 of the ramp per voxel.
                    assert!(p[0] >= 1.0 - step * 0.5 - 1e-12 && p[0] <= 1.0, "{p:?}");
                } else {
                    assert!(p[0] < 1e-12, "({x}, {y}): {p:?}");
                }
            }
        }
    }
    // A ray that misses the box is background in MIP too.
    let wide = ortho(vol.center(), DVec3::Z, DVec3::Y, 64.0);
    let img = render(&vol, &tf, &wide, &no_ert(Mode::Mip), 8, 8, 0.0);
    assert_eq!(img.pixel(0, 0).unwrap(), [0.0; 4]);
}

/// A soft ball: 1 at the centre falling smoothly to 0 at `r` mm.
fn soft_ball(dims: [u32; 3], spacing: [f64; 3], r: f64) -> Volume {
    let c = [0, 1, 2].map(|a| (dims[a] as f64 - 1.0) * 0.5 * spacing[a]);
    volume_from(dims, spacing, [0.0; 3], |i, j, k| {
        let p = [i as f64 * spacing[0] - c[0], j as f64 * spacing[1] - c[1], k as f64 * spacing[2] - c[2]];
        let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() / r;
        (1.0 - d * d).max(0.0).powi(2) as f32
    })
}

#[test]
fn image_converges_as_the_step_shrinks() {
    // Structure at the scale of a few voxels, seen through: every part
    // of the ray contributes, so the step error is not hidden.
    let vol = volume_from([20, 20, 20], [1.0; 3], [0.0; 3], |i, j, k| {
        let (x, y, z) = (i as f64, j as f64, k as f64);
        (0.5 + 0.5 * (0.9 * x).sin() * (0.7 * y).cos() * (0.8 * z + 0.3).sin()) as f32
    });
    let tf = TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [0.0, 0.2, 1.0] }, ColorPoint { x: 1.0, rgb: [1.0, 0.8, 0.1] }],
        vec![OpacityPoint { x: 0.3, a: 0.0 }, OpacityPoint { x: 0.6, a: 0.05 }, OpacityPoint { x: 1.0, a: 0.3 }],
    )
    .unwrap();
    let cam = Camera::looking_at(vol.center(), DVec3::new(0.3, 1.0, 0.2), DVec3::Z, 60.0, 30.0);
    let render_at = |step: f64| {
        let q = Quality { step_voxels: step, ..no_ert(Mode::Composite) };
        render(&vol, &tf, &cam, &q, 24, 24, 0.3)
    };
    let finest = render_at(0.03125);
    let mut errors = Vec::new();
    for step in [0.5, 0.25, 0.125, 0.0625] {
        let img = render_at(step);
        assert_sane(&img);
        errors.push(compare(&finest.pixels, &img.pixels).unwrap().mean_abs);
    }
    // Midpoint sampling of a smooth integrand: halving the step should
    // roughly quarter the error; ask for at least halving.
    for w in errors.windows(2) {
        assert!(w[1] < 0.5 * w[0], "errors do not shrink: {errors:?}");
    }
    assert!(errors[0] > 1e-4, "the test volume is too easy: {errors:?}");
}

#[test]
fn no_nan_at_the_extremes() {
    let vol = soft_ball([12, 10, 9], [0.7, 1.0, 1.9], 5.0);
    let tf = TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [1.0, 0.5, 0.0] }],
        vec![OpacityPoint { x: 0.0, a: 0.0 }, OpacityPoint { x: 0.5, a: 1.0 }],
    )
    .unwrap();
    let shaded = |step: f64, mode: Mode| Quality {
        step_voxels: step,
        shading: Some(Shading::default()),
        ert_threshold: 0.99,
        mode,
        ..Quality::default()
    };
    let c = vol.center();
    let inside = Camera::looking_at(c, DVec3::new(1.0, 0.2, 0.1), DVec3::Z, 0.5, 90.0);
    let outside = Camera::looking_at(c, DVec3::new(-0.4, 1.0, -0.3), DVec3::Z, 40.0, 40.0);
    // Orthographic along z with pixel centres exactly on the x = -0.5
    // and y = -0.5 voxel faces (index space = patient space + offsets).
    let lo = vol.corners()[0];
    let on_faces = Camera {
        eye: DVec3::new(lo.x, lo.y, -100.0),
        target: DVec3::new(lo.x, lo.y, 0.0),
        up: DVec3::Y,
        projection: Projection::Orthographic { height_mm: 2.0 },
        near: 0.0,
    };
    let cases = [
        (inside, shaded(1e-3, Mode::Composite), 6),
        (outside, shaded(1e-3, Mode::Mip), 6),
        (outside, shaded(50.0, Mode::Composite), 16),
        (inside, shaded(50.0, Mode::Composite), 16),
        // Odd sizes put the middle ray exactly on the camera's axis.
        (on_faces, shaded(0.5, Mode::Composite), 17),
        (on_faces, shaded(0.5, Mode::Mip), 17),
        (outside, shaded(-1.0, Mode::Composite), 4),
        (outside, shaded(f64::NAN, Mode::Composite), 4),
        (outside, Quality { opacity_unit_mm: 0.0, ..shaded(0.7, Mode::Composite) }, 8),
    ];
    for (i, (cam, q, size)) in cases.iter().enumerate() {
        let img = render(&vol, &tf, cam, q, *size, *size, 0.99999);
        assert_sane(&img);
        if i < 2 {
            assert!(img.pixels.iter().any(|p| p[3] > 0.0), "case {i} saw nothing");
        }
    }
    // A zero-length ray interval: the eye sits on the far face, looking out.
    let hi = vol.corners()[7];
    let edge = Camera::looking_at(hi, DVec3::ONE, DVec3::Z, 0.0, 60.0);
    assert_sane(&render(&vol, &tf, &edge, &shaded(0.5, Mode::Composite), 8, 8, 0.0));
    // Far from the origin, with a rotated, sheared affine.
    let mut far = vol.clone();
    far.index_to_patient = DMat4::from_cols(
        DVec4::new(0.6, 0.3, 0.0, 0.0),
        DVec4::new(-0.2, 0.9, 0.1, 0.0),
        DVec4::new(0.0, 0.4, 1.8, 0.0),
        DVec4::new(1.0e6, -2.0e6, 5.0e5, 1.0),
    );
    let cam = Camera::looking_at(far.center(), DVec3::new(0.2, 1.0, 0.1), DVec3::Z, 50.0, 30.0);
    let img = render(&far, &tf, &cam, &shaded(0.5, Mode::Composite), 12, 12, 0.0);
    assert_sane(&img);
    assert!(img.pixels.iter().any(|p| p[3] > 0.5));
}

#[test]
fn bad_inputs_render_as_background() {
    let tf = constant_tf([1.0; 3], 0.5);
    let cam = Camera::looking_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 20.0, 30.0);
    let q = Quality::default();
    let good = Volume::axis_aligned([4, 4, 4], [1.0; 3], [-1.5; 3], Voxels::U8(vec![9; 64]));
    assert!(render(&good, &tf, &cam, &q, 6, 6, 0.0).pixels.iter().any(|p| p[3] > 0.5));
    let short = Volume { voxels: Voxels::U8(vec![9; 10]), ..good.clone() };
    let flat = Volume::axis_aligned([4, 4, 4], [1.0, 0.0, 1.0], [-1.5; 3], Voxels::U8(vec![9; 64]));
    let empty = Volume { dims: [4, 0, 4], voxels: Voxels::U8(vec![]), ..good.clone() };
    for vol in [short, flat, empty] {
        let img = render(&vol, &tf, &cam, &q, 6, 6, 0.0);
        assert!(img.pixels.iter().all(|p| *p == [0.0; 4]));
    }
    let no_points = TransferFunction { color: vec![], opacity: tf.opacity.clone() };
    assert!(render(&good, &no_points, &cam, &q, 6, 6, 0.0).pixels.iter().all(|p| *p == [0.0; 4]));
    let img = render(&good, &tf, &cam, &q, 0, 5, 0.0);
    assert!(img.pixels.is_empty() && img.to_rgba8().is_empty());
}

#[test]
fn shading_follows_the_patient_space_normal() {
    // Value = index i on a sheared grid: its iso-surfaces are the planes
    // spanned by the j and k axes in patient space, so a view along the
    // j axis grazes them (n·d = 0) and a view along their normal meets
    // them head-on (n·d = 1).
    let dims = [9, 9, 9];
    let mut vol = volume_from(dims, [1.0; 3], [0.0; 3], |i, _, _| i as f32);
    let (ax, ay, az) = (DVec3::new(0.9, 0.1, 0.0), DVec3::new(0.5, 1.4, 0.2), DVec3::new(0.0, -0.3, 2.0));
    vol.index_to_patient = DMat4::from_cols(ax.extend(0.0), ay.extend(0.0), az.extend(0.0), DVec4::W);
    let normal = ay.cross(az).normalize();
    let rgb = [0.3, 0.5, 0.7];
    let sh = Shading { ambient: 0.2, diffuse: 0.6, specular: 0.25, shininess: 8.0 };
    let tf = constant_tf(rgb, 0.3);
    let q = Quality { shading: Some(sh), ..no_ert(Mode::Composite) };
    for (forward, ndl) in [(ay, 0.0), (normal, 1.0), (-normal, 1.0)] {
        let up = if forward.cross(DVec3::Z).length() > 0.1 { DVec3::Z } else { DVec3::X };
        let cam = ortho(vol.center(), forward, up, 2.0);
        let img = render(&vol, &tf, &cam, &q, 2, 2, 0.0);
        for p in &img.pixels {
            assert!(p[3] > 0.5);
            for c in 0..3 {
                let want = (rgb[c] * (sh.ambient + sh.diffuse * ndl) + sh.specular * f64::powf(ndl, 8.0)).min(1.0);
                assert!((p[c] / p[3] - want).abs() < 1e-9, "n·d = {ndl}: {p:?}, want {want}");
            }
        }
    }
    // A flat field has no normal: it stays unshaded.
    let flat = volume_from(dims, [1.0; 3], [0.0; 3], |_, _, _| 1.0);
    let cam = ortho(flat.center(), DVec3::Y, DVec3::Z, 2.0);
    let img = render(&flat, &tf, &cam, &q, 2, 2, 0.0);
    for p in &img.pixels {
        assert!((p[0] / p[3] - rgb[0]).abs() < 1e-12);
    }
}

#[test]
fn anisotropic_spacing_keeps_the_silhouette() {
    // A ball of radius 8 mm as a distance ramp (iso 0.5 at 8 mm) on a
    // 20 mm cube, sampled isotropically and on a grid 8 times coarser in z.
    let r = 8.0;
    let ball = |spacing: [f64; 3]| {
        let dims = [0, 1, 2].map(|a| (20.0 / spacing[a]).round() as u32);
        let c = [0, 1, 2].map(|a| (dims[a] as f64 - 1.0) * 0.5 * spacing[a]);
        volume_from(dims, spacing, [0.0; 3], |i, j, k| {
            let p =
                DVec3::new(i as f64 * spacing[0] - c[0], j as f64 * spacing[1] - c[1], k as f64 * spacing[2] - c[2]);
            (0.5 + (r - p.length()) * 0.5).clamp(0.0, 1.0) as f32
        })
    };
    let tf = TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [1.0; 3] }],
        vec![OpacityPoint { x: 0.49, a: 0.0 }, OpacityPoint { x: 0.51, a: 1.0 }],
    )
    .unwrap();
    let q = Quality { step_voxels: 0.5, ..no_ert(Mode::Composite) };
    let size = 64;
    let view_mm = 24.0;
    let pixel_area = (view_mm / size as f64).powi(2);
    let expected = std::f64::consts::PI * r * r;
    // Seen along x the silhouette spans the coarse z axis; the oblique
    // view mixes all three.
    for forward in [DVec3::X, DVec3::new(0.5, 0.7, 0.5)] {
        let mut areas = Vec::new();
        for spacing in [[0.5, 0.5, 0.5], [0.25, 0.25, 2.0]] {
            let vol = ball(spacing);
            let cam = ortho(vol.center(), forward, DVec3::Z, view_mm);
            let img = render(&vol, &tf, &cam, &q, size, size, 0.0);
            let covered = img.pixels.iter().filter(|p| p[3] > 0.5).count();
            areas.push(covered as f64 * pixel_area);
        }
        for a in &areas {
            assert!((a / expected - 1.0).abs() < 0.03, "areas {areas:?} vs {expected}");
        }
        assert!((areas[0] / areas[1] - 1.0).abs() < 0.03, "areas {areas:?}");
    }
}

#[test]
fn overlong_rays_are_cut_and_counted() {
    // 1100 voxels at a step of 1e-4 voxels: 1.1e7 cells, over the cap.
    let vol = volume_from([1100, 1, 1], [1.0; 3], [0.0; 3], |i, _, _| if i == 1099 { 1.0 } else { 0.0 });
    let tf = TransferFunction::ramp(0.0, 1.0);
    let cam = ortho(vol.center(), DVec3::X, DVec3::Z, 1.0);
    let q = Quality { step_voxels: 1e-4, ..no_ert(Mode::Mip) };
    let img = render(&vol, &tf, &cam, &q, 1, 1, 0.0);
    assert_eq!(img.truncated_rays, 1);
    // The bright last voxel lies beyond the cut.
    assert_eq!(img.pixels[0], [0.0, 0.0, 0.0, 1.0]);
    let q = Quality { step_voxels: 1e-3, ..q };
    let img = render(&vol, &tf, &cam, &q, 1, 1, 0.0);
    assert_eq!(img.truncated_rays, 0);
    assert!(img.pixels[0][0] > 0.999, "{:?}", img.pixels[0]);
}

#[test]
fn rgba8_rounds_and_clamps() {
    let img = RefImage {
        width: 2,
        height: 1,
        pixels: vec![[0.0, 0.5, 1.0, 1.0], [1.2, -0.1, 0.002, 0.998]],
        truncated_rays: 0,
    };
    assert_eq!(img.to_rgba8(), vec![0, 128, 255, 255, 255, 0, 1, 254]);
    assert_eq!(img.pixel(2, 0), None);
}
