//! Tests of the reference with regions and several datasets: lenses,
//! hull regions, priority, registration, and the extremes.

use glam::{DMat4, DQuat, DVec3};

use super::raycast::{render, render_scene, RefImage};
use crate::scene::Camera;
use crate::scene::{
    CameraSpec, ColorPoint, IntervalSource, Lens, Mode, OpacityPoint, Projection, Proxy, Quality, Region, Scene,
    Shading, Shape, TransferFunction,
};
use crate::volume::{Volume, Voxels};

/// A volume of `f(patient position)` on an axis-aligned grid.
fn volume_of(dims: [u32; 3], spacing: [f64; 3], origin: [f64; 3], f: impl Fn(DVec3) -> f64) -> Volume {
    let mut v = Vec::with_capacity(dims.iter().map(|&d| d as usize).product());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = DVec3::new(
                    origin[0] + i as f64 * spacing[0],
                    origin[1] + j as f64 * spacing[1],
                    origin[2] + k as f64 * spacing[2],
                );
                v.push(f(p) as f32);
            }
        }
    }
    Volume::axis_aligned(dims, spacing, origin, Voxels::F32(v))
}

fn constant_tf(rgb: [f64; 3], a: f64) -> TransferFunction {
    TransferFunction::new(vec![ColorPoint { x: 0.0, rgb }], vec![OpacityPoint { x: 0.0, a }]).unwrap()
}

/// Transparent below 0.49, opaque from 0.51.
fn step_tf(rgb: [f64; 3]) -> TransferFunction {
    TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb }],
        vec![OpacityPoint { x: 0.49, a: 0.0 }, OpacityPoint { x: 0.51, a: 1.0 }],
    )
    .unwrap()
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

fn quality(step: f64, mode: Mode) -> Quality {
    Quality { step_voxels: step, ert_threshold: 1.0, jitter: false, mode, ..Quality::default() }
}

fn scene(volume: Volume, tf: TransferFunction, camera: Camera) -> Scene {
    Scene {
        volume,
        tf,
        camera,
        camera_spec: CameraSpec::default(),
        quality: Quality::default(),
        width: 32,
        height: 32,
        proxy: Proxy::Box,
        datasets: Vec::new(),
        regions: Vec::new(),
        selections: Vec::new(),
        kiosk: Default::default(),
        source: "test".into(),
    }
}

fn lens_region(shape: Shape, center: DVec3, tf: TransferFunction, shading: Option<Shading>) -> Region {
    Region {
        name: "lens".into(),
        source: IntervalSource::Lens(Lens { shape, center, rotation: DQuat::IDENTITY }),
        dataset: 0,
        tf,
        shading,
    }
}

fn sphere(radius: f64) -> Shape {
    Shape::Sphere { radius }
}

fn assert_sane(img: &RefImage) {
    for (i, p) in img.pixels.iter().enumerate() {
        for c in p {
            assert!(c.is_finite() && (0.0..=1.0).contains(c), "pixel {i} = {p:?}");
        }
        assert!(p[0] <= p[3] + 1e-12 && p[1] <= p[3] + 1e-12 && p[2] <= p[3] + 1e-12, "pixel {i} = {p:?}");
    }
}

/// Structure at the scale of a few voxels, so every part of the ray shows.
fn wavy(dims: [u32; 3]) -> Volume {
    volume_of(dims, [1.0, 1.2, 0.9], [0.0; 3], |p| {
        0.5 + 0.5 * (0.9 * p.x).sin() * (0.7 * p.y).cos() * (0.8 * p.z).sin()
    })
}

fn wavy_tf() -> TransferFunction {
    TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [0.0, 0.2, 1.0] }, ColorPoint { x: 1.0, rgb: [1.0, 0.8, 0.1] }],
        vec![OpacityPoint { x: 0.3, a: 0.0 }, OpacityPoint { x: 0.6, a: 0.08 }, OpacityPoint { x: 1.0, a: 0.4 }],
    )
    .unwrap()
}

#[test]
fn without_regions_the_scene_is_the_plain_render() {
    let vol = wavy([14, 12, 10]);
    let cam = Camera::looking_at(vol.center(), DVec3::new(0.3, 1.0, 0.2), DVec3::Z, 40.0, 35.0);
    let q = Quality { shading: Some(Shading::default()), ..quality(0.4, Mode::Composite) };
    let plain = render(&vol, &wavy_tf(), &cam, &q, 20, 20, 0.3);
    assert!(plain.pixels.iter().any(|p| p[3] > 0.2));
    let s = scene(vol, wavy_tf(), cam);
    assert_eq!(render_scene(&s, &q, 20, 20, 0.3), plain);
    let mip = quality(0.4, Mode::Mip);
    assert_eq!(render_scene(&s, &mip, 20, 20, 0.3), render(&s.volume, &s.tf, &cam, &mip, 20, 20, 0.3));
}

#[test]
fn a_lens_with_the_contexts_style_is_seamless() {
    let vol = wavy([16, 14, 12]);
    let c = vol.center();
    let sh = Some(Shading { ambient: 0.2, diffuse: 0.7, specular: 0.3, shininess: 12.0 });
    let q = Quality { shading: sh, ..quality(0.35, Mode::Composite) };
    let outside = Camera::looking_at(c, DVec3::new(0.3, 1.0, 0.2), DVec3::Z, 45.0, 35.0);
    // The eye inside the lens, inside the volume.
    let inside = Camera::looking_at(c, DVec3::new(1.0, 0.1, 0.3), DVec3::Z, 0.5, 80.0);
    for cam in [outside, inside] {
        let plain = render(&vol, &wavy_tf(), &cam, &q, 24, 24, 0.61);
        let mut s = scene(vol.clone(), wavy_tf(), cam);
        s.regions.push(lens_region(sphere(4.5), c + DVec3::new(0.4, -0.3, 0.2), wavy_tf(), sh));
        assert_eq!(render_scene(&s, &q, 24, 24, 0.61).pixels, plain.pixels);
        // The same lens with another style does change the image.
        s.regions[0].tf = constant_tf([1.0, 0.0, 0.0], 0.3);
        let lensed = render_scene(&s, &q, 24, 24, 0.61);
        assert_sane(&lensed);
        let changed = lensed.pixels.iter().zip(&plain.pixels).filter(|(a, b)| (a[0] - b[0]).abs() > 0.05).count();
        assert!(changed > 20, "{changed} pixels changed");
    }
}

#[test]
fn an_opaque_lens_shows_the_analytic_sphere_at_any_volume_resolution() {
    // The same 32 mm cube of value 1, sampled at 1 mm and at 4 mm.
    let fine = volume_of([32; 3], [1.0; 3], [0.0; 3], |_| 1.0);
    let coarse = volume_of([8; 3], [4.0; 3], [1.5; 3], |_| 1.0);
    assert!((fine.center() - coarse.center()).length() < 1e-12);
    let (r, center) = (9.3, fine.center() + DVec3::new(0.17, -0.31, 0.4));
    let size = 64;
    let view_mm = 32.0;
    let pixel_mm = view_mm / size as f64;
    let cam = ortho(fine.center(), DVec3::new(0.2, 0.1, 1.0), DVec3::Y, view_mm);
    let b = cam.basis();
    let mut areas = Vec::new();
    for (vol, step) in [(fine, 0.1), (coarse, 0.025)] {
        let mut s = scene(vol, constant_tf([0.5; 3], 0.0), cam);
        s.regions.push(lens_region(sphere(r), center, constant_tf([1.0; 3], 1.0), None));
        let img = render_scene(&s, &quality(step, Mode::Composite), size, size, 0.0);
        assert_sane(&img);
        let mut covered = 0;
        for y in 0..size {
            for x in 0..size {
                let (o, _) = cam.ray(x as f64, y as f64, size, size);
                let rel = o - center;
                let rho = (rel - b.forward * rel.dot(b.forward)).length();
                let a = img.pixel(x, y).unwrap()[3];
                assert!(a == 0.0 || a == 1.0, "({x}, {y}): {a}");
                if a == 1.0 {
                    covered += 1;
                }
                // A chord of 0.1 mm still holds a sample: the silhouette is
                // sharp to a few micrometres.
                if (rho - r).abs() > 0.01 {
                    assert_eq!(a == 1.0, rho < r, "({x}, {y}) at {rho} mm from the axis");
                }
            }
        }
        areas.push(covered as f64 * pixel_mm * pixel_mm);
    }
    let disc = std::f64::consts::PI * r * r;
    for a in &areas {
        // The pixel count of a disc of 18.6 px diameter: within its rim.
        assert!((a / disc - 1.0).abs() < 0.02, "{areas:?} vs {disc}");
    }
    assert_eq!(areas[0], areas[1]);
}

#[test]
fn the_first_region_wins_where_lenses_overlap() {
    // Two spheres of 5 mm along the view axis, centres 6 mm apart: the
    // central ray crosses 16 mm of lens, 4 mm of it in both.
    let vol = volume_of([24; 3], [1.0; 3], [0.0; 3], |_| 1.0);
    let c = vol.center();
    let cam = ortho(c, DVec3::Z, DVec3::Y, 2.0);
    let (a, red, green) = (0.1, constant_tf([1.0, 0.0, 0.0], 0.1), constant_tf([0.0, 1.0, 0.0], 0.1));
    let front = lens_region(sphere(5.0), c - DVec3::Z * 3.0, red, None);
    let back = lens_region(sphere(5.0), c + DVec3::Z * 3.0, green, None);
    let q = quality(0.02, Mode::Composite);
    let seen = |regions: Vec<Region>| {
        let mut s = scene(vol.clone(), constant_tf([0.0; 3], 0.0), cam);
        s.regions = regions;
        // One pixel: its ray is the axis.
        render_scene(&s, &q, 1, 1, 0.0).pixels[0]
    };
    let t = |mm: f64| (1.0 - a) * f64::powf(1.0 - a, mm - 1.0);
    // Front first: red over 10 mm (its own 6 and the overlap), then green 6.
    let p = seen(vec![front.clone(), back.clone()]);
    let (want_red, want_green) = (1.0 - t(10.0), t(10.0) * (1.0 - t(6.0)));
    assert!((p[0] - want_red).abs() < 2e-3 && (p[1] - want_green).abs() < 2e-3, "{p:?}");
    // Back first: red over 6 mm, green over 10.
    let p = seen(vec![back.clone(), front.clone()]);
    let (want_red, want_green) = (1.0 - t(6.0), t(6.0) * (1.0 - t(10.0)));
    assert!((p[0] - want_red).abs() < 2e-3 && (p[1] - want_green).abs() < 2e-3, "{p:?}");
    // Coincident lenses: the second never shows.
    let mut twin = back.clone();
    twin.source = front.source.clone();
    let p = seen(vec![front, twin]);
    assert!(p[0] > 0.3 && p[1] == 0.0, "{p:?}");
}

/// A ball as a distance ramp: 0.5 at `r` mm from `p0`, 1 mm per unit.
fn ball_at(p0: DVec3, r: f64) -> impl Fn(DVec3) -> f64 {
    move |p| (0.5 + (r - (p - p0).length()) * 0.5).clamp(0.0, 1.0)
}

#[test]
fn registered_datasets_of_other_spacings_line_up() {
    let p0 = DVec3::new(11.3, 12.1, 10.7);
    let r = 6.0;
    let ct = volume_of([24; 3], [1.0; 3], [0.0; 3], ball_at(p0, r));
    // The second dataset's own frame is 7 mm right, 4 mm front and 3 mm
    // below patient space: its registration moves it back.
    let shift = DVec3::new(7.0, -4.0, 3.0);
    let (spacing, origin) = ([0.6, 0.8, 1.5], [-5.0, -3.0, -2.0]);
    let mut mr = volume_of([40, 36, 16], spacing, origin, |native| ball_at(p0, r)(native + shift));
    let unregistered = mr.clone();
    mr.index_to_patient = DMat4::from_translation(shift) * mr.index_to_patient;

    let cam = ortho(p0, DVec3::new(0.3, 1.0, 0.2), DVec3::Z, 24.0);
    let size = 48;
    let q = quality(0.25, Mode::Composite);
    let tf = step_tf([1.0, 1.0, 1.0]);
    let mask = |img: &RefImage| img.pixels.iter().map(|p| p[3] > 0.5).collect::<Vec<bool>>();
    let want = mask(&render(&ct, &tf, &cam, &q, size, size, 0.0));
    let covered = want.iter().filter(|m| **m).count();
    // The disc of 6 mm radius covers about 452 pixels of 0.5 mm.
    assert!((covered as f64 / 452.4 - 1.0).abs() < 0.03, "{covered}");
    let shown_by = |mr: &Volume, source: IntervalSource| {
        let mut s = scene(ct.clone(), constant_tf([0.0; 3], 0.0), cam);
        s.datasets.push(mr.clone());
        s.regions.push(Region { name: "mr".into(), source, dataset: 1, tf: tf.clone(), shading: None });
        let img = render_scene(&s, &q, size, size, 0.0);
        assert_sane(&img);
        mask(&img).iter().zip(&want).filter(|(a, b)| a != b).count()
    };
    let everywhere = IntervalSource::Lens(Lens { shape: sphere(1e3), center: p0, rotation: DQuat::IDENTITY });
    for source in [IntervalSource::Hull { vertices: 1000 }, everywhere] {
        // Only pixels on the rim may differ (the two grids interpolate the
        // ramp differently there).
        let differ = shown_by(&mr, source.clone());
        assert!(differ <= 6, "{differ} pixels differ");
        // Without its registration the ball is elsewhere.
        let differ = shown_by(&unregistered, source);
        assert!(differ > 150, "{differ} pixels differ without the registration");
    }
}

#[test]
fn a_hull_region_leaves_the_context_outside_its_span() {
    // Context: faint everywhere. Hull region: a ball of another dataset on
    // the same grid, red and opaque. Rays that miss the ball see the context
    // only, rays through it see the context up to the ball, then red.
    let vol = volume_of([20; 3], [1.0; 3], [0.0; 3], |_| 1.0);
    let ball = volume_of([20; 3], [1.0; 3], [0.0; 3], ball_at(DVec3::splat(9.5), 5.0));
    let cam = ortho(vol.center(), DVec3::Y, DVec3::Z, 20.0);
    let q = quality(0.2, Mode::Composite);
    let context_tf = constant_tf([0.0, 0.0, 1.0], 0.02);
    let plain = render(&vol, &context_tf, &cam, &q, 20, 20, 0.0);
    let mut s = scene(vol, context_tf, cam);
    s.datasets.push(ball);
    s.regions.push(Region {
        name: "ball".into(),
        source: IntervalSource::Hull { vertices: 1000 },
        dataset: 1,
        tf: step_tf([1.0, 0.0, 0.0]),
        shading: None,
    });
    let img = render_scene(&s, &q, 20, 20, 0.0);
    let b = cam.basis();
    let (mut through, mut beside) = (0, 0);
    for y in 0..20 {
        for x in 0..20 {
            let (o, _) = cam.ray(x as f64, y as f64, 20, 20);
            let rel = o - DVec3::splat(9.5);
            let rho = (rel - b.forward * rel.dot(b.forward)).length();
            let (p, ctx) = (img.pixel(x, y).unwrap(), plain.pixel(x, y).unwrap());
            if rho > 5.5 {
                beside += 1;
                assert_eq!(p, ctx, "({x}, {y})");
            } else if rho < 4.5 {
                through += 1;
                // About 5 mm of context in front, then opaque red.
                assert!(p[3] == 1.0 && p[0] > 0.85 && p[2] > 0.05 && p[2] < 0.15, "({x}, {y}): {p:?}");
            }
        }
    }
    assert!(through > 40 && beside > 150, "{through} {beside}");
    // A hull region whose function is transparent everywhere owns nothing.
    s.regions[0].tf = constant_tf([1.0, 0.0, 0.0], 0.0);
    assert_eq!(render_scene(&s, &q, 20, 20, 0.0).pixels, plain.pixels);
}

#[test]
fn a_clear_lens_around_the_eye_cuts_the_context_away() {
    // The eye at the centre of a uniform 21 mm cube, inside a clear lens of
    // 4 mm: each ray absorbs only from 4 mm to the cube's face.
    let vol = volume_of([21; 3], [1.0; 3], [0.0; 3], |_| 1.0);
    let c = vol.center();
    let a = 0.05;
    let cam = Camera::looking_at(c, DVec3::new(0.2, 1.0, -0.3), DVec3::Z, 0.0, 70.0);
    let mut s = scene(vol, constant_tf([1.0; 3], a), cam);
    s.regions.push(lens_region(sphere(4.0), c, constant_tf([1.0; 3], 0.0), None));
    let step = 0.1;
    let img = render_scene(&s, &quality(step, Mode::Composite), 16, 16, 0.0);
    assert_sane(&img);
    for y in 0..16 {
        for x in 0..16 {
            let (_, d) = cam.ray(x as f64, y as f64, 16, 16);
            let to_face = 10.5 / d.abs().max_element();
            let want = 1.0 - f64::powf(1.0 - a, to_face - 4.0);
            let got = img.pixel(x, y).unwrap()[3];
            // Each end of the clear stretch is off by at most half a step.
            assert!((got - want).abs() < a * step, "({x}, {y}): {got} vs {want}");
        }
    }
}

#[test]
fn a_lens_outside_the_volume_changes_nothing_and_one_around_it_everything() {
    let vol = wavy([12, 12, 12]);
    let c = vol.center();
    let cam = Camera::looking_at(c, DVec3::new(-0.4, 1.0, 0.3), DVec3::Z, 40.0, 40.0);
    let q = quality(0.5, Mode::Composite);
    let plain = render(&vol, &wavy_tf(), &cam, &q, 16, 16, 0.2);
    let mut s = scene(vol.clone(), wavy_tf(), cam);
    let red = constant_tf([1.0, 0.0, 0.0], 1.0);
    s.regions.push(lens_region(sphere(10.0), c + DVec3::new(0.0, 0.0, 30.0), red.clone(), None));
    // Tangent from outside to the top face.
    let top = vol.corners()[7].z;
    s.regions.push(lens_region(
        Shape::Box { half_size: DVec3::splat(2.0) },
        DVec3::new(c.x, c.y, top + 2.0),
        red,
        None,
    ));
    assert_eq!(render_scene(&s, &q, 16, 16, 0.2).pixels, plain.pixels);
    // A lens holding the whole volume is the volume in the lens's style.
    let bone = constant_tf([0.9, 0.9, 0.8], 0.1);
    s.regions = vec![lens_region(sphere(1e4), c, bone.clone(), None)];
    assert_eq!(render_scene(&s, &q, 16, 16, 0.2).pixels, render(&vol, &bone, &cam, &q, 16, 16, 0.2).pixels);
}

#[test]
fn mip_maps_each_sample_by_its_regions_domain() {
    let vol = volume_of([16; 3], [1.0; 3], [0.0; 3], |_| 0.5);
    let c = vol.center();
    let cam = ortho(c, DVec3::Z, DVec3::Y, 16.0);
    let mut s = scene(vol, TransferFunction::ramp(0.0, 2.0), cam);
    s.regions.push(lens_region(sphere(4.0), c, TransferFunction::ramp(0.0, 1.0), None));
    let img = render_scene(&s, &quality(0.5, Mode::Mip), 16, 16, 0.0);
    let b = cam.basis();
    for y in 0..16 {
        for x in 0..16 {
            let (o, _) = cam.ray(x as f64, y as f64, 16, 16);
            let rel = o - c;
            let rho = (rel - b.forward * rel.dot(b.forward)).length();
            let want = if rho < 3.9 {
                0.5
            } else if rho > 4.0 {
                0.25
            } else {
                continue;
            };
            assert_eq!(img.pixel(x, y).unwrap(), [want, want, want, 1.0], "({x}, {y})");
        }
    }
}

#[test]
fn no_nan_at_the_extremes() {
    let vol = wavy([10, 9, 8]);
    let c = vol.center();
    let q = |step: f64, mode: Mode| Quality { shading: Some(Shading::default()), ..quality(step, mode) };
    let outside = Camera::looking_at(c, DVec3::new(-0.4, 1.0, -0.3), DVec3::Z, 30.0, 40.0);
    // The eye on the lens's surface.
    let on_lens = Camera::looking_at(c + DVec3::X * 3.0, DVec3::new(1.0, 0.2, 0.1), DVec3::Z, 0.0, 90.0);
    let grazing = Camera::looking_at(c + DVec3::Z * 3.0, DVec3::X, DVec3::Z, 30.0, 10.0);
    let tf = wavy_tf();
    let lenses = [
        sphere(3.0),
        sphere(1e-9),
        sphere(1e9),
        Shape::Box { half_size: DVec3::new(5.0, 5.0, 1e-7) },
        Shape::Cylinder { radius: 2.0, half_height: 1e6 },
        Shape::Ellipsoid { semi_axes: DVec3::new(1e-6, 4.0, 4.0) },
        Shape::Convex { planes: vec![(DVec3::X, 1.0), (DVec3::NEG_X, 1.0)], source: "slab".into() },
    ];
    let one_point = constant_tf([0.3, 0.6, 0.9], 0.7);
    for shape in lenses {
        for cam in [outside, on_lens, grazing] {
            for (step, mode) in
                [(0.5, Mode::Composite), (1e-2, Mode::Composite), (50.0, Mode::Composite), (0.5, Mode::Mip)]
            {
                let mut s = scene(vol.clone(), tf.clone(), cam);
                s.regions.push(lens_region(
                    shape.clone(),
                    c + DVec3::X * 3.0,
                    one_point.clone(),
                    Some(Shading::default()),
                ));
                s.regions.push(lens_region(sphere(2.0), c, tf.clone(), None));
                assert_sane(&render_scene(&s, &q(step, mode), 6, 6, 0.99999));
            }
        }
    }
    // Far from the origin: the volume and its lens 1e5 mm away.
    let mut far = vol.clone();
    far.index_to_patient = DMat4::from_translation(DVec3::new(1e5, -1e5, 5e4)) * far.index_to_patient;
    let fc = far.center();
    let cam = Camera::looking_at(fc, DVec3::new(0.3, 1.0, 0.2), DVec3::Z, 30.0, 40.0);
    let plain = render(&far, &tf, &cam, &q(0.5, Mode::Composite), 12, 12, 0.0);
    let mut s = scene(far, tf.clone(), cam);
    s.regions.push(lens_region(sphere(3.0), fc, constant_tf([1.0, 0.0, 0.0], 1.0), None));
    let img = render_scene(&s, &q(0.5, Mode::Composite), 12, 12, 0.0);
    assert_sane(&img);
    let red = img.pixels.iter().zip(&plain.pixels).filter(|(p, b)| p[0] > b[0] + 0.3).count();
    assert!(red > 4, "the far lens shows in {red} pixels");
    // Eight regions whose lenses coincide: the first wins everywhere.
    let mut s = scene(vol.clone(), constant_tf([0.0, 0.0, 1.0], 0.1), outside);
    for i in 0..7 {
        let rgb = if i == 0 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        s.regions.push(lens_region(sphere(3.0), c, constant_tf(rgb, 0.5), None));
    }
    // Unshaded: a white highlight would add green.
    let img = render_scene(&s, &quality(0.5, Mode::Composite), 12, 12, 0.0);
    assert_sane(&img);
    assert!(img.pixels.iter().all(|p| p[1] == 0.0) && img.pixels.iter().any(|p| p[0] > 0.3));
}

#[test]
fn unusable_datasets_render_as_background() {
    let vol = wavy([8, 8, 8]);
    let cam = Camera::looking_at(vol.center(), DVec3::Y, DVec3::Z, 30.0, 40.0);
    let q = quality(0.5, Mode::Composite);
    let mut s = scene(vol.clone(), wavy_tf(), cam);
    s.regions.push(Region {
        name: "missing".into(),
        source: IntervalSource::Hull { vertices: 100 },
        dataset: 1,
        tf: wavy_tf(),
        shading: None,
    });
    assert!(render_scene(&s, &q, 6, 6, 0.0).pixels.iter().all(|p| *p == [0.0; 4]));
    // A broken dataset that no region reads does no harm; one that a region
    // reads blanks the image.
    s.datasets.push(Volume { voxels: Voxels::U8(vec![1; 3]), ..vol.clone() });
    s.regions.clear();
    assert!(render_scene(&s, &q, 6, 6, 0.0).pixels.iter().any(|p| p[3] > 0.1));
    s.regions.push(lens_region(sphere(2.0), vol.center(), wavy_tf(), None));
    s.regions[0].dataset = 1;
    assert!(render_scene(&s, &q, 6, 6, 0.0).pixels.iter().all(|p| *p == [0.0; 4]));
    s.regions[0].dataset = 0;
    s.regions[0].tf.opacity.clear();
    assert!(render_scene(&s, &q, 6, 6, 0.0).pixels.iter().all(|p| *p == [0.0; 4]));
}

/// A scene of `tools/scenes/`, or `None` when its datasets have not been
/// fetched (`datasets-scripts/fetch`).
fn tool_scene(name: &str) -> Option<Scene> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/scenes").join(name);
    match crate::scene::load_scene(&path) {
        Ok(s) => Some(s),
        Err(crate::scene::SceneError::Volume { .. }) => None,
        Err(e) => panic!("{e}"),
    }
}

/// Renders a tool scene small, with and without its regions: pixels whose
/// rays miss every lens must not change, and the regions must show.
fn check_tool_scene(scene: &Scene, size: u32) -> (RefImage, RefImage) {
    let q = Quality { jitter: false, ..scene.quality };
    let with = render_scene(scene, &q, size, size, 0.0);
    let mut plain = scene.clone();
    plain.regions.clear();
    let without = render_scene(&plain, &q, size, size, 0.0);
    assert_sane(&with);
    assert_sane(&without);
    let changed = with.pixels.iter().zip(&without.pixels).filter(|(a, b)| (a[0] - b[0]).abs() > 0.05).count();
    assert!(changed > (size * size / 50) as usize, "the regions change only {changed} pixels");
    (with, without)
}

#[test]
fn the_phantom_lens_scene_opens_the_skull() {
    let scene = tool_scene("phantom-lens.toml").unwrap();
    let size = 32;
    let (with, without) = check_tool_scene(&scene, size);
    let IntervalSource::Lens(lens) = &scene.regions[0].source else { panic!("{:?}", scene.regions[0].source) };
    let Shape::Sphere { radius } = lens.shape else { panic!("{:?}", lens.shape) };
    let (mut missed, mut centre) = (0, None);
    for y in 0..size {
        for x in 0..size {
            let (o, d) = scene.camera.ray(x as f64, y as f64, size, size);
            let rel = lens.center - o;
            let miss = (rel - d * rel.dot(d)).length();
            let i = (y * size + x) as usize;
            if miss > radius {
                missed += 1;
                assert_eq!(with.pixels[i], without.pixels[i], "({x}, {y})");
            } else if miss < 0.3 * radius {
                centre = Some(i);
            }
        }
    }
    assert!(missed > 100, "{missed}");
    // Through the lens: the pink brain instead of the bone-white skull.
    let p = with.pixels[centre.unwrap()];
    let q = without.pixels[centre.unwrap()];
    assert!(p[0] > p[2] + 0.1 && (q[0] - q[2]).abs() < 0.15, "{p:?} vs {q:?}");
}

#[test]
fn the_head_ct_and_mni152_region_scenes_show_their_regions() {
    for name in ["head-ct-lens.toml", "mni152-regions.toml"] {
        let Some(scene) = tool_scene(name) else {
            eprintln!("{name}: datasets not fetched; skipped");
            continue;
        };
        check_tool_scene(&scene, 24);
    }
}
