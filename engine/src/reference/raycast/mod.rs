//! The f64 raycaster itself: one function per step of the image model in
//! the module doc (slab test, sample grid, region ownership, trilinear
//! value, gradient, shading, compositing), written for clarity over speed.
//!
//! This file holds the entry points and the regions as the reference sees
//! them (`Layer`, `Owner`); `setup` sanitizes what every ray of an image
//! shares, `sampler` reads a dataset's values, `camera` is the reference's
//! own camera model, `pixels` casts its rays row by row, `segments` cuts a
//! ray into its datasets' intervals and cells, and `march` traces one ray. None of it touches the GPU side: it is
//! the oracle the GPU is measured against.

mod camera;
mod gradient_volume;
mod march;
mod pixels;
mod sampler;
mod segments;
mod setup;
#[cfg(test)]
mod tests;

use crate::scene::{Camera, IntervalSource, Lens, Quality, Scene, Shading, TransferFunction};
use crate::volume::Volume;
use camera::ViewRays;
use march::clamp01;
use pixels::render_rows;
use setup::Setup;

/// The most samples one ray takes; the rest of a longer ray is dropped and
/// the ray is counted in [`RefImage::truncated_rays`].
pub const MAX_STEPS_PER_RAY: u64 = 10_000_000;

/// The step (in voxels) is clamped to this range before use, the range the
/// scene file accepts; a step that is not a positive number becomes the
/// smallest.
pub const STEP_VOXELS_LIMITS: (f64, f64) = (1e-4, 100.0);

/// A rendered reference image: straight from the compositing, i.e. colour
/// premultiplied by alpha, every channel in [0, 1], row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RefImage {
    pub width: u32,
    pub height: u32,
    /// `width * height` pixels, row-major from the top-left.
    pub pixels: Vec<[f64; 4]>,
    /// Rays that reached [`MAX_STEPS_PER_RAY`] and were cut short.
    pub truncated_rays: u64,
}

impl RefImage {
    /// The pixel at column `x`, row `y` (row 0 at the top); `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[f64; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.pixels.get(y as usize * self.width as usize + x as usize).copied()
    }

    /// 8-bit RGBA, premultiplied as stored, rounded to nearest.
    pub fn to_rgba8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.map(|c| (clamp01(c) * 255.0).round() as u8)).collect()
    }

    fn background(width: u32, height: u32) -> RefImage {
        RefImage { width, height, pixels: vec![[0.0; 4]; width as usize * height as usize], truncated_rays: 0 }
    }
}

/// Renders `volume` as the image model in the module doc says, in f64: the
/// scene with its context region only. `grid_offset` is the sample grid
/// offset `j` of every ray (its fractional part is used; non-finite means
/// 0). `quality.jitter` is not read: the GPU's per-pixel hash is not part
/// of the model, so comparisons switch it off there and pass the same
/// offset here.
///
/// A volume whose voxel count does not match its dims, with a zero
/// dimension, or with a non-invertible affine, and a transfer function
/// without colour or opacity points, render as background.
pub fn render(
    volume: &Volume,
    tf: &TransferFunction,
    camera: &Camera,
    quality: &Quality,
    width: u32,
    height: u32,
    grid_offset: f64,
) -> RefImage {
    let context = Layer { dataset: 0, tf, shading: quality.shading, owner: Owner::Context };
    render_layers(&[volume], &[context], camera, quality, width, height, grid_offset)
}

/// Renders a scene with its regions and datasets as the image model in the
/// module doc says, in f64, with `scene.camera`. `quality` replaces
/// `scene.quality` (so a comparison can turn jitter off or change the
/// step); its `shading` is the context's, each region has its own. The grid
/// offset is as in [`render`].
///
/// Renders as background if the context volume, or the dataset of any
/// region, is unusable (voxel count not matching the dims, a zero
/// dimension, a non-invertible affine), if a region names a dataset the
/// scene does not have, or if any transfer function has no colour or no
/// opacity points.
pub fn render_scene(scene: &Scene, quality: &Quality, width: u32, height: u32, grid_offset: f64) -> RefImage {
    render_edited(scene, &[], quality, width, height, grid_offset)
}

/// As [`render_scene`], with the scene's selections carved by the brush:
/// `edits[i]` is every lens pose the brush was applied at on selection `i`,
/// in order (a selection without an entry is uncarved, and so empty). The
/// carving is exact, per ray: it starts at the context's front surface and
/// each pose whose lens holds the current carving depth takes it on to the
/// lens's far side, as the module doc's image model says.
pub fn render_edited(
    scene: &Scene,
    edits: &[Vec<Lens>],
    quality: &Quality,
    width: u32,
    height: u32,
    grid_offset: f64,
) -> RefImage {
    let mut volumes = vec![&scene.volume];
    volumes.extend(scene.datasets.iter());
    let surface_iso = scene.tf.transparent_below();
    let mut layers: Vec<Layer> = scene
        .selections
        .iter()
        .enumerate()
        .map(|(i, s)| Layer {
            dataset: s.dataset,
            tf: &s.tf,
            shading: s.shading,
            owner: Owner::Selection { lenses: edits.get(i).map_or(&[][..], |e| e.as_slice()), iso: surface_iso },
        })
        .collect();
    layers.extend(scene.regions.iter().map(|r| Layer {
        dataset: r.dataset,
        tf: &r.tf,
        shading: r.shading,
        owner: match &r.source {
            IntervalSource::Lens(lens) => Owner::Lens(lens),
            IntervalSource::Hull { .. } => Owner::Hull,
        },
    }));
    layers.push(Layer { dataset: 0, tf: &scene.tf, shading: quality.shading, owner: Owner::Context });
    render_layers(&volumes, &layers, &scene.camera, quality, width, height, grid_offset)
}

/// A region as the reference sees it, in priority order, the context last.
struct Layer<'a> {
    /// Index into the datasets, 0 the context's.
    dataset: usize,
    tf: &'a TransferFunction,
    shading: Option<Shading>,
    owner: Owner<'a>,
}

/// Which samples a region owns (when no region before it does).
#[derive(Clone, Copy)]
enum Owner<'a> {
    /// Those inside the lens (exact test).
    Lens(&'a Lens),
    /// Those inside its dataset's box, between the ray's first and last
    /// sample where its dataset's value is at or above the iso value below
    /// which its transfer function is transparent: the span the GPU's
    /// conservative proxy hull gives, with the hull shrunk onto the
    /// iso-surface.
    Hull,
    /// Those inside its dataset's box.
    Context,
    /// Those from the context's front surface (its first cell at or above
    /// `iso`, the value its proxy hull was built at; the box's entry if
    /// every value shows) up to the carving depth `lenses` leave, within
    /// the selection's dataset's box.
    Selection { lenses: &'a [Lens], iso: Option<f64> },
}

fn render_layers(
    volumes: &[&Volume],
    layers: &[Layer],
    camera: &Camera,
    quality: &Quality,
    width: u32,
    height: u32,
    grid_offset: f64,
) -> RefImage {
    let mut image = RefImage::background(width, height);
    if width == 0 || height == 0 {
        return image;
    }
    let Some(setup) = Setup::new(volumes, layers, quality, camera.near, grid_offset) else {
        return image;
    };
    let rays = ViewRays::new(camera, width, height);
    image.truncated_rays = render_rows(&setup, &rays, width, &mut image.pixels);
    image
}
