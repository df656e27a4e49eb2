//! The surfaces the person is looked for among: each component's area,
//! depth and position sums and box, the depths at which a surface is
//! searched for a torso, and where a cut surface was cut.

use glam::DVec3;

use super::{Tracker, MEMORY_FRAMES};
use crate::kinect::frame::Intrinsics;
use crate::kinect::grid::{self, continuous, Grid};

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
    /// Cuts where they are thin the surfaces (labels in `labels`) too large
    /// for a person, and those `tried` as one and refused that are larger
    /// than a person alone. Of each surface after the cut: whether it is a
    /// piece of one cut, and then whether that one was of a person's size.
    pub(super) fn cut_thin(
        &mut self,
        k: &Intrinsics,
        blobs: &[Blob],
        tried: &[bool],
        sizes: &mut Vec<usize>,
    ) -> Vec<Option<bool>> {
        let c = self.config;
        let g = &self.grid;
        let (w, h, n) = (g.w, g.h, g.w * g.h);
        let mut cut = vec![None; blobs.len()];
        let mut grazing = Vec::new();
        grid::grazing(w, h, &g.z, g.cell_mm(k, 1000.0), c.grazing_ratio, c.continuity_mm, &mut grazing);
        for (l, b) in blobs.iter().enumerate() {
            let refused = tried[l] && b.area > c.max_alone_area_m2;
            if (b.area <= c.max_person_area_m2 && !refused) || b.area > c.max_split_area_m2 {
                continue;
            }
            let z = b.zsum / b.count as f64;
            let cell = g.cell_mm(k, z);
            let r = ((c.split_mm / cell).round() as usize).max(1);
            let min_core = (0.03 / (cell * cell * 1e-6)).ceil() as usize;
            // Limb-sized pieces before it fill it (a hand before a chest).
            let filler: Vec<bool> = (0..n)
                .map(|i| {
                    let ob = blobs.get(self.labels[i] as usize);
                    ob.is_some_and(|ob| ob.area < 0.12 && ob.zsum / (ob.count as f64) < z)
                })
                .collect();
            let (z, labels) = (&g.z, &mut self.labels);
            if grid::split_thin(w, h, z, c.continuity_mm, l as u32, r, min_core, &filler, &grazing, labels, sizes) {
                let alone = b.area <= c.max_person_area_m2;
                cut[l] = Some(alone);
                cut.resize(sizes.len(), Some(alone));
            }
        }
        cut
    }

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

/// Whether any of `cells` borders a cell of another surface, one that
/// `other` accepts, at a depth continuous with its own: where a surface
/// cut where it was thin (a hand resting on a cabinet) was cut, as uncut
/// surfaces never meet so.
pub(super) fn at_cut(
    g: &Grid,
    labels: &[u32],
    base_mm: f64,
    other: impl Fn(usize) -> bool,
    cells: impl Iterator<Item = usize>,
) -> bool {
    let (w, h) = (g.w as isize, g.h as isize);
    cells.into_iter().any(|i| {
        let (x, y) = ((i % g.w) as isize, (i / g.w) as isize);
        (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                let (nx, ny) = (x + dx, y + dy);
                let j = (nx + w * ny) as usize;
                nx >= 0
                    && ny >= 0
                    && nx < w
                    && ny < h
                    && labels[j] != u32::MAX
                    && labels[j] != labels[i]
                    && other(labels[j] as usize)
                    && continuous(g.z[i], g.z[j], base_mm)
            })
        })
    })
}
