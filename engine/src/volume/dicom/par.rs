//! Work over many files on every core, with the loader's progress report.
//! Reading and decoding hundreds of slice files is the slow part of
//! opening a series; each file is independent, so threads take the next
//! one from a shared counter.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

/// What a progress report receives: the stage, items done, items in all.
pub type ProgressFn = dyn Fn(&str, u64, u64) + Send + Sync;

static PROGRESS: OnceLock<Box<ProgressFn>> = OnceLock::new();

/// Installs the process's loading progress report (the `loupe` binary draws
/// a bar with it); the first call wins. Without one, loading is silent.
pub fn set_progress(f: Box<ProgressFn>) {
    let _ = PROGRESS.set(f);
}

pub(super) fn report(stage: &str, done: usize, total: usize) {
    if let Some(f) = PROGRESS.get() {
        f(stage, done as u64, total as u64);
    }
}

fn threads(n: usize) -> usize {
    std::thread::available_parallelism().map(|p| p.get()).unwrap_or(1).clamp(1, 16).min(n.max(1))
}

/// `f` over every item, results in the items' order.
pub(super) fn map<T: Sync, R: Send>(items: &[T], stage: &str, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    report(stage, 0, items.len());
    std::thread::scope(|s| {
        for _ in 0..threads(items.len()) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(i) else { break };
                let r = f(item);
                results.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(r);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                report(stage, d, items.len());
            });
        }
    });
    results.into_inner().unwrap_or_else(|p| p.into_inner()).into_iter().flatten().collect()
}

/// Runs `f`, turning a panic inside dicom-rs on bad input into the panic's
/// message: no input file may bring the process down.
pub(super) fn no_panic<R>(f: impl FnOnce() -> R) -> Result<R, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|p| {
        let why = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
        format!("the DICOM reader failed: {}", why.unwrap_or_default())
    })
}
