//! `loupe kinect`: probe the depth-camera stack (OpenNI2 library, USB
//! cameras, OpenNI2 devices), record depth to a Loupe recording, replay a
//! recording or fakenect dump through the tracker and the gesture mapping,
//! and measure the tracker on a synthetic gesture against its truth.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use glam::DVec3;
use loupe_engine::input::{GestureConfig, GestureMapper, GestureView};
use loupe_engine::kinect::population::{draw, format_report, measure_population, SeedSet};
use loupe_engine::kinect::{
    csv_row, measure, usb, AccuracyReport, DepthSource, FakenectSource, Gesture, Ingest, IngestConfig, Intrinsics,
    OpenNi, OpenNiSource, Pace, Pose, RecordingSource, RecordingWriter, Subject, SubjectConfig, SubjectSource, Tracker,
    TrackerConfig, TrackingState, CSV_HEADER, DUMMY_URI,
};
use loupe_engine::scene::Camera;

/// The parsed arguments of `loupe kinect …`.
pub enum KinectCommand {
    /// Libraries, USB cameras, OpenNI2 devices.
    Probe,
    /// Record `frames` depth frames from `uri` (default device when `None`; `Dummy` works anywhere).
    Record { output: PathBuf, uri: Option<String>, frames: u32, size: Option<(u32, u32)> },
    /// Replay a `.ldr` recording or a fakenect folder, printing joints and
    /// commands, and one CSV row per depth frame to `csv`.
    Replay { input: PathBuf, fast: bool, csv: Option<PathBuf> },
    /// Track a synthetic gesture (or `all`) at `width` x 3/4 width and print the accuracy.
    Track { gesture: String, width: u32, json: Option<PathBuf> },
    /// The tracker over `seeds` drawn subjects per gesture from a seed set, by gesture and condition.
    Accuracy {
        set: String,
        seeds: usize,
        fps: f64,
        gesture: Option<String>,
        threads: usize,
        json: Option<PathBuf>,
        clips: bool,
        frames_of: Option<String>,
    },
    /// Tracker time per frame at `width` x 3/4 width on one thread, and frame-to-pose latency.
    Bench { width: u32, frames: u32 },
}

pub fn run(cmd: KinectCommand) -> Result<()> {
    match cmd {
        KinectCommand::Probe => probe(),
        KinectCommand::Record { output, uri, frames, size } => record(&output, uri.as_deref(), frames, size),
        KinectCommand::Replay { input, fast, csv } => replay(&input, fast, csv.as_deref()),
        KinectCommand::Track { gesture, width, json } => track(&gesture, width, json.as_deref()),
        KinectCommand::Accuracy { frames_of: Some(spec), fps, .. } => frames_of(&spec, fps),
        KinectCommand::Accuracy { set, seeds, fps, gesture, threads, json, clips, frames_of: None } => {
            accuracy(&set, seeds, fps, gesture.as_deref(), threads, json.as_deref(), clips)
        }
        KinectCommand::Bench { width, frames } => bench(width, frames),
    }
}

fn probe() -> Result<()> {
    match OpenNi::load() {
        Ok(ni) => {
            let (a, b, c, d) = ni.version();
            let path = ni.library_path().map(|p| p.display().to_string()).unwrap_or_else(|| "?".into());
            println!("OpenNI2 {a}.{b}.{c}.{d} from {path}");
            for d in ni.drivers() {
                println!("  driver {}", d.display());
            }
            let devices = ni.devices()?;
            println!("OpenNI2 devices: {}", if devices.is_empty() { "none listed" } else { "" });
            for d in &devices {
                println!("  {} ({} {}, {:04x}:{:04x})", d.uri, d.vendor, d.name, d.usb_vendor_id, d.usb_product_id);
            }
            match ni.open(Some(DUMMY_URI)) {
                Ok(dev) => println!(
                    "  {DUMMY_URI}: opens ({} {}), modes {:?}",
                    dev.info().vendor,
                    dev.info().name,
                    dev.depth_modes()
                ),
                Err(e) => println!("  {DUMMY_URI}: {e}"),
            }
        }
        Err(e) => println!("OpenNI2: {e}"),
    }
    match usb::scan() {
        Ok(cams) if cams.is_empty() => println!("USB: no known depth camera"),
        Ok(cams) => cams.iter().for_each(|c| println!("USB: {}", c.describe())),
        Err(e) => println!("USB: {e}"),
    }
    Ok(())
}

fn record(output: &Path, uri: Option<&str>, frames: u32, size: Option<(u32, u32)>) -> Result<()> {
    let ni = OpenNi::load()?;
    let mut src = OpenNiSource::open(ni, uri, size)?;
    let mut writer = None;
    let start = Instant::now();
    for n in 0..frames {
        let f = src.next_frame()?.context("the device ended its stream")?;
        let w = match &mut writer {
            Some(w) => w,
            None => {
                let camera = src.camera(f.width, f.height);
                println!("{}", camera.describe());
                writer.insert(RecordingWriter::create(output, f.width, f.height, f.format, &camera.intrinsics)?)
            }
        };
        w.write(&f)?;
        if n == 0 {
            println!("recording {}x{} {:?} from {} to {}", f.width, f.height, f.format, src.name(), output.display());
        }
    }
    let Some(w) = writer else { bail!("no frames recorded (asked for {frames})") };
    let n = w.finish()?;
    let bytes = std::fs::metadata(output)?.len();
    println!("{n} frames in {:.1} s, {bytes} bytes", start.elapsed().as_secs_f64());
    Ok(())
}

fn default_view() -> GestureView {
    GestureView {
        camera: Camera::looking_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 600.0, 30.0),
        target: DVec3::ZERO,
        radius_mm: 100.0,
    }
}

fn replay(input: &Path, fast: bool, csv: Option<&Path>) -> Result<()> {
    let pace = if fast { Pace::Fast } else { Pace::Recorded };
    let mut src: Box<dyn DepthSource> = if input.join("INDEX.txt").is_file() {
        Box::new(FakenectSource::open(input, pace)?)
    } else {
        Box::new(RecordingSource::open(input, pace)?)
    };
    let mut tracker = Tracker::new(TrackerConfig::default());
    let mut mapper = GestureMapper::new(GestureConfig::default());
    let view = default_view();
    let mut seq = 0;
    let mut camera: Option<(u32, u32, Intrinsics)> = None;
    let mut rows = vec![CSV_HEADER.to_string()];
    let fmt = |p: DVec3| format!("({:.0}, {:.0}, {:.0})", p.x, p.y, p.z);
    println!(
        "joints in camera mm: x to the image's right, y up, z away from the camera; left/right are the person's own"
    );
    while let Some(f) = src.next_frame()? {
        let k = match camera {
            Some((w, h, k)) if (w, h) == (f.width, f.height) => k,
            _ => {
                let model = src.camera(f.width, f.height);
                println!("{}", model.describe());
                camera = Some((f.width, f.height, model.intrinsics));
                model.intrinsics
            }
        };
        let body = tracker.track_with(&f, &k);
        let state = if body.is_some() { TrackingState::Tracking } else { TrackingState::Lost };
        let pose = Pose { seq, timestamp_us: f.timestamp_us, arrived: Instant::now(), state, body };
        rows.push(csv_row(seq, f.index, f.timestamp_us, state, body.as_ref()));
        seq += 1;
        let commands = mapper.update(&pose, &view);
        let joints = match body {
            Some(b) => format!(
                "torso {} shoulders L {} R {} width {:.0} left {} right {}",
                fmt(b.torso),
                fmt(b.left_shoulder),
                fmt(b.right_shoulder),
                b.shoulder_width_mm,
                b.left.map_or("lost".into(), |h| fmt(h.position)),
                b.right.map_or("lost".into(), |h| fmt(h.position))
            ),
            None => "no person".into(),
        };
        println!("frame {} t {:.3} s: {joints} | {commands:?}", f.index, f.timestamp_us as f64 * 1e-6);
    }
    println!("{seq} frames");
    if let Some(path) = csv {
        rows.push(String::new());
        loupe_engine::files::write_atomic(path, rows.join("\n").as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {} ({seq} rows)", path.display());
    }
    Ok(())
}

/// Time from a frame's arrival to its pose in the ring, over a whole script.
fn ingest_latency(gesture: Gesture, cfg: SubjectConfig) -> Result<Duration> {
    let (ingest, _reader) =
        Ingest::spawn(Box::new(SubjectSource::new(Subject::new(gesture, cfg)?)), IngestConfig::default());
    let start = Instant::now();
    while !ingest.is_finished() && start.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let mean = ingest.stats().mean_latency();
    ingest.stop();
    Ok(mean)
}

fn track(gesture: &str, width: u32, json: Option<&Path>) -> Result<()> {
    let gestures: Vec<Gesture> = if gesture == "all" { Gesture::ALL.to_vec() } else { vec![Gesture::parse(gesture)?] };
    let cfg = SubjectConfig { width, height: width * 3 / 4, ..SubjectConfig::default() };
    let mut reports: Vec<(AccuracyReport, Duration)> = Vec::new();
    for g in gestures {
        let r = measure(g, cfg, TrackerConfig::default())?;
        let latency = ingest_latency(g, cfg)?;
        println!(
            "{} {}x{}, {} frames: left hand mean {:.1} p95 {:.1} mm ({}/{} tracked), right hand mean {:.1} p95 {:.1} mm ({}/{}), \
             torso mean {:.1} mm, shoulder width error {:.1} mm; tracker {:.2} ms/frame (max {:.2}), frame-to-pose latency {:.2} ms",
            r.gesture,
            r.width,
            r.height,
            r.frames,
            r.left_hand.mean_mm,
            r.left_hand.p95_mm,
            r.left_hand.tracked,
            r.frames,
            r.right_hand.mean_mm,
            r.right_hand.p95_mm,
            r.right_hand.tracked,
            r.frames,
            r.torso.mean_mm,
            r.shoulder_width.mean_mm,
            r.tracker_ms_mean,
            r.tracker_ms_max,
            latency.as_secs_f64() * 1e3
        );
        reports.push((r, latency));
    }
    if let Some(path) = json {
        let items: Vec<serde_json::Value> = reports
            .iter()
            .map(|(r, l)| {
                let mut v = serde_json::to_value(r).unwrap_or_default();
                v["latency_ms_mean"] = serde_json::json!(l.as_secs_f64() * 1e3);
                v["profile"] = serde_json::json!(if cfg!(debug_assertions) { "debug" } else { "release" });
                v
            })
            .collect();
        let value = if items.len() == 1 { items[0].clone() } else { serde_json::Value::Array(items) };
        loupe_engine::files::write_atomic(path, serde_json::to_string_pretty(&value)?.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn accuracy(
    set: &str,
    seeds: usize,
    fps: f64,
    gesture: Option<&str>,
    threads: usize,
    json: Option<&Path>,
    clips: bool,
) -> Result<()> {
    let Some(seed_set) = SeedSet::parse(set) else { bail!("--set {set:?}: expected tuning or heldout") };
    if seeds == 0 || !(1.0..=60.0).contains(&fps) {
        bail!("--seeds {seeds} --fps {fps}: expected at least one seed and 1..60 fps");
    }
    let gestures = match gesture {
        Some(g) => vec![Gesture::parse(g)?],
        None => Gesture::ALL.to_vec(),
    };
    let start = Instant::now();
    let r = measure_population(seed_set, &gestures, seeds, fps, TrackerConfig::default(), threads)?;
    if clips {
        r.clips.iter().for_each(|c| println!("{c}"));
    }
    print!("{}", format_report(&r));
    println!("({:.1} s)", start.elapsed().as_secs_f64());
    if let Some(path) = json {
        loupe_engine::files::write_atomic(path, serde_json::to_string_pretty(&r)?.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn bench(width: u32, frames: u32) -> Result<()> {
    if !(64..=4096).contains(&width) || frames == 0 {
        bail!("--width {width} --frames {frames}: expected 64..4096 and at least one frame");
    }
    let height = width * 3 / 4;
    // Frames of drawn subjects (tuning seeds), rendered before any timing.
    let mut clips = Vec::new();
    let mut seed = 0;
    while clips.len() < frames as usize {
        let g = Gesture::ALL[seed % Gesture::ALL.len()];
        let (cfg, _) = draw(SeedSet::Tuning.seeds(seed + 1)[seed], g, 10.0);
        let s = Subject::new(g, SubjectConfig { width, height, ..cfg })?;
        for i in (0..s.len()).step_by(3) {
            clips.push((s.render(i).0, s.intrinsics));
        }
        seed += 1;
    }
    clips.truncate(frames as usize);
    // Each frame's time in ms with one tracker of `config`, sorted.
    let timed = |config: TrackerConfig| {
        let mut tracker = Tracker::new(config);
        let mut ms: Vec<f64> = Vec::with_capacity(clips.len());
        for (f, k) in &clips {
            let start = Instant::now();
            std::hint::black_box(tracker.track_with(f, k));
            ms.push(start.elapsed().as_secs_f64() * 1e3);
        }
        ms.sort_unstable_by(f64::total_cmp);
        ms
    };
    let ms = timed(TrackerConfig::default());
    let pick = |q: f64| ms[((ms.len() as f64 * q).ceil() as usize).clamp(1, ms.len()) - 1];
    println!(
        "tracker {width}x{height}, {} frames on one thread ({} build): mean {:.2} ms, median {:.2}, p95 {:.2}, max {:.2}",
        ms.len(),
        if cfg!(debug_assertions) { "debug" } else { "release" },
        ms.iter().sum::<f64>() / ms.len() as f64,
        pick(0.5),
        pick(0.95),
        ms[ms.len() - 1]
    );
    // The dearest frame: nobody taken for a person, so every surface larger
    // than one is searched for thin places to cut, in case a person is joined to it.
    let none_ms = timed(TrackerConfig { min_person_area_m2: f64::INFINITY, ..TrackerConfig::default() });
    println!(
        "the same frames with nobody taken for a person (every larger surface searched for thin places to cut): mean {:.2} ms, median {:.2}",
        none_ms.iter().sum::<f64>() / none_ms.len() as f64,
        none_ms[none_ms.len() / 2]
    );
    let (cfg, _) = draw(SeedSet::Tuning.seeds(1)[0], Gesture::RightSweep, 30.0);
    let latency = ingest_latency(Gesture::RightSweep, SubjectConfig { width, height, ..cfg })?;
    println!(
        "frame-to-pose latency through the ingest (frame arrival to pose in the ring): mean {:.2} ms",
        latency.as_secs_f64() * 1e3
    );
    Ok(())
}

/// Every frame of one drawn clip: the truth, what was tracked, and why a surface was refused.
fn frames_of(spec: &str, fps: f64) -> Result<()> {
    let (g, seed) = spec.split_once(':').with_context(|| format!("--frames-of {spec:?}: expected GESTURE:SEED"))?;
    let g = Gesture::parse(g)?;
    let (cfg, cond) = if seed == "ref" {
        let (_, c) = draw(0, g, fps);
        (SubjectConfig { fps, ..SubjectConfig::default() }, c)
    } else {
        draw(seed.parse().with_context(|| format!("--frames-of {spec:?}: the seed is not a number"))?, g, fps)
    };
    println!("{cond:?}\n{:?}", cfg.physique);
    let s = Subject::new(g, cfg)?;
    let mut t = Tracker::new(TrackerConfig::default());
    let f = |p: DVec3| format!("({:.0},{:.0},{:.0})", p.x, p.y, p.z);
    for i in 0..s.len() {
        let (frame, truth, seen) = s.render_seen(i);
        let b = t.track_with(&frame, &s.intrinsics);
        println!(
            "{i}: truth torso {} R {} L {} seen {:?} | {}",
            f(truth.torso),
            f(truth.right_hand),
            f(truth.left_hand),
            (seen.right, seen.left),
            match b {
                Some(b) => format!(
                    "{:?} torso {} sw {:.0} (true {:.0}) R {} L {}",
                    t.refusals(),
                    f(b.torso),
                    b.shoulder_width_mm,
                    truth.shoulder_width(),
                    b.right.map_or("-".into(), |h| f(h.position)),
                    b.left.map_or("-".into(), |h| f(h.position))
                ),
                None => format!("none: {:?}", t.refusals()),
            }
        );
    }
    Ok(())
}
