//! One dataset's value field as the image model reads it: physical values
//! (`raw · slope + intercept`) at the voxels' native type, trilinear between
//! voxel centres with the index clamped as the GPU's `CLAMP_TO_EDGE` does,
//! and its gradient in patient space (on the fly, or from the gradient
//! volume's model, `gradient_volume`).
//! Plain f64 maths on the volume types; no GPU code.

use glam::{DMat3, DMat4, DVec3};

use super::gradient_volume::{CentralDifferences, GRADIENT_BITS};
use crate::scene::Gradient;
use crate::volume::{Volume, Voxels};

/// One dataset, ready to sample.
pub(super) struct Sampler<'a> {
    pub(super) grid: AnyGrid<'a>,
    pub(super) patient_to_index: DMat4,
    /// D^{-T}: turns an index-space gradient into a patient-space one.
    gradient_to_patient: DMat3,
    pub(super) box_hi: DVec3,
    /// The gradient volume's scale (largest |central difference|), once
    /// [`Sampler::build_gradient_volume`] ran; `None` before.
    gradient_scale: Option<f64>,
}

impl<'a> Sampler<'a> {
    /// `None` for a volume the model renders as background.
    pub(super) fn new(volume: &'a Volume) -> Option<Self> {
        let dims = volume.dims;
        let count = dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d as usize))?;
        if dims.contains(&0) || volume.voxels.len() != count {
            return None;
        }
        let linear = DMat3::from_mat4(volume.index_to_patient);
        let det = linear.determinant();
        let patient_to_index = volume.index_to_patient.inverse();
        if !det.is_finite() || det == 0.0 || !patient_to_index.is_finite() {
            return None;
        }
        let grid = match &volume.voxels {
            Voxels::U8(v) => AnyGrid::U8(Grid::new(volume, v)),
            Voxels::I16(v) => AnyGrid::I16(Grid::new(volume, v)),
            Voxels::U16(v) => AnyGrid::U16(Grid::new(volume, v)),
            Voxels::F32(v) => AnyGrid::F32(Grid::new(volume, v)),
        };
        Some(Sampler {
            grid,
            patient_to_index,
            gradient_to_patient: linear.inverse().transpose(),
            box_hi: DVec3::new(dims[0] as f64 - 0.5, dims[1] as f64 - 0.5, dims[2] as f64 - 0.5),
            gradient_scale: None,
        })
    }

    /// A placeholder for a dataset no layer reads: one voxel, never sampled.
    pub(super) fn unused() -> Self {
        const ZERO: [u8; 1] = [0];
        Sampler {
            grid: AnyGrid::U8(Grid { data: &ZERO, n: [1, 1, 1], slope: 1.0, intercept: 0.0 }),
            patient_to_index: DMat4::IDENTITY,
            gradient_to_patient: DMat3::IDENTITY,
            box_hi: DVec3::splat(-1.0),
            gradient_scale: None,
        }
    }

    /// What the GPU computes at upload for `Gradient::Volume`: the scale
    /// of the stored central differences (a scan of the whole grid).
    pub(super) fn build_gradient_volume(&mut self) {
        if self.gradient_scale.is_none() {
            self.gradient_scale = Some(self.grid.central_scale());
        }
    }

    /// Central differences at ±1 voxel along each index axis (value per
    /// voxel), forward ones from `q` (whose value is `v`), or the gradient
    /// volume's stored central differences (zero before
    /// [`Sampler::build_gradient_volume`]), then D^{-T} to value per mm in
    /// patient space.
    pub(super) fn gradient(&self, q: DVec3, v: f64, kind: Gradient) -> DVec3 {
        let diff = |e: DVec3| match kind {
            Gradient::Central | Gradient::Volume => (self.grid.value(q + e) - self.grid.value(q - e)) * 0.5,
            Gradient::Forward => self.grid.value(q + e) - v,
        };
        let g = match (kind, self.gradient_scale) {
            (Gradient::Volume, Some(scale)) => self.grid.stored_central(q, scale, GRADIENT_BITS) * 0.5,
            (Gradient::Volume, None) => DVec3::ZERO,
            _ => DVec3::new(diff(DVec3::X), diff(DVec3::Y), diff(DVec3::Z)),
        };
        self.gradient_to_patient * g
    }

    /// The gradient volume's stored central differences at `q` with `bits`
    /// per component (index space, value per 2 voxels), and the exact ones:
    /// for measuring what a storage format costs.
    #[cfg(test)]
    pub(super) fn stored_and_exact(&self, q: DVec3, scale: f64, bits: u32) -> (DVec3, DVec3) {
        let exact = |e: DVec3| self.grid.value(q + e) - self.grid.value(q - e);
        (self.grid.stored_central(q, scale, bits), DVec3::new(exact(DVec3::X), exact(DVec3::Y), exact(DVec3::Z)))
    }

    #[cfg(test)]
    pub(super) fn scale(&self) -> f64 {
        self.grid.central_scale()
    }
}

/// The voxel grid at its native type, read as physical values.
pub(super) struct Grid<'a, T> {
    data: &'a [T],
    n: [usize; 3],
    slope: f64,
    intercept: f64,
}

impl<'a, T: Copy + Into<f64>> Grid<'a, T> {
    fn new(volume: &Volume, data: &'a [T]) -> Self {
        let d = volume.dims;
        Grid {
            data,
            n: [d[0] as usize, d[1] as usize, d[2] as usize],
            slope: volume.slope,
            intercept: volume.intercept,
        }
    }

    #[inline]
    fn at(&self, i: usize, j: usize, k: usize) -> f64 {
        self.data[i + self.n[0] * (j + self.n[1] * k)].into() * self.slope + self.intercept
    }

    /// Trilinear value at index-space `q`, clamped to the voxel centres
    /// [0, dims - 1] first (GPU CLAMP_TO_EDGE with texel centres).
    fn value(&self, q: DVec3) -> f64 {
        let (x0, x1, fx) = axis(q.x, self.n[0]);
        let (y0, y1, fy) = axis(q.y, self.n[1]);
        let (z0, z1, fz) = axis(q.z, self.n[2]);
        let lerp = |a: f64, b: f64, f: f64| a + (b - a) * f;
        let c00 = lerp(self.at(x0, y0, z0), self.at(x1, y0, z0), fx);
        let c10 = lerp(self.at(x0, y1, z0), self.at(x1, y1, z0), fx);
        let c01 = lerp(self.at(x0, y0, z1), self.at(x1, y0, z1), fx);
        let c11 = lerp(self.at(x0, y1, z1), self.at(x1, y1, z1), fx);
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }
}

/// A grid of any voxel type: one match per sample keeps the trilinear
/// fetch monomorphic while datasets of different types share a ray.
pub(super) enum AnyGrid<'a> {
    U8(Grid<'a, u8>),
    I16(Grid<'a, i16>),
    U16(Grid<'a, u16>),
    F32(Grid<'a, f32>),
}

impl<T: Copy + Into<f64>> CentralDifferences for Grid<'_, T> {
    fn dims(&self) -> [usize; 3] {
        self.n
    }

    fn voxel(&self, i: usize, j: usize, k: usize) -> f64 {
        self.at(i, j, k)
    }
}

impl AnyGrid<'_> {
    #[inline]
    pub(super) fn value(&self, q: DVec3) -> f64 {
        match self {
            AnyGrid::U8(g) => g.value(q),
            AnyGrid::I16(g) => g.value(q),
            AnyGrid::U16(g) => g.value(q),
            AnyGrid::F32(g) => g.value(q),
        }
    }

    fn central_scale(&self) -> f64 {
        match self {
            AnyGrid::U8(g) => g.central_scale(),
            AnyGrid::I16(g) => g.central_scale(),
            AnyGrid::U16(g) => g.central_scale(),
            AnyGrid::F32(g) => g.central_scale(),
        }
    }

    fn stored_central(&self, q: DVec3, scale: f64, bits: u32) -> DVec3 {
        match self {
            AnyGrid::U8(g) => g.stored_central(q, scale, bits),
            AnyGrid::I16(g) => g.stored_central(q, scale, bits),
            AnyGrid::U16(g) => g.stored_central(q, scale, bits),
            AnyGrid::F32(g) => g.stored_central(q, scale, bits),
        }
    }
}

/// The two neighbouring voxel indices along one axis and the weight of the
/// upper one, after clamping `q` to [0, n - 1].
#[inline]
pub(super) fn axis(q: f64, n: usize) -> (usize, usize, f64) {
    let top = (n - 1) as f64;
    // `q` is finite here (rays with non-finite origins are dropped).
    let c = q.clamp(0.0, top);
    let i0 = (c.floor() as usize).min(n.saturating_sub(2));
    let i1 = (i0 + 1).min(n - 1);
    (i0, i1, c - i0 as f64)
}
