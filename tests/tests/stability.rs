//! The engine at the extremes: tiny and huge steps, anisotropic spacing,
//! far-from-origin coordinates, all-opaque and all-clear transfer
//! functions; never a NaN, and the image converges as the step shrinks.

use glam::DVec3;
use loupe_engine::gpu::Buffer;
use loupe_engine::mesh::box_mesh;
use loupe_engine::render::Renderer;
use loupe_engine::scene::{
    camera_for, demo_transfer_function, Camera, CameraSpec, ColorPoint, OpacityPoint, Projection, Quality,
    TransferFunction,
};
use loupe_engine::volume::{shepp_logan, Volume, Voxels};
use loupe_tests::{against_reference, gpu_frame, hull, Bounds, Validated};

#[test]
fn steps_from_a_hundredth_to_eight_voxels_converge_without_nan() {
    let v = Validated::new();
    let vol = shepp_logan([48, 48, 48], [4.0, 4.0, 4.0]);
    let tf = demo_transfer_function();
    let cam = camera_for(&vol, &CameraSpec::default());
    let mesh = hull(&vol, &tf, 8000);
    let (w, h) = (40, 40);
    let reference = Quality { jitter: false, step_voxels: 0.02, ..Quality::default() };
    let mut errors = Vec::new();
    for step in [8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.01] {
        for jitter in [false, true] {
            let q = Quality { step_voxels: step, jitter, ..Quality::default() };
            let f = gpu_frame(v.ctx(), &vol, &tf, &mesh, &cam, &q, w, h);
            assert_eq!(f.nonfinite_count(), 0, "step {step} jitter {jitter}");
            if !jitter {
                let e = against_reference(&f, &vol, &tf, &cam, &reference, reference.step_voxels);
                println!("step {step:>5}: mean {:.5} p99 {:.5}", e.mean_abs, e.p99_abs);
                if step == 0.01 {
                    // 2x measured (p99 2.29e-3, max 2.67e-3 3.89e-3 1.52e-3
                    // 4.74e-3 per channel), rounded up; the mean is the bound below.
                    Bounds { mean: 1e-3, p99: 5e-3, max: [6e-3, 8e-3, 4e-3, 0.01] }.check(&e, "step 0.01");
                }
                errors.push((step, e.mean_abs));
            }
        }
    }
    // Every smaller step is closer to the reference, and the finest is close.
    for w in errors.windows(2) {
        assert!(w[1].1 < w[0].1, "step {} (error {}) is not better than step {} ({})", w[1].0, w[1].1, w[0].0, w[0].1);
    }
    let finest = errors.last().unwrap().1;
    assert!(finest < 1e-3, "step 0.01: mean error {finest}");
    v.finish();
}

/// A z-aligned cylinder of radius `r` and half-height `hz` (mm) sampled with
/// anti-aliased values (1 inside, 0 outside, linear across one voxel), so its
/// 0.5 iso-surface is the exact cylinder whatever the spacing.
fn cylinder(spacing: [f64; 3], r: f64, hz: f64, extent: [f64; 3]) -> Volume {
    let dims = [0, 1, 2].map(|a| ((extent[a] / spacing[a]).round() as u32).max(2));
    let c = [0, 1, 2].map(|a| (dims[a] as f64 - 1.0) * 0.5);
    let mut data = Vec::with_capacity(dims.iter().map(|&d| d as usize).product());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let x = (i as f64 - c[0]) * spacing[0];
                let y = (j as f64 - c[1]) * spacing[1];
                let z = (k as f64 - c[2]) * spacing[2];
                let radial = (0.5 + (r - (x * x + y * y).sqrt()) / spacing[0]).clamp(0.0, 1.0);
                let axial = (0.5 + (hz - z.abs()) / spacing[2]).clamp(0.0, 1.0);
                data.push((radial.min(axial) * 250.0).round() as u8);
            }
        }
    }
    let origin = [0, 1, 2].map(|a| -c[a] * spacing[a]);
    Volume::axis_aligned(dims, spacing, origin, Voxels::U8(data))
}

#[test]
fn anisotropic_spacing_renders_the_same_object_the_same_size() {
    let v = Validated::new();
    // Opaque above the half value: the silhouette is the iso-surface.
    let tf = TransferFunction::new(
        vec![ColorPoint { x: 0.0, rgb: [1.0; 3] }],
        vec![OpacityPoint { x: 124.0, a: 0.0 }, OpacityPoint { x: 126.0, a: 1.0 }],
    )
    .unwrap();
    let (r, hz) = (4.0, 20.0);
    let size = 96u32;
    let view_mm = 48.0;
    // Views: along +x (the side: a rectangle) and down -z (the top: a disc),
    // with the pixel centres the analytic shape covers.
    let half = view_mm / 2.0;
    let centre = |p: u32| ((p as f64 + 0.5) / size as f64 * 2.0 - 1.0) * half;
    let expected = |inside: &dyn Fn(f64, f64) -> bool| {
        (0..size * size).filter(|&i| inside(centre(i % size), -centre(i / size))).count() as i64
    };
    let side_px = expected(&|x, y| x.abs() <= r && y.abs() <= hz);
    let top_px = expected(&|x, y| x * x + y * y <= r * r);
    let mut counts = Vec::new();
    for spacing in [[0.43, 0.43, 1.0], [0.01, 0.01, 10.0]] {
        let vol = cylinder(spacing, r, hz, [10.0, 10.0, 60.0]);
        let mesh = box_mesh(&vol);
        let mut per_view = Vec::new();
        for (forward, up) in [(DVec3::X, DVec3::Z), (DVec3::NEG_Z, DVec3::Y)] {
            let cam = Camera {
                eye: -forward * 200.0,
                target: DVec3::ZERO,
                up,
                projection: Projection::Orthographic { height_mm: view_mm },
                near: 1.0,
            };
            let q = Quality { step_voxels: 0.5, ..Quality::default() };
            let f = gpu_frame(v.ctx(), &vol, &tf, &mesh, &cam, &q, size, size);
            assert_eq!(f.nonfinite_count(), 0);
            per_view.push(f.pixels.iter().filter(|p| p[3] > 0.5).count() as i64);
        }
        println!(
            "spacing {spacing:?}: side {} px (exact {side_px}), top {} px (exact {top_px})",
            per_view[0], per_view[1]
        );
        counts.push(per_view);
    }
    // Only pixels whose centres lie within a sliver of the outline may differ.
    for c in &counts {
        assert!((c[0] - side_px).abs() <= side_px / 50, "side {} vs {side_px}", c[0]);
        assert!((c[1] - top_px).abs() <= top_px / 25, "top {} vs {top_px}", c[1]);
    }
    assert!((counts[0][0] - counts[1][0]).abs() <= side_px / 50, "{counts:?}");
    assert!((counts[0][1] - counts[1][1]).abs() <= top_px / 25, "{counts:?}");
    v.finish();
}

#[test]
fn far_from_origin_renders_as_at_the_origin() {
    let v = Validated::new();
    let near = shepp_logan([40, 40, 40], [4.0, 4.0, 4.0]);
    let mut far = near.clone();
    far.index_to_patient.w_axis += glam::DVec4::new(1.0e6, -2.0e6, 5.0e5, 0.0);
    let tf = demo_transfer_function();
    let q = Quality { jitter: false, ..Quality::default() };
    let a =
        gpu_frame(v.ctx(), &near, &tf, &hull(&near, &tf, 8000), &camera_for(&near, &CameraSpec::default()), &q, 40, 40);
    let b =
        gpu_frame(v.ctx(), &far, &tf, &hull(&far, &tf, 8000), &camera_for(&far, &CameraSpec::default()), &q, 40, 40);
    assert_eq!(b.nonfinite_count(), 0);
    let e = loupe_engine::reference::compare(&a.pixels, &b.pixels).unwrap();
    println!("origin vs 2e6 mm away: {e:?}");
    assert!(e.mean_abs < 2e-3 && e.p99_abs < 3e-2, "{e:?}");
    v.finish();
}

#[test]
fn opacity_zero_and_one_everywhere() {
    let v = Validated::new();
    let vol = shepp_logan([32, 32, 32], [4.0, 4.0, 4.0]);
    let cam = camera_for(&vol, &CameraSpec::default());
    let clear =
        TransferFunction::new(vec![ColorPoint { x: 0.0, rgb: [1.0; 3] }], vec![OpacityPoint { x: 0.0, a: 0.0 }])
            .unwrap();
    let solid =
        TransferFunction::new(vec![ColorPoint { x: 0.0, rgb: [0.5; 3] }], vec![OpacityPoint { x: 0.0, a: 1.0 }])
            .unwrap();
    for (tf, expect) in [(clear, 0.0f32), (solid, 1.0f32)] {
        for step in [0.01, 1.0, 8.0] {
            let q = Quality { step_voxels: step, ..Quality::default() };
            let f = gpu_frame(v.ctx(), &vol, &tf, &box_mesh(&vol), &cam, &q, 32, 32);
            assert_eq!(f.nonfinite_count(), 0);
            let centre = f.pixels[16 * 32 + 16];
            assert!((centre[3] - expect).abs() < 1e-6, "step {step}: {centre:?}");
        }
    }
    v.finish();
}

#[test]
fn a_volume_larger_than_the_device_allows_is_refused_with_advice() {
    let v = Validated::new();
    let max = v.ctx().caps.max_image_dimension_3d;
    let mut vol = Volume::axis_aligned([max + 1, 1, 1], [1.0; 3], [0.0; 3], Voxels::U8(vec![0; max as usize + 1]));
    vol.source = "long.nrrd".into();
    let tf = demo_transfer_function();
    let m = box_mesh(&vol);
    let err = Renderer::new(v.ctx(), &vol, &tf, &m.positions, &m.indices, 8, 8).err().expect("refused");
    let msg = err.to_string();
    assert!(msg.contains("long.nrrd") && msg.contains(&max.to_string()) && msg.contains("downsample"), "{msg}");
    v.finish();
}

#[test]
fn a_leaked_buffer_is_reported_at_shutdown() {
    let v = Validated::new();
    let store = v.ctx().message_store();
    let b = Buffer::new(
        v.ctx(),
        "deliberately.leaked",
        64,
        ash::vk::BufferUsageFlags::UNIFORM_BUFFER,
        gpu_allocator::MemoryLocation::CpuToGpu,
    )
    .unwrap();
    std::mem::forget(b);
    drop(v.ctx.unwrap());
    let msgs = store.lock().unwrap().clone();
    assert!(msgs.iter().any(|m| m.contains("not destroyed")), "{msgs:?}");
}
