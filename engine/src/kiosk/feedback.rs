//! What the kiosk draws over its 3D view, on the CPU after the raycast:
//! the lens outline (the convex hull of its mesh's projection), the
//! volume's principal axes while two hands turn it, the slice plane of the
//! slice layout, and a small map of the interaction box with both hands'
//! markers (green box: a hand is in it; grey: out). The marks go into the
//! window's overlay image, and come back as the runs of pixels they cover,
//! which the presenter copies over the view as it copies the HUD: nothing
//! else of the rendered picture is touched.

use font8x8::{UnicodeFonts, BASIC_FONTS};
use glam::{DMat4, DVec3};

use super::hud::PixelOrder;
use super::layout::WindowRect;
use crate::input::{HandPose, InteractionSpace};
use crate::mesh::Mesh;
use crate::scene::{Camera, Projection};

pub const LENS_RGB: [u8; 3] = [255, 210, 0];
pub const SLICE_RGB: [u8; 3] = [80, 200, 255];
pub const AXIS_RGB: [[u8; 3]; 3] = [[255, 60, 60], [60, 230, 60], [70, 120, 255]];
const BOX_IN_RGB: [u8; 3] = [60, 230, 60];
const BOX_OUT_RGB: [u8; 3] = [140, 140, 140];
const LEFT_RGB: [u8; 3] = [255, 210, 0];
const RIGHT_RGB: [u8; 3] = [110, 220, 255];
const DARK: [u8; 3] = [16, 16, 16];

/// Where patient point `p` lands in a `width`×`height` view (pixel
/// coordinates as [`Camera::ray`] takes them); `None` behind the eye.
pub fn project(camera: &Camera, p: DVec3, width: u32, height: u32) -> Option<(f64, f64)> {
    let b = camera.basis();
    let (hx, hy) = camera.half_extents(width, height);
    let d = p - camera.eye;
    let z = d.dot(b.forward);
    let (nx, ny) = match camera.projection {
        Projection::Perspective { .. } => {
            if z <= camera.near.max(1e-6) {
                return None;
            }
            (d.dot(b.right) / z / hx, d.dot(b.up) / z / hy)
        }
        Projection::Orthographic { .. } => (d.dot(b.right) / hx, d.dot(b.up) / hy),
    };
    let x = (nx + 1.0) * 0.5 * width as f64 - 0.5;
    let y = (1.0 - ny) * 0.5 * height as f64 - 0.5;
    (x.is_finite() && y.is_finite()).then_some((x, y))
}

/// The 2D convex hull of `points` (Andrew's monotone chain), counter-clockwise.
pub fn convex_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.retain(|p| p.0.is_finite() && p.1.is_finite());
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(points.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> =
            if pass == 0 { Box::new(points.iter()) } else { Box::new(points.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Marks collected in view coordinates, clipped to the view.
struct Marks {
    w: u32,
    h: u32,
    px: Vec<(u32, u32, [u8; 3])>,
}

impl Marks {
    fn dot(&mut self, x: i64, y: i64, rgb: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.w && (y as u32) < self.h {
            self.px.push((x as u32, y as u32, rgb));
        }
    }

    fn line(&mut self, a: (f64, f64), b: (f64, f64), rgb: [u8; 3], thick: i64) {
        // A line far off screen is clipped by the dots; bound its length.
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as i64).clamp(1, 20_000);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = ((a.0 + (b.0 - a.0) * t).round() as i64, (a.1 + (b.1 - a.1) * t).round() as i64);
            for dy in 0..thick {
                for dx in 0..thick {
                    self.dot(x + dx, y + dy, rgb);
                }
            }
        }
    }

    fn polygon(&mut self, pts: &[(f64, f64)], rgb: [u8; 3], thick: i64) {
        for (i, &a) in pts.iter().enumerate() {
            self.line(a, pts[(i + 1) % pts.len()], rgb, thick);
        }
    }

    fn rect(&mut self, x0: i64, y0: i64, w: i64, h: i64, rgb: [u8; 3], filled: bool) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                if filled || y == y0 || y == y0 + h - 1 || x == x0 || x == x0 + w - 1 {
                    self.dot(x, y, rgb);
                }
            }
        }
    }

    fn text(&mut self, x: i64, y: i64, text: &str, rgb: [u8; 3], scale: i64) {
        for (i, ch) in text.chars().enumerate() {
            let glyph = BASIC_FONTS.get(ch).unwrap_or([0; 8]);
            for (gy, row) in glyph.iter().enumerate() {
                for gx in 0..8i64 {
                    if row >> gx & 1 == 1 {
                        let (px, py) = (x + (i as i64 * 8 + gx) * scale, y + gy as i64 * scale);
                        self.rect(px, py, scale, scale, rgb, true);
                    }
                }
            }
        }
    }
}

/// What to draw over one frame's 3D view.
pub struct Feedback<'a> {
    pub camera: &'a Camera,
    /// The 3D view on the window.
    pub view: WindowRect,
    /// The lens's mesh and its mesh-to-patient transform.
    pub lens: Option<(&'a Mesh, DMat4)>,
    /// The volume's centre and radius (mm) and its index-to-patient axes,
    /// drawn while two hands rotate it.
    pub axes: Option<(DVec3, f64, [DVec3; 3])>,
    /// The slice plane's four corners in patient space.
    pub slice_plane: Option<[DVec3; 4]>,
    /// The hands and the interaction box they are mapped in.
    pub hands: Option<(HandPose, &'a InteractionSpace)>,
}

/// Draws the marks into `pixels` (the window's overlay, `stride` pixels
/// wide) and returns the window rectangles they cover, one per run of
/// marked pixels in a row.
pub fn draw(f: &Feedback, pixels: &mut [u8], stride: u32, order: PixelOrder) -> Vec<WindowRect> {
    let (w, h) = (f.view.width, f.view.height);
    let mut m = Marks { w, h, px: Vec::new() };
    let thick = if w >= 960 { 2 } else { 1 };
    let proj = |p: DVec3| project(f.camera, p, w, h);
    if let Some((centre, radius, axes)) = f.axes {
        for (axis, rgb) in axes.iter().zip(AXIS_RGB) {
            if let (Some(a), Some(b)) = (proj(centre), proj(centre + axis.normalize_or_zero() * radius * 0.6)) {
                m.line(a, b, rgb, thick + 1);
            }
        }
    }
    if let Some(corners) = f.slice_plane {
        let pts: Option<Vec<_>> = corners.iter().map(|&c| proj(c)).collect();
        if let Some(pts) = pts {
            m.polygon(&pts, SLICE_RGB, thick);
        }
    }
    if let Some((mesh, to_patient)) = f.lens {
        let pts: Vec<(f64, f64)> = mesh
            .positions
            .iter()
            .filter_map(|p| proj(to_patient.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))))
            .collect();
        // A lens around the eye has no outline to draw.
        if pts.len() == mesh.positions.len() {
            m.polygon(&convex_hull(pts), LENS_RGB, thick);
        }
    }
    if let Some((hands, space)) = f.hands {
        hand_map(&mut m, &hands, space, thick);
    }
    to_overlay(m, f.view, pixels, stride, order)
}

/// The interaction box seen from the front, bottom left of the view, with
/// each tracked hand's marker (filled inside the box, hollow outside).
fn hand_map(m: &mut Marks, hands: &HandPose, space: &InteractionSpace, thick: i64) {
    let s = thick;
    let bw = (m.w as i64 / 6).clamp(48, 320);
    let bh = (bw as f64 * (space.up.1 - space.up.0) / (space.right.1 - space.right.0)).round() as i64;
    let (x0, y0) = (8 * s, m.h as i64 - bh - 8 * s - 12 * s);
    let engaged = hands.left_engaged || hands.right_engaged;
    let rgb = if engaged { BOX_IN_RGB } else { BOX_OUT_RGB };
    m.rect(x0 - 1, y0 - 1, bw + 2, bh + 2, DARK, false);
    m.rect(x0, y0, bw, bh, rgb, false);
    m.text(x0, y0 + bh + 3 * s, if engaged { "IN" } else { "OUT" }, rgb, s);
    let place = |n: DVec3| {
        let u = (n.x - space.right.0) / (space.right.1 - space.right.0);
        let v = (space.up.1 - n.y) / (space.up.1 - space.up.0);
        let clamp = |t: f64, len: i64| (t.clamp(-0.1, 1.1) * len as f64).round() as i64;
        (x0 + clamp(u, bw), y0 + clamp(v, bh))
    };
    let size = 6 * s;
    for (hand, inside, rgb, label) in
        [(hands.left, hands.left_engaged, LEFT_RGB, "L"), (hands.right, hands.right_engaged, RIGHT_RGB, "R")]
    {
        let Some(n) = hand else { continue };
        let (x, y) = place(n);
        m.rect(x - size / 2 - 1, y - size / 2 - 1, size + 2, size + 2, DARK, false);
        m.rect(x - size / 2, y - size / 2, size, size, rgb, inside);
        m.text(x + size / 2 + 2, y - 4 * s, label, rgb, s);
    }
}

/// Writes the marks into the overlay and merges them into row runs.
fn to_overlay(mut m: Marks, view: WindowRect, pixels: &mut [u8], stride: u32, order: PixelOrder) -> Vec<WindowRect> {
    // Later marks win where they overlap: keep the last of each pixel.
    let mut order_of: Vec<(u32, u32, usize)> = m.px.iter().enumerate().map(|(i, p)| (p.1, p.0, i)).collect();
    order_of.sort_unstable();
    let mut runs: Vec<WindowRect> = Vec::new();
    let mut i = 0;
    while i < order_of.len() {
        let (y, x, _) = order_of[i];
        let mut j = i;
        while j + 1 < order_of.len() && order_of[j + 1].0 == y && order_of[j + 1].1 == x {
            j += 1;
        }
        let rgb = m.px[order_of[j].2].2;
        let (wx, wy) = (view.x + x, view.y + y);
        let o = (wy as usize * stride as usize + wx as usize) * 4;
        if wx < stride && o + 4 <= pixels.len() {
            let [r, g, b] = rgb;
            pixels[o..o + 4].copy_from_slice(&match order {
                PixelOrder::Bgra => [b, g, r, 255],
                PixelOrder::Rgba => [r, g, b, 255],
            });
            match runs.last_mut() {
                Some(r) if r.y == wy && r.x + r.width == wx => r.width += 1,
                _ => runs.push(WindowRect::new(wx, wy, 1, 1)),
            }
        }
        i = j + 1;
    }
    m.px.clear();
    runs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Lens, Shape};
    use glam::DQuat;

    fn camera() -> Camera {
        Camera::looking_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 200.0, 30.0)
    }

    #[test]
    fn projection_inverts_the_pixel_rays() {
        let cam = camera();
        for (x, y) in [(10.0, 20.0), (79.5, 59.5), (150.0, 3.0)] {
            let (o, d) = cam.ray(x, y, 160, 120);
            let (px, py) = project(&cam, o + d * 123.0, 160, 120).unwrap();
            assert!((px - x).abs() < 1e-9 && (py - y).abs() < 1e-9, "({px}, {py}) for ({x}, {y})");
        }
        assert!(project(&cam, DVec3::new(0.0, 0.0, 300.0), 160, 120).is_none(), "behind the eye");
        let hull = convex_hull(vec![(0.0, 0.0), (2.0, 0.0), (1.0, 1.0), (2.0, 2.0), (0.0, 2.0), (1.0, 0.0)]);
        assert_eq!(hull.len(), 4, "{hull:?}");
    }

    #[test]
    fn the_lens_outline_rings_its_projection_and_only_marks_are_copied() {
        let cam = camera();
        let lens = Lens { shape: Shape::Sphere { radius: 20.0 }, center: DVec3::ZERO, rotation: DQuat::IDENTITY };
        let mesh = crate::mesh::lens::try_lens_mesh(&lens.shape, 24).unwrap();
        let view = WindowRect::new(10, 0, 160, 120);
        let stride = 200u32;
        let mut px = vec![0u8; (stride * 130 * 4) as usize];
        let f = Feedback {
            camera: &cam,
            view,
            lens: Some((&mesh, lens.to_patient())),
            axes: None,
            slice_plane: None,
            hands: None,
        };
        let runs = draw(&f, &mut px, stride, PixelOrder::Rgba);
        // The sphere's silhouette: radius 20 mm at 200 mm, tan 15° over 60 pixels.
        let r_px = (20.0f64 / (200.0f64 * 200.0 - 400.0).sqrt()) / (15f64.to_radians().tan()) * 60.0;
        let mut n = 0;
        for r in &runs {
            assert!(view.x <= r.x && r.x + r.width <= view.x + view.width && r.y + r.height <= view.height);
            for x in r.x..r.x + r.width {
                let o = ((r.y * stride + x) * 4) as usize;
                assert_eq!(&px[o..o + 3], &LENS_RGB);
                let (dx, dy) = (x as f64 - 10.0 - 79.5, r.y as f64 - 59.5);
                let d = (dx * dx + dy * dy).sqrt();
                assert!((d - r_px).abs() < 2.0, "outline pixel {d:.1} px from the centre, silhouette {r_px:.1}");
                n += 1;
            }
        }
        assert!(n as f64 > 5.0 * r_px, "a closed ring: {n} pixels");
        let marked = px.chunks_exact(4).filter(|c| c[3] == 255).count();
        assert_eq!(marked, n, "only the runs' pixels are written");
    }

    #[test]
    fn axes_slice_plane_and_the_hand_map_show_their_colours() {
        let cam = camera();
        let view = WindowRect::new(0, 0, 320, 240);
        let mut px = vec![0u8; (320 * 240 * 4) as usize];
        let space = InteractionSpace::default();
        let hands = HandPose {
            left: Some(DVec3::new(-0.5, 0.0, 0.0)),
            right: Some(DVec3::new(2.0, 0.0, 0.0)),
            left_engaged: true,
            right_engaged: false,
            rotating: true,
        };
        let plane = [
            DVec3::new(-30.0, -30.0, 0.0),
            DVec3::new(30.0, -30.0, 0.0),
            DVec3::new(30.0, 30.0, 0.0),
            DVec3::new(-30.0, 30.0, 0.0),
        ];
        let f = Feedback {
            camera: &cam,
            view,
            lens: None,
            axes: Some((DVec3::ZERO, 50.0, [DVec3::X, DVec3::Y, DVec3::Z])),
            slice_plane: Some(plane),
            hands: Some((hands, &space)),
        };
        let runs = draw(&f, &mut px, 320, PixelOrder::Rgba);
        let has = |rgb: [u8; 3]| px.chunks_exact(4).any(|c| c[..3] == rgb);
        for rgb in [AXIS_RGB[0], AXIS_RGB[1], SLICE_RGB, BOX_IN_RGB, LEFT_RGB, RIGHT_RGB] {
            assert!(has(rgb), "{rgb:?} drawn");
        }
        assert!(!has(BOX_OUT_RGB), "a hand is in the box");
        assert!(runs.iter().all(|r| r.height == 1 && r.x + r.width <= 320));
        // Both hands out: the box turns grey.
        let out = HandPose { left_engaged: false, ..hands };
        let mut px = vec![0u8; (320 * 240 * 4) as usize];
        draw(
            &Feedback { hands: Some((out, &space)), axes: None, slice_plane: None, ..f },
            &mut px,
            320,
            PixelOrder::Rgba,
        );
        assert!(px.chunks_exact(4).any(|c| c[..3] == BOX_OUT_RGB));
    }
}
