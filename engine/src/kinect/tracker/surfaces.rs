//! The surfaces the person is looked for among: each component's area,
//! depth and position sums and box, and the depths at which a surface is
//! searched for a torso.

use glam::DVec3;

use super::{Tracker, MEMORY_FRAMES};
use crate::kinect::frame::Intrinsics;
use crate::kinect::grid::Grid;

/// Area (m²), depth and position sums, and the box, of each of `count` components.
pub(super) fn blob_sums(g: &Grid, k: &Intrinsics, labels: &[u32], count: usize) -> Vec<Blob> {
    let mut blobs =
        vec![Blob { lo: DVec3::splat(f64::INFINITY), hi: DVec3::splat(f64::NEG_INFINITY), ..Blob::default() }; count];
    for (i, &l) in labels.iter().enumerate() {
        if l != u32::MAX {
            let s = g.cell_mm(k, g.z[i]);
            let b = &mut blobs[l as usize];
            b.area += s * s * 1e-6;
            b.zsum += g.z[i];
            b.sum += g.p[i];
            b.count += 1;
            b.lo = b.lo.min(g.p[i]);
            b.hi = b.hi.max(g.p[i]);
        }
    }
    blobs
}

/// Per-component sums for choosing the person.
#[derive(Clone, Copy, Default)]
pub(super) struct Blob {
    pub area: f64,
    pub zsum: f64,
    pub sum: DVec3,
    pub count: usize,
    /// The corners of its camera-space box.
    pub lo: DVec3,
    pub hi: DVec3,
}

impl Tracker {
    /// The depth at which to look for the person on surface `person`
    /// (labels in `person_labels`): its middle depth, unless the person seen
    /// lately stands elsewhere on it (a cabinet they touch would set it);
    /// and, when the middle depth was taken, the middle depth of what lies
    /// outside the torso band about it, on whichever side holds more of the
    /// surface, if that is a person's worth.
    pub(super) fn depths_of(&self, k: &Intrinsics, person: usize) -> (f64, Option<f64>) {
        let c = self.config;
        let g = &self.grid;
        let labels = &self.person_labels;
        let mut depths: Vec<f64> = (0..g.w * g.h).filter(|&i| labels[i] == person as u32).map(|i| g.z[i]).collect();
        depths.sort_unstable_by(f64::total_cmp);
        let middle = depths[depths.len() / 2];
        if let Some((t, age)) = self.last_torso {
            if age <= MEMORY_FRAMES && (t.z - middle).abs() > c.torso_band_mm {
                return (t.z, None);
            }
        }
        let nearer = depths.partition_point(|&z| z < middle - c.torso_band_mm);
        let further = depths.partition_point(|&z| z <= middle + c.torso_band_mm);
        let rest = if nearer > depths.len() - further { &depths[..nearer] } else { &depths[further..] };
        let cell = g.cell_mm(k, rest.get(rest.len() / 2).copied().unwrap_or(middle));
        let enough = rest.len() as f64 * cell * cell * 1e-6 >= c.min_person_area_m2;
        (middle, enough.then(|| rest[rest.len() / 2]))
    }
}
