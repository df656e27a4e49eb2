//! Multi-frame files: Enhanced CT and MR (and other multi-frame objects),
//! whose frames are images of their own. Each frame's geometry and rescale
//! come from its Per-Frame Functional Groups item, else the Shared
//! Functional Groups, else the top-level attributes (PS3.3 C.7.6.16). A
//! multi-frame file without functional groups may give its frames'
//! positions as a Grid Frame Offset Vector along the slice normal (RT Dose).

use super::attrs::{self as a, Reader};
use super::image::{self, Image};
use crate::volume::error::VolumeError;

/// The functional group `group` for a frame: its own item's, else the
/// shared one's.
fn group<'r>(own: Option<Reader<'r>>, shared: Option<Reader<'r>>, g: a::Attr) -> Option<Reader<'r>> {
    own.and_then(|o| o.item(g)).or_else(|| shared.and_then(|s| s.item(g)))
}

pub(super) fn frames(r: &Reader, base: Image, n: u32) -> Result<Vec<Image>, VolumeError> {
    let per = r.items(a::PER_FRAME);
    let shared = r.item(a::SHARED);
    if !per.is_empty() && per.len() != n as usize {
        return Err(r.bad(
            a::PER_FRAME,
            format!("one item per frame (NumberOfFrames {n})"),
            format!("{} items", per.len()),
        ));
    }
    let offsets = if per.is_empty() && shared.is_none() { r.floats(a::GRID_FRAME_OFFSETS, n as usize)? } else { None };
    let mut out = Vec::with_capacity(n as usize);
    for f in 0..n {
        let own = per.get(f as usize).map(|obj| Reader::new(r.path, obj));
        let mut img = Image { frame: f, ..base.clone() };
        if let Some(g) = group(own, shared, a::PLANE_ORIENTATION) {
            img.orientation = image::orientation(&g)?.or(img.orientation);
        }
        if let Some(g) = group(own, shared, a::PLANE_POSITION) {
            img.position = image::position(&g)?.or(img.position);
        }
        if let Some(g) = group(own, shared, a::PIXEL_MEASURES) {
            img.pixel_spacing = image::pixel_spacing(&g)?.or(img.pixel_spacing);
            img.slice_thickness = image::positive(&g, a::SLICE_THICKNESS)?.or(img.slice_thickness);
            img.spacing_between_slices = image::positive(&g, a::SPACING_BETWEEN_SLICES)?.or(img.spacing_between_slices);
        }
        if let Some(g) = group(own, shared, a::VALUE_TRANSFORM) {
            if let Some((slope, intercept)) = image::rescale(&g)? {
                img.slope = slope;
                img.intercept = intercept;
            }
        }
        if let Some(g) = group(own, shared, a::FRAME_VOI_LUT) {
            img.window = image::window(&g).or(img.window);
        }
        match (&offsets, img.position, img.orientation) {
            (Some(o), Some(p), Some([row, col])) => img.position = Some(p + row.cross(col) * o[f as usize]),
            // Without per-frame positions every frame would claim the
            // top-level one; the frames then stack along the normal.
            (None, Some(_), _) if per.is_empty() && n > 1 => img.position = None,
            _ => {}
        }
        out.push(img);
    }
    Ok(out)
}
