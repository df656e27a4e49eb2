//! The brush's inside test as a `loupe sweep` knob. The same erase strokes
//! (the edit scenarios' brush: a sphere of 0.2 × the volume's smallest
//! extent moving across the front of the volume, on a 30 218-vertex
//! selection) are applied on the GPU with the depth-image test (the
//! dissertation's) or the analytic one, and, as the reference, exactly in
//! f64 on the CPU. Measured: the brush pass's GPU time, the vertices the two
//! classify differently, how far the GPU put the moved vertices from where
//! the exact brush puts them, and the image of the erased region against
//! the image of the exactly erased one.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

use anyhow::{Context as _, Result};
use glam::{DMat4, DQuat, DVec3};
use indicatif::ProgressBar;
use loupe_engine::gpu::{Context, PassTime};
use loupe_engine::render::{Frame, InsideTest, Renderer};
use loupe_engine::scene::{Camera, IntervalSource, Lens, Projection, Region, Scene, Selection, Shape};
use serde::{Deserialize, Serialize};

use crate::bench::image_metrics::{image_error, ErrorInfo};
use crate::bench::measure::{self, Budget, Series};
use crate::bench::stats::Summary;
use crate::bench::workloads::BrushPath;

/// The selection mesh's vertex budget (the `edit-30k` scenario's).
pub const SELECTION_VERTICES: u32 = 30218;
/// Brush radius as a fraction of the volume's smallest extent (`brush-medium`).
pub const RADIUS_FRACTION: f64 = 0.2;
/// A vertex counts as moved when it left its place by more than this (mm).
const MOVED_MM: f64 = 1e-4;

pub fn parse_inside_test(s: &str) -> Result<InsideTest, String> {
    match s.trim() {
        "depth" => Ok(InsideTest::Depth),
        "analytic" => Ok(InsideTest::Analytic),
        _ => Err(format!("expected depth or analytic, found {s:?}")),
    }
}

pub fn test_name(t: InsideTest) -> &'static str {
    match t {
        InsideTest::Depth => "depth",
        InsideTest::Analytic => "analytic",
    }
}

/// What a brush setting measured beyond times and the image error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrushInfo {
    /// "depth" or "analytic".
    pub inside_test: String,
    pub selection_vertices: usize,
    /// Strokes applied (warm-up and timed frames, one each).
    pub strokes: u32,
    pub brush_radius_mm: f64,
    /// Distinct vertices the GPU brush moved, and the exact brush.
    pub moved_vertices: usize,
    pub reference_moved_vertices: usize,
    /// Vertices moved by one of the two and not by the other.
    pub misclassified_vertices: usize,
    /// Over the vertices either moved: distance between the GPU's final
    /// position and the exact one, mm.
    pub position_rmse_mm: f64,
    pub position_max_mm: f64,
}

pub struct BrushMeasured {
    pub times: BTreeMap<String, Summary>,
    pub error: ErrorInfo,
    pub info: BrushInfo,
}

/// The brush's poses: along x across the front of the volume, as in the
/// edit scenarios, centred on the path's middle.
pub fn strokes(scene: &Scene, n: u32) -> (f64, Vec<Lens>) {
    let BrushPath { radius, start, step } = BrushPath::of(scene, RADIUS_FRACTION);
    let lenses = (0..n)
        .map(|k| Lens {
            shape: Shape::Sphere { radius },
            center: start + step * (k as f64 - n as f64 * 0.5),
            rotation: DQuat::IDENTITY,
        })
        .collect();
    (radius, lenses)
}

/// One exact stroke of a sphere brush: every vertex strictly inside moves
/// along its view ray to the sphere's far side (glsl/brush.comp's rule, in
/// f64). Returns the indices moved.
pub fn exact_stroke(positions: &mut [DVec3], mesh_to_patient: DMat4, camera: &Camera, lens: &Lens) -> Vec<usize> {
    let Shape::Sphere { radius } = lens.shape else { return Vec::new() };
    let to_mesh = mesh_to_patient.inverse();
    let forward = camera.basis().forward;
    let mut moved = Vec::new();
    for (i, m) in positions.iter_mut().enumerate() {
        let p = mesh_to_patient.transform_point3(*m);
        let (o, d, tv) = match camera.projection {
            Projection::Perspective { .. } => {
                let v = p - camera.eye;
                (camera.eye, v.normalize_or_zero(), v.length())
            }
            Projection::Orthographic { .. } => {
                let tv = (p - camera.eye).dot(forward);
                (p - forward * tv, forward, tv)
            }
        };
        if (p - lens.center).length_squared() >= radius * radius {
            continue;
        }
        let oc = o - lens.center;
        let b = oc.dot(d);
        let disc = b * b - (oc.length_squared() - radius * radius);
        let t_back = -b + disc.max(0.0).sqrt();
        if t_back > tv {
            *m = to_mesh.transform_point3(o + d * t_back);
            moved.push(i);
        }
    }
    moved
}

/// Runs `warmup + frames` strokes with `test` on `scene` and compares the
/// result with the exact strokes.
pub fn measure(
    ctx: &Context,
    scene: &Scene,
    test: InsideTest,
    frames: u32,
    warmup: u32,
    bar: &ProgressBar,
) -> Result<BrushMeasured> {
    let n = warmup + frames;
    let (radius, lenses) = strokes(scene, n);
    // The brush is also a region (drawn with the context's colours, so it
    // changes nothing visible): the depth test reads its interval layer.
    let mut sc = scene.clone();
    sc.regions.push(Region {
        name: "brush".into(),
        source: IntervalSource::Lens(lenses[0].clone()),
        dataset: 0,
        tf: scene.tf.clone(),
        shading: scene.quality.shading,
    });
    sc.selections.insert(0, Selection::erase("erased", SELECTION_VERTICES));
    let mut renderer = Renderer::for_scene(ctx, &sc, &|_, _| {})?;
    let hull = renderer.selection_mesh(0).expect("one selection").clone();
    let run = run_strokes(ctx, &mut renderer, &sc, &lenses, test, warmup, bar);
    renderer.destroy(ctx);
    let (series, gpu, gpu_moved, frame, exact_frame, exact, exact_moved) = run?;
    let m = sc.volume.index_to_patient;
    let mut sq = 0.0;
    let mut max: f64 = 0.0;
    let either: BTreeSet<usize> = gpu_moved.union(&exact_moved).copied().collect();
    for &i in &either {
        let g = DVec3::from_array(gpu[i].map(f64::from));
        let d = (m.transform_point3(g) - m.transform_point3(exact[i])).length();
        sq += d * d;
        max = max.max(d);
    }
    Ok(BrushMeasured {
        times: series.summaries(),
        error: image_error(&frame, &exact_frame.pixels)?,
        info: BrushInfo {
            inside_test: test_name(test).into(),
            selection_vertices: hull.vertex_count(),
            strokes: n,
            brush_radius_mm: radius,
            moved_vertices: gpu_moved.len(),
            reference_moved_vertices: exact_moved.len(),
            misclassified_vertices: gpu_moved.symmetric_difference(&exact_moved).count(),
            position_rmse_mm: if either.is_empty() { 0.0 } else { (sq / either.len() as f64).sqrt() },
            position_max_mm: max,
        },
    })
}

type Strokes = (Series, Vec<[f32; 3]>, BTreeSet<usize>, Frame, Frame, Vec<DVec3>, BTreeSet<usize>);

/// Each stroke: the brush region moves to the pose, a frame renders (the
/// depth test's layer), the brush applies. Then the final image, and the
/// image with the exact strokes' positions.
fn run_strokes(
    ctx: &Context,
    r: &mut Renderer,
    sc: &Scene,
    lenses: &[Lens],
    test: InsideTest,
    warmup: u32,
    bar: &ProgressBar,
) -> Result<Strokes> {
    let original = r.selection_positions(0).context("the selection has no deformable positions")?;
    let mut exact: Vec<DVec3> = original.iter().map(|p| DVec3::from_array(p.map(f64::from))).collect();
    let mut exact_moved = BTreeSet::new();
    let lens_region = r.region_count() - 2;
    let mut series = Series::default();
    let budget = Budget::frames(lenses.len() as u32 - warmup, warmup);
    measure::run_rounds(
        std::slice::from_mut(&mut series),
        budget,
        Instant::now(),
        bar,
        |_, round| -> Result<(Frame, f64)> {
            let lens = &lenses[round as usize];
            r.set_lens(lens_region, lens)?;
            let f = r.render(ctx, &sc.camera, &sc.quality)?;
            r.brush(ctx, 0, lens, Some(lens_region), &sc.camera, test)?;
            exact_moved.extend(exact_stroke(&mut exact, sc.volume.index_to_patient, &sc.camera, lens));
            Ok((f, r.last_edit_ms().unwrap_or(0.0)))
        },
        |series, _, (f, edit)| {
            // The brush pass counts in the frame's GPU time, last.
            let mut times = f.times;
            times.push(PassTime { pass: "edit", ms: edit });
            series.push(&times, f.cpu_ms);
        },
    )
    .map_err(|(_, e)| e)?;
    let gpu = r.selection_positions(0).context("the selection has no deformable positions")?;
    let moved_mm = |a: [f32; 3], b: [f32; 3]| {
        let d = DVec3::from_array(a.map(f64::from)) - DVec3::from_array(b.map(f64::from));
        sc.volume.index_to_patient.transform_vector3(d).length() > MOVED_MM
    };
    let gpu_moved: BTreeSet<usize> = (0..gpu.len()).filter(|&i| moved_mm(gpu[i], original[i])).collect();
    // Strokes that moved a vertex back onto its start (none do: a vertex
    // only moves away from the eye) would hide it from both sets alike.
    let exact_moved: BTreeSet<usize> =
        exact_moved.into_iter().filter(|&i| moved_mm(exact[i].as_vec3().to_array(), original[i])).collect();
    let frame = r.render(ctx, &sc.camera, &sc.quality)?;
    let exact_f32: Vec<[f32; 3]> = exact.iter().map(|p| p.as_vec3().to_array()).collect();
    r.set_selection_positions(0, &exact_f32)?;
    let exact_frame = r.render(ctx, &sc.camera, &sc.quality)?;
    Ok((series, gpu, gpu_moved, frame, exact_frame, exact, exact_moved))
}

#[cfg(test)]
mod tests {
    use super::*;
    use loupe_engine::scene::default_demo_scene;

    #[test]
    fn an_exact_stroke_moves_the_inside_to_the_far_side_along_the_view_ray() {
        let camera = Camera::looking_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 100.0, 30.0);
        let lens = Lens { shape: Shape::Sphere { radius: 10.0 }, center: DVec3::ZERO, rotation: DQuat::IDENTITY };
        let mut p = vec![DVec3::new(0.0, -5.0, 0.0), DVec3::new(0.0, 0.0, 11.0), DVec3::new(3.0, 2.0, 1.0)];
        let before = p.clone();
        let moved = exact_stroke(&mut p, DMat4::IDENTITY, &camera, &lens);
        assert_eq!(moved, [0, 2]);
        // On the axis: to the back of the sphere, straight behind.
        assert!((p[0] - DVec3::new(0.0, 10.0, 0.0)).length() < 1e-9, "{}", p[0]);
        assert_eq!(p[1], before[1]);
        // Off axis: on the sphere, farther along the same ray from the eye.
        assert!((p[2].length() - 10.0).abs() < 1e-9);
        let (a, b) = ((before[2] - camera.eye).normalize(), (p[2] - camera.eye).normalize());
        assert!((a - b).length() < 1e-12 && (p[2] - camera.eye).length() > (before[2] - camera.eye).length());
        // A second stroke at the same pose moves nothing: all lie on the surface.
        assert!(exact_stroke(&mut p, DMat4::IDENTITY, &camera, &lens).is_empty());
    }

    #[test]
    fn stroke_poses_follow_the_edit_scenarios() {
        let scene = default_demo_scene();
        let (radius, lenses) = strokes(&scene, 4);
        let corners = scene.volume.corners();
        assert!((radius - (corners[7] - corners[0]).abs().min_element() * RADIUS_FRACTION).abs() < 1e-9);
        assert_eq!(lenses.len(), 4);
        let dx = lenses[1].center - lenses[0].center;
        assert!(dx.x > 0.0 && dx.y == 0.0 && dx.z == 0.0);
        assert_eq!(parse_inside_test("depth"), Ok(InsideTest::Depth));
        assert!(parse_inside_test("exact").unwrap_err().contains("depth or analytic"));
    }
}
