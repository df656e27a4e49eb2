//! The mutation fuzzer over every format in `loupe_engine::fuzz::TARGETS`,
//! with this binary's allocations counted so each case's heap is bounded.
//!
//! `cargo test -p loupe-engine --test fuzz` runs a brief pass (what
//! `ci/test` runs: 2,000 cases per format); `LOUPE_FUZZ_CASES=100000` (what `ci/fuzz` sets) runs
//! that many cases per format, `LOUPE_FUZZ_SEED` picks the seed and
//! `LOUPE_FUZZ_TARGET` one format. A failure names the format, the seed and
//! the case, which replay it alone.
//!
//! Past a hard cap (1 GiB held at once) the allocator refuses, so a case
//! that would exhaust the machine aborts the run, after writing which case
//! it was, instead; and a watchdog ends the run, naming the case, when one
//! case runs past `HANG` (the per-case time bound fails a case that
//! returns late; this catches one that never returns).

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

use loupe_engine::fuzz::{self, Bounds, HeapMeter};

struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static BASE: AtomicUsize = AtomicUsize::new(0);
/// The case now running, for the message when the cap is hit.
static CASE: AtomicU64 = AtomicU64::new(u64::MAX);
const HARD_CAP: usize = 1 << 30;
/// When the running case started (ms since the run began), for the watchdog.
static STARTED_MS: AtomicU64 = AtomicU64::new(u64::MAX);
const HANG: Duration = Duration::from_secs(30);

fn over_cap() {
    // No allocation here: the message is assembled on the stack.
    let mut digits = [b'0'; 20];
    let (mut case, mut i) = (CASE.load(Ordering::Relaxed), 20);
    loop {
        i -= 1;
        digits[i] = b'0' + (case % 10) as u8;
        case /= 10;
        if case == 0 {
            break;
        }
    }
    let mut err = std::io::stderr();
    let _ = err.write_all(b"fuzz: case ");
    let _ = err.write_all(&digits[i..]);
    let _ = err.write_all(b" asked for memory past the 1 GiB cap\n");
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if HELD.load(Ordering::Relaxed) + layout.size() > HARD_CAP {
            over_cap();
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = HELD.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() && HELD.load(Ordering::Relaxed) + new_size - layout.size() > HARD_CAP {
            over_cap();
            return std::ptr::null_mut();
        }
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                let now = HELD.fetch_add(new_size - layout.size(), Ordering::Relaxed) + new_size - layout.size();
                PEAK.fetch_max(now, Ordering::Relaxed);
            } else {
                HELD.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

struct Meter;

impl HeapMeter for Meter {
    fn start(&self, case: u64) {
        CASE.store(case, Ordering::Relaxed);
        STARTED_MS.store(epoch().elapsed().as_millis() as u64, Ordering::Relaxed);
        let now = HELD.load(Ordering::Relaxed);
        BASE.store(now, Ordering::Relaxed);
        PEAK.store(now, Ordering::Relaxed);
    }

    fn peak(&self) -> u64 {
        PEAK.load(Ordering::Relaxed).saturating_sub(BASE.load(Ordering::Relaxed)) as u64
    }
}

fn epoch() -> std::time::Instant {
    static EPOCH: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    *EPOCH.get_or_init(std::time::Instant::now)
}

/// Ends the process, naming the case, when a case runs past [`HANG`].
fn watchdog(target: &'static std::sync::Mutex<&'static str>) {
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(200));
        let started = STARTED_MS.load(Ordering::Relaxed);
        let now = epoch().elapsed().as_millis() as u64;
        if started != u64::MAX && now.saturating_sub(started) > HANG.as_millis() as u64 {
            let name = *target.lock().unwrap_or_else(|e| e.into_inner());
            eprintln!("fuzz: {name} case {} has run past {HANG:?}: a hang", CASE.load(Ordering::Relaxed));
            std::process::exit(1);
        }
    });
}

fn env_u64(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => v.parse().unwrap_or_else(|_| panic!("{name}: expected an integer, found {v:?}")),
        Err(_) => default,
    }
}

/// A loader that catches a panic of its own code and returns an error
/// fails the fuzz; only a panic located in dicom-rs may become a refusal.
fn a_panic_caught_in_loupe_code_still_fails(scratch: &std::path::Path) {
    fn corpus(_: &std::path::Path) -> Vec<fuzz::Sample> {
        vec![fuzz::Sample { files: vec![("a".into(), b"abc".to_vec())] }]
    }
    fn hides_a_panic(_: &std::path::Path, _: &loupe_engine::volume::LoadOptions) -> Result<(), String> {
        std::panic::catch_unwind(|| panic!("a bug")).map_err(|_| "refused".to_string())
    }
    let t = fuzz::Target { name: "hides", corpus, load: hides_a_panic };
    let r = fuzz::run(&t, 1, 2, &scratch.join("hides"), Bounds::default(), None).expect("scratch folder writable");
    assert_eq!((r.failures.len(), r.caught), (2, 0), "{:?}", r.failures);
    assert!(r.failures[0].what.contains("tests/fuzz.rs") && r.failures[0].what.contains("a bug"), "{:?}", r.failures);
    assert!(fuzz::in_dicom_rs("CARGO_HOME/registry/src/x/dicom-parser-0.10.1/src/stateful/decode.rs:482"));
    assert!(!fuzz::in_dicom_rs("engine/src/volume/dicom/values.rs:10"));
}

#[test]
fn no_format_panics_hangs_or_overallocates_on_mutated_files() {
    let cases = env_u64("LOUPE_FUZZ_CASES", 2000);
    let seed = env_u64("LOUPE_FUZZ_SEED", 0x10_0e);
    let only = std::env::var("LOUPE_FUZZ_TARGET").ok();
    let scratch = std::env::temp_dir().join(format!("loupe-fuzz-{}", std::process::id()));
    let bounds = Bounds { time: Duration::from_secs(2), ..Bounds::default() };
    // A panicking case is caught and reported; keep its message off stderr,
    // and its location for telling dicom-rs's panics from Loupe's.
    let quiet = fuzz::quiet_panics();
    a_panic_caught_in_loupe_code_still_fails(&scratch);
    static TARGET: std::sync::Mutex<&'static str> = std::sync::Mutex::new("");
    watchdog(&TARGET);
    let mut failures = Vec::new();
    let mut ran = 0;
    for target in fuzz::TARGETS {
        if only.as_deref().is_some_and(|o| o != target.name) {
            continue;
        }
        ran += 1;
        *TARGET.lock().unwrap_or_else(|e| e.into_inner()) = target.name;
        let dir = scratch.join(target.name.replace('+', "_"));
        let r = fuzz::run(target, seed, cases, &dir, bounds, Some(&Meter)).expect("scratch folder writable");
        println!(
            "fuzz {:<10} {:>7} cases in {:>8.2} s ({:>6.1} µs/case), {:>6} still loaded, {} dicom-rs panics refused, \
             slowest {:?}, peak heap {} KiB",
            r.target,
            r.cases,
            r.elapsed.as_secs_f64(),
            r.elapsed.as_secs_f64() * 1e6 / r.cases.max(1) as f64,
            r.loaded,
            r.caught,
            r.slowest,
            r.peak_heap / 1024
        );
        failures.extend(r.failures);
    }
    STARTED_MS.store(u64::MAX, Ordering::Relaxed);
    drop(quiet);
    let _ = std::fs::remove_dir_all(&scratch);
    assert!(ran > 0, "LOUPE_FUZZ_TARGET={only:?} names no format");
    for f in failures.iter().take(20) {
        eprintln!("{} seed {} case {}: {}", f.target, f.seed, f.case, f.what);
    }
    assert!(failures.is_empty(), "{} failing cases (replay with LOUPE_FUZZ_SEED and the case)", failures.len());
}
