//! The synthetic subject's tests: arm lengths in every gesture, the kiosk's raise-then-lower script, the ideal render, a turned subject's truth on its image, the sensor model.

use super::*;

#[test]
fn arms_keep_their_length_in_every_gesture() {
    let p = Physique::REFERENCE;
    for g in Gesture::ALL.into_iter().chain(Gesture::SCRIPTS) {
        for i in 0..40 {
            let j = truth_at(g, i as f64 * 0.1, 2000.0);
            for (side, (s, e, h)) in
                [(j.right_shoulder, j.right_elbow, j.right_hand), (j.left_shoulder, j.left_elbow, j.left_hand)]
                    .into_iter()
                    .enumerate()
            {
                assert!(((e - s).length() - p.upper_arm[side]).abs() < 1e-6, "{g:?} t {i}: upper arm");
                assert!(((h - e).length() - p.forearm[side]).abs() < 1e-6, "{g:?} t {i}: forearm, hand out of reach");
            }
            assert!(
                j.right_hand.x < j.left_hand.x || matches!(g, Gesture::RightSweep | Gesture::HandsCross),
                "{g:?}: the right hand is at smaller x"
            );
        }
    }
    // The crossing gesture really crosses.
    let mid = truth_at(Gesture::HandsCross, 2.0, 2000.0);
    assert!(mid.right_hand.x > mid.left_hand.x + 200.0, "{mid:?}");
}

#[test]
fn raise_then_lower_strokes_at_a_only_while_the_left_hand_is_up() {
    let sw = 2.0 * Physique::REFERENCE.shoulder_half;
    let (mut raised, mut at_b) = (0, 0);
    for i in 0..300 {
        let t = i as f64 / 30.0;
        let j = truth_at(Gesture::RaiseThenLower, t, 2000.0);
        let above = (j.left_hand.y - j.left_shoulder.y) / sw;
        // The right hand's place across the body, in shoulder widths from the torso.
        let across = (j.right_hand.x - j.torso.x) / sw;
        if above > 0.0 {
            raised += 1;
            assert!((1.5..4.0).contains(&t), "raised at {t} s");
            assert!((across - 0.35).abs() < 0.1, "the right hand at A while raised ({t} s): {across}");
        }
        if !(1.0..5.0).contains(&t) {
            at_b += 1;
            assert!(across < -0.4 && above < -0.5, "at B with the left hand down ({t} s): {across}, {above}");
        }
    }
    assert!(raised > 45 && at_b > 150, "{raised} raised, {at_b} at B");
    // The lift's right hand goes from half a shoulder width below the chest to above it.
    let ys: Vec<f64> = (0..120)
        .map(|i| truth_at(Gesture::RightLift, i as f64 / 30.0, 2000.0))
        .map(|j| j.right_hand.y - j.torso.y)
        .collect();
    let (lo, hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &y| (a.0.min(y), a.1.max(y)));
    assert!(lo < -0.4 * sw && hi > 0.4 * sw, "{lo} {hi}");
    assert_eq!(Gesture::parse("raise-then-lower").unwrap(), Gesture::RaiseThenLower);
    assert!(!Gesture::ALL.contains(&Gesture::RightLift), "not in the tracker's sets");
}

#[test]
fn ideal_render_shows_the_torso_at_its_depth() {
    let cfg = SubjectConfig { sensor: SensorModel::IDEAL, ..SubjectConfig::default() };
    let s = Subject::new(Gesture::LeaveBox, cfg).unwrap();
    let (f, truth) = s.render(60);
    // Hands are down: the pixel at the torso centre sees the torso front (110 mm before the centre).
    let (px, py) = s.intrinsics.project(truth.torso);
    let d = f.at(px as u32, py as u32) as f64;
    assert!((d - (truth.torso.z - 110.0)).abs() < 3.0, "torso front at {d}, truth {}", truth.torso.z);
    // A corner sees the wall or the floor, far behind.
    assert!(f.at(2, 2) as f64 > 3000.0);
    // The hand in front of the body at frame 0 is nearer than the torso.
    let (f0, t0, seen) = s.render_seen(0);
    let (hx, hy) = s.intrinsics.project(t0.right_hand);
    let dh = f0.at(hx as u32, hy as u32) as f64;
    assert!((dh - (t0.right_hand.z - 50.0)).abs() < 3.0, "hand front {dh}, truth {}", t0.right_hand.z);
    assert!(seen.left && seen.right);
}

#[test]
fn a_turned_tilted_subject_keeps_its_truth_on_its_image() {
    let placement =
        Placement { yaw_deg: 30.0, offset: 400.0, tilt_deg: 8.0, camera_height: 1400.0, ..Placement::REFERENCE };
    let cfg = SubjectConfig { sensor: SensorModel::IDEAL, placement, ..SubjectConfig::default() };
    let s = Subject::new(Gesture::TwoHandRotate, cfg).unwrap();
    let (f, truth, seen) = s.render_seen(10);
    assert!(seen.left && seen.right);
    for hand in [truth.left_hand, truth.right_hand] {
        let (x, y) = s.intrinsics.project(hand);
        let d = f.at(x as u32, y as u32) as f64;
        assert!((d - (hand.z - 50.0)).abs() < 15.0, "the hand's front at {d}, its centre at {}", hand.z);
    }
    // Turned by +30 degrees the left shoulder is farther than the right.
    assert!(truth.left_shoulder.z > truth.right_shoulder.z + 150.0, "{truth:?}");
    // A hand hidden behind the body is not seen.
    let behind = Placement { yaw_deg: 80.0, ..Placement::REFERENCE };
    let s = Subject::new(Gesture::RightSweep, SubjectConfig { placement: behind, ..cfg }).unwrap();
    let (_, _, seen) = s.render_seen(0);
    assert!(!seen.left, "the far hand of a body turned side-on is hidden");
}

#[test]
fn sensor_model_quantizes_and_leaves_holes() {
    let s = Subject::new(Gesture::RightSweep, SubjectConfig::default()).unwrap();
    let (f, _) = s.render(3);
    let holes = f.depth.iter().filter(|&&d| d == 0).count();
    assert!(holes > 100 && holes < 10_000, "holes {holes}");
    // Depth values near 2 m fall on disparity steps about 12 mm apart.
    let mut near2m: Vec<u16> = f.depth.iter().cloned().filter(|&d| (1850..2150).contains(&d)).collect();
    near2m.sort();
    near2m.dedup();
    assert!(near2m.len() < 40, "{} distinct values near 2 m", near2m.len());
    // Same seed, same frame.
    assert_eq!(s.render(3).0, f);
}
