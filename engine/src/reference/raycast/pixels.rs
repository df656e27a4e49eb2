//! The camera's rays through the image, one per pixel, traced row by row
//! on every available core; the result does not depend on the thread count.
//! Plain CPU threads; no GPU code.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use super::march::trace;
use super::setup::Setup;
use crate::scene::Camera;

/// The rays of the image, one per pixel: the camera and the image size.
pub(super) struct PixelRays<'a> {
    pub(super) camera: &'a Camera,
    pub(super) width: u32,
    pub(super) height: u32,
}

pub(super) fn render_rows(setup: &Setup, rays: &PixelRays, pixels: &mut [[f64; 4]]) -> u64 {
    let width = rays.width as usize;
    let rows: Vec<(usize, &mut [[f64; 4]])> = pixels.chunks_mut(width).enumerate().collect();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).min(rows.len()).max(1);
    // Rows are handed out one at a time: rays through the middle of the
    // volume cost far more than those at the edges.
    let queue = Mutex::new(rows.into_iter());
    let truncated = AtomicU64::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let next = queue.lock().unwrap_or_else(|e| e.into_inner()).next();
                let Some((y, row)) = next else { break };
                for (x, px) in row.iter_mut().enumerate() {
                    let (o, d) = rays.camera.ray(x as f64, y as f64, rays.width, rays.height);
                    let (rgba, cut) = trace(setup, o, d);
                    *px = rgba;
                    if cut {
                        truncated.fetch_add(1, Ordering::Relaxed);
                    }
                }
            });
        }
    });
    truncated.into_inner()
}
