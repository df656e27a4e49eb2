//! The frame's uniforms, computed in f64 on the CPU and only then cast to
//! f32: every matrix the GPU sees is relative to the eye, so a volume far
//! from the patient-space origin keeps its precision.

use glam::{DMat3, DMat4, DVec3, DVec4, Mat4};

use crate::codes::{RaycastMode, SelectionKind, ShapeKind};
use crate::scene::{
    Camera, Gradient, Lens, Mode, Projection, Quality, Shading, Shape, TransferFunction, LUT_SIZE, MAX_DATASETS,
    MAX_REGIONS, STEP_LIMITS,
};
use crate::volume::Volume;

/// How a texel's normalized value maps to the physical value:
/// `physical = texel * scale + offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueMap {
    pub scale: f64,
    pub offset: f64,
}

/// std140 layout of `Frame` in glsl/common.glsl (checked by
/// render/block_layouts.rs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameUniforms {
    pub view_to_tex: [[[f32; 4]; 4]; MAX_DATASETS],
    pub grad_to_view: [[[f32; 4]; 4]; MAX_DATASETS],
    pub extent: [f32; 4],
    pub march: [f32; 4],
    pub region_view_to_local: [[[f32; 4]; 4]; MAX_REGIONS],
    pub region_shape: [[f32; 4]; MAX_REGIONS],
    pub region_planes: [[i32; 4]; MAX_REGIONS],
    /// Pixels drawn (width, height): a frame may cover only the top-left
    /// part of the images, as the kiosk's adaptive resolution does.
    pub viewport: [f32; 4],
    /// A selection's pixels (x0, y0, x1, y1, half-open) where it may be
    /// non-empty; the raycast skips it elsewhere.
    pub region_rect: [[i32; 4]; MAX_REGIONS],
}

impl FrameUniforms {
    pub fn as_bytes(&self) -> &[u8] {
        // SAFETY: plain 4-byte scalars, repr(C), no padding.
        unsafe { std::slice::from_raw_parts(self as *const Self as *const u8, std::mem::size_of::<Self>()) }
    }
}

/// std140 layout of `Looks` in glsl/common.glsl: what only a region's look changes (transfer function,
/// dataset, shading), never the camera, the view's size, the level or a
/// lens's pose. The raycast reads them from a uniform block, which
/// lavapipe may inline into a shader variant; everything that changes
/// from frame to frame it reads from the storage buffer `Frame`, which it
/// never inlines (inlining a per-frame value compiled a new variant, about
/// 0.4 s, every turned frame).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LookUniforms {
    pub texel: [[f32; 4]; MAX_DATASETS],
    pub region_lut: [[f32; 4]; MAX_REGIONS],
    pub region_mip: [[f32; 4]; MAX_REGIONS],
    pub region_light: [[f32; 4]; MAX_REGIONS],
    pub region_info: [[i32; 4]; MAX_REGIONS],
}

impl LookUniforms {
    pub fn as_bytes(&self) -> &[u8] {
        // SAFETY: plain 4-byte scalars, repr(C), no padding.
        unsafe { std::slice::from_raw_parts(self as *const Self as *const u8, std::mem::size_of::<Self>()) }
    }
}

/// Where [`LookUniforms`] start in the frame's uniform buffer, after
/// [`FrameUniforms`]: a multiple of 256, the largest uniform-buffer offset
/// alignment Vulkan allows.
pub const LOOKS_OFFSET: u64 = (std::mem::size_of::<FrameUniforms>() as u64).div_ceil(256) * 256;

/// The frame's uniform buffer: [`FrameUniforms`] at 0, [`LookUniforms`] at
/// [`LOOKS_OFFSET`].
pub const UNIFORMS_SIZE: u64 = LOOKS_OFFSET + std::mem::size_of::<LookUniforms>() as u64;

/// One frame's values for the raycast: `Frame` and `Looks`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Uniforms {
    pub frame: FrameUniforms,
    pub looks: LookUniforms,
}

/// Push constants of the pre-pass (`Push` in glsl/prepass.vert).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct PrepassPush {
    pub index_to_clip: [[f32; 4]; 4],
    pub index_to_view: [[f32; 4]; 4],
}

impl PrepassPush {
    pub fn as_bytes(&self) -> &[u8] {
        // SAFETY: plain f32 arrays, repr(C), no padding.
        unsafe { std::slice::from_raw_parts(self as *const Self as *const u8, std::mem::size_of::<Self>()) }
    }
}

fn f32m(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

/// Patient space to view space: x right, y up, z towards the eye.
pub fn view_from_patient(camera: &Camera) -> DMat4 {
    let b = camera.basis();
    let r = DMat3::from_cols(b.right, b.up, -b.forward).transpose();
    let t = -(r * camera.eye);
    DMat4::from_cols(r.x_axis.extend(0.0), r.y_axis.extend(0.0), r.z_axis.extend(0.0), t.extend(1.0))
}

/// Index space to volume texture coordinates: voxel centre i at (i + 0.5) / n.
pub fn tex_from_index(volume: &Volume) -> DMat4 {
    let n = DVec3::new(volume.dims[0] as f64, volume.dims[1] as f64, volume.dims[2] as f64);
    DMat4::from_scale(1.0 / n) * DMat4::from_translation(DVec3::splat(0.5))
}

/// The farthest distance from the eye to the volume's domain, plus a margin.
pub fn far_distance(volume: &Volume, camera: &Camera) -> f64 {
    let far = volume.corners().iter().map(|c| (*c - camera.eye).length()).fold(0.0, f64::max);
    far * 1.01 + 1.0
}

/// View space to Vulkan clip space (y down) for the pre-pass. Depth is not
/// tested, so it only has to keep the near plane and never clip far
/// geometry: perspective depth is 0.5 (1 - near / distance), in [0, 0.5)
/// for every distance past the near plane. A standard near/far projection
/// with a near plane of micrometres would squeeze all depths against 1.0,
/// where clipping loses whole triangles to cancellation.
pub fn clip_from_view(camera: &Camera, width: u32, height: u32, far: f64) -> DMat4 {
    let (hx, hy) = camera.half_extents(width, height);
    let near = camera.near.max(1e-6);
    let far = far.max(near * 2.0);
    match camera.projection {
        Projection::Perspective { .. } => DMat4::from_cols(
            DVec4::new(1.0 / hx, 0.0, 0.0, 0.0),
            DVec4::new(0.0, -1.0 / hy, 0.0, 0.0),
            DVec4::new(0.0, 0.0, -0.5, -1.0),
            DVec4::new(0.0, 0.0, -0.5 * near, 0.0),
        ),
        // Linear depth: well conditioned, so a real far plane is harmless.
        Projection::Orthographic { .. } => DMat4::from_cols(
            DVec4::new(1.0 / hx, 0.0, 0.0, 0.0),
            DVec4::new(0.0, -1.0 / hy, 0.0, 0.0),
            DVec4::new(0.0, 0.0, -0.5 / (far - near), 0.0),
            DVec4::new(0.0, 0.0, -0.5 * near / (far - near), 1.0),
        ),
    }
}

/// Push constants to draw a mesh whose vertices `mesh_to_patient` places.
pub fn prepass_push(mesh_to_patient: DMat4, camera: &Camera, width: u32, height: u32, far: f64) -> PrepassPush {
    let view = view_from_patient(camera) * mesh_to_patient;
    let clip = clip_from_view(camera, width, height, far) * view;
    PrepassPush { index_to_clip: f32m(clip), index_to_view: f32m(view) }
}

/// A dataset as the raycast sees it.
pub struct DatasetParams<'a> {
    /// Geometry only (dims, affine) is read.
    pub volume: &'a Volume,
    pub map: ValueMap,
    /// Its gradient volume's scale (render/gradient.rs; 0 without one).
    pub gradient_scale: f32,
}

/// A region as the raycast sees it (priority order, context last).
pub struct RegionParams<'a> {
    pub dataset: usize,
    pub tf: &'a TransferFunction,
    pub shading: Option<Shading>,
    /// The lens, for the branching baseline's inside test.
    pub lens: Option<&'a Lens>,
    /// First plane and plane count in the planes buffer (convex lenses).
    pub planes: (i32, i32),
    /// Whether it is a selection, and where its kept surface is read.
    pub selection: SelectionKind,
    /// A selection's edited pixels (x0, y0, x1, y1); ignored otherwise.
    pub rect: [i32; 4],
}

/// A lens shape as the shaders take it: its kind, and its sizes in y, z, w
/// (x is left 0 for the kind).
pub fn shape_uniform(shape: &Shape) -> (ShapeKind, [f32; 4]) {
    match shape {
        Shape::Sphere { radius } => (ShapeKind::Sphere, [0.0, *radius as f32, 0.0, 0.0]),
        Shape::Box { half_size } => (ShapeKind::Box, [0.0, half_size.x as f32, half_size.y as f32, half_size.z as f32]),
        Shape::Cylinder { radius, half_height } => {
            (ShapeKind::Cylinder, [0.0, *radius as f32, *half_height as f32, 0.0])
        }
        Shape::Ellipsoid { semi_axes } => {
            (ShapeKind::Ellipsoid, [0.0, semi_axes.x as f32, semi_axes.y as f32, semi_axes.z as f32])
        }
        Shape::Convex { .. } => (ShapeKind::Convex, [0.0; 4]),
    }
}

/// Everything the raycast needs to know about one frame. The step is in
/// voxels of the context dataset (the last region's).
pub fn frame_uniforms(
    datasets: &[DatasetParams],
    regions: &[RegionParams],
    camera: &Camera,
    quality: &Quality,
    width: u32,
    height: u32,
) -> Uniforms {
    let mut all = Uniforms::default();
    let (u, looks) = (&mut all.frame, &mut all.looks);
    let view = view_from_patient(camera);
    let patient_from_view = view.inverse();
    let rot = DMat3::from_mat4(view);
    for (i, ds) in datasets.iter().take(MAX_DATASETS).enumerate() {
        let v = ds.volume;
        u.view_to_tex[i] = f32m(tex_from_index(v) * v.patient_to_index() * patient_from_view);
        // Texel differences (x+ - x-) are 2 voxels apart in index space, in
        // texel units; to value units per mm in view space.
        let d = DMat3::from_mat4(v.index_to_patient);
        let grad = rot * d.inverse().transpose() * (ds.map.scale * 0.5);
        u.grad_to_view[i] = Mat4::from_mat3(grad.as_mat3()).to_cols_array_2d();
        looks.texel[i] = [1.0 / v.dims[0] as f32, 1.0 / v.dims[1] as f32, 1.0 / v.dims[2] as f32, ds.gradient_scale];
    }
    let n = LUT_SIZE as f64;
    for (r, reg) in regions.iter().take(MAX_REGIONS).enumerate() {
        let map = datasets.get(reg.dataset).map(|d| d.map).unwrap_or(ValueMap { scale: 1.0, offset: 0.0 });
        let (lo, hi) = reg.tf.domain();
        let w = hi - lo;
        // LUT coordinate of a physical value x: ((x - lo) / w * (n - 1) + 0.5) / n.
        let lut_scale = map.scale / w * (n - 1.0) / n;
        let lut_offset = (map.offset - lo) / w * (n - 1.0) / n + 0.5 / n;
        looks.region_lut[r] = [lut_scale as f32, lut_offset as f32, (1e-3 * w) as f32, quality.shade_floor as f32];
        looks.region_mip[r] = [map.scale as f32, map.offset as f32, lo as f32, (1.0 / w) as f32];
        let light = reg.shading.unwrap_or_default();
        looks.region_light[r] =
            [light.ambient as f32, light.diffuse as f32, light.specular as f32, light.shininess as f32];
        looks.region_info[r] = [reg.dataset as i32, reg.shading.is_some() as i32, reg.selection.code() as i32, 0];
        u.region_rect[r] = reg.rect;
        if let Some(lens) = reg.lens {
            let local_from_view = lens.to_patient().inverse() * patient_from_view;
            u.region_view_to_local[r] = f32m(local_from_view);
            let (kind, sizes) = shape_uniform(&lens.shape);
            u.region_shape[r] = [kind.code() as f32, sizes[1], sizes[2], sizes[3]];
            u.region_planes[r] = [reg.planes.0, reg.planes.1, 0, 0];
        }
    }
    let (hx, hy) = camera.half_extents(width, height);
    let context = regions.last().and_then(|r| datasets.get(r.dataset)).or(datasets.first());
    let spacing = context.map(|d| d.volume.min_spacing()).unwrap_or(1.0);
    let step = quality.step_voxels.clamp(STEP_LIMITS.0, STEP_LIMITS.1) * spacing;
    u.extent = [hx as f32, hy as f32, 0.0, camera.near as f32];
    u.viewport = [width as f32, height as f32, 0.0, 0.0];
    u.march = [
        step.max(1e-9) as f32,
        quality.ert_threshold as f32,
        if quality.jitter { 1.0 } else { 0.0 },
        quality.opacity_unit_mm.max(1e-12) as f32,
    ];
    all
}

/// Which raycast shader variant a frame needs (its specialization constants).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Variant {
    pub ortho: bool,
    pub shading: bool,
    pub mip: bool,
    pub regions: u32,
    pub datasets: u32,
    /// What it computes; [`RaycastMode::Mark`] is the marking draw's own
    /// shader (glsl/raycast_mark.frag).
    pub mode: RaycastMode,
    /// The first region the draw considers (FIRST in glsl/raycast.frag):
    /// the regions before it, selections, are empty where it draws.
    pub first: u32,
    /// Which of its rectangle's pixels the draw takes.
    pub route: Route,
    /// Empty-space skipping (SKIP in glsl/raycast_skip.glsl).
    pub skip: bool,
    /// Forward differences for the gradient ([`Gradient::Forward`]).
    pub forward: bool,
    /// The gradient from the gradient volume ([`Gradient::Volume`]).
    pub gradient_volume: bool,
}

/// How an edited frame's raycast splits the pixels between its variants:
/// a first draw marks, in a stencil, the pixels where some selection's
/// interval is open, the full variant draws only those, and the variant
/// without the selections the rest. A draw skips the pixels the stencil
/// test rejects before its shader runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// Every pixel of its rectangle; no stencil.
    All,
    /// The marking draw ([`RaycastMode::Mark`]): stencil 1 where a
    /// selection is open.
    Mark,
    /// Only the marked pixels.
    Marked,
    /// Only the pixels left unmarked.
    Unmarked,
}

impl Variant {
    pub fn constants(&self) -> [u32; 10] {
        [
            self.ortho as u32,
            self.shading as u32,
            self.mip as u32,
            self.regions,
            self.datasets,
            self.mode.code(),
            self.first,
            self.skip as u32,
            self.forward as u32,
            self.gradient_volume as u32,
        ]
    }

    pub fn name(&self) -> String {
        format!(
            "raycast.{}{}{}{}{}{}.r{}{}.d{}.{}{}",
            if self.ortho { "ortho" } else { "perspective" },
            if self.shading { ".shaded" } else { "" },
            if self.forward { ".forward" } else { "" },
            if self.gradient_volume { ".gradvol" } else { "" },
            if self.skip { ".skip" } else { "" },
            if self.mip { ".mip" } else { "" },
            self.regions,
            if self.first > 0 { format!("from{}", self.first) } else { String::new() },
            self.datasets,
            match self.mode {
                RaycastMode::Segmented => "segmented",
                RaycastMode::Branching => "branching",
                RaycastMode::Mask => "mask",
                RaycastMode::Samples => "samples",
                RaycastMode::Roofline => "roofline",
                RaycastMode::Mark => "mark",
            },
            match self.route {
                Route::All | Route::Mark => "",
                Route::Marked => ".marked",
                Route::Unmarked => ".unmarked",
            }
        )
    }
}

/// The variant for a camera, quality and region set.
pub fn variant(
    camera: &Camera,
    quality: &Quality,
    regions: &[RegionParams],
    datasets: usize,
    mode: RaycastMode,
) -> Variant {
    Variant {
        ortho: matches!(camera.projection, Projection::Orthographic { .. }),
        shading: quality.mode == Mode::Composite && regions.iter().any(|r| r.shading.is_some()),
        mip: quality.mode == Mode::Mip,
        regions: regions.len().clamp(1, MAX_REGIONS) as u32,
        datasets: datasets.clamp(1, MAX_DATASETS) as u32,
        mode,
        first: 0,
        route: Route::All,
        // Every sample counts in MIP; the baselines keep their own march;
        // the roofline leaps where the segmented march leaps.
        skip: quality.skip
            && quality.mode == Mode::Composite
            && matches!(mode, RaycastMode::Segmented | RaycastMode::Samples | RaycastMode::Roofline),
        forward: quality.gradient == Gradient::Forward,
        gradient_volume: quality.gradient == Gradient::Volume,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::Voxels;

    fn vol() -> Volume {
        Volume::axis_aligned([4, 5, 6], [0.5, 0.5, 2.0], [1e5, -2e5, 3e5], Voxels::U8(vec![0; 120]))
    }

    #[test]
    fn view_space_puts_eye_at_origin_and_target_down_minus_z() {
        let v = vol();
        let cam = Camera::looking_at(v.center(), DVec3::Y, DVec3::Z, 100.0, 30.0);
        let m = view_from_patient(&cam);
        assert!(m.transform_point3(cam.eye).length() < 1e-6);
        let t = m.transform_point3(cam.target);
        assert!((t - DVec3::new(0.0, 0.0, -100.0)).length() < 1e-6, "{t}");
    }

    #[test]
    fn texture_coordinates_of_voxel_centres() {
        let v = vol();
        let m = tex_from_index(&v);
        let p = m.transform_point3(DVec3::new(0.0, 0.0, 5.0));
        assert!((p - DVec3::new(0.125, 0.1, 11.0 / 12.0)).length() < 1e-12);
    }

    fn regions<'a>(tf: &'a TransferFunction, lens: &'a Lens, rect: [i32; 4]) -> [RegionParams<'a>; 2] {
        let (planes, selection) = ((0, 0), SelectionKind::None);
        let shading = Some(Shading::default());
        [
            RegionParams { dataset: 0, tf, shading, lens: Some(lens), planes, selection, rect },
            RegionParams { dataset: 0, tf, shading: None, lens: None, planes, selection, rect },
        ]
    }

    /// The looks (a uniform block lavapipe inlines) must not change with
    /// the view: otherwise every turned frame would compile a new variant.
    #[test]
    fn the_looks_do_not_change_with_the_camera_size_level_or_lens_pose() {
        let v = vol();
        let tf = TransferFunction::ramp(0.0, 100.0);
        let datasets = [DatasetParams { volume: &v, map: ValueMap { scale: 2.0, offset: -1.0 }, gradient_scale: 0.5 }];
        let lens = |center: DVec3| Lens { shape: Shape::Sphere { radius: 3.0 }, center, rotation: Default::default() };
        let (a, b) = (lens(v.center()), lens(v.center() + DVec3::new(1.0, -2.0, 0.5)));
        let one = Camera::looking_at(v.center(), DVec3::Y, DVec3::Z, 100.0, 30.0);
        let two = Camera::looking_at(v.center(), DVec3::new(0.3, 0.9, 0.1), DVec3::X, 80.0, 40.0);
        let fine = Quality::default();
        let coarse = Quality { step_voxels: fine.step_voxels * 4.0, ..fine };
        let first = frame_uniforms(&datasets, &regions(&tf, &a, [0, 0, 8, 8]), &one, &fine, 64, 48);
        let second = frame_uniforms(&datasets, &regions(&tf, &b, [2, 3, 40, 30]), &two, &coarse, 16, 12);
        // What the storage buffer holds did change.
        assert_ne!(first.frame.view_to_tex, second.frame.view_to_tex);
        assert_ne!(first.frame.region_view_to_local, second.frame.region_view_to_local);
        assert_ne!(first.frame.march, second.frame.march);
        assert_ne!(first.frame.viewport, second.frame.viewport);
        assert_eq!(first.looks, second.looks);
        // A look's change does reach them.
        let other = TransferFunction::ramp(-50.0, 300.0);
        let third = frame_uniforms(&datasets, &regions(&other, &a, [0, 0, 8, 8]), &one, &fine, 64, 48);
        assert_ne!(first.looks, third.looks);
    }

    #[test]
    fn perspective_clip_keeps_the_near_plane_and_no_far_plane() {
        let v = vol();
        let cam = Camera::looking_at(v.center(), DVec3::Y, DVec3::Z, 100.0, 30.0);
        let c = clip_from_view(&cam, 64, 64, 500.0);
        let p = c * DVec4::new(0.0, 0.0, -cam.near, 1.0);
        assert!((p.z / p.w).abs() < 1e-6);
        // Nothing in front of the near plane is ever clipped as too far.
        for d in [1.0, 1e3, 1e6, 1e9] {
            let q = c * DVec4::new(0.0, 0.0, -d, 1.0);
            assert!(q.z / q.w > 0.0 && q.z / q.w < 0.5, "{d}: {}", q.z / q.w);
        }
    }
}
