//! The Kinect ingest end to end, without a camera: OpenNI2's Dummy device
//! through the real FFI path, recordings and fakenect dumps, the tracker's
//! accuracy on synthetic subjects, the pose ring under a fast producer, the
//! ingest's reconnection, and gestures to commands.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use glam::DVec3;
use loupe_engine::input::{Command, GestureConfig, GestureMapper, GestureView, RightHand};
use loupe_engine::kinect::fakenect::{self, FakenectReader};
use loupe_engine::kinect::recording;
use loupe_engine::kinect::{
    measure, pose_ring, DepthFrame, DepthSource, FakenectSource, Gesture, Ingest, IngestConfig, Intrinsics, OpenNi,
    OpenNiSource, Pace, PixelFormat, Pose, RecordingReader, RecordingSource, RecordingWriter, Subject, SubjectConfig,
    SubjectSource, Tracker, TrackerConfig, TrackingState, Unpluggable, DUMMY_URI,
};
use loupe_engine::scene::Camera;

/// Counts heap allocations per thread, so the ring test can show that a
/// producer and a consumer allocate nothing once running.
struct CountingAlloc;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

fn count_alloc() {
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_alloc();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_alloc();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_alloc();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn thread_allocs() -> u64 {
    ALLOCS.with(|c| c.get())
}

/// OpenNI2 keeps process-wide state: one test at a time uses it.
static OPENNI: Mutex<()> = Mutex::new(());

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-kinect-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Half the camera rate keeps the scripts short; the gestures are timed in seconds.
fn subject(g: Gesture) -> Subject {
    Subject::new(g, SubjectConfig { fps: 15.0, ..SubjectConfig::default() }).unwrap()
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < limit, "timed out after {limit:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn dummy_device_streams_depth_through_the_ffi() {
    let _g = OPENNI.lock().unwrap_or_else(|e| e.into_inner());
    let ni = OpenNi::load().expect("ci/setup installs libopenni2-0");
    let (major, minor, ..) = ni.version();
    assert_eq!((major, minor), (2, 2));
    assert!(ni.drivers().iter().any(|d| d.to_string_lossy().contains("DummyDevice")), "{:?}", ni.drivers());
    let listed = ni.devices().unwrap();
    assert!(listed.iter().all(|d| d.uri != DUMMY_URI), "Dummy is opened by URI only: {listed:?}");
    let dev = ni.open(Some(DUMMY_URI)).unwrap();
    assert_eq!(dev.info().uri, DUMMY_URI);
    assert!(dev.depth_modes().iter().any(|m| m.width == 320 && m.height == 240 && m.pixel_format == 100));
    let mut stream = dev.start_depth(Some((320, 240))).unwrap();
    let frames: Vec<DepthFrame> = (0..4).map(|_| stream.read(2000).unwrap()).collect();
    for f in &frames {
        assert_eq!((f.width, f.height, f.format), (320, 240, PixelFormat::Depth1Mm));
        assert_eq!(f.depth.len(), 320 * 240);
        assert!(f.valid_count() > 0, "the Dummy device draws something");
    }
    for p in frames.windows(2) {
        let dt = p[1].timestamp_us - p[0].timestamp_us;
        assert!((30_000..=36_000).contains(&dt), "30 fps timestamps: {dt} us");
        assert_eq!(p[1].index, p[0].index + 1);
    }
    // A size the device does not offer names what it offers.
    let err = dev.start_depth(Some((641, 480))).err().unwrap().to_string();
    assert!(err.contains("641x480") && err.contains("320x240"), "{err}");
    drop(stream);
    drop(dev);
    // A device that is not there: the message says what USB sees and how to get Dummy.
    let err = ni.open(Some("usb://no-such-camera")).err().unwrap().to_string();
    assert!(err.contains("could not open device usb://no-such-camera"), "{err}");
    assert!(err.contains("USB") || err.contains("Dummy"), "{err}");
}

#[test]
fn a_missing_library_names_the_debian_package() {
    let err = OpenNi::load_from("libOpenNI2-not-installed.so.0").err().unwrap().to_string();
    assert!(err.contains("libOpenNI2-not-installed.so.0") && err.contains("libopenni2-0"), "{err}");
}

#[test]
fn record_and_replay_round_trip_bit_exact() {
    let dir = scratch("roundtrip");
    let path = dir.join("take.ldr");
    let frames: Vec<DepthFrame> = subject(Gesture::RightSweep).take(8).map(|(f, _)| f).collect();
    let k = Intrinsics::kinect_v1(320, 240);
    let mut w = RecordingWriter::create(&path, 320, 240, PixelFormat::Depth1Mm, &k).unwrap();
    for f in &frames {
        w.write(f).unwrap();
    }
    assert_eq!(w.finish().unwrap(), 8);
    let raw = std::fs::metadata(&path).unwrap().len();
    println!(
        "recording: {raw} bytes for 8 frames ({:.1} % of raw 16-bit)",
        raw as f64 / (8.0 * 320.0 * 240.0 * 2.0) * 100.0
    );
    assert!(raw < 8 * 320 * 240, "compact: less than half of raw");
    let back: Vec<DepthFrame> = RecordingReader::open(&path).unwrap().map(|r| r.unwrap()).collect();
    assert_eq!(back, frames, "bit-exact, timestamps and indices included");

    // Replayed at the recorded pace, 8 frames at 15 fps take about 7/15 s.
    let mut src = RecordingSource::open(&path, Pace::Recorded).unwrap();
    let start = Instant::now();
    let mut n = 0;
    while let Some(f) = src.next_frame().unwrap() {
        assert_eq!(f, frames[n]);
        n += 1;
    }
    assert_eq!(n, 8);
    assert!(start.elapsed() >= Duration::from_millis(440), "paced: {:?}", start.elapsed());

    // Truncated inside frame 5: frames 0-4 come first, then the error names frame 5.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.ldr");
    let mut offset = recording::FIRST_FRAME_OFFSET as usize;
    for _ in 0..5 {
        let len = u32::from_le_bytes(bytes[offset + 16..offset + 20].try_into().unwrap()) as usize;
        offset += 20 + len + 4;
    }
    std::fs::write(&cut, &bytes[..offset + 30]).unwrap();
    let got: Vec<_> = RecordingReader::open(&cut).unwrap().collect();
    assert_eq!(got.len(), 6);
    assert!(got[..5].iter().zip(&frames).all(|(g, f)| g.as_ref().unwrap() == f));
    let e = got[5].as_ref().unwrap_err().to_string();
    assert!(e.contains("frame 5") && e.contains("truncated") && e.contains("cut.ldr"), "{e}");

    // One flipped bit in frame 2's payload: the checksum catches it there.
    let mut bad = bytes.clone();
    let mut offset = recording::FIRST_FRAME_OFFSET as usize;
    for _ in 0..2 {
        let len = u32::from_le_bytes(bad[offset + 16..offset + 20].try_into().unwrap()) as usize;
        offset += 20 + len + 4;
    }
    bad[offset + 40] ^= 0x10;
    let corrupt = dir.join("bad.ldr");
    std::fs::write(&corrupt, &bad).unwrap();
    let got: Vec<_> = RecordingReader::open(&corrupt).unwrap().collect();
    assert_eq!(got.len(), 3);
    let e = got[2].as_ref().unwrap_err().to_string();
    assert!(e.contains("frame 2") && e.contains("crc32"), "{e}");

    // Not a recording at all.
    std::fs::write(dir.join("x.ldr"), b"P5 320 240 65535\n").unwrap();
    let e = RecordingReader::open(&dir.join("x.ldr")).err().unwrap().to_string();
    assert!(e.contains("not a Loupe depth recording"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn dummy_frames_record_and_replay_exactly() {
    let _g = OPENNI.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("dummy-rec");
    let path = dir.join("dummy.ldr");
    let ni = OpenNi::load().unwrap();
    let mut src = OpenNiSource::open(ni, Some(DUMMY_URI), None).unwrap();
    let frames: Vec<DepthFrame> = (0..3).map(|_| src.next_frame().unwrap().unwrap()).collect();
    drop(src);
    let k = Intrinsics::kinect_v1(frames[0].width, frames[0].height);
    let mut w = RecordingWriter::create(&path, frames[0].width, frames[0].height, frames[0].format, &k).unwrap();
    frames.iter().for_each(|f| w.write(f).unwrap());
    w.finish().unwrap();
    let back: Vec<DepthFrame> = RecordingReader::open(&path).unwrap().map(|r| r.unwrap()).collect();
    assert_eq!(back, frames);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn fakenect_dumps_replay() {
    // A dump written byte by byte as fakenect's `record` does: little-endian
    // 11-bit disparity after a PGM header, colour and accelerometer lines between.
    let dir = scratch("fakenect");
    let raw: Vec<u16> = (0..8 * 4).map(|i| if i % 7 == 0 { 2047 } else { 600 + i as u16 * 10 }).collect();
    let mut index = String::new();
    for (n, t) in [(0u32, 1294373206.5f64), (1, 1294373206.533333)] {
        let name = format!("d-{t:.6}-{}.pgm", 1000 + n);
        let mut bytes = b"P5 8 4 65535\n".to_vec();
        raw.iter().for_each(|&v| bytes.extend_from_slice(&(if v == 2047 { v } else { v + n as u16 }).to_le_bytes()));
        std::fs::write(dir.join(&name), bytes).unwrap();
        index.push_str(&format!("r-{t:.6}-{}.ppm\na-{t:.6}-{}.dump\n{name}\n", 1000 + n, 1000 + n));
    }
    std::fs::write(dir.join("INDEX.txt"), index).unwrap();
    let mut r = FakenectReader::open(&dir).unwrap();
    assert_eq!(r.len(), 2);
    let f0 = r.next_frame().unwrap().unwrap();
    let f1 = r.next_frame().unwrap().unwrap();
    assert!(r.next_frame().unwrap().is_none());
    assert_eq!((f0.width, f0.height, f0.format), (8, 4, PixelFormat::Kinect11Bit));
    assert_eq!((f0.index, f0.timestamp_us, f1.timestamp_us), (1000, 0, 33333));
    assert_eq!(f0.depth[0], 0, "2047 is no reading");
    assert_eq!(f0.depth[1], fakenect::raw_to_mm(610));
    assert_eq!(f1.depth[1], fakenect::raw_to_mm(611));

    // A synthetic subject exported as a dump still tracks after the round trip.
    let dump = dir.join("subject");
    let frames: Vec<DepthFrame> = subject(Gesture::TwoHandRotate).take(3).map(|(f, _)| f).collect();
    fakenect::write_dump(&dump, &frames, 1_700_000_000.0).unwrap();
    let mut src = FakenectSource::open(&dump, Pace::Fast).unwrap();
    let mut tracker = Tracker::new(TrackerConfig::default());
    let mut n = 0;
    while let Some(f) = src.next_frame().unwrap() {
        let diff = f.depth.iter().zip(&frames[n].depth).map(|(&a, &b)| (a as i32 - b as i32).abs()).max().unwrap();
        assert!(diff <= 40, "11-bit quantization only: {diff} mm");
        let body = tracker.track(&f).expect("the person is found in the replayed dump");
        assert!(body.left.is_some() && body.right.is_some());
        n += 1;
    }
    assert_eq!(n, 3);

    // A broken sample names the file and the frame.
    let name = "d-5.000000-7.pgm";
    std::fs::write(dir.join("INDEX.txt"), format!("{name}\n")).unwrap();
    let mut bytes = b"P5 2 1 65535\n".to_vec();
    bytes.extend_from_slice(&[0xff, 0x7f, 0, 0]);
    std::fs::write(dir.join(name), bytes).unwrap();
    let e = FakenectReader::open(&dir).unwrap().next_frame().unwrap_err().to_string();
    assert!(e.contains(name) && e.contains("11-bit"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The bound: p95 hand error under 50 mm and mean under 30 mm, with every
/// frame tracked. 50 mm is about half a hand's width and an eighth of the
/// 1.5-shoulder-width interaction box, so the lens stays where the hand
/// points; the synthetic sensor's quantization alone is about 12 mm at 2 m.
fn assert_accuracy(g: Gesture) {
    let r = measure(g, SubjectConfig { fps: 15.0, ..SubjectConfig::default() }, TrackerConfig::default()).unwrap();
    println!(
        "{}: left mean {:.1} p95 {:.1} mm, right mean {:.1} p95 {:.1} mm, torso mean {:.1} mm, {:.2} ms/frame",
        r.gesture,
        r.left_hand.mean_mm,
        r.left_hand.p95_mm,
        r.right_hand.mean_mm,
        r.right_hand.p95_mm,
        r.torso.mean_mm,
        r.tracker_ms_mean
    );
    for (name, s) in [("left", &r.left_hand), ("right", &r.right_hand)] {
        assert_eq!(s.tracked, s.frames, "{}: {name} hand tracked in {}/{} frames", r.gesture, s.tracked, s.frames);
        assert!(s.mean_mm < 30.0 && s.p95_mm < 50.0, "{}: {name} hand {s:?}", r.gesture);
    }
    // The torso centre comes from population ratios of the shoulder breadth
    // (issue 15), no longer from this subject's own dimensions: 75 mm.
    assert!(r.torso.p95_mm < 75.0, "{}: torso {:?}", r.gesture, r.torso);
    assert!(r.shoulder_width.mean_mm < 50.0, "{}: shoulder width {:?}", r.gesture, r.shoulder_width);
}

#[test]
fn tracker_accuracy_right_sweep() {
    assert_accuracy(Gesture::RightSweep);
}

#[test]
fn tracker_accuracy_left_raise() {
    assert_accuracy(Gesture::LeftRaise);
}

#[test]
fn tracker_accuracy_two_hand_rotate() {
    assert_accuracy(Gesture::TwoHandRotate);
}

#[test]
fn tracker_accuracy_leave_box() {
    assert_accuracy(Gesture::LeaveBox);
}

#[test]
fn ring_at_ten_times_the_camera_rate_keeps_order_and_memory() {
    // Four slots: a 60 Hz consumer sees about five new poses per poll, so the ring overflows.
    let (writer, mut reader) = pose_ring(4, 16);
    let rate = Duration::from_micros(1_000_000 / 300);
    let run_for = Duration::from_secs(2);
    let producer = std::thread::spawn(move || {
        let start = Instant::now();
        let mut seq = 0u64;
        let mut allocs_after_warmup = None;
        let mut max_len = 0;
        while start.elapsed() < run_for {
            writer.push(Pose {
                seq,
                timestamp_us: seq * 3333,
                arrived: Instant::now(),
                state: TrackingState::Lost,
                body: None,
            });
            max_len = max_len.max(writer.len());
            seq += 1;
            if seq == 10 {
                allocs_after_warmup = Some(thread_allocs());
            }
            std::thread::sleep(rate);
        }
        (seq, thread_allocs() - allocs_after_warmup.unwrap(), max_len, writer.capacity())
    });
    // The consumer polls at a renderer's 60 Hz.
    let mut last = None::<u64>;
    let mut polls = 0u64;
    let mut warm = None;
    while !producer.is_finished() {
        if let Some(p) = reader.poll() {
            if let Some(l) = last {
                assert!(p.seq >= l, "never older than the last seen");
            }
            last = Some(p.seq);
        }
        let h: Vec<u64> = reader.history().map(|p| p.seq).collect();
        assert!(h.windows(2).all(|w| w[0] < w[1]), "history in order: {h:?}");
        assert!(h.len() <= 16);
        polls += 1;
        if polls == 5 {
            warm = Some(thread_allocs());
        }
        std::thread::sleep(Duration::from_micros(16_667));
    }
    let (pushed, producer_allocs, max_len, cap) = producer.join().unwrap();
    let consumer_allocs = thread_allocs() - warm.unwrap();
    let newest = reader.poll().unwrap().seq;
    assert_eq!(newest, pushed - 1, "the newest pose is never lost");
    let (p, dropped, read) = reader.counts();
    println!("ring: pushed {p}, dropped {dropped}, read {read}, max queued {max_len}/{cap}, polls {polls}");
    assert_eq!(p, pushed);
    assert_eq!(dropped + read, pushed, "every pose is either read or dropped as the oldest");
    assert!(pushed > 300, "the producer ran at about 300 Hz: {pushed}");
    assert!(dropped > 0, "a consumer at 60 Hz must drop poses from a 300 Hz producer");
    assert!(max_len <= cap);
    assert_eq!(producer_allocs, 0, "pushing allocates nothing");
    // The consumer's loop allocates only the test's own history copies (one Vec per poll).
    assert!(consumer_allocs <= polls, "polling allocates nothing: {consumer_allocs} allocations in {polls} polls");
}

#[test]
fn ingest_reports_a_disconnect_keeps_the_last_body_and_reconnects() {
    let (source, cable) = Unpluggable::new(SubjectSource::new(subject(Gesture::TwoHandRotate)));
    let config = IngestConfig { reconnect_every: Duration::from_millis(20), ..IngestConfig::default() };
    let (ingest, mut reader) = Ingest::spawn(Box::new(source), config);
    wait_for("tracked poses", Duration::from_secs(20), || {
        reader.poll();
        reader.last_body().is_some() && reader.state() == Some(TrackingState::Tracking)
    });
    cable.unplug();
    wait_for("the disconnect", Duration::from_secs(5), || {
        reader.poll();
        reader.state() == Some(TrackingState::Disconnected)
    });
    let (kept, body) = *reader.last_body().unwrap();
    assert_eq!(kept.state, TrackingState::Tracking);
    assert!(body.left.is_some() && body.right.is_some(), "the consumer keeps the last pose");
    std::thread::sleep(Duration::from_millis(100));
    reader.poll();
    assert_eq!(reader.state(), Some(TrackingState::Disconnected), "still unplugged");
    assert_eq!(ingest.stats().disconnects.load(std::sync::atomic::Ordering::Relaxed), 1);
    cable.plug();
    wait_for("tracking again", Duration::from_secs(20), || {
        reader.poll();
        reader.state() == Some(TrackingState::Tracking) && reader.latest().unwrap().seq > kept.seq + 1
    });
    assert_eq!(ingest.stats().reconnects.load(std::sync::atomic::Ordering::Relaxed), 1);
    println!(
        "ingest: mean latency frame -> pose {:?}, max {:?} ns",
        ingest.stats().mean_latency(),
        ingest.stats().latency_ns_max.load(std::sync::atomic::Ordering::Relaxed)
    );
    ingest.stop();
}

#[test]
fn dummy_device_unplugged_under_the_reader_comes_back() {
    let _g = OPENNI.lock().unwrap_or_else(|e| e.into_inner());
    let ni = OpenNi::load().unwrap();
    let (source, cable) = Unpluggable::new(OpenNiSource::open(ni, Some(DUMMY_URI), None).unwrap());
    let config = IngestConfig { reconnect_every: Duration::from_millis(20), ..IngestConfig::default() };
    let (ingest, mut reader) = Ingest::spawn(Box::new(source), config);
    wait_for("Dummy frames", Duration::from_secs(5), || {
        reader.poll();
        reader.latest().is_some_and(|p| p.timestamp_us > 0)
    });
    cable.unplug();
    wait_for("the disconnect", Duration::from_secs(5), || {
        reader.poll();
        reader.state() == Some(TrackingState::Disconnected)
    });
    let at = reader.latest().unwrap().seq;
    cable.plug();
    wait_for("frames after reopening", Duration::from_secs(5), || {
        reader.poll();
        reader.latest().is_some_and(|p| p.seq > at && p.timestamp_us > 0)
    });
    assert_eq!(ingest.stats().reconnects.load(std::sync::atomic::Ordering::Relaxed), 1);
    ingest.stop();
}

fn view() -> GestureView {
    GestureView {
        camera: Camera::looking_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 600.0, 30.0),
        target: DVec3::ZERO,
        radius_mm: 100.0,
    }
}

/// Scripted poses: the synthetic truth of each frame, as the tracker would publish it.
fn scripted(g: Gesture, fps: f64) -> Vec<(Pose, loupe_engine::kinect::Truth)> {
    let s = Subject::new(g, SubjectConfig { fps, ..SubjectConfig::default() }).unwrap();
    (0..s.len())
        .map(|i| {
            let t = i as f64 / fps;
            let truth = loupe_engine::kinect::synthetic::truth_at(g, t, 2000.0);
            let pose = Pose {
                seq: i as u64,
                timestamp_us: (t * 1e6) as u64,
                arrived: Instant::now(),
                state: TrackingState::Tracking,
                body: Some(truth.body()),
            };
            (pose, truth)
        })
        .collect()
}

/// Editing is a dead man's switch: on while the left hand is raised, off
/// the moment it comes down. The synthetic subject raises it twice (up over
/// 0.5–1 s and 2.5–3 s, down over 1.5–2 s and 3.5–4 s).
#[test]
fn editing_is_on_only_while_the_left_hand_is_raised() {
    let on_off = vec![
        Command::SetEditing(true),
        Command::SetEditing(false),
        Command::SetEditing(true),
        Command::SetEditing(false),
    ];
    let mut m = GestureMapper::new(GestureConfig::default());
    let edits: Vec<(f64, Command)> = scripted(Gesture::LeftRaise, 30.0)
        .iter()
        .flat_map(|(p, _)| {
            let t = p.timestamp_us as f64 * 1e-6;
            m.update(p, &view()).into_iter().map(move |c| (t, c))
        })
        .filter(|(_, c)| matches!(c, Command::SetEditing(_)))
        .collect();
    assert_eq!(edits.iter().map(|e| e.1).collect::<Vec<_>>(), on_off, "two raises: on, off, on, off");
    // Each switch falls while the hand goes up or comes down.
    for ((t, _), (lo, hi)) in edits.iter().zip([(0.5, 1.5), (1.5, 2.2), (2.5, 3.5), (3.5, 4.2)]) {
        assert!((lo..=hi).contains(t), "a switch at {t:.2} s, expected within {lo}–{hi} s");
    }

    // The whole path: rendered frames, the tracker, the mapper.
    let mut m = GestureMapper::new(GestureConfig::default());
    let mut tracker = Tracker::new(TrackerConfig::default());
    let mut edits = Vec::new();
    for (frame, _) in subject(Gesture::LeftRaise) {
        let body = tracker.track(&frame);
        let pose = Pose {
            seq: frame.index as u64,
            timestamp_us: frame.timestamp_us,
            arrived: Instant::now(),
            state: if body.is_some() { TrackingState::Tracking } else { TrackingState::Lost },
            body,
        };
        edits.extend(m.update(&pose, &view()).into_iter().filter(|c| matches!(c, Command::SetEditing(_))));
    }
    assert_eq!(edits, on_off, "from depth frames too");
}

#[test]
fn two_hands_rotate_by_the_hand_to_hand_vector() {
    let mut m = GestureMapper::new(GestureConfig::default());
    let script = scripted(Gesture::TwoHandRotate, 30.0);
    let mut begin = None;
    let mut worst: f64 = 0.0;
    let mut rotations = 0;
    for (pose, truth) in &script {
        for c in m.update(pose, &view()) {
            match c {
                Command::RotateBegin => begin = Some((truth.held_yaw_deg, truth.held_pitch_deg)),
                Command::Rotate { about_up_deg, about_right_deg } => {
                    let (y0, p0) = begin.expect("rotation begins first");
                    let err = (about_up_deg - (truth.held_yaw_deg - y0))
                        .abs()
                        .max((about_right_deg - (truth.held_pitch_deg - p0)).abs());
                    worst = worst.max(err);
                    rotations += 1;
                }
                Command::MoveLens { .. } => panic!("no lens moves while both hands rotate"),
                _ => {}
            }
        }
    }
    println!("rotation: {rotations} commands, worst angle error {worst:.2} deg");
    assert!(rotations as usize >= script.len() - 2, "rotating all along: {rotations}");
    // The One Euro filter lags a little behind a 25 deg, 0.5 Hz swing.
    assert!(worst < 6.0, "worst angle error {worst} deg");
}

#[test]
fn right_hand_moves_the_lens_and_leaving_the_box_disengages() {
    let v = view();
    let basis = v.camera.basis();
    let mut m = GestureMapper::new(GestureConfig::default());
    let mut pairs = Vec::new();
    for (pose, truth) in scripted(Gesture::RightSweep, 30.0) {
        for c in m.update(&pose, &v) {
            if let Command::MoveLens { centre, axis } = c {
                assert!((axis - basis.forward).length() < 1e-12);
                assert!((centre - v.target).length() <= 1.5 * 100.0 * 3f64.sqrt() + 1e-9);
                // The person's right is the camera's -x, and the screen's right.
                pairs.push((-truth.right_hand.x, (centre - v.target).dot(basis.right)));
            }
        }
    }
    assert!(pairs.len() > 60, "the lens follows the right hand: {} moves", pairs.len());
    let (hx, lx): (Vec<f64>, Vec<f64>) = pairs.iter().cloned().unzip();
    let corr = correlation(&hx, &lx);
    assert!(corr > 0.95, "lens x follows hand x: r = {corr}");

    let mut m = GestureMapper::new(GestureConfig::default());
    let engaged: Vec<Command> = scripted(Gesture::LeaveBox, 30.0)
        .iter()
        .flat_map(|(p, _)| m.update(p, &v))
        .filter(|c| matches!(c, Command::Engaged(_) | Command::RotateBegin | Command::RotateEnd))
        .collect();
    assert_eq!(
        engaged,
        vec![Command::Engaged(true), Command::RotateBegin, Command::RotateEnd, Command::Engaged(false)]
    );

    // The slice role: right hand height above the torso moves the slice up.
    let cfg = GestureConfig { right_hand: RightHand::Slice, ..GestureConfig::default() };
    let mut m = GestureMapper::new(cfg);
    let mut pose = scripted(Gesture::RightSweep, 30.0)[20].0;
    let mut slices = Vec::new();
    for dy in [-100.0, 0.0, 100.0] {
        let mut b = pose.body.unwrap();
        b.right.as_mut().unwrap().position.y = b.torso.y + dy;
        pose.body = Some(b);
        pose.timestamp_us += 1_000_000;
        slices.extend(m.update(&pose, &v).into_iter().filter_map(|c| {
            if let Command::SetSlice(s) = c {
                Some(s)
            } else {
                None
            }
        }));
    }
    assert_eq!(slices.len(), 3);
    assert!((slices[1] - 0.5).abs() < 0.05 && slices[0] < slices[1] && slices[1] < slices[2], "{slices:?}");

    // Lost tracking is passed on.
    let lost = Pose { state: TrackingState::Lost, body: None, ..pose };
    assert!(m.update(&lost, &v).contains(&Command::Tracking(TrackingState::Lost)));
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn a_cable_unplugs_any_source() {
    let (mut s, cable) = Unpluggable::new(SubjectSource::new(subject(Gesture::LeaveBox)));
    assert!(s.next_frame().unwrap().is_some());
    cable.unplug();
    assert!(s.next_frame().is_err());
    assert!(s.reopen().is_err(), "reopening fails while unplugged");
    cable.plug();
    s.reopen().unwrap();
    assert!(s.next_frame().unwrap().is_some());
}
