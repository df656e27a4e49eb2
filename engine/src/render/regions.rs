//! The regions a renderer draws, in priority order (the context last):
//! what a caller describes ([`RegionDesc`]) and what the renderer holds for
//! each on the GPU ([`RegionGpu`]: the mesh, the context's coarse proxy, a
//! selection's deformable positions and culled index lists, and its screen
//! bookkeeping), built and freed region by region.

use ash::vk;
use glam::{DMat4, DVec3};
use gpu_allocator::MemoryLocation;

use crate::edit::{EditMode, Footprint};
use crate::gpu::{Buffer, Context, Destroy, GpuError, Guard};
use crate::mesh::Mesh;
use crate::scene::{Lens, Shading, TransferFunction};

use super::prepass::MeshBuffers;

/// One region to render, in priority order (the context last).
#[derive(Clone, Debug)]
pub struct RegionDesc {
    pub name: String,
    /// The interval source's mesh, in its own space.
    pub mesh: Mesh,
    /// A mesh of far fewer vertices enclosing every voxel `mesh` encloses
    /// (`mesh::enclosing_hull`), which the pre-pass draws instead for the
    /// kiosk's lower-resolution frames, where `mesh`'s vertices cost more
    /// than its pixels. Only the context has one, where its proxy is a
    /// large hull; ignored for a selection.
    pub coarse: Option<Mesh>,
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

/// GPU memory a renderer holds for its regions, for the benchmark.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RegionMemory {
    pub mesh_bytes: u64,
    pub layer_bytes: u64,
    pub mask_bytes: u64,
}

pub(super) struct RegionGpu {
    pub(super) desc: RegionDesc,
    pub(super) buffers: MeshBuffers,
    /// The coarse proxy's buffers (`RegionDesc::coarse`).
    pub(super) coarse: Option<MeshBuffers>,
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
    pub(super) culled: Option<Buffer>,
    /// Its convex lens's planes in the planes buffer: first, count.
    pub(super) planes: (i32, i32),
    /// Corners of the mesh's bounding box in mesh space.
    pub(super) corners: [DVec3; 8],
}

impl RegionGpu {
    /// The regions of `descs` on the GPU, each with its range of lens planes.
    pub(super) fn build_all(
        ctx: &Context,
        descs: Vec<RegionDesc>,
        planes: &[(i32, i32)],
    ) -> Result<Vec<RegionGpu>, GpuError> {
        let shared = kept_shared(&descs);
        let mut regions = Guard::new(ctx, Vec::new());
        for (i, desc) in descs.into_iter().enumerate() {
            let region = RegionGpu::new(ctx, i, desc, shared[i], planes[i])?;
            regions.push(region);
        }
        Ok(regions.done())
    }

    fn new(
        ctx: &Context,
        index: usize,
        desc: RegionDesc,
        kept_shared: bool,
        planes: (i32, i32),
    ) -> Result<RegionGpu, GpuError> {
        let name = format!("region.{index}.{}", desc.name);
        let buffers = Guard::new(ctx, MeshBuffers::new(ctx, &name, &desc.mesh.positions, &desc.mesh.indices)?);
        let coarse = match (&desc.coarse, &desc.deformed) {
            (Some(m), None) => Some(MeshBuffers::new(ctx, &format!("{name}.coarse"), &m.positions, &m.indices)?),
            _ => None,
        };
        let coarse = Guard::new(ctx, coarse);
        let (deformed, culled) = match &desc.deformed {
            Some(d) if d.positions.len() == desc.mesh.positions.len() => {
                let bytes: Vec<u8> = d.positions.iter().flat_map(|v| v.iter().flat_map(|c| c.to_le_bytes())).collect();
                let usage = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
                let deformed = Guard::new(ctx, Buffer::with_data(ctx, &format!("{name}.deformed"), &bytes, usage)?);
                let usage = vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
                let size = 8 * desc.mesh.indices.len() as u64;
                let culled = Buffer::new(ctx, &format!("{name}.culled"), size, usage, MemoryLocation::GpuOnly)?;
                (Some(deformed.done()), Some(culled))
            }
            Some(d) => {
                return Err(GpuError::Limit(format!(
                    "selection {}: {} deformable positions for a {}-vertex mesh",
                    desc.name,
                    d.positions.len(),
                    desc.mesh.positions.len()
                )))
            }
            None => (None, None),
        };
        let kept_hash =
            if deformed.is_some() { crate::edit::mesh_hash(&desc.mesh.positions, &desc.mesh.indices) } else { 0 };
        let footprint = desc.deformed.as_ref().map(|d| {
            let mut f = Footprint::new(&desc.mesh);
            f.set_positions(&desc.mesh, &d.positions);
            f
        });
        Ok(RegionGpu {
            corners: mesh_corners(&desc.mesh, desc.coarse.as_ref().filter(|_| coarse.is_some())),
            desc,
            buffers: buffers.done(),
            coarse: coarse.done(),
            deformed,
            kept_shared,
            kept_hash,
            footprint,
            culled,
            planes,
        })
    }
}

impl Destroy for RegionGpu {
    fn destroy(self, ctx: &Context) {
        self.buffers.destroy(ctx);
        self.coarse.destroy(ctx);
        self.deformed.destroy(ctx);
        self.culled.destroy(ctx);
    }
}

/// Per region: a selection built on the context's own proxy hull (the same
/// mesh), which need not draw its kept copy, since the context's layer has
/// its surface.
fn kept_shared(regions: &[RegionDesc]) -> Vec<bool> {
    let context = regions.last().expect("at least the context");
    regions
        .iter()
        .map(|r| {
            r.deformed.is_some()
                && context.deformed.is_none()
                && r.mesh_to_patient == context.mesh_to_patient
                && r.mesh.indices == context.mesh.indices
                && r.mesh.positions == context.mesh.positions
        })
        .collect()
}

/// The corners of the bounds of `mesh` and of its coarse proxy, if drawn.
fn mesh_corners(mesh: &Mesh, coarse: Option<&Mesh>) -> [DVec3; 8] {
    let (mut lo, mut hi) = mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO));
    if let Some((l, h)) = coarse.and_then(|c| c.bounds()) {
        (lo, hi) = (lo.min(l), hi.max(h));
    }
    std::array::from_fn(|c| {
        DVec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        )
    })
}
