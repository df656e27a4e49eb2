//! The slice images: the four-quadrant layout's axial, coronal and sagittal
//! slices through the lens centre (the volume's centre without a lens),
//! and the slice layout's axial slice at the height the right hand sets
//! ([`axial_point`]), drawn on the CPU from the scene's voxels in
//! radiological orientation, greyscale over a window, with the lens's
//! outline where it cuts the plane and a cross at its centre.

use glam::DVec3;

use super::hud::{draw_text, PixelOrder};
use super::layout::WindowRect;
use crate::scene::Lens;
use crate::volume::Volume;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plane {
    Axial,
    Coronal,
    Sagittal,
}

impl Plane {
    pub const ALL: [Plane; 3] = [Plane::Axial, Plane::Coronal, Plane::Sagittal];

    pub fn name(self) -> &'static str {
        match self {
            Plane::Axial => "AXIAL",
            Plane::Coronal => "CORONAL",
            Plane::Sagittal => "SAGITTAL",
        }
    }

    /// Image right and image down in patient LPS: patient's right on the
    /// viewer's left, anterior up in the axial, superior up otherwise.
    pub fn axes(self) -> (DVec3, DVec3) {
        match self {
            Plane::Axial => (DVec3::X, DVec3::Y),
            Plane::Coronal => (DVec3::X, DVec3::NEG_Z),
            Plane::Sagittal => (DVec3::Y, DVec3::NEG_Z),
        }
    }
}

/// A slice image: where its pixels are in patient space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SliceFrame {
    /// Patient position of the rectangle's top-left pixel centre.
    pub origin: DVec3,
    pub right: DVec3,
    pub down: DVec3,
    pub mm_per_px: f64,
}

/// Fits the volume's extent along the plane's axes into a `w`×`h` pixel
/// rectangle (same scale on both axes), through `through`.
pub fn slice_frame(volume: &Volume, plane: Plane, through: DVec3, w: u32, h: u32) -> SliceFrame {
    let (right, down) = plane.axes();
    let corners = volume.corners();
    let span = |a: DVec3| {
        let d: Vec<f64> = corners.iter().map(|c| c.dot(a)).collect();
        (d.iter().copied().fold(f64::INFINITY, f64::min), d.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    };
    let (u0, u1) = span(right);
    let (v0, v1) = span(down);
    let mm = ((u1 - u0) / w.max(1) as f64).max((v1 - v0) / h.max(1) as f64).max(1e-9);
    let normal = right.cross(down);
    // The plane through `through`, centred on the volume's extent.
    let centre_uv = right * (u0 + u1) * 0.5 + down * (v0 + v1) * 0.5;
    let centre = centre_uv + normal * through.dot(normal);
    let origin = centre - right * (w as f64 * 0.5 - 0.5) * mm - down * (h as f64 * 0.5 - 0.5) * mm;
    SliceFrame { origin, right, down, mm_per_px: mm }
}

/// The patient point at height `slice` (0: the volume's lowest corner, 1:
/// its highest) on the volume's centre line: where the slice layout's
/// axial plane passes.
pub fn axial_point(volume: &Volume, slice: f64) -> DVec3 {
    let z = volume.corners().map(|c| c.z);
    let (lo, hi) =
        (z.iter().copied().fold(f64::INFINITY, f64::min), z.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    let c = volume.center();
    DVec3::new(c.x, c.y, lo + (hi - lo) * slice.clamp(0.0, 1.0))
}

fn sample(volume: &Volume, to_index: &glam::DMat4, p: DVec3) -> Option<f64> {
    let i = to_index.transform_point3(p).round();
    let inside = (0..3).all(|a| i[a] >= 0.0 && i[a] < volume.dims[a] as f64);
    inside.then(|| volume.value(i.x as u32, i.y as u32, i.z as u32))
}

/// Draws one slice into `rect` of a `stride`-pixel-wide image of 4-byte pixels.
#[allow(clippy::too_many_arguments)]
pub fn draw_slice(
    volume: &Volume,
    plane: Plane,
    through: DVec3,
    window: (f64, f64),
    lens: Option<&Lens>,
    pixels: &mut [u8],
    stride: u32,
    rect: WindowRect,
    order: PixelOrder,
) {
    let f = slice_frame(volume, plane, through, rect.width, rect.height);
    let to_index = volume.patient_to_index();
    let (lo, hi) = window;
    let scale = 255.0 / (hi - lo).max(1e-12);
    let at = |x: u32, y: u32| f.origin + f.right * (x as f64 * f.mm_per_px) + f.down * (y as f64 * f.mm_per_px);
    let inside = |x: u32, y: u32| lens.is_some_and(|l| l.contains(at(x, y)));
    let rows = pixels.len() / (stride as usize * 4).max(1);
    for y in 0..rect.height {
        let py = rect.y + y;
        if py as usize >= rows {
            break;
        }
        let mut left_in = inside(0, y);
        for x in 0..rect.width {
            let px = rect.x + x;
            if px >= stride {
                break;
            }
            let here = left_in;
            let right_in = if x + 1 < rect.width { inside(x + 1, y) } else { here };
            let below_in = y + 1 < rect.height && inside(x, y + 1);
            let edge = lens.is_some() && (here != right_in || (y + 1 < rect.height && here != below_in));
            let rgb = if edge {
                [255, 210, 0]
            } else {
                match sample(volume, &to_index, at(x, y)) {
                    Some(v) => {
                        let g = ((v - lo) * scale).clamp(0.0, 255.0) as u8;
                        [g, g, g]
                    }
                    None => [0, 0, 0],
                }
            };
            left_in = right_in;
            let o = (py as usize * stride as usize + px as usize) * 4;
            let [r, g, b] = rgb;
            pixels[o..o + 4].copy_from_slice(&match order {
                PixelOrder::Bgra => [b, g, r, 255],
                PixelOrder::Rgba => [r, g, b, 255],
            });
        }
    }
    // A cross at the lens centre, and the plane's name.
    if let Some(l) = lens {
        let d = l.center - f.origin;
        let (cx, cy) = (d.dot(f.right) / f.mm_per_px, d.dot(f.down) / f.mm_per_px);
        for k in -4i64..=4 {
            for (x, y) in [(cx as i64 + k, cy as i64), (cx as i64, cy as i64 + k)] {
                if x >= 0 && y >= 0 && (x as u32) < rect.width && (y as u32) < rect.height {
                    let o = ((rect.y + y as u32) as usize * stride as usize + (rect.x + x as u32) as usize) * 4;
                    if o + 4 <= pixels.len() {
                        pixels[o..o + 4].copy_from_slice(&[0, 255, 0, 255]);
                    }
                }
            }
        }
    }
    draw_text(pixels, stride, rows as u32, rect.x + 4, rect.y + 4, plane.name(), [110, 220, 255], 1, order);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Shape;
    use crate::volume::Voxels;
    use glam::DQuat;

    /// 20×30×40 voxels of 1 mm, value = its z index, origin at 0.
    fn ramp() -> Volume {
        let d = [20u32, 30, 40];
        let mut v = Vec::new();
        for k in 0..d[2] {
            for _ in 0..d[0] * d[1] {
                v.push(k as u8);
            }
        }
        Volume::axis_aligned(d, [1.0; 3], [0.0; 3], Voxels::U8(v))
    }

    #[test]
    fn frames_fit_the_volume_in_radiological_orientation() {
        let v = ramp();
        // Axial: x across (20 mm), y down (30 mm) into 40×30 pixels: 1 mm per pixel.
        let f = slice_frame(&v, Plane::Axial, DVec3::new(0.0, 0.0, 12.0), 40, 30);
        assert!((f.mm_per_px - 1.0).abs() < 1e-12);
        assert!((f.origin.z - 12.0).abs() < 1e-12, "through the given point");
        // Coronal: superior at the top, so the first row is the highest z.
        let f = slice_frame(&v, Plane::Coronal, DVec3::ZERO, 20, 40);
        assert!(f.origin.z > 38.0, "{}", f.origin);
    }

    #[test]
    fn slices_show_the_values_and_the_lens_outline() {
        let v = ramp();
        let (w, h) = (60u32, 60u32);
        let mut px = vec![0u8; (w * h * 4) as usize];
        let lens = Lens {
            shape: Shape::Sphere { radius: 6.0 },
            center: DVec3::new(9.5, 14.5, 19.5),
            rotation: DQuat::IDENTITY,
        };
        let rect = WindowRect::new(0, 0, w, h);
        draw_slice(&v, Plane::Coronal, lens.center, (0.0, 39.0), Some(&lens), &mut px, w, rect, PixelOrder::Rgba);
        let at = |x: u32, y: u32| {
            let o = ((y * w + x) * 4) as usize;
            [px[o], px[o + 1], px[o + 2]]
        };
        // Grey rises towards the top (superior, higher z) of the coronal slice.
        // A column off the lens, inside the volume's 30-pixel-wide image.
        let col = 20;
        let (top, bottom) = (at(col, 20), at(col, 50));
        assert!(top[0] > bottom[0] && top[0] == top[1] && top[1] == top[2], "{top:?} {bottom:?}");
        let yellow = px.chunks_exact(4).filter(|c| c[..3] == [255, 210, 0]).count();
        // A 6 mm circle at 2/3 mm per pixel: a ring of some 2π·9 ≈ 57 pixels, doubled at most.
        assert!((40..130).contains(&yellow), "{yellow} outline pixels");
        let green = px.chunks_exact(4).filter(|c| c[..3] == [0, 255, 0]).count();
        assert!(green >= 9, "the cross at the lens centre");
        // Without a lens: no outline.
        let mut plain = vec![0u8; (w * h * 4) as usize];
        draw_slice(&v, Plane::Sagittal, v.center(), (0.0, 39.0), None, &mut plain, w, rect, PixelOrder::Rgba);
        assert_eq!(plain.chunks_exact(4).filter(|c| c[..3] == [255, 210, 0]).count(), 0);
    }

    #[test]
    fn the_slice_layouts_slice_is_the_volume_resampled_at_its_plane() {
        // Values that differ along every axis, an origin off zero and unequal spacing.
        let d = [24u32, 20, 16];
        let mut v = Vec::new();
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    v.push(((i * 7 + j * 3 + k * 11) % 251) as u8);
                }
            }
        }
        let vol = Volume::axis_aligned(d, [1.5, 2.0, 2.5], [-10.0, 5.0, 30.0], Voxels::U8(v));
        let layout = crate::kiosk::layout_lines(crate::kiosk::Arrangement::Slice, 200, 110, 1);
        let (plane, rect) = layout.slices[0];
        assert_eq!(plane, Plane::Axial);
        let stride = 200u32;
        let mut px = vec![0u8; (stride * 110 * 4) as usize];
        let through = axial_point(&vol, 0.4);
        draw_slice(&vol, plane, through, (0.0, 250.0), None, &mut px, stride, rect, PixelOrder::Rgba);
        // Independently: the volume's x extent [-10.75, 25.25] and y extent
        // [4, 44] (voxel centres ± half a voxel) fit into the rectangle at one
        // scale; z at 40 % of [28.75, 68.75]; nearest voxel, the window 0..250.
        let z = 28.75 + 0.4 * 40.0;
        assert!((through.z - z).abs() < 1e-9, "{through}");
        let mm = (36.0 / rect.width as f64).max(40.0 / rect.height as f64);
        let (cx, cy) = (7.25, 24.0);
        let mut checked = 0;
        for y in 20..rect.height {
            for x in 0..rect.width {
                let (px_x, px_y) = (
                    cx + (x as f64 + 0.5 - rect.width as f64 / 2.0) * mm,
                    cy + (y as f64 + 0.5 - rect.height as f64 / 2.0) * mm,
                );
                let (i, j, k) =
                    (((px_x + 10.0) / 1.5).round(), ((px_y - 5.0) / 2.0).round(), ((z - 30.0) / 2.5).round());
                let o = (((rect.y + y) * stride + rect.x + x) * 4) as usize;
                let got = px[o];
                if i < 0.0 || j < 0.0 || i >= 24.0 || j >= 20.0 {
                    assert_eq!(&px[o..o + 3], &[0, 0, 0], "outside the volume at ({x}, {y})");
                    continue;
                }
                // Pixels on a voxel boundary may round either way: skip those.
                let fi = (px_x + 10.0) / 1.5;
                let fj = (px_y - 5.0) / 2.0;
                if (fi - fi.floor() - 0.5).abs() < 0.02 || (fj - fj.floor() - 0.5).abs() < 0.02 {
                    continue;
                }
                let value = ((i as u32 * 7 + j as u32 * 3 + k as u32 * 11) % 251) as f64;
                let want = (value * 255.0 / 250.0).clamp(0.0, 255.0) as u8;
                assert_eq!(got, want, "pixel ({x}, {y}) at voxel ({i}, {j}, {k})");
                checked += 1;
            }
        }
        assert!(checked > 4000, "{checked} pixels compared");
    }
}
