//! The one model of a volume: voxel grid, voxel type, spacing, and the
//! index-to-patient affine, in millimetres.

use glam::{DMat3, DMat4, DVec3, DVec4};

/// Voxel storage at the file's native type.
#[derive(Clone, Debug, PartialEq)]
pub enum Voxels {
    U8(Vec<u8>),
    I16(Vec<i16>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

impl Voxels {
    pub fn len(&self) -> usize {
        match self {
            Voxels::U8(v) => v.len(),
            Voxels::I16(v) => v.len(),
            Voxels::U16(v) => v.len(),
            Voxels::F32(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The stored value at a linear index, as f64 (before the rescale).
    #[inline]
    pub fn raw(&self, i: usize) -> f64 {
        match self {
            Voxels::U8(v) => v[i] as f64,
            Voxels::I16(v) => v[i] as f64,
            Voxels::U16(v) => v[i] as f64,
            Voxels::F32(v) => v[i] as f64,
        }
    }

    pub fn type_name(&self) -> &'static str {
        match self {
            Voxels::U8(_) => "u8",
            Voxels::I16(_) => "i16",
            Voxels::U16(_) => "u16",
            Voxels::F32(_) => "f32",
        }
    }

    pub fn bytes_per_voxel(&self) -> usize {
        match self {
            Voxels::U8(_) => 1,
            Voxels::I16(_) | Voxels::U16(_) => 2,
            Voxels::F32(_) => 4,
        }
    }
}

/// A scalar volume. Voxel `(i, j, k)` is stored at `i + dims[0] * (j + dims[1] * k)`;
/// its centre in patient space is `index_to_patient * (i, j, k, 1)`.
/// The physical value (e.g. Hounsfield units) is `raw * slope + intercept`.
#[derive(Clone, Debug)]
pub struct Volume {
    pub dims: [u32; 3],
    pub voxels: Voxels,
    /// Index-to-patient affine (mm). Its columns are the spacing-scaled axis
    /// directions and the origin. The axes need not be orthogonal: a DICOM
    /// series with a gantry tilt keeps its slice step as acquired, a shear.
    pub index_to_patient: DMat4,
    pub slope: f64,
    pub intercept: f64,
    /// Where the volume came from, for messages ("phantom", a path).
    pub source: String,
}

impl Volume {
    /// Builds an axis-aligned volume with the given spacing, origin at the
    /// first voxel centre.
    pub fn axis_aligned(dims: [u32; 3], spacing: [f64; 3], origin: [f64; 3], voxels: Voxels) -> Self {
        let m = DMat4::from_cols(
            DVec4::new(spacing[0], 0.0, 0.0, 0.0),
            DVec4::new(0.0, spacing[1], 0.0, 0.0),
            DVec4::new(0.0, 0.0, spacing[2], 0.0),
            DVec4::new(origin[0], origin[1], origin[2], 1.0),
        );
        Volume { dims, voxels, index_to_patient: m, slope: 1.0, intercept: 0.0, source: String::new() }
    }

    /// A copy of everything but the voxels (which are left empty).
    pub fn clone_geometry(&self) -> Volume {
        Volume {
            dims: self.dims,
            voxels: Voxels::U8(Vec::new()),
            index_to_patient: self.index_to_patient,
            slope: self.slope,
            intercept: self.intercept,
            source: self.source.clone(),
        }
    }

    pub fn voxel_count(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }

    /// Spacing (mm) along each index axis: the lengths of the affine's columns.
    pub fn spacing(&self) -> [f64; 3] {
        let m = self.index_to_patient;
        [m.x_axis.truncate().length(), m.y_axis.truncate().length(), m.z_axis.truncate().length()]
    }

    pub fn min_spacing(&self) -> f64 {
        let s = self.spacing();
        s[0].min(s[1]).min(s[2])
    }

    pub fn origin(&self) -> DVec3 {
        self.index_to_patient.w_axis.truncate()
    }

    /// Unit direction cosines of the index axes (columns).
    pub fn directions(&self) -> DMat3 {
        let s = self.spacing();
        let m = DMat3::from_mat4(self.index_to_patient);
        DMat3::from_cols(m.x_axis / s[0], m.y_axis / s[1], m.z_axis / s[2])
    }

    pub fn patient_to_index(&self) -> DMat4 {
        self.index_to_patient.inverse()
    }

    #[inline]
    pub fn linear_index(&self, i: u32, j: u32, k: u32) -> usize {
        i as usize + self.dims[0] as usize * (j as usize + self.dims[1] as usize * k as usize)
    }

    /// Physical value of a voxel.
    #[inline]
    pub fn value(&self, i: u32, j: u32, k: u32) -> f64 {
        self.voxels.raw(self.linear_index(i, j, k)) * self.slope + self.intercept
    }

    /// Minimum and maximum physical value.
    pub fn value_range(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for i in 0..self.voxels.len() {
            let v = self.voxels.raw(i);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        let a = lo * self.slope + self.intercept;
        let b = hi * self.slope + self.intercept;
        if a <= b {
            (a, b)
        } else {
            (b, a)
        }
    }

    /// The eight corners of the volume's domain in patient space: voxel
    /// extents, i.e. index space [-0.5, dims - 0.5].
    pub fn corners(&self) -> [DVec3; 8] {
        let mut out = [DVec3::ZERO; 8];
        for (c, o) in out.iter_mut().enumerate() {
            let p = DVec3::new(
                if c & 1 == 0 { -0.5 } else { self.dims[0] as f64 - 0.5 },
                if c & 2 == 0 { -0.5 } else { self.dims[1] as f64 - 0.5 },
                if c & 4 == 0 { -0.5 } else { self.dims[2] as f64 - 0.5 },
            );
            *o = self.index_to_patient.transform_point3(p);
        }
        out
    }

    /// Centre of the domain in patient space.
    pub fn center(&self) -> DVec3 {
        let c = DVec3::new(
            (self.dims[0] as f64 - 1.0) * 0.5,
            (self.dims[1] as f64 - 1.0) * 0.5,
            (self.dims[2] as f64 - 1.0) * 0.5,
        );
        self.index_to_patient.transform_point3(c)
    }

    /// Diagonal length of the domain (mm).
    pub fn diagonal(&self) -> f64 {
        let c = self.corners();
        (c[7] - c[0]).length()
    }
}
