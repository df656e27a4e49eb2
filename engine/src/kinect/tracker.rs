//! Torso and hand tracking from one depth frame, without NiTE: find the
//! person (a person-sized surface with a narrow head above its shoulders,
//! at first sight one rising well above them, standing before what is
//! around it, the one tracked before if it is still there, by its middle or
//! a cell at their torso's place; one surface though a forearm held across
//! it cuts it in two; when none is, a larger surface cut where it is thin,
//! as a person joined to a cabinet they touch (also one of a person's size
//! refused as one, and then a hand where it was cut is lost), or along a
//! cabinet's side seen at a grazing angle; a first sight whose head only
//! leaves the image gives way to one whose head shows), take the part at
//! torso depth (the surface's middle depth, or, where a cabinet joined to
//! the person holds most of it, the depth of the rest) and open it with a
//! square wider than an arm and a head (what survives is the torso, with
//! the rows across a waist narrower than the square; a piece
//! with nothing of the person above it, or a top as wide as itself, is a
//! cabinet they touch and is dropped, less a forearm standing before its
//! face where a hand is expected), fit the torso's front plane
//! (its turn and the camera's tilt) and a quadric through it (what stands
//! before the curved chest is a hand held against it, and by a smaller step
//! where a hand's track expects one), and treat every other part of the
//! person (arms beside the body, arms and hands in front of it, what stands
//! before the torso in the ring about it) as limbs, less the legs they touch,
//! each cut limb in its pieces: each limb goes to an arm and each arm's hand
//! is its far end (`hands`: by the shoulder a limb is attached to, else by
//! where each hand's track expects it, else to the arm that shows no hand of
//! its own).
//!
//! Every body measure is a ratio of the person's own shoulder breadth, as
//! anthropometry gives it, so that no constant belongs to one build. The
//! body found in the last few frames vouches for the person: their breadth
//! is kept through a frame that cannot measure it, and a frame whose head is
//! hidden (hands raised before it) does not lose them while the torso is
//! where theirs was. What cannot be seen is reported as lost (`None`),
//! never predicted: hands' tracks only decide which arm a piece is.

use glam::DVec3;

use super::fit::{fit_plane, fit_quadric, levelling, quadric_z};
use super::frame::{DepthFrame, Intrinsics};
use super::grid::{self, Grid};
use super::hands::{Arms, HandTrack, Limb};
use super::pose::{Body, Hand};
use super::segment::{cut_leg, fill_waist, floor_plane, open_torso, open_torso_split, pieces, torso_pieces};

mod config;
mod surfaces;
pub use config::TrackerConfig;
use surfaces::{at_cut, blob_sums, Blob};

/// The tracker with its scratch buffers (reused between frames), the
/// estimate of the vertical (the camera does not move), and the previous
/// body, used to keep the person and to tell which hand is which when a
/// hand floats free of both arms.
pub struct Tracker {
    pub config: TrackerConfig,
    grid: Grid,
    /// Grid points in the levelled frame (y along the vertical).
    q: Vec<DVec3>,
    labels: Vec<u32>,
    person_labels: Vec<u32>,
    stack: Vec<usize>,
    mask: Vec<bool>,
    torso: Vec<bool>,
    tmp: Vec<bool>,
    table: Vec<u32>,
    floor: Vec<bool>,
    in_person: Vec<bool>,
    /// Cells that may be a hand the ring about the torso cut away, and their pieces.
    ahead: Vec<bool>,
    /// Torso cells found to stand before the quadric through it.
    carved: Vec<bool>,
    ahead_labels: Vec<u32>,
    /// The vertical in camera coordinates, smoothed over frames.
    up: Option<DVec3>,
    /// The last body found, and how many frames ago.
    previous: Option<(Body, u32)>,
    /// Each hand's track (right, left), camera mm.
    tracks: [Option<HandTrack>; 2],
    /// Where the person's torso was last seen, and how many frames ago.
    last_torso: Option<(DVec3, u32)>,
    refusals: Vec<&'static str>,
    /// Whether the surface being tried was cut from a larger one, and
    /// from one of a person's size (refused as one).
    cut_piece: bool,
    cut_alone: bool,
    /// Whether the last body found showed no head but where it leaves the image.
    head_at_edge: bool,
}

/// Frames (about a second) a person's place is kept for them while they are not found.
const MEMORY_FRAMES: u32 = 30;

/// Frames a body found before still vouches for a person at its place: their
/// breadth is kept, and a frame that hides their head or the top of their
/// shoulders (hands raised before them) does not lose them.
const BODY_MEMORY: u32 = 3;

impl Tracker {
    pub fn new(config: TrackerConfig) -> Tracker {
        Tracker {
            config,
            grid: Grid::new(),
            q: Vec::new(),
            labels: Vec::new(),
            person_labels: Vec::new(),
            stack: Vec::new(),
            mask: Vec::new(),
            torso: Vec::new(),
            tmp: Vec::new(),
            table: Vec::new(),
            floor: Vec::new(),
            in_person: Vec::new(),
            ahead: Vec::new(),
            carved: Vec::new(),
            ahead_labels: Vec::new(),
            up: None,
            previous: None,
            tracks: [None, None],
            last_torso: None,
            refusals: Vec::new(),
            cut_piece: false,
            cut_alone: false,
            head_at_edge: false,
        }
    }

    /// Tracks one frame with the Kinect v1 camera model.
    pub fn track(&mut self, frame: &DepthFrame) -> Option<Body> {
        let k = Intrinsics::kinect_v1(frame.width, frame.height);
        self.track_with(frame, &k)
    }

    /// Why the surfaces tried in the last frame were not taken for a person, in order (for reports).
    pub fn refusals(&self) -> &[&'static str] {
        &self.refusals
    }

    fn refuse(&mut self, why: &'static str) -> Option<Body> {
        self.refusals.push(why);
        None
    }

    pub fn track_with(&mut self, frame: &DepthFrame, k: &Intrinsics) -> Option<Body> {
        let body = self.track_inner(frame, k);
        self.previous = match (body, self.previous) {
            (Some(b), _) => Some((b, 0)),
            (None, Some((b, age))) if age < BODY_MEMORY => Some((b, age + 1)),
            _ => None,
        };
        let seen = [body.and_then(|b| b.right), body.and_then(|b| b.left)].map(|h| h.map(|h| h.position));
        self.tracks = [HandTrack::update(self.tracks[0], seen[0]), HandTrack::update(self.tracks[1], seen[1])];
        self.last_torso = match (body, self.last_torso) {
            (Some(b), _) => Some((b.torso, 0)),
            (None, Some((t, age))) => Some((t, age.saturating_add(1))),
            (None, None) => None,
        };
        body
    }

    fn track_inner(&mut self, frame: &DepthFrame, k: &Intrinsics) -> Option<Body> {
        let c = self.config;
        self.refusals.clear();
        if frame.depth.len() != (frame.width * frame.height) as usize || frame.width < 16 || frame.height < 16 {
            return self.refuse("a frame whose pixels do not match its size");
        }
        self.grid.fill(frame, k, c.max_range_mm);
        let (w, h) = (self.grid.w, self.grid.h);
        let n = w * h;

        // 1. Floor cells are left out first, or the feet would join the person
        //    to the floor and the room; the floor also gives the vertical.
        let plane = floor_plane(&self.grid);
        if let Some((nrm, _)) = plane {
            self.up = Some(match self.up {
                Some(u) => (u * 0.8 + nrm * 0.2).normalize(),
                None => nrm,
            });
        }
        let g = &self.grid;
        self.floor.clear();
        self.floor
            .extend((0..n).map(|i| g.z[i] > 0.0 && plane.is_some_and(|(nrm, d)| (nrm.dot(g.p[i]) + d).abs() < 50.0)));
        self.mask.clear();
        self.mask.extend((0..n).map(|i| g.z[i] > 0.0 && !self.floor[i]));
        let sizes = grid::components(w, h, &self.mask, &g.z, c.continuity_mm, &mut self.labels, &mut self.stack);
        // The person's surface cut by a forearm across it is still one surface.
        let cell_1m = g.cell_mm(k, 1000.0);
        let sizes = grid::bridge_occluders(
            w,
            h,
            &self.mask,
            &g.z,
            c.continuity_mm,
            c.bridge_mm,
            cell_1m,
            &mut self.labels,
            &sizes,
        );
        let mut sizes = sizes;
        let mut blobs = blob_sums(g, k, &self.labels, sizes.len());
        // The person seen lately: other surfaces are not taken for them until
        // they have been gone a while.
        let prev = self.last_torso.filter(|&(_, age)| age <= MEMORY_FRAMES).map(|(t, _)| t);
        let mut cut_piece = vec![None; blobs.len()];
        let mut tried = vec![false; blobs.len()];
        for round in 0..2 {
            if round == 1 {
                // No person among the surfaces of a person's size: one may be
                // joined to a cabinet they touch (or through it to the wall)
                // into a surface too large, or into one refused that is larger
                // than a person alone. Cut those where they are thin.
                std::mem::swap(&mut self.labels, &mut self.person_labels);
                cut_piece = self.cut_thin(k, &blobs, &tried, &mut sizes);
                if cut_piece.iter().all(Option::is_none) {
                    break;
                }
                blobs = blob_sums(&self.grid, k, &self.labels, sizes.len());
            }
            // The person tracked before, if a surface is still where they were;
            // otherwise the nearest person-sized surface.
            let mut candidates: Vec<usize> = (0..blobs.len())
                .filter(|&l| round == 0 || cut_piece[l].is_some())
                .filter(|&l| blobs[l].area >= c.min_person_area_m2 && blobs[l].area <= c.max_person_area_m2)
                .collect();
            if let Some(t) = prev {
                // Still there: its middle near theirs, or (a cabinet they
                // touch joined to them draws the middle away) its surface
                // over the place of their torso.
                let g = &self.grid;
                let by_middle = |l: usize| (blobs[l].sum / blobs[l].count as f64 - t).length() < 800.0;
                let mut over = vec![false; blobs.len()];
                if candidates.iter().any(|&l| !by_middle(l)) {
                    for (i, &l) in self.labels.iter().enumerate() {
                        if l != u32::MAX
                            && (g.z[i] - t.z).abs() < c.still_there_mm
                            && (g.p[i] - t).length() < c.still_there_mm
                        {
                            over[l as usize] = true;
                        }
                    }
                }
                candidates.retain(|&l| by_middle(l) || over[l]);
            }
            let key = |l: usize| {
                let b = &blobs[l];
                match prev {
                    Some(t) => (b.sum / b.count as f64 - t).length(),
                    None => b.zsum / b.count as f64,
                }
            };
            candidates.sort_by(|&a, &b| key(a).total_cmp(&key(b)));
            std::mem::swap(&mut self.labels, &mut self.person_labels);
            self.cut_piece = round == 1;
            // A first sight whose head only leaves the image (a cabinet cut
            // by the image's top looks so) gives way to a surface whose head
            // shows.
            let mut by_edge = None;
            // A cabinet nearer or further than the person, joined to them,
            // may hold most of the surface and set its middle depth: where no
            // surface is a person at its middle depth, the person may stand
            // at the depth of the rest.
            let first: Vec<usize> = candidates.iter().take(4).copied().collect();
            if round == 0 {
                for &l in &first {
                    tried[l] = true;
                }
            }
            let mut rest = Vec::with_capacity(first.len());
            for step in 0..first.len() * 2 {
                let (cand, z) = match step.checked_sub(first.len()) {
                    None => {
                        let (at, other) = self.depths_of(k, first[step]);
                        rest.push(other.map(|z| (first[step], z)));
                        (first[step], at)
                    }
                    Some(j) => match rest[j] {
                        Some(t) => t,
                        None => continue,
                    },
                };
                self.cut_alone = cut_piece[cand] == Some(true);
                match self.person(k, cand, &blobs, plane, z) {
                    Some(body) if prev.is_none() && self.head_at_edge => {
                        by_edge.get_or_insert(body);
                    }
                    Some(body) => return Some(body),
                    None => {}
                }
            }
            if by_edge.is_some() {
                return by_edge;
            }
        }
        None
    }

    /// The body of component `person` (labels in `person_labels`), its torso
    /// looked for at depth `z_person`, if it is one.
    fn person(
        &mut self,
        k: &Intrinsics,
        person: usize,
        blobs: &[Blob],
        plane: Option<(DVec3, f64)>,
        z_person: f64,
    ) -> Option<Body> {
        let c = self.config;
        let g = &self.grid;
        let (w, h, n) = (g.w, g.h, g.w * g.h);
        let labels = &self.person_labels;
        let centre = blobs[person].sum / blobs[person].count as f64;
        // A person stands before what is around them; the wall seen between
        // a person and a cabinet meets them, nearer, all round.
        if grid::nearer_share(w, h, &g.z, labels, person as u32, c.continuity_mm, 4) > c.max_nearer_share {
            return self.refuse("nearer surfaces all round it");
        }

        // 2. The person: their own surface and the limb-sized pieces before
        //    it (a hand held out is often cut off by a depth jump), not the
        //    room or furniture beside them.
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for i in (0..n).filter(|&i| labels[i] == person as u32) {
            lo = lo.min(g.p[i]);
            hi = hi.max(g.p[i]);
        }
        let margin = DVec3::new(300.0, 300.0, 0.0);
        // A surface seen edge-on (a cabinet's side) breaks into strips a
        // cell or two wide, each cell a depth step from the next, reaching
        // further in depth than across: no arm is so narrow (one cut by the
        // image's edge still shows its breadth, one held at the camera is
        // broader than two cells).
        let strip = |b: &Blob| {
            let d = b.hi - b.lo;
            let length = d.x.max(d.y);
            let cell = (b.area * 1e6 / b.count as f64).sqrt();
            length > 150.0 && b.area * 1e6 / length < c.strip_cells * cell && d.z > 1.5 * d.x.min(d.y)
        };
        let near_piece = |l: usize| {
            let b = &blobs[l];
            let m = b.sum / b.count as f64;
            b.area < 0.12
                && !strip(b)
                && b.zsum / (b.count as f64) < z_person + 100.0
                && m.x > lo.x - margin.x
                && m.x < hi.x + margin.x
                && m.y > lo.y - margin.y
                && m.y < hi.y + margin.y
        };
        let near: Vec<bool> = (0..blobs.len()).map(|l| l == person || near_piece(l)).collect();
        // The person's own surface: their piece, and the near pieces at its
        // depth that a forearm held across the chest cut from it (the head
        // and the top of the shoulders above the arm, the hips below it).
        let same: Vec<bool> = (0..blobs.len())
            .map(|l| {
                l == person || (near[l] && (blobs[l].zsum / blobs[l].count as f64 - z_person).abs() < c.torso_band_mm)
            })
            .collect();
        let floor = &self.floor;
        self.in_person.clear();
        self.in_person.extend((0..n).map(|i| {
            let l = labels[i];
            l != u32::MAX
                && near[l as usize]
                && !floor[i]
                && g.z[i] > z_person - 1000.0
                && g.z[i] < z_person + c.torso_band_mm + 250.0
                && (g.p[i].x - centre.x).abs() < 1200.0
        }));
        let inp = &self.in_person;
        self.mask.clear();
        self.mask.extend((0..n).map(|i| inp[i] && (g.z[i] - z_person).abs() < c.torso_band_mm));
        let cell_mm = g.cell_mm(k, z_person);
        // A small person, or one turned far, shows a chest narrower than
        // the square: the person found lately sets a smaller one.
        let opening = match self.previous {
            Some((b, _)) => c.opening_mm.min(c.opening_share * b.shoulder_width_mm / c.shoulder_joint_ratio),
            None => c.opening_mm,
        };
        // 3. The torso's front plane (camera space) gives the camera's tilt where
        //    no floor shows, and the person's turn. A chest narrower than the
        //    square (a small person far away, a turned one) leaves nothing
        //    to fit: the square is shrunk a cell at a time.
        let r_set = ((opening / cell_mm).round() as usize).max(1);
        let mut r = r_set;
        let fit = loop {
            open_torso(
                w,
                h,
                &g.z,
                inp,
                &self.mask,
                z_person - c.torso_band_mm,
                r,
                &mut self.tmp,
                &mut self.torso,
                &mut self.table,
            );
            for i in 0..n {
                self.torso[i] &= self.mask[i];
            }
            match fit_plane((0..n).filter(|&i| self.torso[i]).map(|i| g.p[i])) {
                Some(fit) => break fit,
                None if r > 1 && (r - 1) as f64 >= c.opening_floor * r_set as f64 => r -= 1,
                None => return self.refuse("no torso to fit"),
            }
        };
        if self.up.is_none() || plane.is_none() {
            // z = a + b x + c y: an upright front seen by a camera tilted down
            // by t has dz/dy = -tan t, so the vertical is (0, 1, -c).
            let est = DVec3::new(0.0, 1.0, -fit.2.clamp(-0.5, 0.5)).normalize();
            self.up = Some(match (self.up, plane) {
                (Some(u), None) => (u * 0.9 + est * 0.1).normalize(),
                (Some(u), Some(_)) => u,
                (None, _) => est,
            });
        }
        let up = self.up.unwrap_or(DVec3::Y);
        let level = levelling(up);
        self.q.clear();
        self.q.extend(g.p.iter().map(|&p| level * p));
        let q = &self.q;
        // Refit in the levelled frame: z = a + b x (the turn), over the opened torso.
        let Some(front) = fit_plane((0..n).filter(|&i| self.torso[i]).map(|i| q[i])) else {
            return self.refuse("no torso to fit");
        };
        let surface = |p: DVec3| front.0 + front.1 * p.x + front.2.clamp(-0.3, 0.3) * p.y;
        self.mask.clear();
        self.mask.extend((0..n).map(|i| inp[i] && (q[i].z - surface(q[i])).abs() < c.plane_band_mm));
        // Cells well before the plane are arms and hands held before the body.
        self.tmp.clear();
        self.tmp.extend((0..n).map(|i| inp[i] && q[i].z <= surface(q[i]) - c.plane_band_mm));
        let before = std::mem::take(&mut self.tmp);
        open_torso_split(
            w,
            h,
            &g.z,
            &self.mask,
            &before,
            r,
            c.shadow_step_mm,
            &mut self.tmp,
            &mut self.torso,
            &mut self.table,
        );
        self.tmp = before;
        for i in 0..n {
            self.torso[i] &= self.mask[i];
        }
        // Keep the opened pieces of some size (the torso may be cut by an arm held before it).
        let torso_sizes = grid::components(w, h, &self.torso, &g.z, c.continuity_mm, &mut self.labels, &mut self.stack);
        let Some(largest) = torso_sizes.iter().copied().max() else { return self.refuse("no torso") };
        // A cabinet or a wall's edge touching the person survives the opening as
        // a piece of its own: the torso is the piece with a head above it, and
        // the pieces beside it that an arm cut from it.
        let own = |i: usize| labels[i] != u32::MAX && same[labels[i] as usize];
        let keep = torso_pieces(
            w,
            &self.labels,
            &torso_sizes,
            q,
            own,
            c.min_head_area_m2 / (cell_mm * cell_mm * 1e-6),
            c.wide_top,
        );
        let mut tcount = 0;
        // Where the hands of the body found lately are expected (levelled).
        let expected: Vec<DVec3> = match self.previous {
            Some(_) => self.tracks.iter().flatten().map(|t| level * t.predicted()).collect(),
            None => Vec::new(),
        };
        // What was refused is no part of the person (nor its edges, a few
        // cells wide): a piece not kept, of a fifth of the largest or more.
        let refused_piece = |l: usize| !keep[l] && torso_sizes[l] * 5 >= largest;
        let mut refused = Vec::with_capacity(n);
        for i in 0..n {
            let l = self.labels[i];
            self.torso[i] = l != u32::MAX && keep[l as usize];
            tcount += self.torso[i] as usize;
            refused.push(l != u32::MAX && refused_piece(l as usize));
        }
        let band: Vec<bool> = (0..n).map(|i| self.mask[i] && !refused[i]).collect();
        tcount += fill_waist(w, h, &band, &mut self.torso, 2 * r + 1, r);
        if refused.iter().any(|&b| b) {
            // A forearm hanging between the person and a cabinet beside them
            // survives the opening as part of the cabinet's piece: what
            // stands well before a refused piece's own face where a hand is
            // expected, at the torso's depth, is not refused with it, nor as
            // its edge (a cabinet's corner may stand before its fitted face too).
            let faces: Vec<(f64, f64, f64)> = (0..torso_sizes.len())
                .filter(|&l| refused_piece(l))
                .filter_map(|l| fit_plane((0..n).filter(|&i| self.labels[i] == l as u32).map(|i| g.p[i])))
                .collect();
            let spared: Vec<bool> = (0..n)
                .map(|i| {
                    let p = g.p[i];
                    !faces.is_empty()
                        && self.mask[i]
                        && expected.iter().any(|&e| (e - q[i]).length() < c.hand_follow_mm)
                        && faces.iter().all(|f| p.z < f.0 + f.1 * p.x + f.2 * p.y - c.before_refused_mm)
                })
                .collect();
            for (r, s) in refused.iter_mut().zip(&spared) {
                *r &= !s;
            }
            let mut grown = Vec::new();
            grid::dilate(w, h, &refused, 2, &mut self.table, &mut grown);
            for (i, gone) in grown.iter().enumerate() {
                let gone = *gone && !spared[i];
                self.in_person[i] &= !gone;
                self.mask[i] &= !gone;
                self.tmp[i] &= !gone;
            }
        }
        // A hand or forearm held against the chest lies within the plane's
        // band; the chest is curved, so a quadric through the torso tells
        // what stands before it, and that is limb. Where a hand of the body
        // found lately is expected, half that step is enough: a hand hanging
        // by the hip or resting on the thigh stands only a little before it,
        // and far away the opening merges it with the hip (the hand is still
        // only what the frame shows; its track only says where to look).
        let hand_r = self.previous.map_or(0.0, |(b, _)| c.expected_hand * b.shoulder_width_mm);
        self.carved.clear();
        self.carved.resize(n, false);
        if let Some(fit) = fit_quadric((0..n).filter(|&i| self.torso[i]).map(|i| q[i])) {
            for (i, &p) in q.iter().enumerate() {
                if !self.torso[i] {
                    continue;
                }
                let step = c.against_chest_mm + 0.01 * p.z;
                let near_hand = expected.iter().any(|&e| (e - p).length() < hand_r);
                let before = quadric_z(&fit, p) - p.z;
                if before > step || (near_hand && before > c.against_hand * step) {
                    self.torso[i] = false;
                    self.carved[i] = true;
                    tcount -= 1;
                }
            }
        }
        let inp = &self.in_person;
        let torso_area = tcount as f64 * cell_mm * cell_mm * 1e-6;
        if torso_area < c.min_person_area_m2 * 0.5 {
            return self.refuse("torso too small");
        }
        // The top of the shoulders over the torso's middle third (by x), so that
        // an arm or a stray cell at one side does not set it.
        let mut all_x: Vec<f64> = (0..n).filter(|&i| self.torso[i]).map(|i| q[i].x).collect();
        all_x.sort_unstable_by(f64::total_cmp);
        let (x_lo, x_hi) = (all_x[all_x.len() / 3], all_x[all_x.len() * 2 / 3]);
        let Some(top_cell) = (0..n)
            .filter(|&i| self.torso[i] && q[i].x >= x_lo && q[i].x <= x_hi)
            .max_by(|&a, &b| q[a].y.total_cmp(&q[b].y))
        else {
            return self.refuse("no torso");
        };
        let top = q[top_cell].y;
        if top_cell / w == 0 {
            // The shoulders leave the image: no top to measure from.
            return self.refuse("shoulders leave the image");
        }

        // Width across the shoulders, just below their top, from the unopened
        // torso-depth part. Each side is walked out from the centre line along
        // the turned front, and the narrower side counts twice, so an arm
        // raised or held out on one side does not widen the body.
        let mut xs: Vec<f64> = (0..n).filter(|&i| self.torso[i] && q[i].y > top - 250.0).map(|i| q[i].x).collect();
        if xs.is_empty() {
            return self.refuse("no torso top");
        }
        xs.sort_unstable_by(f64::total_cmp);
        let mid_x = xs[xs.len() / 2];
        // The head sits over the spine. On a turned person, or one whose arm
        // hides a side of the chest, the torso's cells shift to one side of
        // it; the head's middle, where one shows, is the centre line.
        let (mut head_sum, mut head_n) = (0.0, 0usize);
        for i in (0..n).filter(|&i| inp[i] && own(i) && q[i].y > top + 20.0 && q[i].y < top + 200.0) {
            if (q[i].x - mid_x).abs() < 150.0 && q[i].z > surface(q[i]) - c.plane_band_mm {
                head_sum += q[i].x;
                head_n += 1;
            }
        }
        let head_mid =
            (head_n as f64 * cell_mm * cell_mm * 1e-6 >= c.min_head_area_m2).then(|| head_sum / head_n as f64);
        let slope = front.1.clamp(-1.5, 1.5);
        let stretch = (1.0 + slope * slope).sqrt();
        // The centre line runs through the torso or an arm held before it
        // (hands before the chest leave no torso cell at its middle).
        let centre_col = |gy: usize, mid_x: f64| {
            (0..w)
                .filter(|&gx| self.torso[gx + w * gy] || self.tmp[gx + w * gy])
                .min_by(|&a, &b| (q[a + w * gy].x - mid_x).abs().total_cmp(&(q[b + w * gy].x - mid_x).abs()))
        };
        // The half-widths on the rows from `below.0` to `below.1` mm under
        // the top, about the centre line at `mid_x`.
        let halves = |below: (f64, f64), mid_x: f64| {
            let (mut left_half, mut right_half) = (Vec::new(), Vec::new());
            for gy in 0..h {
                let Some(gcx) = centre_col(gy, mid_x) else { continue };
                let i0 = gcx + w * gy;
                if (q[i0].x - mid_x).abs() > 2.0 * cell_mm || q[i0].y > top - below.0 || q[i0].y < top - below.1 {
                    continue;
                }
                for (dir, out) in [(1isize, &mut left_half), (-1isize, &mut right_half)] {
                    let (mut gx, mut gap, mut last) = (gcx as isize, 0, gcx);
                    while gx >= 0 && (gx as usize) < w && gap <= 2 {
                        let j = gx as usize + w * gy;
                        // Arms held before the chest hide it; they count as body here.
                        if self.mask[j] || self.tmp[j] {
                            last = gx as usize;
                            gap = 0;
                        } else {
                            gap += 1;
                        }
                        gx += dir;
                    }
                    out.push((q[last + w * gy].x - mid_x).abs() * stretch + cell_mm * 0.5);
                }
            }
            if left_half.is_empty() || right_half.is_empty() {
                return Err("no shoulder rows");
            }
            left_half.sort_unstable_by(f64::total_cmp);
            right_half.sort_unstable_by(f64::total_cmp);
            Ok(2.0 * left_half[left_half.len() / 2].min(right_half[right_half.len() / 2]))
        };
        // The person found lately vouches for their own breadth; a first
        // sight must measure one. Shoulders slope from the neck: on a person
        // near the camera and turned, the rows just under the top still run
        // along the far shoulder's slope, and the rows below it measure them.
        let known = self.previous.map(|(b, _)| b);
        let in_range = |m: f64| m >= c.shoulder_span_mm.0 && m <= c.shoulder_span_mm.1;
        let measure = |x: f64| match halves((30.0, 110.0), x) {
            Ok(m) if m < c.shoulder_span_mm.0 && known.is_none() => {
                halves((110.0, 190.0), x).ok().filter(|&m| in_range(m)).ok_or("shoulder span out of range")
            }
            Ok(m) if !in_range(m) => Err("shoulder span out of range"),
            other => other,
        };
        // A box or hands held before the chest may leave nothing of the
        // person under the head's middle, or a head cut by the image's top
        // may be no more than its neck: then the torso's is the centre.
        let by_torso = || (mid_x, measure(mid_x));
        let (mid_x, measured) = match head_mid.map(|x| (x, measure(x))) {
            Some(by_head) if by_head.1.is_ok() => by_head,
            Some(by_head) => Some(by_torso()).filter(|t| t.1.is_ok()).unwrap_or(by_head),
            None => by_torso(),
        };
        // A person's breadth does not change from frame to frame; arms and
        // noise at the shoulders' edge do: follow it slowly, and keep it
        // through a frame that cannot measure it.
        let outer = match (known, measured) {
            (Some(b), Ok(m)) => 0.85 * b.shoulder_width_mm / c.shoulder_joint_ratio + 0.15 * m,
            (Some(b), Err(_)) => b.shoulder_width_mm / c.shoulder_joint_ratio,
            // A piece cut from a larger surface is seen first only as wide
            // as an adult (a strip of wall between a person's arms is not).
            (None, Ok(m)) if self.cut_piece && m < c.min_cut_span_mm => return self.refuse("a cut piece too narrow"),
            (None, Ok(m)) => m,
            (None, Err(why)) => return self.refuse(why),
        };
        // A head (or a neck running out of the image) above the shoulders'
        // middle, and nothing as wide as the shoulders just above them.
        let (mut head_area, mut head_edge, mut above_wide, mut head_x) = (0.0, false, 0usize, 0.0);
        // The head is of one piece with the shoulders. Hands held before the
        // body are no box's top face; before the face, they hide the head
        // behind them, and count for it.
        let (mut hidden_area, mut head_zs, mut head_top) = (0.0, Vec::new(), f64::NEG_INFINITY);
        for i in (0..n).filter(|&i| inp[i] && q[i].y > top + 20.0 && q[i].y < top + 0.6 * outer) {
            let own_cell = labels[i] != u32::MAX && same[labels[i] as usize];
            let ahead = q[i].z < surface(q[i]) - c.plane_band_mm;
            let dx = (q[i].x - mid_x).abs();
            if dx < 0.3 * outer {
                let s = g.cell_mm(k, g.z[i]);
                if own_cell {
                    head_top = head_top.max(q[i].y);
                    head_area += s * s * 1e-6;
                    head_x += s * s * 1e-6 * q[i].x;
                    head_zs.push(q[i].z);
                    head_edge |= i / w == 0;
                } else if ahead {
                    hidden_area += s * s * 1e-6;
                }
            } else if own_cell && !ahead && dx < 0.45 * outer && q[i].y < top + 0.25 * outer {
                above_wide += 1;
            }
        }
        let headless = if head_area + hidden_area < c.min_head_area_m2 && !head_edge { Some("no head") } else { None };
        // At first sight a head that shows (not hidden behind the hands, not
        // leaving the image) rises well above the shoulders: a cabinet's top
        // face seen from above, beside it, passes for a flat one.
        let flat =
            known.is_none() && !head_edge && hidden_area <= head_area && head_top - top < c.first_head_rise * outer;
        let headless = headless.or(flat.then_some("a flat head at first sight"));
        self.head_at_edge = head_area + hidden_area < c.min_head_area_m2;
        // The head's own middle, not the torso's: on a turned person the
        // torso's visible part shifts to its near side while the head stays.
        let head_x = if head_area > 0.0 { head_x / head_area } else { mid_x };
        let head_cells = head_area / (cell_mm * cell_mm * 1e-6);
        head_zs.sort_unstable_by(f64::total_cmp);
        let head_z = head_zs.get(head_zs.len() * 3 / 4).copied();
        // A box's top face seen from above fills the band beside the head as
        // densely as above the middle (half as many cells, the band being half
        // as wide); a head leaves it empty.
        let headless = headless
            .or((above_wide as f64 > c.wide_top * head_cells).then_some("as wide above the shoulders as below"));
        let (mut sum, mut cnt, mut ahead) = (0.0, 0usize, Vec::new());
        for i in (0..n).filter(|&i| self.torso[i] && q[i].y > top - c.torso_window * outer) {
            sum += q[i].x;
            cnt += 1;
            // The front's depth off the turned plane, so a turn does not skew the median.
            ahead.push(q[i].z - surface(q[i]));
        }
        if cnt == 0 {
            return self.refuse("no torso window");
        }
        ahead.sort_unstable_by(f64::total_cmp);
        let tx = sum / cnt as f64;
        let ty = top - c.torso_drop * outer;
        // Along the turned front (x, z), and into the body along its normal.
        let along = DVec3::new(1.0, 0.0, slope).normalize();
        let inward = DVec3::new(-slope, 0.0, 1.0).normalize();
        let front_z = surface(DVec3::new(tx, ty, 0.0)) + ahead[ahead.len() / 2];
        let torso = DVec3::new(tx, ty, front_z) + inward * c.torso_depth * outer;
        // No head seen above the shoulders (hands raised before the face, the
        // head turned into a projector shadow): still the person found lately,
        // if this torso is where theirs was.
        if let Some(why) = headless {
            let vouched = known.is_some_and(|b| (level * b.torso - torso).length() < 0.5 * b.shoulder_width_mm);
            if !vouched {
                return self.refuse(why);
            }
        }
        let sw = outer * c.shoulder_joint_ratio;
        let sy = top - c.shoulder_drop * outer;
        let joint_line = torso + DVec3::Y * (sy - ty);
        let right_shoulder = joint_line - along * sw * 0.5;
        let left_shoulder = joint_line + along * sw * 0.5;

        // 4. Limbs: the rest of the person, less the torso, the head above it
        //    and the legs that run from below it out of the image or to the floor.
        grid::dilate(w, h, &self.torso, 1, &mut self.table, &mut self.tmp);
        // A hand held well before the face is no part of the head (hands
        // before it may hide half the face: its depth is the head's third
        // quartile).
        let head = |p: DVec3| {
            ((p.x - torso.x).abs() < 0.32 * sw || (p.x - head_x).abs() < 0.32 * sw)
                && p.y > top - 40.0
                && head_z.is_none_or(|z| p.z > z - c.plane_band_mm)
        };
        self.mask.clear();
        for i in 0..n {
            self.mask.push(inp[i] && !self.tmp[i] && !head(q[i]));
        }
        let limb_sizes = grid::components(w, h, &self.mask, &g.z, c.continuity_mm, &mut self.labels, &mut self.stack);
        let min_cells = c.min_limb_area_mm2 / (cell_mm * cell_mm);
        let kept = |l: u32| l != u32::MAX && limb_sizes[l as usize] as f64 >= min_cells;
        // The ring about the torso is its edge, but not where it stands before
        // the torso (well before its front, or before the quadric through
        // it): a hand held a little before the body, far away, is a few
        // cells across, and the ring leaves too little of it for a limb. Such
        // a hand is taken again from those ring cells and what the ring left
        // of it, apart from every piece kept already (joined to those, the
        // forearms crossing before the chest would become one piece).
        self.ahead.clear();
        for i in 0..n {
            let p = q[i];
            let ring = self.tmp[i] && !self.torso[i] && (self.carved[i] || p.z <= surface(p) - c.plane_band_mm);
            let small = self.mask[i] && !kept(self.labels[i]);
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            let by_kept = || {
                (-1..=1isize).any(|dy| {
                    (-1..=1isize).any(|dx| {
                        let (nx, ny) = (x + dx, y + dy);
                        nx >= 0
                            && ny >= 0
                            && (nx as usize) < w
                            && (ny as usize) < h
                            && kept(self.labels[nx as usize + w * ny as usize])
                    })
                })
            };
            self.ahead.push(inp[i] && (small || ring) && !head(p) && !by_kept());
        }
        let ahead_sizes =
            grid::components(w, h, &self.ahead, &g.z, c.continuity_mm, &mut self.ahead_labels, &mut self.stack);
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); limb_sizes.len() + ahead_sizes.len()];
        for i in 0..n {
            let (l, a) = (self.labels[i], self.ahead_labels[i]);
            if kept(l) {
                members[l as usize].push(i);
            } else if a != u32::MAX {
                members[limb_sizes.len() + a as usize].push(i);
            }
        }
        let floor_level = plane.map(|(nrm, d)| (level * nrm, d));
        let torso_bottom = (0..n).filter(|&i| self.torso[i]).map(|i| q[i].y).fold(f64::INFINITY, f64::min);
        let mut limbs: Vec<Limb> = Vec::new();
        for cells in members {
            if (cells.len() as f64) * cell_mm * cell_mm < c.min_limb_area_mm2 {
                continue;
            }
            // Legs run out of the image or down to the floor below the torso.
            let grounded = |i: usize| i / w == h - 1 || floor_level.is_some_and(|(nrm, d)| nrm.dot(q[i]) + d < 150.0);
            let grounded_limb = cells.iter().any(|&i| grounded(i));
            let leg = grounded_limb && cells.iter().all(|&i| q[i].y < torso.y);
            if leg {
                continue;
            }
            // An arm whose hand touches a leg: the leg is the part below the
            // torso standing over the limb's lowest cells (a leg is upright),
            // a hand hangs beside it. What the cut leaves is as many limbs as
            // it has pieces: an arm, and apart from it a strip of the far hip
            // that touched the legs, or the other leg. The image's edge cuts
            // two legs at different heights and the cut takes the lower: a
            // piece still grounded, with cells below the torso beyond an
            // arm's reach, holds the other leg, and is cut again.
            let beyond = |i: usize| {
                q[i].y < torso_bottom
                    && (q[i] - right_shoulder).length().min((q[i] - left_shoulder).length()) > c.max_reach * sw
            };
            let cut = |p: &[usize]| pieces(w, h, &cut_leg(p, q, torso_bottom, cell_mm), &g.z, c.continuity_mm);
            let mut parts = if grounded_limb { cut(&cells) } else { vec![cells] };
            if grounded_limb {
                parts = parts
                    .into_iter()
                    .flat_map(|p| {
                        if p.iter().any(|&i| grounded(i)) && p.iter().any(|&i| beyond(i)) {
                            cut(&p)
                        } else {
                            vec![p]
                        }
                    })
                    .collect();
            }
            for cells in parts {
                if (cells.len() as f64) * cell_mm * cell_mm < c.min_limb_area_mm2 {
                    continue;
                }
                // A piece the cut left that is all leg: the other leg.
                if grounded_limb && cells.iter().any(|&i| grounded(i)) && cells.iter().all(|&i| q[i].y < torso.y) {
                    continue;
                }
                // Bigger than both arms together: a cabinet's face before the body, no limb.
                if (cells.len() as f64) * cell_mm * cell_mm * 1e-6 > c.max_limb_area_m2 {
                    continue;
                }
                let root = |s: DVec3| cells.iter().map(|&i| (q[i] - s).length()).fold(f64::INFINITY, f64::min);
                let centroid = cells.iter().fold(DVec3::ZERO, |a, &i| a + q[i]) / cells.len() as f64;
                limbs.push(Limb { root_right: root(right_shoulder), root_left: root(left_shoulder), cells, centroid });
            }
        }

        // 5. Each limb to an arm, and each arm's hand at its far end.
        let arms = Arms {
            config: c,
            q,
            front,
            shoulders: [right_shoulder, left_shoulder],
            sw,
            predicted: self.tracks.map(|t| t.map(|t| level * t.predicted())),
            cell_mm,
            width: w,
        };
        let [right_cells, left_cells] = arms.assign(&limbs);
        let back = level.transpose();
        // A hand where a surface of a person's size was cut (the person and
        // a cabinet they touch at their own depth) may lie beyond the cut:
        // it is lost, not put where the cut ends its arm.
        // (What lies beyond is any surface not taken as the person's.)
        let cut = |cells: &[usize], x: &Hand| {
            let hand = cells.iter().copied().filter(|&i| (q[i] - x.position).length() < 2.5 * c.hand_cap_mm);
            self.cut_alone && at_cut(g, labels, c.continuity_mm, |l| !near[l], hand)
        };
        let to_camera = |x: Option<Hand>, cells: &[usize]| {
            x.filter(|x| !cut(cells, x)).map(|x| Hand { position: back * x.position, ..x })
        };
        Some(Body {
            torso: back * torso,
            left_shoulder: back * left_shoulder,
            right_shoulder: back * right_shoulder,
            shoulder_width_mm: sw,
            torso_confidence: (torso_area / 0.15).clamp(0.0, 1.0),
            left: to_camera(arms.hand(&left_cells, left_shoulder), &left_cells),
            right: to_camera(arms.hand(&right_cells, right_shoulder), &right_cells),
        })
    }
}

#[cfg(test)]
mod tests;
