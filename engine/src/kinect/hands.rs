//! The tracker's hands: which limb pieces belong to which arm, and each
//! arm's hand at its far end. A piece attached to one shoulder is that arm.
//! A piece free of both goes to the hand predicted where it lies (each hand
//! keeps a track, its last position and velocity, for a few frames while it
//! is hidden or missed); failing that, to the arm that shows no hand of its
//! own (an arm hidden behind the other, or folded into the torso, shows only
//! its forearm and hand); failing that, to the hand or shoulder it is
//! nearer. Where both hands are predicted close together (crossing), two
//! free pieces each clearly nearer one shoulder are those arms. A piece
//! holding both predicted hands (hands crossing, a hand touching the other
//! arm) is split between them. A free piece smaller than a hand, far from
//! both hands found where expected, is no arm's. Pure functions over the
//! tracker's levelled grid points; the tracks live in the tracker.

use glam::DVec3;

use super::grid;
use super::pose::Hand;
use super::tracker::TrackerConfig;

/// A connected piece of the person that is neither torso, head nor leg.
pub(super) struct Limb {
    pub cells: Vec<usize>,
    pub root_right: f64,
    pub root_left: f64,
    pub centroid: DVec3,
}

/// Frames a hand's track is kept while the hand is not found.
pub(super) const HAND_MEMORY: u32 = 4;

/// Where a hand was last found (camera mm), how it moved per frame, and how many frames ago.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct HandTrack {
    pub position: DVec3,
    pub velocity: DVec3,
    pub age: u32,
}

/// How much nearer one shoulder than the other (in shoulder widths) a free
/// piece's root is to count as that arm's, when another is the other's.
const ROOT_MARGIN: f64 = 0.2;

/// How far along from its shoulder (in shoulder widths) such a piece reaches
/// to hold a hand: an elbow showing beside the other arm reaches less.
const ROOTED_REACH: f64 = 1.5;

/// The most a prediction moves a hand from where it was last found: about
/// the distance a working hand covers in a fifth of a second.
const MAX_PREDICTION_MM: f64 = 150.0;

impl HandTrack {
    /// Where the hand is expected in the next frame.
    pub fn predicted(&self) -> DVec3 {
        let step = self.velocity * (self.age + 1) as f64;
        self.position + step.clamp_length_max(MAX_PREDICTION_MM)
    }

    /// The track after a frame in which the hand was found at `seen` (or not).
    pub fn update(track: Option<HandTrack>, seen: Option<DVec3>) -> Option<HandTrack> {
        match (track, seen) {
            (Some(t), Some(p)) => {
                let v = (p - t.position) / (t.age + 1) as f64;
                // Half the new motion, half the old: noise of a few cells does not throw it.
                let velocity = (0.5 * v + 0.5 * t.velocity).clamp_length_max(MAX_PREDICTION_MM);
                Some(HandTrack { position: p, velocity, age: 0 })
            }
            (None, Some(p)) => Some(HandTrack { position: p, velocity: DVec3::ZERO, age: 0 }),
            (Some(t), None) if t.age < HAND_MEMORY => Some(HandTrack { age: t.age + 1, ..t }),
            _ => None,
        }
    }
}

/// What assigning limbs to arms needs of the frame (levelled coordinates).
pub(super) struct Arms<'a> {
    pub config: TrackerConfig,
    pub q: &'a [DVec3],
    /// The torso's front plane: depth under a point's x and y.
    pub front: (f64, f64, f64),
    /// Shoulder joints, right then left.
    pub shoulders: [DVec3; 2],
    /// Shoulder-joint distance.
    pub sw: f64,
    /// Where each hand (right, left) is expected, when it has a track.
    pub predicted: [Option<DVec3>; 2],
    /// Side of a cell in mm at the person's depth.
    pub cell_mm: f64,
    /// Grid cells across (cells are indices into `q`, row by row).
    pub width: usize,
}

impl Arms<'_> {
    fn surface(&self, p: DVec3) -> f64 {
        self.front.0 + self.front.1 * p.x + self.front.2.clamp(-0.3, 0.3) * p.y
    }

    fn nearest(&self, cells: &[usize], p: DVec3) -> f64 {
        cells.iter().map(|&i| (self.q[i] - p).length()).fold(f64::INFINITY, f64::min)
    }

    /// Each cell's distance along the arm from shoulder `s` (in the order of
    /// `cells`): the straight line from the shoulder, and a share of what
    /// the path is longer (from the shoulder to the nearest cells of each
    /// connected part, then through the part from cell to cell), so a bent
    /// arm's hand is farther than its elbow. An arm folded towards the
    /// camera brings its hand nearer the shoulder than its elbow, so what
    /// stands before the body counts as farther.
    fn along(&self, cells: &[usize], s: DVec3) -> Vec<f64> {
        let (q, w) = (self.q, self.width as isize);
        let h = (q.len() / self.width) as isize;
        let mut local = vec![u32::MAX; q.len()];
        for (k, &i) in cells.iter().enumerate() {
            local[i] = k as u32;
        }
        let neighbours = |k: usize| {
            let i = cells[k];
            let (x, y) = ((i % self.width) as isize, (i / self.width) as isize);
            let local = &local;
            (-1..=1isize).flat_map(move |dy| (-1..=1isize).map(move |dx| (x + dx, y + dy))).filter_map(
                move |(nx, ny)| {
                    if nx < 0 || ny < 0 || nx >= w || ny >= h || (nx, ny) == (x, y) {
                        return None;
                    }
                    let j = local[(nx + w * ny) as usize] as usize;
                    (j != u32::MAX as usize && (q[cells[j]].z - q[i].z).abs() < self.config.continuity_mm).then_some(j)
                },
            )
        };
        // The connected parts, and how near each comes to the shoulder.
        let mut part = vec![u32::MAX; cells.len()];
        let mut root = Vec::new();
        let mut stack = Vec::new();
        for k in 0..cells.len() {
            if part[k] != u32::MAX {
                continue;
            }
            let l = root.len() as u32;
            let mut nearest = f64::INFINITY;
            part[k] = l;
            stack.push(k);
            while let Some(a) = stack.pop() {
                nearest = nearest.min((q[cells[a]] - s).length());
                for b in neighbours(a) {
                    if part[b] == u32::MAX {
                        part[b] = l;
                        stack.push(b);
                    }
                }
            }
            root.push(nearest);
        }
        // Shortest paths from each part's cells nearest the shoulder.
        let tol = 1.5 * self.cell_mm;
        let mut dist: Vec<f64> = (0..cells.len())
            .map(|k| {
                let d = (q[cells[k]] - s).length();
                if d <= root[part[k] as usize] + tol {
                    d
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        let mut heap: std::collections::BinaryHeap<std::cmp::Reverse<(u64, usize)>> = (0..cells.len())
            .filter(|&k| dist[k].is_finite())
            .map(|k| std::cmp::Reverse((dist[k].to_bits(), k)))
            .collect();
        while let Some(std::cmp::Reverse((bits, a))) = heap.pop() {
            let d = f64::from_bits(bits);
            if d > dist[a] {
                continue;
            }
            for b in neighbours(a) {
                let nd = d + (q[cells[a]] - q[cells[b]]).length();
                if nd < dist[b] {
                    dist[b] = nd;
                    heap.push(std::cmp::Reverse((nd.to_bits(), b)));
                }
            }
        }
        let c = &self.config;
        cells
            .iter()
            .zip(dist)
            .map(|(&i, path)| {
                let straight = (q[i] - s).length();
                straight + c.bend_weight * (path - straight) + c.ahead_weight * (self.surface(q[i]) - q[i].z).max(0.0)
            })
            .collect()
    }

    /// How far along the arm from `s` the cells within reach get, given
    /// each cell's distance `along` it.
    fn far_of(&self, cells: &[usize], along: &[f64], s: DVec3) -> f64 {
        let reach = self.config.max_reach * self.sw;
        cells
            .iter()
            .zip(along)
            .filter(|&(&i, _)| (self.q[i] - s).length() <= reach)
            .map(|(_, &a)| a)
            .fold(0.0, f64::max)
    }

    /// How far along the arm from `s` the cells within reach get.
    fn far(&self, cells: &[usize], s: DVec3) -> f64 {
        self.far_of(cells, &self.along(cells, s), s)
    }

    /// Each limb's cells to the right or the left arm.
    pub fn assign(&self, limbs: &[Limb]) -> [Vec<usize>; 2] {
        let c = &self.config;
        let q = self.q;
        let attach = c.attach * self.sw;
        // Each kept limb with the side it is attached to (`None`: free of both).
        let mut kept: Vec<(&Limb, Option<usize>)> = Vec::new();
        for limb in limbs {
            let side = if limb.root_right < attach && limb.root_right + 40.0 < limb.root_left {
                Some(0)
            } else if limb.root_left < attach && limb.root_left + 40.0 < limb.root_right {
                Some(1)
            } else {
                None
            };
            // A piece attached to neither shoulder is an arm only where arms
            // are: before the body, near where a hand is expected, or within
            // an upper arm of a shoulder (a forearm hanging at the side);
            // slivers at the hips and legs are not.
            if side.is_none() {
                let before = limb.cells.iter().filter(|&&i| q[i].z < self.surface(q[i]) - c.plane_band_mm).count();
                let near_hand = self.predicted.iter().flatten().any(|&h| (limb.centroid - h).length() < 250.0);
                let near_shoulder = limb.root_right.min(limb.root_left) < c.free_forearm * self.sw;
                if before * 3 < limb.cells.len() && !near_hand && !near_shoulder {
                    continue;
                }
            }
            kept.push((limb, side));
        }
        // An arm attached to its shoulder and reaching past the elbow shows its own hand.
        let mut has_hand = [false; 2];
        for (limb, side) in &kept {
            if let Some(s) = *side {
                has_hand[s] |= self.far(&limb.cells, self.shoulders[s]) > self.sw;
            }
        }
        // Free pieces clearly nearer one shoulder than the other, one nearer
        // each (forearms crossing before the body, cut from their shoulders
        // by the torso): each is the arm its root is nearer. An arm's elbow
        // stays on its own side; a prediction gone astray behind the other
        // hand does not.
        // Only where the predictions cannot tell the hands apart: pieces
        // cut off at the hands alone lie on the side their hands crossed to.
        let confused = matches!(self.predicted, [Some(pr), Some(pl)] if (pr - pl).length() < c.hand_follow_mm);
        let free_sides: Vec<Option<usize>> = if confused {
            let mut owner = vec![u32::MAX; q.len()];
            for (k, (l, _)) in kept.iter().enumerate() {
                for &i in &l.cells {
                    owner[i] = k as u32;
                }
            }
            let by_root = |k: usize, l: &Limb| {
                let s = clear_root(l, self.sw)?;
                // Reaching as far as a hand from that shoulder, not an elbow
                // alone, and not running on behind the other piece (the hand
                // hidden there).
                let along = self.along(&l.cells, self.shoulders[s]);
                let far = self.far_of(&l.cells, &along, self.shoulders[s]);
                let behind = self.runs_behind(&l.cells, &along, self.shoulders[s], far, &owner, k as u32);
                (far >= ROOTED_REACH * self.sw && !behind).then_some(s)
            };
            kept.iter().enumerate().map(|(k, (l, side))| if side.is_none() { by_root(k, l) } else { None }).collect()
        } else {
            vec![None; kept.len()]
        };
        let rooted = free_sides.contains(&Some(0)) && free_sides.contains(&Some(1));
        let mut out = [Vec::new(), Vec::new()];
        // Both hands found where expected: a free piece smaller than a hand,
        // far from both (a sliver by the hip), is no arm's.
        let near = |l: &Limb, p: Option<DVec3>| p.is_some_and(|p| self.nearest(&l.cells, p) < c.hand_follow_mm);
        let found = self.predicted.map(|p| kept.iter().any(|(l, _)| near(l, p)));
        let hand_cells = (80.0 * 80.0) / (self.cell_mm * self.cell_mm);
        for ((limb, side), free) in kept.into_iter().zip(free_sides) {
            let sliver = side.is_none() && (limb.cells.len() as f64) < hand_cells;
            if found == [true, true] && sliver && !self.predicted.iter().any(|&p| near(limb, p)) {
                continue;
            }
            if let (true, Some(s)) = (rooted, free) {
                out[s].extend_from_slice(&limb.cells);
                continue;
            }
            // Both expected hands in one piece: each hand is the part of it
            // about where that hand is expected, nearer it than the other;
            // unless it is one arm's and the other shows its own hand
            // elsewhere (the hands parted again, one lying over the other's arm).
            if let [Some(pr), Some(pl)] = self.predicted {
                let near = |p: DVec3| limb.cells.iter().any(|&i| (q[i] - p).length() < c.hand_follow_mm * 0.6);
                let other_own = side.is_some_and(|s| has_hand[1 - s]);
                if (pr - pl).length() > 80.0 && near(pr) && near(pl) && !other_own {
                    let mut share = [Vec::new(), Vec::new()];
                    for &i in &limb.cells {
                        let (dr, dl) = ((q[i] - pr).length(), (q[i] - pl).length());
                        if dr < dl && dr < c.hand_follow_mm {
                            share[0].push(i);
                        } else if dl <= dr && dl < c.hand_follow_mm {
                            share[1].push(i);
                        }
                    }
                    // A wrong prediction's share takes in the other arm's
                    // forearm behind its hand: of a share in parts, each arm
                    // keeps the part its own shoulder reaches first.
                    for (s, cells) in share.into_iter().enumerate() {
                        out[s].extend(self.part_nearest(cells, self.shoulders[s]));
                    }
                    continue;
                }
            }
            let s = side.unwrap_or_else(|| self.free_side(limb, has_hand));
            out[s].extend_from_slice(&limb.cells);
        }
        out
    }

    /// Whether the far end of `cells` from shoulder `s` (reaching `far`
    /// along it) borders a cell of another piece nearer the camera: the arm
    /// runs on behind it.
    fn runs_behind(&self, cells: &[usize], along: &[f64], s: DVec3, far: f64, owner: &[u32], me: u32) -> bool {
        let (w, h) = (self.width as isize, (self.q.len() / self.width) as isize);
        let reach = self.config.max_reach * self.sw;
        cells.iter().zip(along).any(|(&i, &a)| {
            let p = self.q[i];
            if (p - s).length() > reach || a <= far - self.config.hand_cap_mm {
                return false;
            }
            let (x, y) = ((i % self.width) as isize, (i / self.width) as isize);
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        return false;
                    }
                    let j = (nx + w * ny) as usize;
                    owner[j] != u32::MAX && owner[j] != me && self.q[j].z < p.z - self.config.continuity_mm
                })
            })
        })
    }

    /// Of `cells` in grid-connected, depth-continuous parts, the part of
    /// some size (a fifth of them) nearest shoulder `s`; all of them when
    /// they are one part.
    fn part_nearest(&self, cells: Vec<usize>, s: DVec3) -> Vec<usize> {
        let n = self.q.len();
        let mut mask = vec![false; n];
        for &i in &cells {
            mask[i] = true;
        }
        let z: Vec<f64> = self.q.iter().map(|p| p.z).collect();
        let (mut labels, mut stack) = (Vec::new(), Vec::new());
        let sizes =
            grid::components(self.width, n / self.width, &mask, &z, self.config.continuity_mm, &mut labels, &mut stack);
        if sizes.len() < 2 {
            return cells;
        }
        let mut root = vec![f64::INFINITY; sizes.len()];
        for &i in &cells {
            let l = labels[i] as usize;
            root[l] = root[l].min((self.q[i] - s).length());
        }
        let big = (cells.len() / 5).max(1);
        let best = (0..sizes.len()).filter(|&l| sizes[l] >= big).min_by(|&a, &b| root[a].total_cmp(&root[b]));
        match best {
            Some(b) => cells.into_iter().filter(|&i| labels[i] as usize == b).collect(),
            None => Vec::new(),
        }
    }

    /// The arm a piece free of both shoulders belongs to (0 right, 1 left).
    fn free_side(&self, limb: &Limb, has_hand: [bool; 2]) -> usize {
        let c = &self.config;
        // By the piece's nearest point, not its middle: a forearm reaching
        // across the body has its middle nearer the other hand.
        let d = self.predicted.map(|p| p.map_or(f64::INFINITY, |p| self.nearest(&limb.cells, p)));
        let by_root = if limb.root_right < limb.root_left { 0 } else { 1 };
        let closer = if d[0] <= d[1] { 0 } else { 1 };
        // Where a hand is expected, nearer it than the other: that hand.
        if d[closer] < 0.6 * c.hand_follow_mm && d[1 - closer] > 2.0 * d[closer] {
            return closer;
        }
        // One arm shows its hand on its own piece: this one is the other's,
        // if that shoulder can reach it.
        if has_hand[0] != has_hand[1] {
            let other = if has_hand[0] { 1 } else { 0 };
            let root = if other == 0 { limb.root_right } else { limb.root_left };
            if root <= c.max_reach * self.sw {
                return other;
            }
        }
        match self.predicted {
            [Some(_), Some(_)] => closer,
            [Some(pr), None] => {
                if (limb.centroid - pr).length() < 250.0 {
                    0
                } else {
                    by_root
                }
            }
            [None, Some(pl)] => {
                if (limb.centroid - pl).length() < 250.0 {
                    1
                } else {
                    by_root
                }
            }
            [None, None] => by_root,
        }
    }

    /// The hand at the far end of an arm's cells from shoulder `s`, within the longest reach.
    pub fn hand(&self, cells: &[usize], s: DVec3) -> Option<Hand> {
        let c = &self.config;
        let q = self.q;
        let reach = c.max_reach * self.sw;
        let along = self.along(cells, s);
        let within = |i: usize| (q[i] - s).length() <= reach;
        let far = self.far_of(cells, &along, s);
        if far < c.min_reach_mm {
            return None;
        }
        let (mut sum, mut cnt) = (DVec3::ZERO, 0usize);
        for (&i, &a) in cells.iter().zip(&along) {
            if within(i) && a > far - c.hand_cap_mm {
                sum += q[i];
                cnt += 1;
            }
        }
        let cap = sum / cnt as f64;
        // The cap lies on the hand's far side from the shoulder and on its
        // visible front: step back along the limb, and into the depth across it.
        let u = (cap - s).normalize_or_zero();
        let v = cap.normalize_or_zero();
        let across = (v - u * v.dot(u)).normalize_or_zero() * (1.0 - v.dot(u).abs());
        let centre = cap - u * c.hand_centre_mm + across * c.hand_depth_mm;
        // Expect about a hand's cross-section of cells in the cap.
        let expected = (80.0 * 80.0) / (self.cell_mm * self.cell_mm);
        let confidence = (cnt as f64 / expected).clamp(0.0, 1.0) * (cells.len() as f64 / (2.0 * expected)).min(1.0);
        Some(Hand { position: centre, confidence })
    }
}

/// The shoulder (0 right, 1 left) a piece's root is clearly nearer, by
/// `ROOT_MARGIN` shoulder widths.
fn clear_root(l: &Limb, sw: f64) -> Option<usize> {
    let m = ROOT_MARGIN * sw;
    if l.root_right + m < l.root_left {
        Some(0)
    } else if l.root_left + m < l.root_right {
        Some(1)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_share_in_parts_keeps_the_part_its_shoulder_reaches_first() {
        // A 10x4 grid, cells 20 mm apart at 2 m: a share made of the left
        // hand's part (columns 6-8) and the other forearm's (columns 0-2).
        let w = 10;
        let q: Vec<DVec3> = (0..40).map(|i| DVec3::new((i % w) as f64 * 20.0, (i / w) as f64 * 20.0, 2000.0)).collect();
        let arms = Arms {
            config: TrackerConfig::default(),
            q: &q,
            front: (2100.0, 0.0, 0.0),
            shoulders: [DVec3::new(-300.0, 200.0, 2100.0), DVec3::new(300.0, 200.0, 2100.0)],
            sw: 380.0,
            predicted: [None, None],
            cell_mm: 20.0,
            width: w,
        };
        let forearm: Vec<usize> = (0..4).flat_map(|y| (0..3).map(move |x| x + w * y)).collect();
        let hand: Vec<usize> = (0..4).flat_map(|y| (6..9).map(move |x| x + w * y)).collect();
        let share: Vec<usize> = forearm.iter().chain(&hand).copied().collect();
        let mut kept = arms.part_nearest(share.clone(), arms.shoulders[1]);
        kept.sort_unstable();
        assert_eq!(kept, hand, "the left shoulder reaches the hand's part first");
        // One part is kept whole.
        assert_eq!(arms.part_nearest(hand.clone(), arms.shoulders[0]), hand);
        // A sliver nearer the shoulder than a fifth of the share is passed over.
        let sliver: Vec<usize> = vec![9 + w * 3];
        let with: Vec<usize> = forearm.iter().chain(&sliver).copied().collect();
        let mut kept = arms.part_nearest(with, arms.shoulders[1]);
        kept.sort_unstable();
        assert_eq!(kept, forearm);
    }

    /// A limb of `cells` with its roots at `arms`' shoulders.
    fn limb(arms: &Arms, cells: Vec<usize>) -> Limb {
        let root = |s: DVec3| cells.iter().map(|&i| (arms.q[i] - s).length()).fold(f64::INFINITY, f64::min);
        let centroid = cells.iter().fold(DVec3::ZERO, |a, &i| a + arms.q[i]) / cells.len() as f64;
        Limb { root_right: root(arms.shoulders[0]), root_left: root(arms.shoulders[1]), centroid, cells }
    }

    #[test]
    fn crossed_forearms_cut_from_their_shoulders_go_by_the_shoulder_their_elbow_is_nearer() {
        // Two forearms crossing before the body, each cut from its shoulder
        // (its elbow on its own side), with both hands predicted near the
        // right one's hand: the left hand's track went astray behind it.
        let w = 12;
        // The right forearm in row 2, before the left one in `left_row`.
        let build = |left_row: usize| {
            let mut q = vec![DVec3::new(0.0, 0.0, 5000.0); w * 8];
            let (mut right, mut left) = (vec![1 + w], vec![1 + w * 6]);
            q[1 + w] = DVec3::new(-220.0, 100.0, 1900.0);
            q[1 + w * 6] = DVec3::new(220.0, 100.0, 1950.0);
            for col in 0..w {
                q[col + w * 2] = DVec3::new(-300.0 + col as f64 * 40.0, -100.0, 1800.0);
                q[col + w * left_row] = DVec3::new(300.0 - col as f64 * 40.0, -60.0, 1900.0);
                right.push(col + w * 2);
                left.push(col + w * left_row);
            }
            (q, right, left)
        };
        let assign = |q: &[DVec3], right: &[usize], left: &[usize]| -> [Vec<usize>; 2] {
            let arms = Arms {
                config: TrackerConfig::default(),
                q,
                front: (2100.0, 0.0, 0.0),
                shoulders: [DVec3::new(-180.0, 300.0, 2100.0), DVec3::new(180.0, 300.0, 2100.0)],
                sw: 360.0,
                predicted: [Some(DVec3::new(80.0, -100.0, 1800.0)), Some(DVec3::new(0.0, -100.0, 1850.0))],
                cell_mm: 40.0,
                width: w,
            };
            let limbs = [limb(&arms, right.to_vec()), limb(&arms, left.to_vec())];
            arms.assign(&limbs)
        };
        let (q, right, left) = build(5);
        assert_eq!(assign(&q, &right, &left), [right, left], "each forearm is its elbow's arm");
        // The left forearm's end borders the right one, which stands before
        // it: the left hand may be hidden there, so the right piece is
        // shared out by the predictions, and the left hand sought in it.
        let (q, right, left) = build(3);
        let out = assign(&q, &right, &left);
        assert!(out[1].iter().any(|i| right.contains(i)), "{out:?}");
    }

    #[test]
    fn a_bent_arm_has_its_hand_at_the_end_of_the_forearm_not_at_the_elbow() {
        // One row of cells, each the next one's grid neighbour: an upper arm
        // out to the side, its elbow 300 mm from the shoulder, and a forearm
        // folded back up, its hand 277 mm from the shoulder in a straight line.
        let (elbow, hand) = (DVec3::new(300.0, 0.0, 2000.0), DVec3::new(120.0, 250.0, 2000.0));
        let mut q: Vec<DVec3> = (3..=15).map(|k| DVec3::new(k as f64 * 20.0, 0.0, 2000.0)).collect();
        q.extend((1..=14).map(|t| elbow.lerp(hand, t as f64 / 14.0)));
        let cells: Vec<usize> = (0..q.len()).collect();
        let arms = |bend_weight: f64| Arms {
            config: TrackerConfig { bend_weight, ..TrackerConfig::default() },
            q: &q,
            front: (2000.0, 0.0, 0.0),
            shoulders: [DVec3::new(0.0, 0.0, 2000.0), DVec3::new(400.0, 0.0, 2000.0)],
            sw: 360.0,
            predicted: [None, None],
            cell_mm: 20.0,
            width: q.len(),
        };
        let s = DVec3::new(0.0, 0.0, 2000.0);
        let found = arms(TrackerConfig::default().bend_weight).hand(&cells, s).unwrap().position;
        assert!((found - hand).length() < 100.0, "{found:?}");
        // By the straight line alone, the far end is about the elbow.
        let straight = arms(0.0).hand(&cells, s).unwrap().position;
        assert!((straight - elbow).length() < (straight - hand).length(), "{straight:?}");
    }

    #[test]
    fn a_sliver_far_from_both_found_hands_is_no_arms() {
        // Each hand predicted on its own free forearm, and a sliver of two
        // cells by the hip, far from both: it would be the far end of either.
        let w = 10;
        let mut q = vec![DVec3::new(0.0, 0.0, 5000.0); w * 3];
        let (mut right, mut left) = (Vec::new(), Vec::new());
        for col in 0..4 {
            q[col] = DVec3::new(-400.0 + col as f64 * 20.0, 0.0, 1800.0);
            q[col + 6] = DVec3::new(300.0 + col as f64 * 20.0, 0.0, 1800.0);
            right.push(col);
            left.push(col + 6);
        }
        let sliver = vec![w * 2, 1 + w * 2];
        q[w * 2] = DVec3::new(-60.0, -100.0, 2000.0);
        q[1 + w * 2] = DVec3::new(-40.0, -100.0, 2000.0);
        let arms = Arms {
            config: TrackerConfig::default(),
            q: &q,
            front: (2100.0, 0.0, 0.0),
            shoulders: [DVec3::new(-180.0, 300.0, 2100.0), DVec3::new(180.0, 300.0, 2100.0)],
            sw: 360.0,
            predicted: [Some(DVec3::new(-360.0, 0.0, 1800.0)), Some(DVec3::new(320.0, 0.0, 1800.0))],
            cell_mm: 20.0,
            width: w,
        };
        let limbs = [limb(&arms, right.clone()), limb(&arms, left.clone()), limb(&arms, sliver)];
        assert_eq!(arms.assign(&limbs), [right, left]);
    }

    #[test]
    fn a_track_predicts_along_its_motion_and_is_forgotten_after_its_memory() {
        let a = HandTrack::update(None, Some(DVec3::new(0.0, 0.0, 1000.0))).unwrap();
        assert_eq!(a.predicted(), DVec3::new(0.0, 0.0, 1000.0));
        let b = HandTrack::update(Some(a), Some(DVec3::new(40.0, 0.0, 1000.0))).unwrap();
        // Half of the 40 mm step: the first motion is not trusted whole.
        assert!((b.predicted() - DVec3::new(60.0, 0.0, 1000.0)).length() < 1e-9, "{b:?}");
        // Missed for a frame: expected two steps on, never more than the cap.
        let c = HandTrack::update(Some(b), None).unwrap();
        assert_eq!(c.age, 1);
        assert!((c.predicted() - DVec3::new(80.0, 0.0, 1000.0)).length() < 1e-9);
        let fast = HandTrack { velocity: DVec3::new(500.0, 0.0, 0.0), ..c };
        assert!((fast.predicted() - fast.position).length() <= MAX_PREDICTION_MM + 1e-9);
        let mut t = Some(c);
        for _ in 0..HAND_MEMORY {
            t = HandTrack::update(t, None);
        }
        assert!(t.is_none(), "forgotten after {HAND_MEMORY} frames");
    }
}
