//! The mask-volume baseline's label volume, built on the CPU: over the
//! context dataset's box, each label voxel names the region owning its
//! centre (1 + region index; the context owns whatever no region claims).
//! Lenses use their exact inside test; a hull region claims voxels where
//! its dataset reaches the region's visible iso value (nearest voxel).

use glam::DVec3;

use crate::volume::Volume;

use super::regions::RegionDesc;

/// Label volume dimensions (longest side `resolution`) and contents.
pub fn build_mask(datasets: &[&Volume], regions: &[RegionDesc], resolution: u32) -> ([u32; 3], Vec<u8>) {
    let context = regions.last().map(|r| r.dataset).unwrap_or(0);
    let ctx_vol = datasets[context];
    let longest = ctx_vol.dims.iter().copied().max().unwrap_or(1).max(1) as f64;
    let scale = resolution.max(1) as f64 / longest;
    let dims = ctx_vol.dims.map(|d| ((d as f64 * scale).round() as u32).max(1));
    let isos: Vec<Option<f64>> = regions.iter().map(|r| r.tf.transparent_below()).collect();
    let inv: Vec<_> = datasets.iter().map(|v| v.patient_to_index()).collect();
    let mut labels = vec![0u8; dims.iter().map(|&d| d as usize).product()];
    let last = regions.len().saturating_sub(1);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                // Label voxel centre in the context's index space.
                let q = DVec3::new(
                    (i as f64 + 0.5) / dims[0] as f64 * ctx_vol.dims[0] as f64 - 0.5,
                    (j as f64 + 0.5) / dims[1] as f64 * ctx_vol.dims[1] as f64 - 0.5,
                    (k as f64 + 0.5) / dims[2] as f64 * ctx_vol.dims[2] as f64 - 0.5,
                );
                let p = ctx_vol.index_to_patient.transform_point3(q);
                let mut owner = last;
                for (r, reg) in regions.iter().enumerate().take(last) {
                    let inside = match &reg.lens {
                        Some(lens) => lens.contains(p),
                        None => {
                            let v = datasets[reg.dataset];
                            let qi = inv[reg.dataset].transform_point3(p).round();
                            let inb = (0..3).all(|a| qi[a] >= 0.0 && qi[a] <= v.dims[a] as f64 - 1.0);
                            inb && match isos[r] {
                                Some(iso) => v.value(qi.x as u32, qi.y as u32, qi.z as u32) >= iso,
                                None => false,
                            }
                        }
                    };
                    if inside {
                        owner = r;
                        break;
                    }
                }
                labels[(i + dims[0] * (j + dims[1] * k)) as usize] = owner as u8 + 1;
            }
        }
    }
    (dims, labels)
}
