//! The reference camera's rays through the image, one per pixel, traced row by row
//! on every available core; the result does not depend on the thread count.
//! Plain CPU threads; no GPU code.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use super::camera::ViewRays;
use super::march::trace;
use super::setup::Setup;

/// Traces `rays` into `pixels` (`width` per row); returns the number of
/// rays cut at the step limit.
pub(super) fn render_rows(setup: &Setup, rays: &ViewRays, width: u32, pixels: &mut [[f64; 4]]) -> u64 {
    let width = width as usize;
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
                    let (o, d) = rays.ray(x as f64, y as f64);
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
