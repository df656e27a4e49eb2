//! Where things go on the screen: the 3D view alone, the clinical
//! four-quadrant layout (3D view top left, axial top right, coronal bottom
//! left, sagittal bottom right), or the dissertation's Kinect slice (the 3D
//! view on the left half, one axial slice on the right), above the
//! heads-up strip of one or more lines.

pub use crate::screen::WindowRect;

use super::hud::bar_height_lines;
use super::slices::Plane;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrangement {
    Single,
    Quadrants,
    /// The 3D view beside one axial slice the right hand's height moves.
    Slice,
}

impl Arrangement {
    pub fn parse(text: &str) -> Result<Arrangement, String> {
        match text {
            "single" => Ok(Arrangement::Single),
            "quadrants" => Ok(Arrangement::Quadrants),
            "slice" => Ok(Arrangement::Slice),
            _ => Err(format!("{text:?}: expected single, quadrants or slice")),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    pub view: WindowRect,
    pub slices: Vec<(Plane, WindowRect)>,
    pub hud: WindowRect,
}

/// The layout of a `width`×`height` window with a one-line HUD; every
/// rectangle is at least 1×1.
pub fn layout(arrangement: Arrangement, width: u32, height: u32) -> Layout {
    layout_lines(arrangement, width, height, 1)
}

/// The layout with a HUD of `hud_lines` lines.
pub fn layout_lines(arrangement: Arrangement, width: u32, height: u32, hud_lines: u32) -> Layout {
    let (w, h) = (width.max(2), height.max(2));
    let hud_h = bar_height_lines(h, hud_lines).min(h - 1);
    let hud = WindowRect::new(0, h - hud_h, w, hud_h);
    let area_h = h - hud_h;
    match arrangement {
        Arrangement::Single => Layout { view: WindowRect::new(0, 0, w, area_h), slices: Vec::new(), hud },
        Arrangement::Quadrants => {
            let (lw, th) = ((w / 2).max(1), (area_h / 2).max(1));
            let (rw, bh) = ((w - lw).max(1), (area_h - th).max(1));
            Layout {
                view: WindowRect::new(0, 0, lw, th),
                slices: vec![
                    (Plane::Axial, WindowRect::new(lw, 0, rw, th)),
                    (Plane::Coronal, WindowRect::new(0, th, lw, bh)),
                    (Plane::Sagittal, WindowRect::new(lw, th, rw, bh)),
                ],
                hud,
            }
        }
        Arrangement::Slice => {
            let lw = (w / 2).max(1);
            Layout {
                view: WindowRect::new(0, 0, lw, area_h),
                slices: vec![(Plane::Axial, WindowRect::new(lw, 0, (w - lw).max(1), area_h))],
                hud,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrants_tile_the_area_above_the_strip() {
        let l = layout(Arrangement::Quadrants, 1281, 721);
        let hud = l.hud;
        assert_eq!((hud.y + hud.height, hud.width), (721, 1281));
        let area: u64 =
            std::iter::once(l.view).chain(l.slices.iter().map(|s| s.1)).map(|r| r.width as u64 * r.height as u64).sum();
        assert_eq!(area, 1281 * hud.y as u64, "no gaps, no overlaps");
        assert!(l.slices.iter().all(|(_, r)| r.x + r.width <= 1281 && r.y + r.height <= hud.y));
        let single = layout(Arrangement::Single, 160, 120);
        assert_eq!(single.view, WindowRect::new(0, 0, 160, 120 - single.hud.height));
        assert!(single.view.contains(0.0, 0.0) && !single.view.contains(160.0, 0.0));
        assert!(Arrangement::parse("grid").unwrap_err().contains("single, quadrants or slice"));
        let slice = layout_lines(Arrangement::parse("slice").unwrap(), 801, 600, 2);
        assert_eq!(slice.hud, WindowRect::new(0, 600 - 2 * 16 - 4 - 4, 801, 2 * 16 + 4 + 4));
        assert_eq!(slice.view, WindowRect::new(0, 0, 400, slice.hud.y));
        assert_eq!(slice.slices, vec![(Plane::Axial, WindowRect::new(400, 0, 401, slice.hud.y))]);
    }
}
