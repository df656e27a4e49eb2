//! The headless renderer: owns the GPU resources of one scene (volume
//! texture, LUT, proxy mesh, interval layers, output, readback) and records
//! a frame as pre-pass → raycast → readback, with a timestamp around each.

use std::path::Path;
use std::time::Instant;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::{check, Buffer, Context, GpuError, Image, ImageDesc, ImageState, PassTime, SavedStates, Timestamps};
use glam::{DMat3, DMat4, DVec3};

use crate::edit::{EditMode, Footprint, Rect, Redraw, View};
use crate::mesh::Mesh;
use crate::scene::{Camera, Lens, Projection, Quality, Shading, Shape, TransferFunction, MAX_DATASETS, MAX_REGIONS};
use crate::volume::Volume;

use super::brush::BrushPass;
use super::frame::{
    far_distance, frame_uniforms, prepass_push, variant, DatasetParams, FrameUniforms, PrepassPush, RegionParams,
    Route, Variant, MARK_MODE,
};
use super::mask::build_mask;
use super::prepass::{MeshBuffers, Partial as PartialDraw, PrePass, PrepassDraw, PrepassIo, LAYER_FORMAT};
use super::raycast::{roofline_budget, RaycastInputs, RaycastIo, RaycastPass, OUTPUT_FORMAT};
use super::textures::{create_3d, create_luts, upload_volume, write_lut, VolumeTexture};

/// One rendered frame, read back to the host.
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Premultiplied RGBA, row 0 at the top.
    pub pixels: Vec<[f32; 4]>,
    /// GPU time of each pass.
    pub times: Vec<PassTime>,
    /// Wall-clock time from recording to readback, in milliseconds.
    pub cpu_ms: f64,
}

impl Frame {
    /// Pixels with a NaN or infinite channel (must be 0).
    pub fn nonfinite_count(&self) -> usize {
        self.pixels.iter().filter(|p| p.iter().any(|c| !c.is_finite())).count()
    }

    pub fn time(&self, pass: &str) -> Option<f64> {
        self.times.iter().find(|t| t.pass == pass).map(|t| t.ms)
    }

    /// 8-bit RGB over a black background.
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .flat_map(|p| {
                let c = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                [c(p[0]), c(p[1]), c(p[2])]
            })
            .collect()
    }

    /// Writes an 8-bit RGB PNG, atomically (temporary file, then rename).
    pub fn write_png(&self, path: &Path) -> std::io::Result<()> {
        write_png_rgb8(path, self.width, self.height, &self.to_rgb8())
    }
}

/// Writes an RGB PNG atomically (see [`crate::files`]), so a failure never
/// leaves a half-written image.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    crate::files::write_atomic_with(path, |out| {
        let mut enc = png::Encoder::new(out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(rgb).map_err(std::io::Error::other)?;
        w.finish().map_err(std::io::Error::other)
    })
}

/// Copies every layer of `image` (from whatever state its last user left)
/// into `buffer` and makes the copy visible to the host.
fn record_copy_to_host(ctx: &Context, cmd: vk::CommandBuffer, image: &Image, buffer: &Buffer) {
    let layers = image.desc.layers;
    image.require(ctx, cmd, ImageState::COPY_SOURCE);
    let region = vk::BufferImageCopy::default()
        .image_subresource(
            vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(layers),
        )
        .image_extent(image.desc.extent);
    unsafe {
        ctx.device.cmd_copy_image_to_buffer(
            cmd,
            image.raw,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            buffer.raw,
            &[region],
        )
    };
    let bb = [vk::BufferMemoryBarrier2::default()
        .src_stage_mask(vk::PipelineStageFlags2::COPY)
        .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
        .dst_stage_mask(vk::PipelineStageFlags2::HOST)
        .dst_access_mask(vk::AccessFlags2::HOST_READ)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(buffer.raw)
        .size(vk::WHOLE_SIZE)];
    unsafe { ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().buffer_memory_barriers(&bb)) };
}

fn decode_rgba32f(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(16)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            [f(0), f(4), f(8), f(12)]
        })
        .collect()
}

/// What a frame needs once its pipelines exist: the raycast variant, the
/// uniforms, and each region's pre-pass push constants and winding.
struct FramePlan {
    variant: Variant,
    /// The raycast's draws: a variant and the pixels it draws.
    pieces: Vec<(Variant, vk::Rect2D)>,
    uniforms: FrameUniforms,
    pushes: Vec<RegionDraw>,
}

fn vk_rect(r: Rect) -> vk::Rect2D {
    vk::Rect2D {
        offset: vk::Offset2D { x: r.x0 as i32, y: r.y0 as i32 },
        extent: vk::Extent2D { width: r.x1.saturating_sub(r.x0), height: r.y1.saturating_sub(r.y0) },
    }
}

/// One region's pre-pass draw this frame: its push constants, whether its
/// mesh is reflected (its winding flips), and for a selection what of its
/// layer to draw again.
struct RegionDraw {
    push: PrepassPush,
    reflected: bool,
    redraw: Option<Redraw>,
}

/// A view [`Renderer::record_view`] recorded, until the caller says
/// whether it submitted it ([`Renderer::view_submitted`]).
#[must_use = "tell the renderer whether the recording was submitted"]
pub struct RecordedView {
    saved: SavedStates,
}

/// How the raycast decides which region owns each part of the ray.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Loupe's method: ordered segments from the interval layers.
    Segmented,
    /// Baseline: a per-sample inside test against each region's shape.
    Branching,
    /// Baseline: a label volume at this many voxels along its longest side,
    /// looked up per sample.
    Mask { resolution: u32 },
    /// Diagnostic: the segmented march, writing per pixel the number of
    /// samples it took (R) instead of a colour.
    SampleCount,
    /// The limit: as many samples as the segmented raycast takes, each only
    /// a fetch and a transfer-function lookup; [`Renderer::fit_roofline`]
    /// sets how many (until then, every sample of the ray's interval).
    Roofline,
}

impl Method {
    fn mode(self) -> u32 {
        match self {
            Method::Segmented => 0,
            Method::Branching => 1,
            Method::Mask { .. } => 2,
            Method::SampleCount => 3,
            Method::Roofline => 4,
        }
    }
}

/// One region to render, in priority order (the context last).
#[derive(Clone, Debug)]
pub struct RegionDesc {
    pub name: String,
    /// The interval source's mesh, in its own space.
    pub mesh: Mesh,
    pub mesh_to_patient: DMat4,
    pub dataset: usize,
    pub tf: TransferFunction,
    /// Ignored for the context region, whose shading is the frame's quality.
    pub shading: Option<Shading>,
    /// The lens, for the baselines' inside tests; `None` for hull regions.
    pub lens: Option<Lens>,
    /// A selection: `mesh` is the kept mesh and this the deformable one;
    /// the region is the ray between the two meshes' nearest surfaces.
    pub deformed: Option<Deformable>,
}

/// A selection's deformable mesh: its starting positions (the kept mesh's
/// indices) and what the selection does.
#[derive(Clone, Debug)]
pub struct Deformable {
    pub mode: EditMode,
    pub positions: Vec<[f32; 3]>,
}

impl Deformable {
    /// Starting as the kept mesh.
    pub fn of(mesh: &Mesh, mode: EditMode) -> Option<Deformable> {
        Some(Deformable { mode, positions: mesh.positions.clone() })
    }
}

pub(super) struct RegionGpu {
    pub(super) desc: RegionDesc,
    buffers: MeshBuffers,
    /// A selection's deformable positions: vertex input to the pre-pass,
    /// storage for the brush, host-visible for undo and saved states.
    pub(super) deformed: Option<Buffer>,
    /// A selection whose kept mesh is the context's proxy: the pre-pass
    /// draws only its deformed mesh, and the raycast reads the kept surface
    /// from the context's layer.
    pub(super) kept_shared: bool,
    /// A selection's kept-mesh hash (`edit::mesh_hash`), which never
    /// changes: computed once, not on every saved or mirrored state.
    pub(super) kept_hash: u64,
    /// A selection's screen bookkeeping: where it differs from its kept
    /// mesh, and what of its layer earlier frames left valid.
    pub(super) footprint: Option<Footprint>,
    /// A selection's partial draws' index lists: the deformed mesh's at 0,
    /// the kept mesh's after it.
    culled: Option<Buffer>,
    layer_view: vk::ImageView,
    planes: (i32, i32),
    /// Corners of the mesh's bounding box in mesh space.
    corners: [DVec3; 8],
}

fn mesh_corners(mesh: &Mesh) -> [DVec3; 8] {
    let (lo, hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    std::array::from_fn(|c| {
        DVec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

pub struct Renderer {
    /// Datasets' geometry (dims, affine); their voxels live on the GPU only.
    datasets: Vec<(Volume, VolumeTexture)>,
    placeholder: Image,
    pub(super) regions: Vec<RegionGpu>,
    luts: Image,
    pub(super) layers: Image,
    output: Image,
    /// The raycast's routing stencil, for scenes with selections.
    stencil: Option<Image>,
    /// Whether edited frames route their raycast by the stencil.
    routing: bool,
    readback: Buffer,
    uniforms: Buffer,
    planes: Buffer,
    mask: Image,
    mask_bytes: u64,
    method: Method,
    prepass: PrePass,
    raycast: RaycastPass,
    /// Built on the first stroke: a scene that never edits never pays for it.
    pub(super) brush: Option<BrushPass>,
    /// The last brush application, when it moved nothing.
    pub(super) idle_brush: Option<super::editing::IdleBrush>,
    timestamps: Timestamps,
    width: u32,
    height: u32,
}

/// GPU memory a renderer holds for its regions, for the benchmark.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RegionMemory {
    pub mesh_bytes: u64,
    pub layer_bytes: u64,
    pub mask_bytes: u64,
}

/// Frees what was built so far when a later step of construction fails.
#[derive(Default)]
struct Partial {
    images: Vec<Image>,
    buffers: Vec<Buffer>,
    meshes: Vec<MeshBuffers>,
    views: Vec<vk::ImageView>,
}

impl Partial {
    fn free(self, ctx: &Context) {
        for v in self.views {
            unsafe { ctx.device.destroy_image_view(v, None) };
        }
        self.images.into_iter().for_each(|i| i.destroy(ctx));
        self.buffers.into_iter().for_each(|b| b.destroy(ctx));
        self.meshes.into_iter().for_each(|m| m.destroy(ctx));
    }
}

impl Renderer {
    /// One volume, one transfer function, one proxy mesh (`positions` in
    /// the volume's index space): the plain raycaster.
    pub fn new(
        ctx: &Context,
        volume: &Volume,
        tf: &TransferFunction,
        positions: &[[f32; 3]],
        indices: &[u32],
        width: u32,
        height: u32,
    ) -> Result<Self, GpuError> {
        let context = RegionDesc {
            name: "context".into(),
            mesh: Mesh { positions: positions.to_vec(), indices: indices.to_vec() },
            mesh_to_patient: volume.index_to_patient,
            dataset: 0,
            tf: tf.clone(),
            shading: None,
            lens: None,
            deformed: None,
        };
        Renderer::with_regions(ctx, &[volume], vec![context], width, height, Method::Segmented)
    }

    /// Regions in priority order, the context last; `datasets[0]` is the
    /// context's volume.
    pub fn with_regions(
        ctx: &Context,
        datasets: &[&Volume],
        regions: Vec<RegionDesc>,
        width: u32,
        height: u32,
        method: Method,
    ) -> Result<Self, GpuError> {
        let max2d = ctx.caps.max_image_dimension_2d;
        if width == 0 || height == 0 || width > max2d || height > max2d {
            return Err(GpuError::Limit(format!(
                "image size {width}×{height} is outside 1..={max2d} pixels per side on {}",
                ctx.caps.device_name
            )));
        }
        if datasets.is_empty() || datasets.len() > MAX_DATASETS {
            return Err(GpuError::Limit(format!("a scene has 1 to {MAX_DATASETS} datasets, not {}", datasets.len())));
        }
        if regions.is_empty() || regions.len() > MAX_REGIONS {
            return Err(GpuError::Limit(format!("a scene has 1 to {MAX_REGIONS} regions, not {}", regions.len())));
        }
        if let Some(r) = regions.iter().find(|r| r.dataset >= datasets.len()) {
            return Err(GpuError::Limit(format!(
                "region {} uses dataset {} but the scene has {}",
                r.name,
                r.dataset,
                datasets.len()
            )));
        }
        let mut partial = Partial::default();
        match Self::build(ctx, datasets, regions, width, height, method, &mut partial) {
            Ok(r) => Ok(r),
            Err(e) => {
                partial.free(ctx);
                Err(e)
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        ctx: &Context,
        datasets: &[&Volume],
        regions: Vec<RegionDesc>,
        width: u32,
        height: u32,
        method: Method,
        partial: &mut Partial,
    ) -> Result<Self, GpuError> {
        let mut textures = Vec::new();
        for (i, v) in datasets.iter().enumerate() {
            let t = upload_volume(ctx, v, &format!("volume.{i}"))?;
            partial.images.push(t.image);
            textures.push(t.map);
        }
        partial.images.push(create_3d(ctx, "volume.placeholder", [1, 1, 1], vk::Format::R8_UNORM, &[0])?);
        let tfs: Vec<&TransferFunction> = regions.iter().map(|r| &r.tf).collect();
        partial.images.push(create_luts(ctx, &tfs, "regions.luts")?);
        let k = regions.len() as u32;
        let extent = vk::Extent3D { width, height, depth: 1 };
        partial.images.push(Image::new(
            ctx,
            "raycast.layers",
            ImageDesc {
                kind: vk::ImageType::TYPE_2D,
                view: vk::ImageViewType::TYPE_2D_ARRAY,
                extent,
                layers: k,
                format: LAYER_FORMAT,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT
                    | vk::ImageUsageFlags::SAMPLED
                    | vk::ImageUsageFlags::TRANSFER_SRC,
            },
        )?);
        partial.images.push(Image::new(
            ctx,
            "raycast.output",
            ImageDesc {
                kind: vk::ImageType::TYPE_2D,
                view: vk::ImageViewType::TYPE_2D,
                extent,
                layers: 1,
                format: OUTPUT_FORMAT,
                usage: vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            },
        )?);
        let (mask_dims, mask_data) = match method {
            Method::Mask { resolution } => build_mask(datasets, &regions, resolution),
            _ => ([1, 1, 1], vec![0u8]),
        };
        partial.images.push(create_3d(ctx, "raycast.mask", mask_dims, vk::Format::R8_UINT, &mask_data)?);
        // An edited frame routes its segmented raycast by a stencil: only
        // scenes with selections, drawn with segments, have one.
        let segmented = matches!(method, Method::Segmented | Method::SampleCount | Method::Roofline);
        let edits = segmented && regions.iter().any(|r| r.deformed.is_some());
        if edits {
            let format = ctx.caps.stencil_format.ok_or_else(|| {
                GpuError::Unsupported(format!("{} has no stencil attachment format", ctx.caps.device_name))
            })?;
            partial.images.push(Image::new(
                ctx,
                "raycast.stencil",
                ImageDesc {
                    kind: vk::ImageType::TYPE_2D,
                    view: vk::ImageViewType::TYPE_2D,
                    extent,
                    layers: 1,
                    format,
                    usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
                },
            )?);
        }
        partial.buffers.push(Buffer::new(
            ctx,
            "readback",
            width as u64 * height as u64 * 16,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?);
        partial.buffers.push(Buffer::new(
            ctx,
            "frame.uniforms",
            std::mem::size_of::<FrameUniforms>() as u64,
            // TRANSFER_DST: `record_view` writes them in the command stream.
            vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::CpuToGpu,
        )?);
        // Convex lenses' planes in their local frames, for the branching baseline.
        let mut planes: Vec<[f32; 4]> = Vec::new();
        let mut ranges = Vec::new();
        for r in &regions {
            let first = planes.len() as i32;
            if let Some(Lens { shape: Shape::Convex { planes: p, .. }, .. }) = &r.lens {
                planes.extend(p.iter().map(|(n, d)| [n.x as f32, n.y as f32, n.z as f32, *d as f32]));
            }
            ranges.push((first, planes.len() as i32 - first));
        }
        if method == Method::Roofline {
            planes = roofline_budget(&vec![u32::MAX; width as usize * height as usize]);
        }
        if planes.is_empty() {
            planes.push([0.0; 4]);
        }
        let plane_bytes: Vec<u8> = planes.iter().flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes())).collect();
        partial.buffers.push(Buffer::with_data(
            ctx,
            "raycast.planes",
            &plane_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER,
        )?);
        let mut deformed = Vec::new();
        for (i, r) in regions.iter().enumerate() {
            let name = format!("region.{i}.{}", r.name);
            partial.meshes.push(MeshBuffers::new(ctx, &name, &r.mesh.positions, &r.mesh.indices)?);
            deformed.push(match &r.deformed {
                Some(d) if d.positions.len() == r.mesh.positions.len() => {
                    let bytes: Vec<u8> =
                        d.positions.iter().flat_map(|v| v.iter().flat_map(|c| c.to_le_bytes())).collect();
                    let usage = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
                    partial.buffers.push(Buffer::with_data(ctx, &format!("{name}.deformed"), &bytes, usage)?);
                    let usage = vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
                    let size = 8 * r.mesh.indices.len() as u64;
                    let culled = Buffer::new(ctx, &format!("{name}.culled"), size, usage, MemoryLocation::GpuOnly)?;
                    partial.buffers.push(culled);
                    true
                }
                Some(d) => {
                    return Err(GpuError::Limit(format!(
                        "selection {}: {} deformable positions for a {}-vertex mesh",
                        r.name,
                        d.positions.len(),
                        r.mesh.positions.len()
                    )))
                }
                None => false,
            });
        }
        let layers_raw = partial.images[datasets.len() + 2].raw;
        for i in 0..k {
            let vinfo = vk::ImageViewCreateInfo::default()
                .image(layers_raw)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(LAYER_FORMAT)
                .subresource_range(Image::full_range(1).base_array_layer(i));
            let view = check("vkCreateImageView", unsafe { ctx.device.create_image_view(&vinfo, None) })?;
            ctx.name(view, &format!("raycast.layers.{i}"));
            partial.views.push(view);
        }
        let prepass = PrePass::new(ctx)?;
        let raycast = match RaycastPass::new(ctx) {
            Ok(r) => r,
            Err(e) => {
                prepass.destroy(ctx);
                return Err(e);
            }
        };
        let timestamps = match Timestamps::new(ctx, "frame.timestamps", 4) {
            Ok(t) => t,
            Err(e) => {
                prepass.destroy(ctx);
                raycast.destroy(ctx);
                return Err(e);
            }
        };
        // Everything exists: hand ownership from `partial` to the renderer.
        let mut images = std::mem::take(&mut partial.images).into_iter();
        let mut dsets = Vec::new();
        for (v, map) in datasets.iter().zip(textures) {
            let image = images.next().expect("uploaded above");
            dsets.push((v.clone_geometry(), VolumeTexture { image, map }));
        }
        let mut next = || images.next().expect("created above");
        let (placeholder, luts, layers, output, mask) = (next(), next(), next(), next(), next());
        let stencil = if edits { Some(next()) } else { None };
        let mut buffers = std::mem::take(&mut partial.buffers).into_iter();
        let mut nextb = || buffers.next().expect("created above");
        let (readback, uniforms, planes_buf) = (nextb(), nextb(), nextb());
        let deformed: Vec<Option<(Buffer, Buffer)>> =
            deformed.into_iter().map(|has| if has { Some((nextb(), nextb())) } else { None }).collect();
        // A selection built on the context's own proxy hull (the same mesh)
        // need not draw its kept copy: the context's layer has its surface.
        let context = regions.last().expect("at least the context");
        let shared: Vec<bool> = regions
            .iter()
            .map(|r| {
                r.deformed.is_some()
                    && context.deformed.is_none()
                    && r.mesh_to_patient == context.mesh_to_patient
                    && r.mesh.indices == context.mesh.indices
                    && r.mesh.positions == context.mesh.positions
            })
            .collect();
        let regions = regions
            .into_iter()
            .zip(std::mem::take(&mut partial.meshes))
            .zip(std::mem::take(&mut partial.views))
            .zip(ranges)
            .zip(deformed)
            .zip(shared)
            .map(|(((((desc, buffers), layer_view), planes), deformed), kept_shared)| {
                let corners = mesh_corners(&desc.mesh);
                let kept_hash = if deformed.is_some() {
                    crate::edit::mesh_hash(&desc.mesh.positions, &desc.mesh.indices)
                } else {
                    0
                };
                let footprint = desc.deformed.as_ref().map(|d| {
                    let mut f = Footprint::new(&desc.mesh);
                    f.set_positions(&desc.mesh, &d.positions);
                    f
                });
                let (deformed, culled) = deformed.map_or((None, None), |(d, c)| (Some(d), Some(c)));
                RegionGpu {
                    desc,
                    buffers,
                    deformed,
                    kept_shared,
                    kept_hash,
                    footprint,
                    culled,
                    layer_view,
                    planes,
                    corners,
                }
            })
            .collect();
        let r = Renderer {
            datasets: dsets,
            placeholder,
            regions,
            luts,
            layers,
            output,
            stencil,
            routing: true,
            readback,
            uniforms,
            planes: planes_buf,
            mask,
            mask_bytes: mask_data.len() as u64,
            method,
            prepass,
            raycast,
            brush: None,
            idle_brush: None,
            timestamps,
            width,
            height,
        };
        r.bind(ctx);
        Ok(r)
    }

    /// What the raycast samples (unused dataset slots: the placeholder).
    fn raycast_inputs(&self) -> RaycastInputs<'_> {
        let vol = |i: usize| self.datasets.get(i).map(|d| &d.1.image).unwrap_or(&self.placeholder);
        RaycastInputs {
            uniforms: &self.uniforms,
            volumes: [vol(0), vol(1), vol(2), vol(3)],
            luts: &self.luts,
            layers: &self.layers,
            mask: &self.mask,
            planes: &self.planes,
        }
    }

    fn bind(&self, ctx: &Context) {
        self.raycast.bind(ctx, &self.raycast_inputs());
    }

    /// Every image the renderer holds, whose recorded states a failed
    /// submit puts back.
    fn images(&self) -> Vec<&Image> {
        let mut images: Vec<&Image> = self.datasets.iter().map(|(_, t)| &t.image).collect();
        images.extend([&self.placeholder, &self.luts, &self.layers, &self.output, &self.mask]);
        images.extend(self.stencil.as_ref());
        images
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    pub fn region_count(&self) -> usize {
        self.regions.len()
    }

    /// GPU memory the region machinery holds (meshes, interval layers, mask).
    pub fn region_memory(&self) -> RegionMemory {
        RegionMemory {
            mesh_bytes: self.regions.iter().map(|r| r.buffers.vertices.size + r.buffers.indices.size).sum(),
            layer_bytes: self.width as u64 * self.height as u64 * 16 * self.regions.len() as u64,
            mask_bytes: if matches!(self.method, Method::Mask { .. }) { self.mask_bytes } else { 0 },
        }
    }

    /// Changes the context's transfer function without rebuilding anything.
    pub fn set_transfer_function(&mut self, ctx: &Context, tf: &TransferFunction) -> Result<(), GpuError> {
        let last = self.regions.len() - 1;
        self.set_region_transfer_function(ctx, last, tf)
    }

    /// Changes a region's transfer function: one LUT layer is rewritten; no
    /// pipeline or descriptor changes.
    pub fn set_region_transfer_function(
        &mut self,
        ctx: &Context,
        region: usize,
        tf: &TransferFunction,
    ) -> Result<(), GpuError> {
        let Some(r) = self.regions.get_mut(region) else {
            return Err(GpuError::Limit(format!("no region {region}")));
        };
        write_lut(ctx, &self.luts, region as u32, tf, "regions.luts")?;
        r.desc.tf = tf.clone();
        Ok(())
    }

    /// Shows another loaded dataset in a region: a uniform changes, nothing else.
    pub fn set_region_dataset(&mut self, region: usize, dataset: usize) -> Result<(), GpuError> {
        let n = self.datasets.len();
        match self.regions.get_mut(region) {
            Some(r) if dataset < n => {
                r.desc.dataset = dataset;
                Ok(())
            }
            _ => Err(GpuError::Limit(format!("no region {region} or no dataset {dataset} (the scene has {n})"))),
        }
    }

    /// Moves a lens region: its mesh is redrawn at the new pose next frame.
    pub fn set_lens(&mut self, region: usize, lens: &Lens) -> Result<(), GpuError> {
        match self.regions.get_mut(region) {
            Some(r) if r.desc.lens.is_some() => {
                r.desc.mesh_to_patient = lens.to_patient();
                r.desc.lens = Some(lens.clone());
                Ok(())
            }
            _ => Err(GpuError::Limit(format!("region {region} is not a lens"))),
        }
    }

    pub fn render(&mut self, ctx: &Context, camera: &Camera, quality: &Quality) -> Result<Frame, GpuError> {
        let frame = self.render_frame(ctx, camera, quality);
        self.or_invalidate(frame)
    }

    /// A failed frame may have planned selection draws that never ran.
    fn or_invalidate<T>(&mut self, result: Result<T, GpuError>) -> Result<T, GpuError> {
        if result.is_err() {
            self.invalidate_layers();
        }
        result
    }

    fn render_frame(&mut self, ctx: &Context, camera: &Camera, quality: &Quality) -> Result<Frame, GpuError> {
        let start = Instant::now();
        let (w, h) = (self.width, self.height);
        let plan = self.plan(ctx, camera, quality, w, h)?;
        self.uniforms.write(0, plan.uniforms.as_bytes())?;
        let draws = Self::draws(&self.regions, &plan.pushes);
        let (pieces, ortho, area) = (&plan.pieces, plan.variant.ortho, vk::Extent2D { width: w, height: h });
        let inputs = self.raycast_inputs();
        let raycast_io =
            RaycastIo { inputs: &inputs, pieces, output: &self.output, stencil: self.stencil.as_ref(), area };
        let (timestamps, prepass, raycast) = (&self.timestamps, &self.prepass, &self.raycast);
        let (layers, readback) = (&self.layers, &self.readback);
        ctx.submit_tracked("frame", &self.images(), |cmd| {
            timestamps.reset(ctx, cmd);
            timestamps.begin(ctx, cmd, "prepass");
            prepass.record(ctx, cmd, &PrepassIo { draws: &draws, orthographic: ortho, layers, area });
            timestamps.end(ctx, cmd);
            timestamps.begin(ctx, cmd, "raycast");
            raycast.record(ctx, cmd, &raycast_io);
            timestamps.end(ctx, cmd);
            timestamps.begin(ctx, cmd, "readback");
            record_copy_to_host(ctx, cmd, raycast_io.output, readback);
            timestamps.end(ctx, cmd);
        })?;
        let times = self.timestamps.read(ctx)?;
        let bytes = self.readback.mapped().ok_or_else(|| GpuError::Unsupported("readback is not mapped".into()))?;
        let pixels = decode_rgba32f(bytes);
        Ok(Frame { width: w, height: h, pixels, times, cpu_ms: start.elapsed().as_secs_f64() * 1e3 })
    }

    /// Records pre-pass and raycast into `cmd`, for a display that submits
    /// and presents itself (the kiosk), which then hands the returned
    /// [`RecordedView`] to [`Renderer::view_submitted`]: only the top-left
    /// `width`×`height` pixels of the output are drawn (at most the
    /// renderer's size), and the uniforms are written in the command
    /// stream, so frames still in flight keep theirs. Whoever reads
    /// `output()` next asks for the state it needs (`gpu::Image::require`).
    pub fn record_view(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        camera: &Camera,
        quality: &Quality,
        size: (u32, u32),
    ) -> Result<RecordedView, GpuError> {
        let saved = SavedStates::of(&self.images());
        let recorded = self.record_frame(ctx, cmd, camera, quality, size);
        if recorded.is_err() {
            saved.restore(&self.images());
        }
        self.or_invalidate(recorded).map(|()| RecordedView { saved })
    }

    /// Whether the command buffer `record_view` recorded into was
    /// submitted: if not, the images' recorded states go back to what they
    /// were before it, and the selections' layers are not taken as drawn.
    pub fn view_submitted(&mut self, view: RecordedView, submitted: bool) {
        if !submitted {
            view.saved.restore(&self.images());
            self.invalidate_layers();
        }
    }

    fn record_frame(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        camera: &Camera,
        quality: &Quality,
        (width, height): (u32, u32),
    ) -> Result<(), GpuError> {
        if width == 0 || height == 0 || width > self.width || height > self.height {
            return Err(GpuError::Limit(format!(
                "a view of {width}×{height} pixels does not fit this renderer's {}×{}",
                self.width, self.height
            )));
        }
        let plan = self.plan(ctx, camera, quality, width, height)?;
        let draws = Self::draws(&self.regions, &plan.pushes);
        let area = vk::Extent2D { width, height };
        let d = &ctx.device;
        let uniform_barrier = |src: (vk::PipelineStageFlags2, vk::AccessFlags2), dst: (_, _)| {
            let b = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(src.0)
                .src_access_mask(src.1)
                .dst_stage_mask(dst.0)
                .dst_access_mask(dst.1)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .buffer(self.uniforms.raw)
                .size(vk::WHOLE_SIZE)];
            unsafe { d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().buffer_memory_barriers(&b)) };
        };
        let read = (vk::PipelineStageFlags2::FRAGMENT_SHADER, vk::AccessFlags2::UNIFORM_READ);
        let write = (vk::PipelineStageFlags2::ALL_TRANSFER, vk::AccessFlags2::TRANSFER_WRITE);
        // The previous frame's raycast read these uniforms.
        uniform_barrier(read, write);
        unsafe { d.cmd_update_buffer(cmd, self.uniforms.raw, 0, plan.uniforms.as_bytes()) };
        uniform_barrier(write, read);
        let ortho = plan.variant.ortho;
        self.prepass.record(ctx, cmd, &PrepassIo { draws: &draws, orthographic: ortho, layers: &self.layers, area });
        let inputs = self.raycast_inputs();
        let io = RaycastIo {
            inputs: &inputs,
            pieces: &plan.pieces,
            output: &self.output,
            stencil: self.stencil.as_ref(),
            area,
        };
        self.raycast.record(ctx, cmd, &io);
        Ok(())
    }

    /// Routing on (the default), an edited frame's raycast draws each pixel
    /// with the variant that covers only what is open there; off, the full
    /// variant draws every pixel: the image routing must leave unchanged,
    /// and the cost it saves.
    pub fn set_routing(&mut self, on: bool) {
        self.routing = on;
    }

    /// Forgets what the selections' layers hold, so that the next frame
    /// draws them wherever it reads them: for a display whose recorded
    /// frame (`record_view`) may not have run.
    pub fn invalidate_layers(&mut self) {
        for f in self.regions.iter_mut().filter_map(|r| r.footprint.as_mut()) {
            f.invalidate();
        }
    }

    /// The raycast's RGBA32F output image (premultiplied, row 0 at the top).
    pub fn output(&self) -> &Image {
        &self.output
    }

    /// Builds the pipelines a frame needs and computes its uniforms and
    /// pre-pass push constants for a `width`×`height` view.
    fn plan(
        &mut self,
        ctx: &Context,
        camera: &Camera,
        quality: &Quality,
        width: u32,
        height: u32,
    ) -> Result<FramePlan, GpuError> {
        let pushes = self.plan_prepass(
            ctx,
            camera,
            matches!(camera.projection, Projection::Orthographic { .. }),
            width,
            height,
        )?;
        let last = self.regions.len() - 1;
        let params: Vec<RegionParams> = self
            .regions
            .iter()
            .enumerate()
            .map(|(i, r)| RegionParams {
                dataset: r.desc.dataset,
                tf: &r.desc.tf,
                shading: if i == last { quality.shading } else { r.desc.shading },
                lens: r.desc.lens.as_ref(),
                planes: r.planes,
                selection: match (&r.deformed, r.kept_shared) {
                    (None, _) => 0,
                    (Some(_), false) => 1,
                    (Some(_), true) => 2,
                },
                rect: pushes[i].redraw.as_ref().map_or([0; 4], |d| {
                    let e = d.edited;
                    [e.x0 as i32, e.y0 as i32, e.x1 as i32, e.y1 as i32]
                }),
            })
            .collect();
        let dparams: Vec<DatasetParams> =
            self.datasets.iter().map(|(v, t)| DatasetParams { volume: v, map: t.map }).collect();
        let variant = variant(camera, quality, &params, self.datasets.len(), self.method.mode());
        let uniforms = frame_uniforms(&dparams, &params, camera, quality, width, height);
        drop(params);
        let pieces = self.raycast_pieces(variant, &pushes, width, height);
        for &(v, _) in &pieces {
            self.raycast.prepare(ctx, v)?;
        }
        Ok(FramePlan { variant, pieces, uniforms, pushes })
    }

    /// The raycast's draws. Where no selection's edited rectangle reaches,
    /// no selection is open; inside the bounds of those rectangles a first
    /// draw marks the pixels where one is. The full variant draws the
    /// marked pixels, a variant that skips the selections (they come
    /// first) all others, so a selection costs only the pixels it covers.
    /// The baselines draw in one piece.
    fn raycast_pieces(
        &self,
        full: Variant,
        plans: &[RegionDraw],
        width: u32,
        height: u32,
    ) -> Vec<(Variant, vk::Rect2D)> {
        let whole = Rect::full(width, height);
        let leading = self.regions.iter().take_while(|r| r.deformed.is_some()).count();
        let routed = self.routing && self.stencil.is_some();
        if leading == 0 || leading != self.selection_count() || leading >= self.regions.len() || !routed {
            return vec![(full, vk_rect(whole))];
        }
        let union =
            plans[..leading].iter().filter_map(|p| p.redraw.as_ref()).fold(Rect::EMPTY, |u, d| u.union(&d.edited));
        let outside = Variant { first: leading as u32, ..full };
        let u = union.intersect(&whole);
        if u.is_empty() {
            return vec![(outside, vk_rect(whole))];
        }
        vec![
            (Variant { mode: MARK_MODE, route: Route::Mark, ..full }, vk_rect(u)),
            (Variant { route: Route::Marked, ..full }, vk_rect(u)),
            (Variant { route: Route::Unmarked, ..outside }, vk_rect(whole)),
        ]
    }

    /// Builds the pre-pass pipelines the regions need and plans each
    /// region's draw: its push constants and winding, and for a selection
    /// what of its layer to draw again (its footprint takes the plan as
    /// done: the caller records the draws).
    fn plan_prepass(
        &mut self,
        ctx: &Context,
        camera: &Camera,
        ortho: bool,
        width: u32,
        height: u32,
    ) -> Result<Vec<RegionDraw>, GpuError> {
        let far = self.far_distance(camera);
        let mut plans = Vec::new();
        for r in &mut self.regions {
            let reflected = DMat3::from_mat4(r.desc.mesh_to_patient).determinant() < 0.0;
            for role in if r.deformed.is_some() { 1..3 } else { 0..1 } {
                self.prepass.prepare(ctx, ortho, reflected, role)?;
            }
            let push = prepass_push(r.desc.mesh_to_patient, camera, width, height, far);
            let view = View { clip: push.index_to_clip, width, height };
            let redraw = r.footprint.as_mut().map(|f| f.plan(&r.desc.mesh, view, !r.kept_shared));
            plans.push(RegionDraw { push, reflected, redraw });
        }
        Ok(plans)
    }

    /// The pre-pass draws, in region order: one per region; per selection,
    /// none when nothing of its layer changes, else its kept mesh (unless
    /// it is the context's proxy) and its deformed mesh, in part.
    fn draws<'a>(regions: &'a [RegionGpu], plans: &'a [RegionDraw]) -> Vec<PrepassDraw<'a>> {
        let mut draws: Vec<PrepassDraw> = Vec::new();
        for (r, plan) in regions.iter().zip(plans) {
            let draw = |role, vertices, partial| PrepassDraw {
                mesh: &r.buffers,
                push: plan.push,
                reflected: plan.reflected,
                layer_view: r.layer_view,
                role,
                vertices,
                partial,
            };
            match (&r.deformed, &plan.redraw, &r.culled) {
                (Some(b), Some(redraw), Some(culled)) => {
                    if redraw.rect.is_empty() {
                        continue;
                    }
                    let rect = vk_rect(redraw.rect);
                    let part = |indices: &'a [u32], offset| PartialDraw { rect, indices, buffer: culled.raw, offset };
                    if !r.kept_shared {
                        let half = 4 * r.desc.mesh.indices.len() as u64;
                        draws.push(draw(1, None, Some(part(&redraw.kept, half))));
                    }
                    draws.push(draw(2, Some(b.raw), Some(part(&redraw.deformed, 0))));
                }
                _ => draws.push(draw(0, None, None)),
            }
        }
        draws
    }

    /// Only the pre-pass: the interval layers for `camera`, as a frame would
    /// leave them (the depth inside test reads the lens's layer), without
    /// the raycast. Returns its GPU time (ms) where timestamps are supported.
    pub(super) fn prepass_only(&mut self, ctx: &Context, camera: &Camera) -> Result<Option<f64>, GpuError> {
        let drawn = self.prepass_frame(ctx, camera);
        self.or_invalidate(drawn)
    }

    fn prepass_frame(&mut self, ctx: &Context, camera: &Camera) -> Result<Option<f64>, GpuError> {
        let ortho = matches!(camera.projection, Projection::Orthographic { .. });
        let (w, h) = (self.width, self.height);
        let pushes = self.plan_prepass(ctx, camera, ortho, w, h)?;
        let draws = Self::draws(&self.regions, &pushes);
        let area = vk::Extent2D { width: w, height: h };
        let (timestamps, prepass, layers) = (&self.timestamps, &self.prepass, &self.layers);
        ctx.submit_tracked("prepass_only", &[layers], |cmd| {
            timestamps.reset(ctx, cmd);
            timestamps.begin(ctx, cmd, "prepass");
            prepass.record(ctx, cmd, &PrepassIo { draws: &draws, orthographic: ortho, layers, area });
            timestamps.end(ctx, cmd);
        })?;
        Ok(self.timestamps.read(ctx)?.iter().find(|t| t.pass == "prepass").map(|t| t.ms))
    }

    /// The interval layers of the last frame, layer after layer (R nearest
    /// front face, G nearest back face, A farthest; 3e38 / -3e38 where
    /// nothing was drawn), for tests and diagnostics.
    pub fn read_intervals(&self, ctx: &Context) -> Result<Vec<[f32; 4]>, GpuError> {
        let (w, h) = (self.width, self.height);
        let n = self.layers.desc.layers;
        let buf = Buffer::new(
            ctx,
            "raycast.layers.readback",
            w as u64 * h as u64 * 16 * n as u64,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let layers = &self.layers;
        let result = ctx.submit_tracked("read_intervals", &[layers], |cmd| record_copy_to_host(ctx, cmd, layers, &buf));
        let pixels = result.and_then(|_| {
            buf.mapped().map(decode_rgba32f).ok_or_else(|| GpuError::Unsupported("readback is not mapped".into()))
        });
        buf.destroy(ctx);
        pixels
    }

    /// Roofline renderers: renders the sample-count variant with this camera
    /// and quality, and makes the roofline take as many samples per pixel
    /// from then on. Returns the samples per frame.
    pub fn fit_roofline(&mut self, ctx: &Context, camera: &Camera, quality: &Quality) -> Result<u64, GpuError> {
        if self.method != Method::Roofline {
            return Err(GpuError::Limit("fit_roofline needs a renderer built with Method::Roofline".into()));
        }
        self.method = Method::SampleCount;
        let frame = self.render(ctx, camera, quality);
        self.method = Method::Roofline;
        let counts: Vec<u32> = frame?.pixels.iter().map(|p| p[0] as u32).collect();
        let bytes: Vec<u8> =
            roofline_budget(&counts).iter().flat_map(|v| v.iter().flat_map(|c| c.to_le_bytes())).collect();
        self.planes.write(0, &bytes)?;
        Ok(counts.iter().map(|&c| c as u64).sum())
    }

    /// Farthest distance the pre-pass must keep (orthographic depth range).
    fn far_distance(&self, camera: &Camera) -> f64 {
        let mut far: f64 = 1.0;
        for (v, _) in &self.datasets {
            far = far.max(far_distance(v, camera));
        }
        for r in &self.regions {
            for c in r.corners {
                far = far.max((r.desc.mesh_to_patient.transform_point3(c) - camera.eye).length());
            }
        }
        far * 1.01 + 1.0
    }

    pub fn destroy(self, ctx: &Context) {
        unsafe {
            let _ = ctx.device.device_wait_idle();
        }
        self.prepass.destroy(ctx);
        self.raycast.destroy(ctx);
        if let Some(b) = self.brush {
            b.destroy(ctx);
        }
        self.timestamps.destroy(ctx);
        for (_, t) in self.datasets {
            t.image.destroy(ctx);
        }
        for r in self.regions {
            unsafe { ctx.device.destroy_image_view(r.layer_view, None) };
            r.buffers.destroy(ctx);
            if let Some(b) = r.deformed {
                b.destroy(ctx);
            }
            if let Some(b) = r.culled {
                b.destroy(ctx);
            }
        }
        self.placeholder.destroy(ctx);
        self.luts.destroy(ctx);
        self.layers.destroy(ctx);
        self.output.destroy(ctx);
        if let Some(s) = self.stencil {
            s.destroy(ctx);
        }
        self.mask.destroy(ctx);
        self.readback.destroy(ctx);
        self.uniforms.destroy(ctx);
        self.planes.destroy(ctx);
    }
}
