//! Where things go on the screen: the 3D view alone, or the clinical
//! four-quadrant layout (3D view top left, axial top right, coronal bottom
//! left, sagittal bottom right), above the heads-up strip.

pub use crate::screen::WindowRect;

use super::hud::bar_height;
use super::slices::Plane;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrangement {
    Single,
    Quadrants,
}

impl Arrangement {
    pub fn parse(text: &str) -> Result<Arrangement, String> {
        match text {
            "single" => Ok(Arrangement::Single),
            "quadrants" => Ok(Arrangement::Quadrants),
            _ => Err(format!("{text:?}: expected single or quadrants")),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    pub view: WindowRect,
    pub slices: Vec<(Plane, WindowRect)>,
    pub hud: WindowRect,
}

/// The layout of a `width`×`height` window; every rectangle is at least 1×1.
pub fn layout(arrangement: Arrangement, width: u32, height: u32) -> Layout {
    let (w, h) = (width.max(2), height.max(2));
    let hud_h = bar_height(h).min(h - 1);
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
        assert!(Arrangement::parse("grid").is_err());
    }
}
