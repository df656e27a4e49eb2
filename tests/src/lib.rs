//! Shared helpers for the end-to-end tests: a validated GPU context that
//! fails the test on any validation message, small synthetic volumes, the
//! repository's scene files at a test's image size, and the
//! GPU-against-reference comparison with its bounds.

use std::sync::{Arc, Mutex};

use loupe_engine::gpu::{Context, ContextOptions};
use loupe_engine::volume::{Volume, Voxels};

/// A context with the validation layer (and synchronization validation) on.
pub struct Validated {
    pub ctx: Option<Context>,
    store: Arc<Mutex<Vec<String>>>,
}

impl Validated {
    pub fn new() -> Self {
        let opts = ContextOptions { validation: true, ..ContextOptions::from_env() };
        let ctx = Context::new(&opts).expect("a Vulkan 1.3 device with the validation layer");
        let store = ctx.message_store();
        Validated { ctx: Some(ctx), store }
    }

    pub fn ctx(&self) -> &Context {
        self.ctx.as_ref().expect("context alive")
    }

    /// Shuts the device down and fails on any validation message, including
    /// objects the layer reports as leaked at vkDestroyDevice.
    pub fn finish(mut self) {
        drop(self.ctx.take());
        let msgs = self.store.lock().map(|m| m.clone()).unwrap_or_default();
        assert!(msgs.is_empty(), "validation messages:\n{}", msgs.join("\n"));
    }
}

impl Default for Validated {
    fn default() -> Self {
        Self::new()
    }
}

/// A u8 ball of value 200 in a cube of `n` voxels with the given spacing,
/// centred at the origin.
pub fn ball(n: u32, spacing: [f64; 3], radius_mm: f64) -> Volume {
    let mut v = vec![0u8; (n * n * n) as usize];
    let c = (n as f64 - 1.0) * 0.5;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = [(i as f64 - c) * spacing[0], (j as f64 - c) * spacing[1], (k as f64 - c) * spacing[2]];
                if (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() <= radius_mm {
                    v[(i + n * (j + n * k)) as usize] = 200;
                }
            }
        }
    }
    let origin = [-c * spacing[0], -c * spacing[1], -c * spacing[2]];
    let mut vol = Volume::axis_aligned([n, n, n], spacing, origin, Voxels::U8(v));
    vol.source = "ball".into();
    vol
}

/// The volume's domain box in index space, as an outward closed mesh.
pub fn box_mesh(v: &Volume) -> (Vec<[f32; 3]>, Vec<u32>) {
    let lo = -0.5f32;
    let [x, y, z] = v.dims.map(|d| d as f32 - 0.5);
    let p = (0..8)
        .map(|c| [if c & 1 == 0 { lo } else { x }, if c & 2 == 0 { lo } else { y }, if c & 4 == 0 { lo } else { z }])
        .collect();
    #[rustfmt::skip]
    let idx = vec![
        0, 2, 1, 1, 2, 3, // -z
        4, 5, 6, 5, 7, 6, // +z
        0, 1, 4, 1, 5, 4, // -y
        2, 6, 3, 3, 6, 7, // +y
        0, 4, 2, 2, 4, 6, // -x
        1, 3, 5, 3, 7, 5, // +x
    ];
    (p, idx)
}

use loupe_engine::mesh::{box_mesh as proxy_box, hull_for_vertex_target, Mesh};
use loupe_engine::reference::{self, compare, ImageError};
use loupe_engine::render::{Frame, Renderer};
use loupe_engine::scene::{Camera, Quality, TransferFunction};

/// Renders once on the GPU with the given proxy mesh.
#[allow(clippy::too_many_arguments)]
pub fn gpu_frame(
    ctx: &Context,
    vol: &Volume,
    tf: &TransferFunction,
    mesh: &Mesh,
    cam: &Camera,
    q: &Quality,
    w: u32,
    h: u32,
) -> Frame {
    let mut r = Renderer::new(ctx, vol, tf, &mesh.positions, &mesh.indices, w, h).expect("renderer");
    let f = r.render(ctx, cam, q).expect("frame");
    r.destroy(ctx);
    f
}

/// The hull the renderer would use for this transfer function.
pub fn hull(vol: &Volume, tf: &TransferFunction, vertices: usize) -> Mesh {
    match tf.transparent_below() {
        Some(iso) if iso.is_finite() => hull_for_vertex_target(vol, iso, vertices, &|_, _| {}).0,
        _ => proxy_box(vol),
    }
}

/// GPU frame against the f64 reference at `ref_step` voxels (grid offset 0,
/// so the GPU must run without jitter for a like-for-like comparison).
pub fn against_reference(
    frame: &Frame,
    vol: &Volume,
    tf: &TransferFunction,
    cam: &Camera,
    q: &Quality,
    ref_step: f64,
) -> ImageError {
    let rq = Quality { step_voxels: ref_step, ..*q };
    let img = reference::render(vol, tf, cam, &rq, frame.width, frame.height, 0.0);
    compare(&frame.pixels, &img.pixels).expect("same size")
}

/// A sub-block of a volume (voxel ranges per axis), with its affine moved so
/// it stays where it was in patient space.
pub fn crop(v: &Volume, lo: [u32; 3], hi: [u32; 3]) -> Volume {
    let d = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let mut idx = Vec::with_capacity((d[0] * d[1] * d[2]) as usize);
    for k in lo[2]..hi[2] {
        for j in lo[1]..hi[1] {
            for i in lo[0]..hi[0] {
                idx.push(v.linear_index(i, j, k));
            }
        }
    }
    let voxels = match &v.voxels {
        Voxels::U8(x) => Voxels::U8(idx.iter().map(|&i| x[i]).collect()),
        Voxels::I16(x) => Voxels::I16(idx.iter().map(|&i| x[i]).collect()),
        Voxels::U16(x) => Voxels::U16(idx.iter().map(|&i| x[i]).collect()),
        Voxels::F32(x) => Voxels::F32(idx.iter().map(|&i| x[i]).collect()),
    };
    let shift = v.index_to_patient.transform_point3(glam::DVec3::new(lo[0] as f64, lo[1] as f64, lo[2] as f64));
    let mut m = v.index_to_patient;
    m.w_axis = shift.extend(1.0);
    Volume {
        dims: d,
        voxels,
        index_to_patient: m,
        slope: v.slope,
        intercept: v.intercept,
        source: format!("{} (crop)", v.source),
    }
}

/// The repository's datasets/ folder (filled by datasets-scripts/fetch).
pub fn dataset(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../datasets").join(name)
}

use loupe_engine::render::Method;
use loupe_engine::scene::{camera_for, CameraSpec, Proxy, Region, Scene};

/// A scene around `volume` with the given regions (priority order) above
/// the context.
pub fn scene_of(volume: Volume, tf: TransferFunction, regions: Vec<Region>, datasets: Vec<Volume>, size: u32) -> Scene {
    let camera_spec = CameraSpec::default();
    let camera = camera_for(&volume, &camera_spec);
    Scene {
        volume,
        tf,
        camera,
        camera_spec,
        quality: Quality { jitter: false, ..Quality::default() },
        width: size,
        height: size,
        proxy: Proxy::Hull { vertices: 8000 },
        datasets,
        regions,
        selections: Vec::new(),
        kiosk: Default::default(),
        source: "test".into(),
    }
}

/// Renders a scene once on the GPU with a region method.
pub fn gpu_scene(ctx: &Context, scene: &Scene, method: Method) -> Frame {
    let mut r = Renderer::for_scene_with(ctx, scene, method, &|_, _| {}).expect("renderer");
    let f = r.render(ctx, &scene.camera, &scene.quality).expect("frame");
    r.destroy(ctx);
    f
}

/// What a comparison must stay under: the mean and the 99th percentile of
/// the absolute error over every channel of every pixel, and the worst
/// error per channel (r, g, b, a) over the pixels the volume covers
/// ([`ImageError::max_covered`]).
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    pub mean: f64,
    pub p99: f64,
    pub max: [f64; 4],
}

impl Bounds {
    /// Prints the measured error (`cargo test -- --nocapture` shows what a
    /// bound was chosen from) and fails the test if any bound is reached.
    pub fn check(&self, e: &ImageError, what: &str) {
        println!(
            "{what}: mean {:.3e} p99 {:.3e} max rgba {} over {} covered px",
            e.mean_abs,
            e.p99_abs,
            e.max_covered.map(|m| format!("{m:.2e}")).join(" "),
            e.covered_pixels
        );
        assert!(e.mean_abs < self.mean && e.p99_abs < self.p99, "{what}: {e:?} against {self:?}");
        assert_worst_pixel(e, self.max, what);
    }
}

/// Fails unless the worst error per channel (r, g, b, a) over the covered
/// pixels ([`ImageError::max_covered`]) is below `max`.
pub fn assert_worst_pixel(e: &ImageError, max: [f64; 4], what: &str) {
    let over = e.max_covered.iter().zip(&max).any(|(m, b)| m >= b);
    assert!(!over, "{what}: worst pixel per channel {:?} against the bound {max:?} ({e:?})", e.max_covered);
}

/// The scene's GPU frame against the reference at `ref_step` voxels.
pub fn scene_vs_reference(frame: &Frame, scene: &Scene, ref_step: f64) -> ImageError {
    let q = Quality { step_voxels: ref_step, ..scene.quality };
    let img = reference::render_scene(scene, &q, frame.width, frame.height, 0.0);
    compare(&frame.pixels, &img.pixels).expect("same size")
}

/// A path in the repository, `relative` to its root.
pub fn repo_path(relative: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(relative)
}

/// The scene file at `path`, its image resized to `width`×`height` (small
/// images keep GPU tests quick on two cores).
pub fn scene_sized(path: &std::path::Path, width: u32, height: u32) -> Scene {
    let mut s = loupe_engine::scene::load_scene(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    s.width = width;
    s.height = height;
    s
}
