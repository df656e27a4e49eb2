//! The tracker's unit tests: an empty room, levelling, and the tuning
//! clips whose failures its steps were made for (hands hanging far away,
//! a cabinet beside the person, a cabinet's side seen edge-on, an arm
//! hanging beside the hip past its shadow, a small person turned far, a
//! small person far away raising a hand, the wall seen between a person
//! and a cabinet, an arm lying along a cabinet's side, a person near and
//! turned, a turned person's breadth, hands before the face, a hand
//! hanging against both legs, a cabinet joined to the person holding most
//! of their surface, a cabinet's top taken for a neck or a head at first
//! sight, a person and a cabinet one surface of a person's size, a waist
//! narrower than the opening).

use super::*;
use crate::kinect::frame::PixelFormat;

/// Asserts that a clip lost under `lost` of its visible hand-frames, and
/// put its hands within `mean_mm` of the truth on average.
fn assert_found(what: &str, f: &crate::kinect::population::Row, lost: f64, mean_mm: f64) {
    assert!(
        f.lost_share < lost && f.hand.mean_mm < mean_mm,
        "{what}: lost {:.3}, mean {:.0} mm",
        f.lost_share,
        f.hand.mean_mm
    );
}

#[test]
fn an_empty_room_has_no_person() {
    let f = DepthFrame {
        width: 320,
        height: 240,
        timestamp_us: 0,
        index: 0,
        format: PixelFormat::Depth1Mm,
        depth: vec![3300; 320 * 240],
    };
    let mut t = Tracker::new(TrackerConfig::default());
    // A wall beyond the range is background, not a person.
    assert!(t.track(&f).is_none());
    let blank = DepthFrame { depth: vec![0; 320 * 240], ..f.clone() };
    assert!(t.track(&blank).is_none());
    let wrong = DepthFrame { depth: vec![1000; 10], ..f };
    assert!(t.track(&wrong).is_none(), "a frame whose pixels do not match its size is refused");
}

#[test]
fn hands_hanging_by_the_hips_far_away_are_found_where_their_tracks_expect_them() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seed 1020 of leave-box: 3.4 m away, both hands drop from
    // before the body to hang by the hips, where the opening merges them
    // with it. Two steps part them: half the step before the quadric where
    // a hand is expected, and the shadow between hand and hip left unbridged.
    let lost = |against_hand: f64, shadow_step_mm: f64| {
        let config = TrackerConfig { against_hand, shadow_step_mm, ..TrackerConfig::default() };
        run_clip(1020, Gesture::LeaveBox, 8.0, config).unwrap().figures().lost_share
    };
    let d = TrackerConfig::default();
    for (against, step) in
        [(d.against_hand, d.shadow_step_mm), (d.against_hand, f64::INFINITY), (1.0, d.shadow_step_mm)]
    {
        let found = lost(against, step);
        assert!(found < 0.02, "lost {:.1} % of the visible hand-frames ({against}, {step})", found * 100.0);
    }
    // Neither (the whole step everywhere, every hole bridged) loses them.
    let neither = lost(1.0, f64::INFINITY);
    assert!(neither > 0.1, "lost {:.1} %", neither * 100.0);
}

#[test]
fn a_cabinet_beside_the_person_is_not_taken_for_them() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let config = TrackerConfig::default();
    // Tuning seed 1004 of two-hand-rotate: a cabinet beside the person,
    // its front and side faces one piece larger than the torso, with a
    // few cells above it; the torso is the piece under the head.
    let beside = run_clip(1004, Gesture::TwoHandRotate, 5.0, config).unwrap().figures();
    assert!(beside.lost_share < 0.01, "lost {:.1} % of the visible hand-frames", beside.lost_share * 100.0);
    // Tuning seed 1084 of leave-box: 1.4 m away, turned 31 degrees with
    // the hands before the chest; the person must be found at first
    // sight, or a turned cabinet behind them is taken and kept.
    let behind = run_clip(1084, Gesture::LeaveBox, 5.0, config).unwrap().figures();
    assert!(behind.torso_mean_mm < 150.0, "torso off by {:.0} mm", behind.torso_mean_mm);
    assert!(behind.lost_share < 0.02, "lost {:.1} %", behind.lost_share * 100.0);
}

#[test]
fn levelling_maps_the_vertical_to_y_and_keeps_lengths() {
    let t: f64 = 0.2;
    let up = DVec3::new(0.0, t.cos(), t.sin());
    let l = levelling(up);
    assert!((l * up - DVec3::Y).length() < 1e-12);
    assert!(((l * DVec3::new(3.0, 4.0, 5.0)).length() - 50f64.sqrt()).abs() < 1e-12);
    let (a, b, c) = fit_plane((0..50).map(|i| {
        let (x, y) = ((i % 7) as f64 * 10.0, (i / 7) as f64 * 10.0);
        DVec3::new(x, y, 2000.0 + 0.5 * x - 0.25 * y)
    }))
    .unwrap();
    assert!((a - 2000.0).abs() < 1e-9 && (b - 0.5).abs() < 1e-12 && (c + 0.25).abs() < 1e-12);
}

#[test]
fn a_person_joined_to_a_cabinet_or_the_wall_is_cut_from_it_where_thin() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |seed: u64, g: Gesture, split: bool| {
        let mut config = TrackerConfig::default();
        if !split {
            config.max_split_area_m2 = 0.0;
        }
        run_clip(seed, g, 5.0, config).unwrap().figures()
    };
    // Tuning seed 1031 of right-sweep: turned 32 degrees, 2.5 m away, a
    // cabinet beside the person, one surface with them in every frame.
    let beside = clip(1031, Gesture::RightSweep, true);
    assert!(beside.lost_share < 0.02, "lost {:.1} % of the visible hand-frames", beside.lost_share * 100.0);
    assert!(beside.torso_mean_mm < 120.0, "torso off by {:.0} mm", beside.torso_mean_mm);
    assert!(clip(1031, Gesture::RightSweep, false).lost_share > 0.9, "uncut, the person is never found");
    // Tuning seed 1373 of leave-box: 3.4 m away, the legs joined through
    // the floor's noisy far edge to the wall while the hands come down.
    let wall = clip(1373, Gesture::LeaveBox, true);
    assert!(wall.lost_share < 0.02, "lost {:.1} %", wall.lost_share * 100.0);
    assert!(clip(1373, Gesture::LeaveBox, false).lost_share > 0.1);
}

#[test]
fn an_arm_hanging_beside_the_hip_past_its_shadow_is_no_torso() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |seed: u64, g: Gesture, shadow_step_mm: f64| {
        let config = TrackerConfig { shadow_step_mm, ..TrackerConfig::default() };
        run_clip(seed, g, 5.0, config).unwrap().figures()
    };
    let step = TrackerConfig::default().shadow_step_mm;
    // Tuning seed 1316 of right-sweep: 3.5 m away at 320x240, the left hand
    // hangs beside the hip, parted from it by the projector's shadow and
    // touching it lower down. Bridging that shadow, the opening keeps the
    // forearm in the torso, and the hand is found at the elbow.
    let parted = clip(1316, Gesture::RightSweep, step);
    assert!(parted.hand.p95_mm < 60.0, "p95 {:.0} mm", parted.hand.p95_mm);
    let bridged = clip(1316, Gesture::RightSweep, f64::INFINITY);
    assert!(bridged.hand.p95_mm > 150.0, "p95 {:.0} mm", bridged.hand.p95_mm);
    // Tuning seed 1078 of front-torso: 2.9 m away, the left hand the same.
    assert!(clip(1078, Gesture::FrontTorso, step).hand.mean_mm < 40.0);
    assert!(clip(1078, Gesture::FrontTorso, f64::INFINITY).hand.mean_mm > 80.0);
}

#[test]
fn a_small_person_turned_far_keeps_a_chest_narrower_than_the_opening() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |opening_share: f64| {
        let config = TrackerConfig { opening_share, ..TrackerConfig::default() };
        run_clip(1548, Gesture::RightSweep, 5.0, config).unwrap().figures()
    };
    // Tuning seed 1548 of right-sweep: 1.52 m tall, turned 34 degrees, 1.8
    // m away at 320x240. The chest as seen is barely wider than the
    // opening's square; with the square sized for adults it is lost from
    // the fifth frame on, the legs taken for the torso and both hands
    // sought from there.
    let sized = clip(TrackerConfig::default().opening_share);
    assert!(sized.torso_mean_mm < 120.0, "torso off by {:.0} mm", sized.torso_mean_mm);
    assert!(sized.hand.mean_mm < 40.0, "hands off by {:.0} mm", sized.hand.mean_mm);
    let fixed = clip(f64::INFINITY);
    assert!(fixed.torso_mean_mm > 200.0, "torso off by {:.0} mm", fixed.torso_mean_mm);
}

#[test]
fn a_cabinets_side_seen_edge_on_is_no_arm() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |seed: u64, strip_cells: f64| {
        let config = TrackerConfig { strip_cells, ..TrackerConfig::default() };
        run_clip(seed, Gesture::RightSweep, 5.0, config).unwrap().figures()
    };
    let cells = TrackerConfig::default().strip_cells;
    // Tuning seeds 1283 (2.7 m away, 320x240) and 1373 (3.1 m, 640x480) of
    // right-sweep: a cabinet beside the person shows its side edge-on, as
    // strips a cell or two wide broken by depth steps, nearer than the
    // person and beside them. Taken for pieces of the person, a strip
    // became an arm and its end a hand (160 mm mean on 1373 since a limb
    // attaches to its shoulder up to `attach` 0.3: a strip near the
    // shoulder then joins that arm and its end is no hand, 400 mm at 0.25).
    for (seed, within, without) in [(1283, 30.0, 100.0), (1373, 50.0, 120.0)] {
        let parted = clip(seed, cells);
        assert!(parted.hand.mean_mm < within, "seed {seed}: mean {:.0} mm", parted.hand.mean_mm);
        let taken = clip(seed, 0.0);
        assert!(taken.hand.mean_mm > without, "seed {seed} with every strip taken: mean {:.0} mm", taken.hand.mean_mm);
    }
}

#[test]
fn a_chest_narrower_than_the_square_shrinks_the_square_not_the_person() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |opening_floor: f64| {
        let config = TrackerConfig { opening_floor, ..TrackerConfig::default() };
        run_clip(1083, Gesture::LeftRaise, 5.0, config).unwrap().figures()
    };
    // Tuning seed 1083 of left-raise: 1.57 m tall, turned 33 degrees, 1.24
    // m away. With the left arm raised, the chest as seen is narrower than
    // the opening's square, which leaves nothing of the torso to fit: the
    // person was lost in a third of the frames.
    let shrunk = clip(TrackerConfig::default().opening_floor);
    assert!(shrunk.lost_share < 0.05, "lost {:.1} %", shrunk.lost_share * 100.0);
    assert!(shrunk.hand.mean_mm < 25.0, "mean {:.0} mm", shrunk.hand.mean_mm);
    let fixed = clip(1.0);
    assert!(fixed.lost_share > 0.2, "lost {:.1} %", fixed.lost_share * 100.0);
}

#[test]
fn the_wall_seen_between_the_person_and_a_cabinet_is_no_person() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |seed: u64, max_nearer_share: f64| {
        let config = TrackerConfig { max_nearer_share, ..TrackerConfig::default() };
        run_clip(seed, Gesture::LeaveBox, 5.0, config).unwrap().figures()
    };
    // Tuning seed 1215 of leave-box (3.2 m away): the person joined to a
    // cabinet is no surface of a person's size, and a piece of the wall
    // between them, cut out by their shadows, was taken for the person and
    // kept through the clip. (1467 and 1105 failed so too until their first
    // sight measured the shoulders below the far one's slope. In the first
    // three frames of 1215 the raised right hand touches the cabinet and
    // goes with it when the surface is cut: the hand is put at the elbow.)
    // Since the breadth is measured about the head's middle, the person is
    // found at first sight in 1215 even with the rule off (51 mm mean): the
    // rule's own proof is `grid`'s test of the wall between two surfaces.
    let found = clip(1215, TrackerConfig::default().max_nearer_share);
    assert!(found.hand.mean_mm < 60.0, "mean {:.0} mm", found.hand.mean_mm);
    assert!(found.lost_share < 0.15, "lost {:.1} %", found.lost_share * 100.0);
}

#[test]
fn hands_held_before_the_face_are_hands_not_head() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seeds 1036 and 1017 of two-hand-rotate (1.9 and 1.5 m away):
    // both hands held up before the face, where everything above the
    // shoulders' middle was taken for the head and left out of the limbs;
    // a hand was put at a fold across the belly instead (46.0 / 215.8 mm
    // and 39.2 / 161.8 mm mean / p95). Cells well before the head's depth
    // are limb.
    for seed in [1036, 1017] {
        let f = run_clip(seed, Gesture::TwoHandRotate, 5.0, TrackerConfig::default()).unwrap().figures();
        assert!(
            f.hand.mean_mm < 25.0 && f.hand.p95_mm < 40.0,
            "seed {seed}: {:.1} / {:.1} mm",
            f.hand.mean_mm,
            f.hand.p95_mm
        );
    }
}

#[test]
fn a_turned_persons_breadth_is_measured_about_the_middle_of_their_head() {
    use crate::kinect::population::draw;
    use crate::kinect::synthetic::{Gesture, Subject};
    // Tuning seeds of left-raise 1.3-1.7 m away and turned 24-33°, the
    // right hand held before the chest: its arm hides a side of the chest,
    // and the torso's cells lean to the other. Walked out from their
    // median, the breadth at first sight was 0.62-0.72 of the true one;
    // from the head's middle, over the spine, it is 0.92-0.97.
    for seed in [1023, 1052, 1061, 1120] {
        let (config, _) = draw(seed, Gesture::LeftRaise, 5.0);
        let s = Subject::new(Gesture::LeftRaise, config).unwrap();
        let mut t = Tracker::new(TrackerConfig::default());
        let (frame, truth, _) = s.render_seen(0);
        let b = t.track_with(&frame, &s.intrinsics).expect("the person is found at first sight");
        let ratio = b.shoulder_width_mm / truth.shoulder_width();
        assert!((0.85..1.15).contains(&ratio), "seed {seed}: breadth {ratio:.2} of the true one");
    }
}

#[test]
fn an_arm_lying_against_a_cabinets_side_is_cut_from_it() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |grazing_ratio: f64| {
        let config = TrackerConfig { grazing_ratio, ..TrackerConfig::default() };
        run_clip(1342, Gesture::LeaveBox, 5.0, config).unwrap().figures()
    };
    // Tuning seed 1342 of leave-box: 3 m away, 320x240, a cabinet nearer
    // the camera beside the person, its side seen past its front. The left
    // arm, lowered, lies along that side, and the person and the cabinet
    // are one surface with nothing thin between them to cut: the person was
    // lost from the moment the hands came down (70 % of hand-frames).
    let cut = clip(TrackerConfig::default().grazing_ratio);
    assert!(cut.hand.mean_mm < 40.0, "mean {:.0} mm", cut.hand.mean_mm);
    assert!(cut.lost_share < 0.05, "lost {:.1} %", cut.lost_share * 100.0);
    let joined = clip(f64::INFINITY);
    assert!(joined.lost_share > 0.5, "with the side not cut: lost {:.1} %", joined.lost_share * 100.0);
}

#[test]
fn a_person_near_and_turned_is_measured_below_the_slope_of_their_far_shoulder() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seeds 1144 (1.28 m away, turned 31°) and 1105 (1.35 m) of
    // leave-box: the rows just under the top of the shoulders run along the
    // far shoulder's slope from the neck, the breadth measured there was
    // under any adult's, and the person was not seen until their hands came
    // down (46.7 % and 26.1 % of hand-frames lost).
    for seed in [1144, 1105] {
        let clip = run_clip(seed, Gesture::LeaveBox, 5.0, TrackerConfig::default()).unwrap().figures();
        assert!(clip.lost_share < 0.05, "seed {seed}: lost {:.1} %", clip.lost_share * 100.0);
        assert!(clip.hand.mean_mm < 40.0, "seed {seed}: mean {:.0} mm", clip.hand.mean_mm);
    }
}

#[test]
fn a_hand_hanging_against_both_legs_is_no_leg() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seed 1150 of right-sweep: 3.3 m away, 640x480, the left hand
    // hanging against the legs, which the image's bottom edge cuts at
    // different heights. Cutting the lower leg left the other joined to the
    // arm, and the hand was put at its far end, on the legs (92.5 mm mean,
    // 10 % of the hand-frames lost).
    let clip = run_clip(1150, Gesture::RightSweep, 5.0, TrackerConfig::default()).unwrap().figures();
    assert!(clip.hand.mean_mm < 60.0, "mean {:.0} mm", clip.hand.mean_mm);
    assert!(clip.lost_share < 0.02, "lost {:.1} %", clip.lost_share * 100.0);
}

#[test]
fn an_arm_hanging_a_little_off_its_shoulder_is_still_that_arm() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |seed: u64, gesture: Gesture, attach: f64| {
        let config = TrackerConfig { attach, ..TrackerConfig::default() };
        run_clip(seed, gesture, 5.0, config).unwrap().figures()
    };
    let attach = TrackerConfig::default().attach;
    // Tuning seed 1597 of right-sweep (1.21 m, turned 30 degrees): the
    // hanging left arm's nearest cell lies 91 mm from its shoulder joint,
    // 0.26 of the shoulder-joint distance (a deltoid's thickness over the
    // joint). Free of both shoulders it showed no hand of its own, so the
    // right forearm held out at the camera, cut from its upper arm by a
    // depth jump, went to it at first sight, and the hands stayed swapped.
    // Seed 1003 of left-raise (2.88 m) lost its left arm the same way.
    for (seed, gesture, within, without) in
        [(1597, Gesture::RightSweep, 30.0, 300.0), (1003, Gesture::LeftRaise, 40.0, 60.0)]
    {
        let held = clip(seed, gesture, attach);
        assert!(held.hand.mean_mm < within, "seed {seed}: mean {:.0} mm", held.hand.mean_mm);
        let strict = clip(seed, gesture, 0.25);
        assert!(strict.hand.mean_mm > without, "seed {seed} attached within 0.25: mean {:.0} mm", strict.hand.mean_mm);
    }
}

#[test]
fn a_person_joined_to_the_cabinet_they_stand_by_is_still_where_they_were() {
    use crate::kinect::population::draw;
    use crate::kinect::synthetic::{Gesture, Subject};
    // Tuning seed 1439 of leave-box: 2.78 m away, turned 33 degrees, a
    // cabinet beside them. In frame 6 the person's surface, cut from the
    // room, still holds the cabinet, and its middle lies 808 mm from the
    // torso found in frame 5: taken for someone else's place, no surface
    // was tried and the person was lost.
    let found = |still_there_mm: f64| {
        let (config, _) = draw(1439, Gesture::LeaveBox, 5.0);
        let s = Subject::new(Gesture::LeaveBox, config).unwrap();
        let mut t = Tracker::new(TrackerConfig { still_there_mm, ..TrackerConfig::default() });
        (0..s.len()).map(|i| t.track_with(&s.render_seen(i).0, &s.intrinsics).is_some()).collect::<Vec<bool>>()
    };
    let frames = found(TrackerConfig::default().still_there_mm);
    let first = frames.iter().position(|&f| f).expect("the person is found");
    assert!(frames[first..].iter().all(|&f| f), "lost after the first sight: {frames:?}");
    assert!(!found(0.0)[6], "frame 6 found by its middle alone");
}

#[test]
fn a_forearm_between_the_person_and_a_cabinet_is_not_refused_with_it() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    let clip = |before_refused_mm: f64| {
        let config = TrackerConfig { before_refused_mm, ..TrackerConfig::default() };
        run_clip(1477, Gesture::LeaveBox, 5.0, config).unwrap().figures()
    };
    // Tuning seed 1477 of leave-box: 2.76 m away, turned 26 degrees, a
    // cabinet beside them. The left hand drops to hang between the hip and
    // the cabinet, 150 mm before the cabinet's face; the opening joins the
    // forearm to the cabinet's piece, which is refused as no torso, and
    // the forearm went with it: the left hand was lost for the last four
    // frames.
    let kept = clip(TrackerConfig::default().before_refused_mm);
    assert_found("1477", &kept, 0.04, 30.0);
    let refused = clip(f64::INFINITY);
    assert!(refused.lost_share > 0.1, "with the forearm refused: lost {:.3}", refused.lost_share);
}

#[test]
fn a_person_behind_the_cabinet_joined_to_them_is_looked_for_at_their_own_depth() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seed 1307 of left-raise: 2.70 m away, turned 30 degrees, a
    // cabinet 500 mm nearer beside them, joined to them through its side
    // seen edge-on. The cabinet holds most of the surface and set the depth
    // the torso was looked for at: the torso found was the cabinet's face,
    // with no head, and the person was never found.
    let clip = run_clip(1307, Gesture::LeftRaise, 5.0, TrackerConfig::default()).unwrap().figures();
    assert!(clip.lost_share < 0.5, "lost {:.3}", clip.lost_share);
    assert!(clip.torso_mean_mm < 80.0, "torso {:.0} mm", clip.torso_mean_mm);
    assert!(clip.hand.mean_mm < 30.0, "hand mean {:.0} mm", clip.hand.mean_mm);
}

#[test]
fn a_cabinet_cut_by_the_images_top_gives_way_to_a_person_whose_head_shows() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seed 1377 of hands-cross: 1.72 m away, a cabinet 300 mm nearer
    // beside them, its top out of the image. At first sight the nearer
    // surface is tried first, and the cabinet's slanted top, cut by the
    // image's top, passed for a neck leaving it: the cabinet was tracked
    // for the whole clip, a metre from the person.
    let clip = run_clip(1377, Gesture::HandsCross, 5.0, TrackerConfig::default()).unwrap().figures();
    assert!(clip.torso_mean_mm < 100.0, "torso {:.0} mm", clip.torso_mean_mm);
    assert_found("1377", &clip, 0.05, 30.0);
}

#[test]
fn a_cabinets_top_face_seen_from_above_is_no_head_at_first_sight() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seeds 1566 of hands-cross (1.37 m away) and 1533 of
    // right-sweep (1.29 m), a cabinet nearer than the person beside them:
    // its top face, seen from above and cut by the image's side, showed
    // 0.004-0.007 m² over its middle, rising 0.24 and 0.16 of the measured
    // breadth above the "shoulders", and the cabinet was taken for the
    // person for the whole clip, 0.7 m from them.
    let clip = |seed: u64, g: Gesture, first_head_rise: f64| {
        let config = TrackerConfig { first_head_rise, ..TrackerConfig::default() };
        run_clip(seed, g, 5.0, config).unwrap().figures()
    };
    for (seed, g) in [(1566, Gesture::HandsCross), (1533, Gesture::RightSweep)] {
        let found = clip(seed, g, TrackerConfig::default().first_head_rise);
        assert!(found.torso_mean_mm < 100.0, "{seed}: torso {:.0} mm", found.torso_mean_mm);
        assert_found(&seed.to_string(), &found, 0.05, 30.0);
        let cabinet = clip(seed, g, 0.0);
        assert!(cabinet.torso_mean_mm > 300.0, "{seed}: with any rise, torso {:.0} mm", cabinet.torso_mean_mm);
    }
}

#[test]
fn a_person_joined_to_a_cabinet_into_a_surface_of_a_persons_size_is_cut_from_it() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seeds 1157 of rest-thigh (2.29 m away, the left hand resting
    // by the thigh against a cabinet's face at the person's depth) and 1407
    // of hands-cross (2.00 m): the person and the cabinet are one surface of
    // 1.0-1.7 m², within a person's size, and refused as one (the torso's
    // middle third lies on the cabinet). Cut where it is thin, the person
    // is found; the resting hand the cut takes with the cabinet is lost,
    // not put where the cut ends its arm (that was 118 mm mean in 1157).
    let clip = |seed: u64, g: Gesture, max_alone_area_m2: f64| {
        let config = TrackerConfig { max_alone_area_m2, ..TrackerConfig::default() };
        run_clip(seed, g, 5.0, config).unwrap().figures()
    };
    for (seed, g, most) in [(1157, Gesture::RestThigh, 0.7), (1407, Gesture::HandsCross, 0.05)] {
        let cut = clip(seed, g, TrackerConfig::default().max_alone_area_m2);
        assert_found(&seed.to_string(), &cut, most, 30.0);
        let whole = clip(seed, g, f64::INFINITY);
        assert!(whole.lost_share > cut.lost_share + 0.1, "{seed}: uncut, lost {:.3}", whole.lost_share);
    }
    // Front-torso 1577 (2.27 m): the left hand hanging by the cabinet went
    // with a thin piece the cut left apart, and was put 150-330 mm high
    // (56 mm mean) until a hand bordering any surface not the person's
    // was lost too.
    let cut = clip(1577, Gesture::FrontTorso, TrackerConfig::default().max_alone_area_m2);
    assert_found("1577", &cut, 0.25, 35.0);
}

#[test]
fn a_waist_narrower_than_the_opening_is_torso_not_a_limb() {
    use crate::kinect::population::run_clip;
    use crate::kinect::synthetic::Gesture;
    // Tuning seed 1119 of left-raise (1.79 m away, 1.56 m tall, turned 18°,
    // joined to a cabinet beside her): her waist as seen is narrower than
    // the opening's square, which cut the torso in two there. The band
    // between the pieces became a limb; where a depth step cut the raised
    // forearm from its upper arm, the band went to the left arm for want of
    // a hand of its own, and the left hand was put at the right hip (136 mm
    // mean with the surface cut from the cabinet, before the waist was
    // given back to the torso).
    let f = run_clip(1119, Gesture::LeftRaise, 5.0, TrackerConfig::default()).unwrap().figures();
    assert_found("1119", &f, 0.25, 20.0);
}
