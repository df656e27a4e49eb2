//! Torso and hand tracking from one depth frame, without NiTE: segment the
//! nearest person-sized surface, take the part at torso depth and open it
//! with a square wider than an arm and a head (what survives is the torso),
//! then treat every other part of the person (arms beside the body, arms
//! and hands in front of it) as limbs: each limb goes to the shoulder it
//! starts nearest to, and its hand is the end farthest from that shoulder.
//!
//! What cannot be seen is reported as lost (`None`), never predicted.

use glam::DVec3;

use super::frame::{DepthFrame, Intrinsics};
use super::grid::{self, Grid};
use super::pose::{Body, Hand};

/// Tuning of the tracker; the defaults are an adult 1-3.5 m from a Kinect v1.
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
    /// Widths across the shoulders accepted for a person.
    pub shoulder_span_mm: (f64, f64),
    /// Half-thickness of the torso-depth band around the person's median depth.
    pub torso_band_mm: f64,
    /// Half-side of the opening square; wider than an arm's and a head's half-width.
    pub opening_mm: f64,
    /// Height of the torso from the top of the shoulders: the part averaged for its centre.
    pub torso_height_mm: f64,
    /// The torso centre (mid-chest) lies this far below the top of the shoulders.
    pub torso_drop_mm: f64,
    /// The torso centre lies this far behind its visible front.
    pub torso_depth_mm: f64,
    /// Shoulder-joint distance over the width across the shoulders
    /// (biacromial over bideltoid breadth is about 0.8 in adults).
    pub shoulder_joint_ratio: f64,
    /// Shoulder joints lie this far below the top of the shoulders.
    pub shoulder_drop_mm: f64,
    /// Depth of the cap at a limb's end that is averaged into the hand.
    pub hand_cap_mm: f64,
    /// Distance from the cap's centroid back along the limb to the hand's centre.
    pub hand_centre_mm: f64,
    /// Depth from the visible front of a hand to its centre (2r/3 for a ball of radius r).
    pub hand_depth_mm: f64,
    /// A limb whose end is nearer its shoulder than this is no arm.
    pub min_reach_mm: f64,
    /// Smaller pieces are noise (a hand seen end-on covers about 8000 mm²).
    pub min_limb_area_mm2: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            max_range_mm: 4000.0,
            continuity_mm: 60.0,
            min_person_area_m2: 0.08,
            max_person_area_m2: 1.6,
            shoulder_span_mm: (250.0, 800.0),
            torso_band_mm: 170.0,
            opening_mm: 115.0,
            torso_height_mm: 600.0,
            torso_drop_mm: 270.0,
            torso_depth_mm: 80.0,
            shoulder_joint_ratio: 0.82,
            shoulder_drop_mm: 45.0,
            hand_cap_mm: 40.0,
            hand_centre_mm: 35.0,
            hand_depth_mm: 33.0,
            min_reach_mm: 180.0,
            min_limb_area_mm2: 5000.0,
        }
    }
}

/// The tracker with its scratch buffers (reused between frames) and the
/// previous body, used only to tell which hand is which when a hand floats
/// in front of the chest.
pub struct Tracker {
    pub config: TrackerConfig,
    grid: Grid,
    labels: Vec<u32>,
    stack: Vec<usize>,
    mask: Vec<bool>,
    torso: Vec<bool>,
    tmp: Vec<bool>,
    table: Vec<u32>,
    members: Vec<usize>,
    floor: Vec<bool>,
    previous: Option<Body>,
}

struct Limb {
    cells: Vec<usize>,
    root_right: f64,
    root_left: f64,
    centroid: DVec3,
}

impl Tracker {
    pub fn new(config: TrackerConfig) -> Tracker {
        Tracker {
            config,
            grid: Grid::new(),
            labels: Vec::new(),
            stack: Vec::new(),
            mask: Vec::new(),
            torso: Vec::new(),
            tmp: Vec::new(),
            table: Vec::new(),
            members: Vec::new(),
            floor: Vec::new(),
            previous: None,
        }
    }

    /// Tracks one frame with the Kinect v1 camera model.
    pub fn track(&mut self, frame: &DepthFrame) -> Option<Body> {
        let k = Intrinsics::kinect_v1(frame.width, frame.height);
        self.track_with(frame, &k)
    }

    pub fn track_with(&mut self, frame: &DepthFrame, k: &Intrinsics) -> Option<Body> {
        let body = self.track_inner(frame, k);
        self.previous = body;
        body
    }

    fn track_inner(&mut self, frame: &DepthFrame, k: &Intrinsics) -> Option<Body> {
        let c = self.config;
        if frame.depth.len() != (frame.width * frame.height) as usize || frame.width < 16 || frame.height < 16 {
            return None;
        }
        self.grid.fill(frame, k, c.max_range_mm);
        let g = &self.grid;
        let (w, h, n) = (g.w, g.h, g.w * g.h);

        // 1. The nearest person-sized surface. Floor cells are left out first,
        //    or the feet would join the person to the floor and the room.
        let plane = floor_plane(g);
        self.floor.clear();
        self.floor
            .extend((0..n).map(|i| g.z[i] > 0.0 && plane.is_some_and(|(nrm, d)| (nrm.dot(g.p[i]) + d).abs() < 50.0)));
        self.mask.clear();
        self.mask.extend((0..n).map(|i| g.z[i] > 0.0 && !self.floor[i]));
        let sizes = grid::components(w, h, &self.mask, &g.z, c.continuity_mm, &mut self.labels, &mut self.stack);
        let mut area = vec![0.0; sizes.len()];
        let mut zsum = vec![0.0; sizes.len()];
        for i in 0..n {
            let l = self.labels[i];
            if l != u32::MAX {
                let s = g.cell_mm(k, g.z[i]);
                area[l as usize] += s * s * 1e-6;
                zsum[l as usize] += g.z[i];
            }
        }
        let person = (0..sizes.len())
            .filter(|&l| area[l] >= c.min_person_area_m2 && area[l] <= c.max_person_area_m2)
            .min_by(|&a, &b| (zsum[a] / sizes[a] as f64).total_cmp(&(zsum[b] / sizes[b] as f64)))?;
        self.members.clear();
        self.members.extend((0..n).filter(|&i| self.labels[i] == person as u32));
        let mut depths: Vec<f64> = self.members.iter().map(|&i| g.z[i]).collect();
        depths.sort_unstable_by(f64::total_cmp);
        let z_person = depths[depths.len() / 2];
        let centre = self.members.iter().fold(DVec3::ZERO, |a, &i| a + g.p[i]) / self.members.len() as f64;

        // 2. Everything near enough to be part of that person, and the part at torso depth.
        let floor = &self.floor;
        let in_person = |i: usize| {
            let p = g.p[i];
            g.z[i] > 0.0
                && !floor[i]
                && p.z > z_person - 900.0
                && p.z < z_person + c.torso_band_mm + 100.0
                && (p.x - centre.x).abs() < 1100.0
                && (p.y - centre.y).abs() < 1300.0
        };
        self.mask.clear();
        self.mask.extend((0..n).map(|i| in_person(i) && (g.z[i] - z_person).abs() < c.torso_band_mm));

        // 3. Open the torso-depth part: arms, head and legs are thinner than the
        //    square. Cells in front of the torso (arms and hands held before it)
        //    count as torso for the erosion, so they do not cut it apart.
        let cell_mm = g.cell_mm(k, z_person);
        let r = ((c.opening_mm / cell_mm).round() as usize).max(1);
        self.torso.clear();
        self.torso.extend((0..n).map(|i| self.mask[i] || (in_person(i) && g.z[i] <= z_person - c.torso_band_mm)));
        let body = &self.torso;
        // Holes between person cells (projector shadows beside an arm, dropped
        // edge pixels) count too: they hide the torso, they are not background.
        let hole_inside = |i: usize| {
            let (x, y) = (i % w, i / w);
            let near = |dx: isize, dy: isize| {
                (1..=3).any(|s| {
                    let (nx, ny) = (x as isize + dx * s, y as isize + dy * s);
                    nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h && body[nx as usize + w * ny as usize]
                })
            };
            g.z[i] == 0.0 && ((near(-1, 0) && near(1, 0)) || (near(0, -1) && near(0, 1)))
        };
        self.tmp.clear();
        self.tmp.extend((0..n).map(|i| body[i] || hole_inside(i)));
        grid::erode(w, h, &self.tmp, r, &mut self.table, &mut self.torso);
        std::mem::swap(&mut self.tmp, &mut self.torso);
        grid::dilate(w, h, &self.tmp, r, &mut self.table, &mut self.torso);
        for i in 0..n {
            self.torso[i] &= self.mask[i];
        }
        // Keep the opened pieces of some size (the torso may be cut by an arm held before it).
        let torso_sizes = grid::components(w, h, &self.torso, &g.z, c.continuity_mm, &mut self.labels, &mut self.stack);
        let largest = torso_sizes.iter().copied().max()?;
        let mut tcount = 0;
        for i in 0..n {
            let l = self.labels[i];
            self.torso[i] = l != u32::MAX && torso_sizes[l as usize] * 5 >= largest;
            tcount += self.torso[i] as usize;
        }
        let torso_area = tcount as f64 * cell_mm * cell_mm * 1e-6;
        if torso_area < c.min_person_area_m2 * 0.5 {
            return None;
        }
        let top = (0..n).filter(|&i| self.torso[i]).map(|i| g.p[i].y).fold(f64::NEG_INFINITY, f64::max);
        let (mut sum, mut cnt, mut front) = (DVec3::ZERO, 0usize, Vec::new());
        for i in (0..n).filter(|&i| self.torso[i] && g.p[i].y > top - c.torso_height_mm) {
            sum += g.p[i];
            cnt += 1;
            front.push(g.z[i]);
        }
        if cnt == 0 {
            return None;
        }
        front.sort_unstable_by(f64::total_cmp);
        let mid = sum / cnt as f64;
        let torso = DVec3::new(mid.x, top - c.torso_drop_mm, front[front.len() / 2] + c.torso_depth_mm);

        // Width across the shoulders, just below their top, from the unopened
        // torso-depth part (the opening rounds the shoulders off). Each side is
        // walked out from the centre line, and the narrower side counts twice,
        // so an arm raised or held out on one side does not widen the body.
        let (cx, _) = k.project(torso);
        let gcx = ((cx / g.cell as f64) as usize).min(w - 1);
        let (mut left_half, mut right_half) = (Vec::new(), Vec::new());
        for gy in 0..h {
            let i0 = gcx + w * gy;
            if !self.torso[i0] || g.p[i0].y > top - 30.0 || g.p[i0].y < top - 110.0 {
                continue;
            }
            for (dir, out) in [(1isize, &mut left_half), (-1isize, &mut right_half)] {
                let (mut gx, mut gap, mut last) = (gcx as isize, 0, gcx);
                while gx >= 0 && (gx as usize) < w && gap <= 2 {
                    if self.mask[gx as usize + w * gy] {
                        last = gx as usize;
                        gap = 0;
                    } else {
                        gap += 1;
                    }
                    gx += dir;
                }
                out.push((g.p[last + w * gy].x - torso.x).abs() + cell_mm * 0.5);
            }
        }
        if left_half.is_empty() {
            return None;
        }
        left_half.sort_unstable_by(f64::total_cmp);
        right_half.sort_unstable_by(f64::total_cmp);
        let outer = 2.0 * left_half[left_half.len() / 2].min(right_half[right_half.len() / 2]);
        if outer < c.shoulder_span_mm.0 || outer > c.shoulder_span_mm.1 {
            return None;
        }
        let sw = outer * c.shoulder_joint_ratio;
        let sy = top - c.shoulder_drop_mm;
        let right_shoulder = DVec3::new(torso.x - sw * 0.5, sy, torso.z);
        let left_shoulder = DVec3::new(torso.x + sw * 0.5, sy, torso.z);

        // 4. Limbs: the rest of the person, less the torso, the head above it
        //    and the legs that run from below it out of the image or to the floor.
        grid::dilate(w, h, &self.torso, 1, &mut self.table, &mut self.tmp);
        self.mask.clear();
        for i in 0..n {
            let p = g.p[i];
            let head = (p.x - torso.x).abs() < 0.32 * sw && p.y > top - 40.0;
            self.mask.push(in_person(i) && !self.tmp[i] && !head);
        }
        let limb_sizes = grid::components(w, h, &self.mask, &g.z, c.continuity_mm, &mut self.labels, &mut self.stack);
        let mut limbs: Vec<Limb> = Vec::new();
        for (l, &size) in limb_sizes.iter().enumerate() {
            if (size as f64) * cell_mm * cell_mm < c.min_limb_area_mm2 {
                continue;
            }
            let cells: Vec<usize> = (0..n).filter(|&i| self.labels[i] == l as u32).collect();
            // Legs run out of the image or down to the floor below the torso.
            let grounded = |i: usize| i / w == h - 1 || plane.is_some_and(|(nrm, d)| nrm.dot(g.p[i]) + d < 150.0);
            let leg = cells.iter().any(|&i| grounded(i)) && cells.iter().all(|&i| g.p[i].y < torso.y);
            if leg {
                continue;
            }
            let root = |s: DVec3| cells.iter().map(|&i| (g.p[i] - s).length()).fold(f64::INFINITY, f64::min);
            let centroid = cells.iter().fold(DVec3::ZERO, |a, &i| a + g.p[i]) / cells.len() as f64;
            limbs.push(Limb { root_right: root(right_shoulder), root_left: root(left_shoulder), cells, centroid });
        }

        // 5. Each limb to a side; the hand is the far end of that side's limbs.
        let mut right_cells = Vec::new();
        let mut left_cells = Vec::new();
        for limb in &limbs {
            let right = if (limb.root_right - limb.root_left).abs() > 60.0 {
                limb.root_right < limb.root_left
            } else if let Some((pr, pl)) = self.previous.and_then(|b| Some((b.right?.position, b.left?.position))) {
                (limb.centroid - pr).length() < (limb.centroid - pl).length()
            } else {
                limb.centroid.x < torso.x
            };
            if right {
                right_cells.extend_from_slice(&limb.cells);
            } else {
                left_cells.extend_from_slice(&limb.cells);
            }
        }
        let hand = |cells: &[usize], s: DVec3| -> Option<Hand> {
            let far = cells.iter().map(|&i| (g.p[i] - s).length()).fold(0.0, f64::max);
            if far < c.min_reach_mm {
                return None;
            }
            let (mut sum, mut cnt) = (DVec3::ZERO, 0usize);
            for &i in cells {
                if (g.p[i] - s).length() > far - c.hand_cap_mm {
                    sum += g.p[i];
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
            let expected = (80.0 * 80.0) / (cell_mm * cell_mm);
            let confidence = (cnt as f64 / expected).clamp(0.0, 1.0) * (cells.len() as f64 / (2.0 * expected)).min(1.0);
            Some(Hand { position: centre, confidence })
        };
        Some(Body {
            torso,
            left_shoulder,
            right_shoulder,
            shoulder_width_mm: sw,
            torso_confidence: (torso_area / 0.15).clamp(0.0, 1.0),
            left: hand(&left_cells, left_shoulder),
            right: hand(&right_cells, right_shoulder),
        })
    }
}

/// The floor, if the bottom of the image shows one: of planes through three
/// cells of the bottom rows and within about 35 degrees of horizontal, the
/// one (unit normal, offset) that most cells of the lower half lie within
/// 30 mm of (RANSAC with a fixed seed, so tracking is deterministic).
fn floor_plane(g: &Grid) -> Option<(DVec3, f64)> {
    let cand: Vec<usize> = (g.w * (g.h / 2)..g.w * g.h).filter(|&i| g.z[i] > 0.0).step_by(3).collect();
    // Where a floor shows at all, it shows in the bottom rows: sample there.
    let bottom: Vec<usize> = (g.w * (g.h - g.h / 6)..g.w * g.h).filter(|&i| g.z[i] > 0.0).collect();
    if bottom.len() < 30 {
        return None;
    }
    let mut seed = 0x2545_F491_4F6C_DD1Du64 ^ bottom.len() as u64;
    let mut pick = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        bottom[(seed % bottom.len() as u64) as usize]
    };
    let mut best: Option<(DVec3, f64)> = None;
    let mut best_count = bottom.len() / 6;
    for _ in 0..80 {
        let (a, b, c) = (g.p[pick()], g.p[pick()], g.p[pick()]);
        let nrm = (b - a).cross(c - a);
        if nrm.length() < 1e-6 {
            continue;
        }
        let mut nrm = nrm.normalize();
        if nrm.y < 0.0 {
            nrm = -nrm;
        }
        if nrm.y < 0.82 {
            continue;
        }
        let d = -nrm.dot(a);
        let count = cand.iter().filter(|&&i| (nrm.dot(g.p[i]) + d).abs() < 30.0).count();
        if count > best_count {
            best_count = count;
            best = Some((nrm, d));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinect::frame::PixelFormat;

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
}
