//! The brush's inside test as a `loupe sweep` knob. The same erase strokes
//! (the edit scenarios' brush: a sphere of 0.2 × the volume's smallest
//! extent moving across the front of the volume, on a 30 218-vertex
//! selection) are applied on the GPU with the depth-image test (the
//! dissertation's) or the analytic one, and, as the reference, exactly in
//! f64 on the CPU. Measured: the brush pass's GPU time, the vertices the two
//! classify differently, how far the GPU put the moved vertices from where
//! the exact brush puts them, and the image of the erased region against
//! the image of the exactly erased one.

use std::collections::BTreeSet;

use anyhow::{Context as _, Result};
use glam::{DMat4, DQuat, DVec3};
use loupe_engine::gpu::{Context, PassTime};
use loupe_engine::render::{InsideTest, Renderer};
use loupe_engine::scene::{Camera, IntervalSource, Lens, Projection, Region, Scene, Selection, Shape};
use serde::{Deserialize, Serialize};

use crate::bench::image_metrics::{image_error, ErrorInfo};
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

/// One brush setting under way: the scene with the brush region and the
/// erased selection, its renderer, the poses, and the exact strokes so far.
/// One stroke per round of the sweep's loop ([`BrushRun::stroke`]), then
/// [`BrushRun::finish`] judges the result against the exact strokes.
pub struct BrushRun {
    test: InsideTest,
    radius: f64,
    lenses: Vec<Lens>,
    scene: Scene,
    renderer: Renderer,
    lens_region: usize,
    selection_vertices: usize,
    original: Vec<[f32; 3]>,
    exact: Vec<DVec3>,
    exact_moved: BTreeSet<usize>,
}

impl BrushRun {
    /// Builds the setting for `strokes` strokes (warm-up and timed) with `test`.
    pub fn new(ctx: &Context, scene: &Scene, test: InsideTest, strokes: u32) -> Result<BrushRun> {
        let (radius, lenses) = self::strokes(scene, strokes);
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
        let renderer = Renderer::for_scene(ctx, &sc, &|_, _| {})?;
        let hull = renderer.selection_mesh(0).map(|m| m.vertex_count());
        let original = renderer.selection_positions(0);
        let (Some(selection_vertices), Some(original)) = (hull, original) else {
            renderer.destroy(ctx);
            anyhow::bail!("the brush setting's selection has no deformable positions");
        };
        let exact = original.iter().map(|p| DVec3::from_array(p.map(f64::from))).collect();
        let lens_region = renderer.region_count() - 2;
        Ok(BrushRun {
            test,
            radius,
            lenses,
            scene: sc,
            renderer,
            lens_region,
            selection_vertices,
            original,
            exact,
            exact_moved: BTreeSet::new(),
        })
    }

    /// Stroke `round`: the brush region moves to the pose, a frame renders
    /// (the depth test's layer), the brush applies, and so does the exact
    /// stroke. Returns the frame's pass times with the brush pass last, as
    /// `edit`, and its CPU time.
    pub fn stroke(&mut self, ctx: &Context, round: u64) -> Result<(Vec<PassTime>, f64)> {
        let lens = self.lenses.get(round as usize).context("more rounds than strokes")?;
        let (r, sc) = (&mut self.renderer, &self.scene);
        r.set_lens(self.lens_region, lens)?;
        let f = r.render(ctx, &sc.camera, &sc.quality)?;
        r.brush(ctx, 0, lens, Some(self.lens_region), &sc.camera, self.test)?;
        self.exact_moved.extend(exact_stroke(&mut self.exact, sc.volume.index_to_patient, &sc.camera, lens));
        let mut times = f.times;
        times.push(PassTime { pass: "edit", ms: r.last_edit_ms().unwrap_or(0.0) });
        Ok((times, f.cpu_ms))
    }

    /// Compares the strokes applied with the exact ones and frees the renderer.
    pub fn finish(mut self, ctx: &Context) -> Result<BrushMeasured> {
        let judged = self.judge(ctx);
        self.renderer.destroy(ctx);
        judged
    }

    pub fn destroy(self, ctx: &Context) {
        self.renderer.destroy(ctx);
    }

    /// The final image, and the image with the exact strokes' positions.
    fn judge(&mut self, ctx: &Context) -> Result<BrushMeasured> {
        let (r, sc) = (&mut self.renderer, &self.scene);
        let original = &self.original;
        let gpu = r.selection_positions(0).context("the selection has no deformable positions")?;
        let moved_mm = |a: [f32; 3], b: [f32; 3]| {
            let d = DVec3::from_array(a.map(f64::from)) - DVec3::from_array(b.map(f64::from));
            sc.volume.index_to_patient.transform_vector3(d).length() > MOVED_MM
        };
        let gpu_moved: BTreeSet<usize> = (0..gpu.len()).filter(|&i| moved_mm(gpu[i], original[i])).collect();
        // Strokes that moved a vertex back onto its start (none do: a vertex
        // only moves away from the eye) would hide it from both sets alike.
        let exact = &self.exact;
        let exact_moved: BTreeSet<usize> = self
            .exact_moved
            .iter()
            .copied()
            .filter(|&i| moved_mm(exact[i].as_vec3().to_array(), original[i]))
            .collect();
        let frame = r.render(ctx, &sc.camera, &sc.quality)?;
        let exact_f32: Vec<[f32; 3]> = exact.iter().map(|p| p.as_vec3().to_array()).collect();
        r.set_selection_positions(0, &exact_f32)?;
        let exact_frame = r.render(ctx, &sc.camera, &sc.quality)?;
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
            error: image_error(&frame, &exact_frame.pixels)?,
            info: BrushInfo {
                inside_test: test_name(self.test).into(),
                selection_vertices: self.selection_vertices,
                strokes: self.lenses.len() as u32,
                brush_radius_mm: self.radius,
                moved_vertices: gpu_moved.len(),
                reference_moved_vertices: exact_moved.len(),
                misclassified_vertices: gpu_moved.symmetric_difference(&exact_moved).count(),
                position_rmse_mm: if either.is_empty() { 0.0 } else { (sq / either.len() as f64).sqrt() },
                position_max_mm: max,
            },
        })
    }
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
