//! The tracker's tuning: every threshold and ratio the steps in
//! `tracker` use, with what each is for and the anthropometry behind it.

/// Tuning of the tracker; the defaults are adults 1-3.5 m from a Kinect v1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerConfig {
    /// Readings beyond this are background.
    pub max_range_mm: f64,
    /// Depth jump (plus 2 % of depth) that still joins neighbouring cells.
    pub continuity_mm: f64,
    /// Smallest surface taken for a person (a torso is about 0.17 m²).
    pub min_person_area_m2: f64,
    /// Largest: walls and floors are bigger than anyone's front.
    pub max_person_area_m2: f64,
    /// Larger surfaces (up to this) are cut where they are thin, in case a
    /// person is joined to a cabinet they touch.
    pub max_split_area_m2: f64,
    /// The most a person alone shows (1.95 m tall, arms out, a box held,
    /// is about 0.8 m²): a surface of a person's size larger than this,
    /// refused as one, is cut as the larger ones are.
    pub max_alone_area_m2: f64,
    /// Parts narrower than about twice this are thin (arms, hands, a neck).
    pub split_mm: f64,
    /// A surface whose depth rises more than this many cells' breadth per
    /// cell (2.5: turned more than 68° from the camera, as a cabinet's side
    /// seen past its front) holds no part of a cut's cores: an arm lying
    /// against it is cut from it as if it were thin.
    pub grazing_ratio: f64,
    /// Narrowest shoulders for a first sight on a piece cut from a larger
    /// surface (bideltoid breadth is over 400 mm in 95 % of adult women).
    pub min_cut_span_mm: f64,
    /// Widths across the shoulders accepted for a person.
    pub shoulder_span_mm: (f64, f64),
    /// Half-thickness of the first torso-depth band around the person's median depth.
    pub torso_band_mm: f64,
    /// Half-thickness of the band about the fitted torso plane.
    pub plane_band_mm: f64,
    /// Half-side of the opening square; wider than an arm's and a head's half-width.
    pub opening_mm: f64,
    /// And at most this share of the breadth across the shoulders of the
    /// person found lately, as seen (narrower when turned).
    pub opening_share: f64,
    /// Where the square leaves no torso to fit (a chest narrower than it), it
    /// shrinks a cell at a time, down to this share of its half-side.
    pub opening_floor: f64,
    /// The opening bridges a hole (a projector shadow, dropped pixels)
    /// between torso-depth cells whose depths differ by less than this; a
    /// shadow between the hip and an arm hanging beside it at another
    /// depth is not bridged (infinite: every hole is).
    pub shadow_step_mm: f64,
    /// The part averaged for the torso's centre line reaches this many shoulder breadths below its top.
    pub torso_window: f64,
    /// Mid-chest lies this many shoulder breadths below the top of the shoulders
    /// (the shoulders' top about 0.84 H and mid-chest 0.72 H in adults, bideltoid breadth about 0.26 H).
    pub torso_drop: f64,
    /// The torso centre lies this many shoulder breadths behind its visible front
    /// (chest depth is about 0.45 of bideltoid breadth).
    pub torso_depth: f64,
    /// Shoulder-joint distance over the width across the shoulders
    /// (biacromial over bideltoid breadth is about 0.8 in adults).
    pub shoulder_joint_ratio: f64,
    /// Shoulder joints lie this many shoulder breadths below the top of the shoulders.
    pub shoulder_drop: f64,
    /// Depth of the cap at a limb's end that is averaged into the hand.
    pub hand_cap_mm: f64,
    /// Distance from the cap's centroid back along the limb to the hand's centre.
    pub hand_centre_mm: f64,
    /// Depth from the visible front of a hand to its centre (an adult hand is about 60 mm thick).
    pub hand_depth_mm: f64,
    /// A limb whose end is nearer its shoulder than this is no arm.
    pub min_reach_mm: f64,
    /// Smaller pieces are noise (a hand seen end-on covers about 8000 mm²).
    pub min_limb_area_mm2: f64,
    /// The widest part of a limb before the person across which the person's
    /// surface behind it is still one (a forearm with its projector shadow).
    pub bridge_mm: f64,
    /// Larger pieces are no limb (both arms of a tall, bulky person held out cover about 0.2 m²).
    pub max_limb_area_m2: f64,
    /// A piece apart from the person's surface, longer than 150 mm, narrower
    /// than this many cells on average and reaching further in depth than
    /// across, is a surface seen edge-on (a cabinet's side), not an arm.
    pub strip_cells: f64,
    /// A head above the shoulders covers at least this much (m²), unless it leaves the image.
    pub min_head_area_m2: f64,
    /// At first sight a head that shows rises at least this far above the
    /// shoulders' top, in their breadths (head and neck rise about 0.6; a
    /// cabinet's top face seen from above rose 0.04-0.24 where a head would be).
    pub first_head_rise: f64,
    /// The farthest a hand's centre gets from its shoulder joint, in shoulder-joint distances
    /// (arm length is about 0.36 H and biacromial breadth 0.21-0.24 H, so about 1.6, up to 2.1).
    pub max_reach: f64,
    /// How far a hand may have moved since the last frame, where both hands share one piece.
    pub hand_follow_mm: f64,
    /// Weight of the depth before the torso's front in a limb point's distance along the arm.
    pub ahead_weight: f64,
    /// Share of the path through the limb, over the straight line from the
    /// shoulder, in a limb point's distance along the arm: a bent arm's hand
    /// (raised above the elbow) lies farther along it than the elbow, while
    /// a path winding through noise does not make a far end of its own.
    pub bend_weight: f64,
    /// A limb piece whose nearest cell lies within this many shoulder-joint
    /// distances of one shoulder joint (and 40 mm nearer it than the other)
    /// is attached to that shoulder: the upper arm's root, about a deltoid's
    /// thickness from the joint.
    pub attach: f64,
    /// A piece free of both shoulders is a forearm when it begins within this many
    /// shoulder-joint distances of one (an upper arm hanging against the torso
    /// merges with it, far away, and the forearm begins at the elbow, about 0.8 of them down).
    pub free_forearm: f64,
    /// A surface with a cell this near the torso found lately is where the
    /// person was, though its middle is far from theirs (a cabinet they stand
    /// by joined to them); the torso's centre lies about 100 mm behind the chest.
    pub still_there_mm: f64,
    /// Cells this far before the face (a plane fitted through it) of a piece
    /// refused as a cabinet's, at the torso's depth and within
    /// `hand_follow_mm` of where a hand is expected, are no part of it: a
    /// forearm hanging between the person and the cabinet, merged with it by
    /// the opening.
    pub before_refused_mm: f64,
    /// A surface whose edge meets nearer surfaces (past a shadow up to 4
    /// cells wide) along more than this share of it is background seen
    /// between them, no person (a person's edge meets what is behind them).
    pub max_nearer_share: f64,
    /// A surface is no person when the band beside its head holds more than
    /// this share of the cells over its middle.
    pub wide_top: f64,
    /// Torso cells this far (plus 1 % of depth) before the quadric through the torso are a limb held against it.
    pub against_chest_mm: f64,
    /// Radius about a hand's expected place, in the body's shoulder-joint
    /// distances (0.3 is about half a hand's length: a hand is about 0.11 H
    /// long, the shoulder joints 0.21-0.24 H apart).
    pub expected_hand: f64,
    /// Within that radius, this share of the step before the quadric
    /// (`against_chest_mm` plus 1 % of depth) is enough for a limb.
    pub against_hand: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            max_range_mm: 4200.0,
            continuity_mm: 60.0,
            min_person_area_m2: 0.08,
            max_person_area_m2: 1.8,
            max_split_area_m2: 30.0,
            max_alone_area_m2: 1.0,
            split_mm: 60.0,
            grazing_ratio: 2.5,
            min_cut_span_mm: 330.0,
            shoulder_span_mm: (250.0, 800.0),
            torso_band_mm: 170.0,
            plane_band_mm: 150.0,
            opening_mm: 115.0,
            opening_share: 0.35,
            opening_floor: 0.66,
            shadow_step_mm: 60.0,
            torso_window: 1.3,
            torso_drop: 0.46,
            torso_depth: 0.23,
            shoulder_joint_ratio: 0.77,
            shoulder_drop: 0.1,
            hand_cap_mm: 40.0,
            hand_centre_mm: 33.0,
            hand_depth_mm: 30.0,
            min_reach_mm: 180.0,
            min_limb_area_mm2: 3500.0,
            max_limb_area_m2: 0.25,
            strip_cells: 2.5,
            bridge_mm: 160.0,
            min_head_area_m2: 0.004,
            first_head_rise: 0.3,
            max_reach: 2.45,
            hand_follow_mm: 200.0,
            ahead_weight: 1.0,
            bend_weight: 0.3,
            attach: 0.3,
            free_forearm: 1.3,
            still_there_mm: 250.0,
            before_refused_mm: 75.0,
            max_nearer_share: 0.75,
            wide_top: 0.3,
            against_chest_mm: 50.0,
            expected_hand: 0.3,
            against_hand: 0.5,
        }
    }
}
