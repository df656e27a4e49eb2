//! A population of synthetic subjects and the tracker's accuracy over it.
//! Each seed draws a person (height 1.50-1.95 m with proportions to match,
//! shoulder width, arm lengths with a left/right difference, clothing
//! bulk), where they stand (1.2-3.5 m away, up to 0.6 m to the side as far
//! as the view allows, turned up to 35 degrees), the camera (0.8-1.6 m up,
//! a tilt of up to 15 degrees aimed near the chest, its own zero plane), sometimes a cabinet or a second
//! person beside them, and the sensor's noise, shadows and dropout, at
//! 320x240 or (one clip in five) 640x480.
//!
//! Seeds come in two sets: `Tuning` for adjusting the tracker, `HeldOut`
//! for the figures reported and asserted, never used while tuning. Results
//! are split by gesture and by condition (distance band, yaw, offset, prop,
//! resolution) as mean and p95 hand error over the frames where the hand
//! can be seen and was tracked, and the share of those frames lost.

use glam::DVec3;
use serde::Serialize;

use super::accuracy::ErrorStats;
use super::calibration::ZeroPlane;
use super::shapes::Rng;
use super::synthetic::{Gesture, Physique, Placement, Prop, SensorModel, Subject, SubjectConfig, SyntheticError};
use super::tracker::{Tracker, TrackerConfig};

/// Which seeds a run draws its subjects from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedSet {
    /// Seeds the tracker may be tuned on.
    Tuning,
    /// Seeds the tuning never saw: the figures reported.
    HeldOut,
}

impl SeedSet {
    pub fn parse(s: &str) -> Option<SeedSet> {
        match s {
            "tuning" => Some(SeedSet::Tuning),
            "heldout" | "held-out" => Some(SeedSet::HeldOut),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SeedSet::Tuning => "tuning",
            SeedSet::HeldOut => "heldout",
        }
    }

    /// The `n` first seeds of the set (disjoint ranges).
    pub fn seeds(self, n: usize) -> Vec<u64> {
        let base = match self {
            SeedSet::Tuning => 1_000,
            SeedSet::HeldOut => 700_000,
        };
        (0..n as u64).map(|i| base + i).collect()
    }
}

/// The conditions a clip was drawn under, for splitting results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Condition {
    pub distance_mm: f64,
    pub yaw_deg: f64,
    pub offset_mm: f64,
    pub height_mm: f64,
    pub prop: String,
    pub width: u32,
}

impl Condition {
    pub fn distance_band(&self) -> &'static str {
        match self.distance_mm {
            d if d < 1800.0 => "1.2-1.8 m",
            d if d < 2600.0 => "1.8-2.6 m",
            _ => "2.6-3.5 m",
        }
    }

    pub fn yaw_band(&self) -> &'static str {
        match self.yaw_deg.abs() {
            y if y < 12.0 => "yaw 0-12",
            y if y < 24.0 => "yaw 12-24",
            _ => "yaw 24-35",
        }
    }

    pub fn offset_band(&self) -> &'static str {
        match self.offset_mm.abs() {
            o if o < 200.0 => "offset 0-0.2 m",
            o if o < 400.0 => "offset 0.2-0.4 m",
            _ => "offset 0.4-0.6 m",
        }
    }
}

/// A person drawn from the population's ranges.
pub fn draw_physique(rng: &mut Rng) -> Physique {
    let h = rng.range(1500.0, 1950.0);
    let bulk = rng.range(0.0, 40.0);
    let (width, depth, hips) = (rng.range(0.88, 1.15), rng.range(0.85, 1.25), rng.range(0.9, 1.15));
    let torso_up = h * 0.72 * rng.range(0.98, 1.02);
    // Head breadth about 0.088 H, height 0.13 H, length 0.11 H.
    let head = DVec3::new(0.044, 0.065, 0.055) * h * rng.range(0.92, 1.08);
    let arm = |rng: &mut Rng, ratio: f64| {
        let base = h * ratio * rng.range(0.94, 1.06);
        let asym = rng.range(-0.03, 0.03);
        [base * (1.0 + asym), base * (1.0 - asym)]
    };
    let upper_arm = arm(rng, 0.172);
    let forearm = arm(rng, 0.19);
    Physique {
        height: h,
        torso_up,
        shoulder_half: h * 0.105 * width.sqrt() * rng.range(0.94, 1.06),
        shoulder_up: h * 0.098 * rng.range(0.92, 1.08),
        upper_arm,
        forearm,
        hand_radius: h * 0.027 * rng.range(0.9, 1.1),
        chest: DVec3::new(h * 0.1 * width + bulk, h * 0.165, h * 0.06 * depth + bulk),
        shoulder_radius: h * 0.036 + bulk * 0.7,
        pelvis_drop: h * 0.17,
        pelvis: DVec3::new(h * 0.095 * hips + bulk * 0.7, h * 0.075, h * 0.06 * depth + bulk * 0.7),
        head_up: h - head.y - torso_up,
        head,
        neck_radius: h * 0.03,
        leg_radius: h * 0.045 + bulk * 0.5,
        hip_half: h * 0.055 * hips,
        upper_arm_radius: h * 0.028 + bulk * 0.5,
        forearm_radius: h * 0.022 + bulk * 0.3,
    }
}

/// The subject of `seed` for `gesture`, and the conditions it was drawn under.
pub fn draw(seed: u64, gesture: Gesture, fps: f64) -> (SubjectConfig, Condition) {
    let g = Gesture::ALL.iter().position(|&x| x == gesture).unwrap_or(0) as u64;
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (g + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
    let physique = draw_physique(&mut rng);
    let zero_plane = ZeroPlane {
        reference_distance: rng.range(118.0, 122.0),
        reference_pixel_size: rng.range(0.1035, 0.1050),
        dcmos_emitter_dist: rng.range(7.3, 7.7),
        const_shift: rng.range(180.0, 220.0),
    };
    let (width, height) = if rng.uniform() < 0.2 { (640, 480) } else { (320, 240) };
    let distance = rng.range(1200.0, 3500.0);
    // Off-centre, but with the torso inside the middle of the view.
    let half_view = distance * (zero_plane.intrinsics(width, height).cx / zero_plane.focal_px(width));
    let offset = rng.range(-1.0, 1.0) * 600f64.min(0.55 * half_view);
    let yaw = rng.range(-35.0, 35.0);
    let camera_height = rng.range(800.0, 1600.0);
    // Aimed near the chest, as installers do, within what a mount allows.
    let aim = ((camera_height - physique.torso_up) / distance).atan().to_degrees();
    let tilt = (aim + rng.range(-5.0, 5.0)).clamp(-15.0, 15.0);
    let wall = distance + rng.range(700.0, 1600.0);
    let side = if offset > 0.0 { -1.0 } else { 1.0 };
    let prop = match rng.uniform() {
        u if u < 0.34 => Prop::None,
        u if u < 0.67 => Prop::Cabinet {
            x: offset + side * rng.range(750.0, 1200.0),
            z: distance + rng.range(-300.0, 600.0),
            size: DVec3::new(rng.range(400.0, 900.0), rng.range(1200.0, 2000.0), rng.range(350.0, 600.0)),
            yaw_deg: rng.range(-20.0, 20.0),
        },
        _ => Prop::Person {
            x: offset + side * rng.range(850.0, 1300.0),
            z: distance + rng.range(300.0, 1000.0),
            physique: draw_physique(&mut rng),
        },
    };
    let sensor = SensorModel {
        disparity_sigma: rng.range(0.2, 0.6),
        quantize: true,
        shadows: true,
        edge_dropout: rng.range(0.1, 0.5),
        hole_rate: rng.range(0.002, 0.02),
    };
    let placement = Placement { distance, offset, yaw_deg: yaw, camera_height, tilt_deg: tilt, wall };
    let config = SubjectConfig {
        width,
        height,
        fps,
        distance_mm: distance,
        sensor,
        seed,
        physique,
        placement,
        prop,
        zero_plane: Some(zero_plane),
    };
    let condition = Condition {
        distance_mm: distance,
        yaw_deg: yaw,
        offset_mm: offset,
        height_mm: physique.height,
        prop: prop.name().to_string(),
        width,
    };
    (config, condition)
}

/// Per frame and hand, what the tracker made of a hand that could be seen.
#[derive(Clone, Debug, Default)]
struct Tally {
    errors: Vec<f64>,
    visible: usize,
    lost: usize,
    torso: Vec<f64>,
    /// In line of sight, whatever the sensor read there, and of those lost.
    in_sight: usize,
    lost_in_sight: usize,
}

impl Tally {
    fn add(&mut self, other: &Tally) {
        self.errors.extend_from_slice(&other.errors);
        self.visible += other.visible;
        self.lost += other.lost;
        self.torso.extend_from_slice(&other.torso);
        self.in_sight += other.in_sight;
        self.lost_in_sight += other.lost_in_sight;
    }
}

/// One clip's result.
#[derive(Clone, Debug)]
pub struct ClipResult {
    pub seed: u64,
    pub gesture: Gesture,
    pub condition: Condition,
    tally: Tally,
    pub frames: usize,
}

impl ClipResult {
    /// The clip's own figures.
    pub fn figures(&self) -> Row {
        row(String::new(), &[self])
    }

    /// One line: the seed, the conditions and the clip's own figures.
    pub fn describe(&self) -> String {
        let r = row(String::new(), &[self]);
        let c = &self.condition;
        format!(
            "{} seed {}: {:.2} m, offset {:.2} m, yaw {:.0}, height {:.2} m, {}, {}x{}: hand mean {:.1} p95 {:.1} mm, lost {:.1} %, torso {:.1} mm",
            self.gesture.name(),
            self.seed,
            c.distance_mm * 1e-3,
            c.offset_mm * 1e-3,
            c.yaw_deg,
            c.height_mm * 1e-3,
            c.prop,
            c.width,
            c.width * 3 / 4,
            r.hand.mean_mm,
            r.hand.p95_mm,
            r.lost_share * 100.0,
            r.torso_mean_mm
        )
    }
}

/// Runs the tracker over one drawn clip.
pub fn run_clip(seed: u64, gesture: Gesture, fps: f64, tracker: TrackerConfig) -> Result<ClipResult, SyntheticError> {
    let (config, condition) = draw(seed, gesture, fps);
    let s = Subject::new(gesture, config)?;
    let mut t = Tracker::new(tracker);
    let mut tally = Tally::default();
    for i in 0..s.len() {
        let (frame, truth, seen) = s.render_seen(i);
        let body = t.track_with(&frame, &s.intrinsics);
        if let Some(b) = body {
            tally.torso.push((b.torso - truth.torso).length());
        }
        for (visible, sight, tracked, real) in [
            (seen.right, seen.right_exact, body.and_then(|b| b.right), truth.right_hand),
            (seen.left, seen.left_exact, body.and_then(|b| b.left), truth.left_hand),
        ] {
            if sight {
                tally.in_sight += 1;
                tally.lost_in_sight += tracked.is_none() as usize;
            }
            if !visible {
                continue;
            }
            tally.visible += 1;
            match tracked {
                Some(h) => tally.errors.push((h.position - real).length()),
                None => tally.lost += 1,
            }
        }
    }
    Ok(ClipResult { seed, gesture, condition, tally, frames: s.len() as usize })
}

/// One row of a table: a group of clips.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    pub group: String,
    pub clips: usize,
    /// Hand-frames where the hand could be seen.
    pub visible: usize,
    pub hand: ErrorStats,
    /// Share of `visible` the tracker reported lost.
    pub lost_share: f64,
    /// The same over hand-frames in line of sight, whether the sensor read
    /// the hand or not (the hand wholly in a projector shadow counts here).
    pub lost_in_sight_share: f64,
    pub torso_mean_mm: f64,
}

fn row(group: String, clips: &[&ClipResult]) -> Row {
    let mut t = Tally::default();
    for c in clips {
        t.add(&c.tally);
    }
    let torso_mean_mm = if t.torso.is_empty() { 0.0 } else { t.torso.iter().sum::<f64>() / t.torso.len() as f64 };
    Row {
        group,
        clips: clips.len(),
        visible: t.visible,
        hand: ErrorStats::from_errors(t.visible, t.errors),
        lost_share: if t.visible == 0 { 0.0 } else { t.lost as f64 / t.visible as f64 },
        lost_in_sight_share: if t.in_sight == 0 { 0.0 } else { t.lost_in_sight as f64 / t.in_sight as f64 },
        torso_mean_mm,
    }
}

/// Results split every way the note reports them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PopulationReport {
    pub set: String,
    pub seeds: usize,
    pub fps: f64,
    pub by_gesture: Vec<Row>,
    pub by_distance: Vec<Row>,
    pub by_yaw: Vec<Row>,
    pub by_offset: Vec<Row>,
    pub by_prop: Vec<Row>,
    pub by_resolution: Vec<Row>,
    pub all: Row,
    /// Each clip's line (`ClipResult::describe`).
    pub clips: Vec<String>,
}

/// Groups clip results into the report's tables.
pub fn report(set: SeedSet, seeds: usize, fps: f64, clips: &[ClipResult]) -> PopulationReport {
    let split = |key: &dyn Fn(&ClipResult) -> String| -> Vec<Row> {
        let mut keys: Vec<String> = clips.iter().map(key).collect();
        keys.sort();
        keys.dedup();
        keys.into_iter()
            .map(|k| {
                let members: Vec<&ClipResult> = clips.iter().filter(|c| key(c) == k).collect();
                row(k, &members)
            })
            .collect()
    };
    let mut by_gesture = Vec::new();
    for g in Gesture::ALL {
        let members: Vec<&ClipResult> = clips.iter().filter(|c| c.gesture == g).collect();
        if !members.is_empty() {
            by_gesture.push(row(g.name().to_string(), &members));
        }
    }
    PopulationReport {
        set: set.name().to_string(),
        seeds,
        fps,
        by_gesture,
        by_distance: split(&|c| c.condition.distance_band().to_string()),
        by_yaw: split(&|c| c.condition.yaw_band().to_string()),
        by_offset: split(&|c| c.condition.offset_band().to_string()),
        by_prop: split(&|c| c.condition.prop.clone()),
        by_resolution: split(&|c| format!("{}x{}", c.condition.width, c.condition.width * 3 / 4)),
        all: row("all".into(), &clips.iter().collect::<Vec<_>>()),
        clips: clips.iter().map(ClipResult::describe).collect(),
    }
}

/// Runs `seeds` clips of each gesture from `set` on `threads` threads.
pub fn measure_population(
    set: SeedSet,
    gestures: &[Gesture],
    seeds: usize,
    fps: f64,
    tracker: TrackerConfig,
    threads: usize,
) -> Result<PopulationReport, SyntheticError> {
    let jobs: Vec<(u64, Gesture)> =
        gestures.iter().flat_map(|&g| set.seeds(seeds).into_iter().map(move |s| (s, g))).collect();
    let threads = threads.clamp(1, 64);
    let results: Vec<Result<ClipResult, SyntheticError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let jobs = &jobs;
                scope.spawn(move || {
                    jobs.iter().skip(t).step_by(threads).map(|&(s, g)| run_clip(s, g, fps, tracker)).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap_or_default()).collect()
    });
    let clips = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(report(set, seeds, fps, &clips))
}

/// The report as text tables: one per split, a row per group.
pub fn format_report(r: &PopulationReport) -> String {
    let mut out = format!(
        "{} seeds ({} per gesture), {} fps; hand error over visible, tracked hand-frames; lost = visible hand-frames \
(a third of the hand's disc read by the sensor) reported lost; sight = the same over hand-frames in line of sight\n",
        r.set, r.seeds, r.fps
    );
    for (title, rows) in [
        ("gesture", &r.by_gesture),
        ("distance", &r.by_distance),
        ("yaw", &r.by_yaw),
        ("offset", &r.by_offset),
        ("prop", &r.by_prop),
        ("resolution", &r.by_resolution),
        ("", &vec![r.all.clone()]),
    ] {
        out.push_str(&format!(
            "{:<18} {:>5} {:>8} {:>10} {:>9} {:>8} {:>7} {:>7} {:>11}\n",
            if title.is_empty() { "total" } else { title },
            "clips",
            "visible",
            "mean mm",
            "p95 mm",
            "max mm",
            "lost %",
            "sight %",
            "torso mm"
        ));
        for row in rows {
            out.push_str(&format!(
                "  {:<16} {:>5} {:>8} {:>10.1} {:>9.1} {:>8.0} {:>7.2} {:>7.2} {:>11.1}\n",
                row.group,
                row.clips,
                row.visible,
                row.hand.mean_mm,
                row.hand.p95_mm,
                row.hand.max_mm,
                row.lost_share * 100.0,
                row.lost_in_sight_share * 100.0,
                row.torso_mean_mm
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_draw_people_across_the_ranges_and_the_sets_never_meet() {
        let tuning = SeedSet::Tuning.seeds(200);
        let held = SeedSet::HeldOut.seeds(200);
        assert!(tuning.iter().all(|s| !held.contains(s)));
        let drawn: Vec<(SubjectConfig, Condition)> =
            tuning.iter().map(|&s| draw(s, Gesture::RightSweep, 15.0)).collect();
        let span = |f: &dyn Fn(&(SubjectConfig, Condition)) -> f64| {
            let v: Vec<f64> = drawn.iter().map(f).collect();
            (v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
        };
        let (h0, h1) = span(&|d| d.1.height_mm);
        assert!((1500.0..1550.0).contains(&h0) && (1900.0..=1950.0).contains(&h1), "height {h0}..{h1}");
        let (d0, d1) = span(&|d| d.1.distance_mm);
        assert!(d0 < 1300.0 && d1 > 3400.0, "distance {d0}..{d1}");
        let (y0, y1) = span(&|d| d.1.yaw_deg);
        assert!(y0 < -30.0 && y1 > 30.0, "yaw {y0}..{y1}");
        let (o0, o1) = span(&|d| d.1.offset_mm);
        assert!(o0 < -450.0 && o1 > 450.0 && o0 >= -600.0 && o1 <= 600.0, "offset {o0}..{o1}");
        let (a0, a1) = span(&|d| d.0.physique.upper_arm[0] - d.0.physique.upper_arm[1]);
        assert!(a0 < -10.0 && a1 > 10.0, "left/right difference {a0}..{a1}");
        assert!(drawn.iter().any(|d| d.1.width == 640) && drawn.iter().any(|d| d.1.width == 320));
        for prop in ["none", "cabinet", "second person"] {
            assert!(drawn.iter().any(|d| d.1.prop == prop), "{prop}");
        }
        // The same seed, the same subject; another gesture, another subject.
        assert_eq!(draw(1000, Gesture::LeftRaise, 15.0), draw(1000, Gesture::LeftRaise, 15.0));
        assert_ne!(draw(1000, Gesture::LeftRaise, 15.0).1, draw(1000, Gesture::RightSweep, 15.0).1);
    }
}
