//! A seeded mutation fuzzer for every format Loupe reads, on stable Rust.
//! One table, [`TARGETS`]: a format's name, a corpus of valid files made in
//! code ([`corpus`]) and the loader; a new format is one more entry.
//!
//! A case takes one corpus sample, applies one to four mutations
//! ([`mutate`]) to one of its files, writes the files to a scratch folder
//! and loads. It passes when the loader returns (a value or an error)
//! without panicking, within the time bound, having allocated no more than
//! the memory bound (measured by the caller's [`HeapMeter`]: the fuzz test
//! binary counts its allocations). Loads run under [`LoadOptions`] with a
//! declared-size limit, so no mutated header can make a loader allocate
//! past it. Case `i` of a run with seed `s` depends on `(s, i)` alone, so a
//! failure is replayed from the two numbers it reports.
//!
//! A panic inside dicom-rs on bad input is caught by the DICOM loader and
//! becomes a refusal; any other panic is a failure, caught or not. Under
//! [`quiet_panics`] (the fuzz binary's hook) panics print nothing and their
//! locations are kept, so a caught one is told apart by where it happened.
//!
//! Plain data: no GPU code here.

pub mod corpus;
pub mod dicom_corpus;
pub mod mutate;

use std::panic::{catch_unwind, AssertUnwindSafe, PanicHookInfo};
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::volume::{self, LoadOptions};
use mutate::{mutate, Rng};

/// A set of files that load together; the first is the one the loader opens.
#[derive(Clone, Debug)]
pub struct Sample {
    pub files: Vec<(String, Vec<u8>)>,
}

/// One fuzzed format.
pub struct Target {
    pub name: &'static str,
    /// Valid samples; `scratch` is a folder writers may use.
    pub corpus: fn(scratch: &Path) -> Vec<Sample>,
    /// Loads the first file of a sample; `Err` is a refusal, which passes.
    pub load: fn(path: &Path, opts: &LoadOptions) -> Result<(), String>,
}

fn load_volume(path: &Path, opts: &LoadOptions) -> Result<(), String> {
    volume::load_with(path, opts).map(|_| ()).map_err(|e| e.to_string())
}

fn load_dicom(path: &Path, opts: &LoadOptions) -> Result<(), String> {
    let dicom = volume::DicomOptions { load: *opts, ..volume::DicomOptions::default() };
    volume::load_dicom_with(path, &dicom).map(|_| ()).map_err(|e| e.to_string())
}

fn load_scene(path: &Path, _: &LoadOptions) -> Result<(), String> {
    let text = String::from_utf8_lossy(&std::fs::read(path).map_err(|e| e.to_string())?).into_owned();
    let base = path.parent().unwrap_or(Path::new(""));
    crate::scene::parse_scene_spec_in(&text, base, "s.toml").map(|_| ()).map_err(|e| e.to_string())
}

fn load_strokes(path: &Path, _: &LoadOptions) -> Result<(), String> {
    let text = String::from_utf8_lossy(&std::fs::read(path).map_err(|e| e.to_string())?).into_owned();
    let base = path.parent().unwrap_or(Path::new(""));
    crate::edit::parse_strokes(&text, base, "s.toml").map(|_| ()).map_err(|e| e.to_string())
}

/// Panics seen under [`quiet_panics`]: where (`file:line`) and the message.
static SEEN: Mutex<Vec<(String, String)>> = Mutex::new(Vec::new());

type Hook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

/// While held, panics print nothing and are kept for [`run`] to judge;
/// dropping it puts the previous hook back. For a process running one
/// fuzz at a time (the hook is the process's).
pub struct QuietPanics(Option<Hook>);

pub fn quiet_panics() -> QuietPanics {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        let at = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
        let what = payload_text(info.payload());
        SEEN.lock().unwrap_or_else(|p| p.into_inner()).push((at, what));
    }));
    QuietPanics(Some(previous))
}

impl Drop for QuietPanics {
    fn drop(&mut self) {
        if let Some(previous) = self.0.take() {
            let _ = std::panic::take_hook();
            std::panic::set_hook(previous);
        }
    }
}

fn payload_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default()
}

/// Whether a panic's `file:line` lies in a dicom-rs crate's sources
/// (`…/dicom-parser-0.10.1/src/…`), not in Loupe's or the standard library's.
pub fn in_dicom_rs(at: &str) -> bool {
    at.split(['/', '\\']).any(|c| c.starts_with("dicom-"))
}

/// Every format Loupe reads.
pub const TARGETS: &[Target] = &[
    Target { name: "raw+json", corpus: corpus::raw_json, load: load_volume },
    Target { name: "nrrd", corpus: corpus::nrrd, load: load_volume },
    Target { name: "nifti", corpus: corpus::nifti_samples, load: load_volume },
    Target { name: "inv3", corpus: corpus::inv3, load: load_volume },
    Target { name: "metaimage", corpus: corpus::metaimage, load: load_volume },
    Target { name: "dicom", corpus: dicom_corpus::dicom, load: load_dicom },
    Target { name: "scene", corpus: corpus::scene, load: load_scene },
    Target { name: "strokes", corpus: corpus::strokes, load: load_strokes },
];

/// Reads the heap use of the process: `start` begins case `case`'s
/// measure, `peak` is the most bytes held since above what was held then.
pub trait HeapMeter {
    fn start(&self, case: u64);
    fn peak(&self) -> u64;
}

/// What a case may take.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    pub time: Duration,
    /// The declared voxel data a loader accepts ([`LoadOptions::max_voxel_bytes`]).
    pub max_voxel_bytes: u64,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds { time: Duration::from_secs(2), max_voxel_bytes: 16 << 20 }
    }
}

impl Bounds {
    /// The heap a case may use: its decoded voxels a few times over (file
    /// bytes, decoded samples, a type conversion) and the input itself a few
    /// times over (headers and text kept as strings), plus a fixed margin.
    pub fn heap_bytes(&self, input_bytes: u64) -> u64 {
        4 * self.max_voxel_bytes + 16 * input_bytes + (4 << 20)
    }
}

/// A case that panicked, ran too long or took too much memory.
#[derive(Clone, Debug)]
pub struct Failure {
    pub target: &'static str,
    pub seed: u64,
    pub case: u64,
    pub what: String,
}

#[derive(Clone, Debug)]
pub struct Report {
    pub target: &'static str,
    pub cases: u64,
    /// Cases whose mutated files still loaded.
    pub loaded: u64,
    /// Panics inside dicom-rs that the loader caught and refused with.
    pub caught: u64,
    pub elapsed: Duration,
    pub slowest: Duration,
    pub peak_heap: u64,
    pub failures: Vec<Failure>,
}

/// Runs cases `0..cases` of `target` with `seed` in `scratch` (created;
/// each case is written to a fresh folder in it, removed after the case, so
/// a loader that reads a file's neighbours, as DICOM does, sees only the
/// case's own files).
pub fn run(
    target: &Target,
    seed: u64,
    cases: u64,
    scratch: &Path,
    bounds: Bounds,
    heap: Option<&dyn HeapMeter>,
) -> std::io::Result<Report> {
    std::fs::create_dir_all(scratch)?;
    let samples = (target.corpus)(scratch);
    let opts = LoadOptions { allow_outside_data: false, max_voxel_bytes: Some(bounds.max_voxel_bytes) };
    let mut report = Report {
        target: target.name,
        cases,
        loaded: 0,
        caught: 0,
        elapsed: Duration::ZERO,
        slowest: Duration::ZERO,
        peak_heap: 0,
        failures: Vec::new(),
    };
    let start = Instant::now();
    for case in 0..cases {
        let files = case_files(&samples, seed, case);
        let dir = scratch.join("case");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir(&dir)?;
        for (name, bytes) in &files {
            std::fs::write(dir.join(name), bytes)?;
        }
        let input: u64 = files.iter().map(|(_, b)| b.len() as u64).sum();
        if let Some(h) = heap {
            h.start(case);
        }
        SEEN.lock().unwrap_or_else(|p| p.into_inner()).clear();
        let t = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| (target.load)(&dir.join(&files[0].0), &opts)));
        let took = t.elapsed();
        let used = heap.map_or(0, |h| h.peak());
        report.slowest = report.slowest.max(took);
        report.peak_heap = report.peak_heap.max(used);
        let fail = |what: String| Failure { target: target.name, seed, case, what };
        let seen = std::mem::take(&mut *SEEN.lock().unwrap_or_else(|p| p.into_inner()));
        match result {
            Ok(r) => {
                report.loaded += r.is_ok() as u64;
                for (at, what) in seen {
                    if in_dicom_rs(&at) {
                        report.caught += 1;
                    } else {
                        report.failures.push(fail(format!("panicked at {at} (caught inside the loader): {what}")));
                    }
                }
            }
            Err(p) => {
                let at = seen.last().map(|(at, _)| format!(" at {at}")).unwrap_or_default();
                report.failures.push(fail(format!("panicked{at}: {}", payload_text(&*p))));
            }
        }
        if took > bounds.time {
            report.failures.push(fail(format!("took {took:?}, over the bound of {:?}", bounds.time)));
        }
        if used > bounds.heap_bytes(input) {
            report
                .failures
                .push(fail(format!("allocated {used} bytes, over the bound of {}", bounds.heap_bytes(input))));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    report.elapsed = start.elapsed();
    Ok(report)
}

/// The files of case `case`: a sample, one of its files mutated 1 to 4 times.
pub fn case_files(samples: &[Sample], seed: u64, case: u64) -> Vec<(String, Vec<u8>)> {
    let mut rng = Rng::new(seed ^ case.wrapping_mul(0x2545_f491_4f6c_dd1d));
    let mut files = rng.pick(samples).files.clone();
    // Mostly the header (the first file), where the fields are.
    let which = if rng.below(4) == 0 { rng.below(files.len()) } else { 0 };
    for _ in 0..1 + rng.below(4) {
        mutate(&mut rng, &mut files[which].1);
    }
    files
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_corpus_sample_loads_unmutated() {
        let scratch = std::env::temp_dir().join(format!("loupe-fuzz-corpus-{}", std::process::id()));
        std::fs::create_dir_all(&scratch).unwrap();
        for t in TARGETS {
            let samples = (t.corpus)(&scratch);
            assert!(!samples.is_empty(), "{}", t.name);
            for (i, s) in samples.iter().enumerate() {
                let dir = scratch.join(format!("{}-{i}", t.name));
                std::fs::create_dir_all(&dir).unwrap();
                for (name, bytes) in &s.files {
                    std::fs::write(dir.join(name), bytes).unwrap();
                }
                let r = (t.load)(&dir.join(&s.files[0].0), &LoadOptions::default());
                assert!(r.is_ok(), "{} sample {i} ({}): {r:?}", t.name, s.files[0].0);
            }
        }
        let _ = std::fs::remove_dir_all(&scratch);
    }

    #[test]
    fn cases_replay_from_seed_and_index() {
        let samples = vec![Sample { files: vec![("a".into(), b"NRRD0004\nsizes: 1 2 3\n".to_vec())] }];
        assert_eq!(case_files(&samples, 5, 17)[0].1, case_files(&samples, 5, 17)[0].1);
    }

    #[test]
    fn panics_slow_cases_and_heavy_cases_are_failures() {
        fn corpus(_: &Path) -> Vec<Sample> {
            vec![Sample { files: vec![("a".into(), b"abc".to_vec())] }]
        }
        fn panics(_: &Path, _: &LoadOptions) -> Result<(), String> {
            panic!("boom")
        }
        fn slow(_: &Path, _: &LoadOptions) -> Result<(), String> {
            std::thread::sleep(Duration::from_millis(2));
            Err("refused".into())
        }
        fn fine(_: &Path, _: &LoadOptions) -> Result<(), String> {
            Ok(())
        }
        struct Heavy;
        impl HeapMeter for Heavy {
            fn start(&self, _: u64) {}
            fn peak(&self) -> u64 {
                1 << 40
            }
        }
        let scratch = std::env::temp_dir().join(format!("loupe-fuzz-self-{}", std::process::id()));
        let b = Bounds::default();
        let r = run(&Target { name: "p", corpus, load: panics }, 1, 3, &scratch, b, None).unwrap();
        assert_eq!(r.failures.len(), 3);
        assert!(r.failures.iter().all(|f| f.what == "panicked: boom"), "{:?}", r.failures);
        let quick = Bounds { time: Duration::from_millis(1), ..b };
        let r = run(&Target { name: "s", corpus, load: slow }, 1, 2, &scratch, quick, None).unwrap();
        assert!(r.failures.len() == 2 && r.failures[1].what.starts_with("took"), "{:?}", r.failures);
        let r = run(&Target { name: "h", corpus, load: fine }, 1, 2, &scratch, b, Some(&Heavy)).unwrap();
        assert_eq!((r.loaded, r.failures.len()), (2, 2));
        assert!(r.failures[0].what.starts_with("allocated 1099511627776 bytes, over the bound"), "{:?}", r.failures);
        let r = run(&Target { name: "f", corpus, load: fine }, 1, 2, &scratch, b, None).unwrap();
        assert!(r.failures.is_empty());
        let _ = std::fs::remove_dir_all(&scratch);
    }
}
