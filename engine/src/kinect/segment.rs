//! The tracker's segmentation helpers: the floor, the opening of the
//! torso-depth part (bridging shadows within one surface, not one between
//! the hip and an arm hanging beside it), which opened pieces are the
//! person's torso (not a cabinet or a wall's edge touching them), the
//! waist an opening cut the torso at, and a leg cut away from an arm whose
//! hand touches it. Pure functions over the
//! tracker's grid (levelled points and labels); no state, no I/O.

use glam::DVec3;

use super::grid::{self, Grid};

/// Gives back to the `torso` the rows where the opening cut it at a waist
/// narrower than its square: a run of `band` cells (at the torso's depth)
/// across the whole body, from its outline on one side to its outline on
/// the other, holding no torso cell, with torso within `reach` rows above
/// and below each of its cells, and at least `least` cells long. An arm
/// or a hand beside the torso meets it or the body's other parts, and is
/// no such run. Returns how many cells it gave back.
pub(super) fn fill_waist(w: usize, h: usize, band: &[bool], torso: &mut [bool], reach: usize, least: usize) -> usize {
    // Measured against the torso as the opening left it, not as given back.
    let opened = torso.to_vec();
    let torso_near = |x: usize, y: usize, up: bool| {
        (1..=reach).any(|d| {
            let yy = if up { y.checked_sub(d) } else { Some(y + d).filter(|&v| v < h) };
            yy.is_some_and(|yy| opened[x + w * yy])
        })
    };
    let mut given = 0;
    for y in 0..h {
        let mut x = 0;
        while x < w {
            if !band[x + w * y] {
                x += 1;
                continue;
            }
            let start = x;
            while x < w && band[x + w * y] {
                x += 1;
            }
            let run = start..x;
            let bounded = start > 0 && x < w;
            let across = run.clone().all(|x| !opened[x + w * y] && torso_near(x, y, true) && torso_near(x, y, false));
            if bounded && across && run.len() >= least {
                for x in run {
                    torso[x + w * y] = true;
                    given += 1;
                }
            }
        }
    }
    given
}

/// Which opened pieces (labels, sizes) are the torso. A cabinet or a wall's
/// edge touching the person survives the opening as a piece of its own,
/// with nothing of them above it, or a top face as wide as itself. The
/// torso is the largest piece (of those at least a fifth of the largest)
/// with a head above it (at least `head_cells` of the person's own cells
/// over its middle, or cells leaving the image, and the band beside them
/// holding at most `wide_top` of their count), with the pieces within its
/// breadth that have something of the person above them and are a fifth of
/// its size or lie above its top (the chest over an arm held across it,
/// small beside the hips and legs below the arm); without a head
/// anywhere, the pieces with something above them; without those, every
/// big one (the caller then refuses a headless person).
pub(super) fn torso_pieces(
    w: usize,
    labels: &[u32],
    sizes: &[usize],
    q: &[DVec3],
    own: impl Fn(usize) -> bool,
    head_cells: f64,
    wide_top: f64,
) -> Vec<bool> {
    let largest = sizes.iter().copied().max().unwrap_or(0);
    let big: Vec<bool> = sizes.iter().map(|&s| s * 5 >= largest).collect();
    // Pieces worth a look: the big ones, and (the legs making the piece below
    // an arm across the chest the largest) smaller ones that may be the chest above it.
    let some: Vec<bool> = sizes.iter().map(|&s| s * 20 >= largest).collect();
    let m = sizes.len();
    let (mut lo, mut hi) = (vec![f64::INFINITY; m], vec![f64::NEG_INFINITY; m]);
    let mut ysum = vec![0.0; m];
    for (i, &l) in labels.iter().enumerate() {
        if l != u32::MAX && some[l as usize] {
            lo[l as usize] = lo[l as usize].min(q[i].x);
            hi[l as usize] = hi[l as usize].max(q[i].x);
            ysum[l as usize] += q[i].y;
        }
    }
    // Something above (`loose`): a head, or the chest over a hip cut off by
    // an arm. A head (`narrow`) leaves the band beside it empty, where a box's
    // top face or a chest fills it as densely (half as many cells, the band
    // being half as wide).
    let (mut loose, mut narrow) = (vec![false; m], vec![false; m]);
    let mut tops = vec![f64::NEG_INFINITY; m];
    let mut heads = vec![0usize; m];
    for l in (0..m).filter(|&l| some[l]) {
        let (width, mid) = (hi[l] - lo[l], (lo[l] + hi[l]) * 0.5);
        let top = labels
            .iter()
            .enumerate()
            .filter(|&(i, &x)| x == l as u32 && (q[i].x - mid).abs() <= width / 6.0)
            .map(|(i, _)| q[i].y)
            .fold(f64::NEG_INFINITY, f64::max);
        let (mut above, mut beside, mut edge) = (0usize, 0usize, false);
        for i in (0..q.len()).filter(|&i| own(i) && labels[i] != l as u32) {
            let dx = (q[i].x - mid).abs();
            if q[i].y > top + 20.0 && q[i].y < top + 0.6 * width && dx < 0.3 * width {
                above += 1;
                edge |= i / w == 0;
            } else if q[i].y > top + 20.0 && q[i].y < top + 0.25 * width && dx < 0.45 * width {
                beside += 1;
            }
        }
        tops[l] = top;
        heads[l] = above;
        loose[l] = above as f64 >= head_cells || edge;
        narrow[l] = loose[l] && beside as f64 <= wide_top * above as f64;
    }
    // Of the pieces with a head above them, the one with the most head: a
    // cabinet beside the person, joined to its own side face, may be larger
    // than the torso and have a few cells of something above it (its far
    // edge, the arm beside it), but not a head's worth.
    if let Some(main) = (0..m).filter(|&l| narrow[l] && big[l]).max_by_key(|&l| (heads[l], sizes[l])) {
        // The torso under that head, and what an arm cut from it beneath it, or above it.
        return (0..m)
            .map(|l| {
                let mid = (lo[l] + hi[l]) * 0.5;
                // Within the main piece's breadth: a cabinet's edge beside it is not.
                let beside = mid > lo[main] && mid < hi[main];
                // The chest above an arm held across it: over the main piece's top, with a head above.
                let over = ysum[l] / sizes[l] as f64 > tops[main];
                l == main || (loose[l] && (sizes[l] * 5 >= sizes[main] || over) && beside)
            })
            .collect();
    }
    let Some(largest) = (0..m).filter(|&l| loose[l] && big[l]).map(|l| sizes[l]).max() else { return big };
    (0..m).map(|l| loose[l] && sizes[l] * 5 >= largest).collect()
}

/// A limb's cells less the leg it touches: below the torso's bottom, the
/// cells within the x range of the limb's lowest part (a leg runs upright
/// from the floor or the image's edge; a hand beside it hangs outside that range).
pub(super) fn cut_leg(cells: &[usize], q: &[DVec3], torso_bottom: f64, cell_mm: f64) -> Vec<usize> {
    let lowest = cells.iter().map(|&i| q[i].y).fold(f64::INFINITY, f64::min);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &i in cells.iter().filter(|&&i| q[i].y < lowest + 100.0) {
        lo = lo.min(q[i].x);
        hi = hi.max(q[i].x);
    }
    let (lo, hi) = (lo - cell_mm, hi + cell_mm);
    cells.iter().copied().filter(|&i| !(q[i].y < torso_bottom && q[i].x >= lo && q[i].x <= hi)).collect()
}

/// The connected pieces (8-connected, depth-continuous) of a set of cells:
/// what cutting the legs out of a limb leaves may be several, an arm and a
/// strip of the far hip or the other leg.
pub(super) fn pieces(w: usize, h: usize, cells: &[usize], z: &[f64], base_mm: f64) -> Vec<Vec<usize>> {
    let mut mask = vec![false; w * h];
    for &i in cells {
        mask[i] = true;
    }
    let (mut labels, mut stack) = (Vec::new(), Vec::new());
    let sizes = grid::components(w, h, &mask, z, base_mm, &mut labels, &mut stack);
    let mut out: Vec<Vec<usize>> = sizes.iter().map(|&s| Vec::with_capacity(s)).collect();
    for &i in cells {
        out[labels[i] as usize].push(i);
    }
    out
}

/// Opens the torso-depth `mask` with a (2r+1)² square into `out`. Cells
/// before the torso (`z <= before_z`, in the person) count as torso for the
/// erosion, so arms held before it do not cut it apart; holes between
/// person cells (projector shadows, dropped edge pixels) count too, all of
/// them (this first opening only fits the torso's plane).
#[allow(clippy::too_many_arguments)]
pub(super) fn open_torso(
    w: usize,
    h: usize,
    z: &[f64],
    in_person: &[bool],
    mask: &[bool],
    before_z: f64,
    r: usize,
    tmp: &mut Vec<bool>,
    out: &mut Vec<bool>,
    table: &mut Vec<u32>,
) {
    let before: Vec<bool> = (0..w * h).map(|i| in_person[i] && z[i] > 0.0 && z[i] <= before_z).collect();
    open_torso_split(w, h, z, mask, &before, r, f64::INFINITY, tmp, out, table);
}

/// `open_torso` with the cells before the torso given, bridging only the
/// holes whose sides differ in depth by less than `shadow_step_mm` (or
/// where one side stands before the torso).
#[allow(clippy::too_many_arguments)]
pub(super) fn open_torso_split(
    w: usize,
    h: usize,
    z: &[f64],
    mask: &[bool],
    before: &[bool],
    r: usize,
    shadow_step_mm: f64,
    tmp: &mut Vec<bool>,
    out: &mut Vec<bool>,
    table: &mut Vec<u32>,
) {
    out.clear();
    out.extend((0..w * h).map(|i| mask[i] || before[i]));
    let body = &*out;
    // Whether a hole lies between body cells, and whether those are of one
    // surface (or one stands before it: an arm casting its shadow on the
    // chest), not the body and an arm hanging beside it at another depth.
    let hole = |i: usize| {
        let (x, y) = (i % w, i / w);
        // The first body cell within three steps one way.
        let near = |dx: isize, dy: isize| {
            (1..=3).find_map(|s| {
                let (nx, ny) = (x as isize + dx * s, y as isize + dy * s);
                let inside = nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h;
                let j = if inside { nx as usize + w * ny as usize } else { return None };
                body[j].then_some(j)
            })
        };
        let across = |a: Option<usize>, b: Option<usize>| match (a, b) {
            (Some(a), Some(b)) => Some(before[a] || before[b] || (z[a] - z[b]).abs() < shadow_step_mm),
            _ => None,
        };
        if z[i] != 0.0 {
            return (false, false);
        }
        let (row, col) = (across(near(-1, 0), near(1, 0)), across(near(0, -1), near(0, 1)));
        (row.is_some() || col.is_some(), row == Some(true) || col == Some(true))
    };
    let holes: Vec<(bool, bool)> = (0..w * h).map(hole).collect();
    let opened = |fill: &dyn Fn(usize) -> bool, tmp: &mut Vec<bool>, out: &mut Vec<bool>, table: &mut Vec<u32>| {
        tmp.clear();
        tmp.extend((0..w * h).map(|i| mask[i] || before[i] || fill(i)));
        grid::erode(w, h, tmp, r, table, out);
        std::mem::swap(tmp, out);
        grid::dilate(w, h, tmp, r, table, out);
    };
    // Opened across every hole, the hips and legs stay one with the torso;
    // across the shadows of one surface only, an arm hanging beside the
    // hip stays apart. A piece that only bridging a shadow between depths
    // keeps is arm where it lies beside the torso; reaching below it (the
    // legs, one before the other, and the flanks over them), it stays torso.
    opened(&|i| holes[i].0, tmp, out, table);
    if !holes.iter().any(|&(any, same)| any && !same) {
        return;
    }
    let mut strict = Vec::new();
    opened(&|i| holes[i].1, tmp, &mut strict, table);
    let Some(bottom) = (0..w * h).rev().find(|&i| strict[i] && mask[i]).map(|i| i / w) else { return };
    let extra: Vec<bool> = (0..w * h).map(|i| out[i] && !strict[i] && mask[i]).collect();
    let (mut labels, mut stack) = (Vec::new(), Vec::new());
    let sizes = grid::components(w, h, &extra, z, f64::INFINITY, &mut labels, &mut stack);
    let mut bridged = vec![false; sizes.len()];
    for i in (0..w * h).filter(|&i| extra[i]) {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        let by_shadow = (-1..=1isize).any(|dy| {
            (-1..=1isize).any(|dx| {
                let (nx, ny) = (x + dx, y + dy);
                nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h && {
                    let (any, same) = holes[nx as usize + w * ny as usize];
                    any && !same
                }
            })
        });
        bridged[labels[i] as usize] |= by_shadow;
    }
    // A piece reaching below the torso is the legs (or joined to them); one
    // wider in some row than the opening's half-side is no arm but torso
    // (an unbridged hole where the torso is barely as wide as the square).
    let mut lowest = vec![0usize; sizes.len()];
    let mut widest = vec![0usize; sizes.len()];
    let mut row_count = vec![0usize; sizes.len()];
    for y in 0..h {
        for i in (w * y..w * (y + 1)).filter(|&i| extra[i]) {
            let l = labels[i] as usize;
            lowest[l] = y;
            row_count[l] += 1;
            widest[l] = widest[l].max(row_count[l]);
        }
        for i in (w * y..w * (y + 1)).filter(|&i| extra[i]) {
            row_count[labels[i] as usize] = 0;
        }
    }
    let arm = |l: usize| bridged[l] && lowest[l] <= bottom && widest[l] <= r;
    for (i, o) in out.iter_mut().enumerate() {
        *o &= !(extra[i] && arm(labels[i] as usize));
    }
}

/// The floor, if the bottom of the image shows one: of planes through three
/// cells of the bottom rows and within about 35 degrees of horizontal, the
/// one (unit normal, offset) that most cells of the lower half lie within
/// 30 mm of, with at most a twentieth as many cells 150 mm or more below it
/// (RANSAC with a fixed seed, so tracking is deterministic).
pub(super) fn floor_plane(g: &Grid) -> Option<(DVec3, f64)> {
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
        // Nothing stands below a floor: a plane that cuts through the person
        // (an arm held towards the camera and the legs below it, seen at a
        // slant) has as much of the scene beneath it as on it.
        let (mut count, mut below) = (0, 0);
        for &i in &cand {
            let s = nrm.dot(g.p[i]) + d;
            count += (s.abs() < 30.0) as usize;
            below += (s < -150.0) as usize;
        }
        if count > best_count && below * 20 <= count {
            best_count = count;
            best = Some((nrm, d));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A torso (20 cells wide) with legs below it, one standing before the
    /// other past a hole; beside it, past a shadow a cell wide, an arm at
    /// depth `arm_z` whose hand touches the hip lower down. What the
    /// opening keeps of the arm's cells, and of the legs'.
    fn opened(arm_z: f64, shadow_step_mm: f64) -> (usize, usize) {
        let (w, h) = (40, 46);
        let mut z = vec![0.0; w * h];
        let mut set = |cols: std::ops::RangeInclusive<usize>, rows: std::ops::RangeInclusive<usize>, d: f64| {
            for y in rows {
                for x in cols.clone() {
                    z[x + w * y] = d;
                }
            }
        };
        set(5..=24, 3..=35, 2000.0);
        set(26..=29, 8..=33, arm_z);
        set(25..=25, 31..=33, 1950.0);
        set(5..=11, 36..=45, 2000.0);
        set(13..=19, 36..=45, 1880.0);
        let mask: Vec<bool> = z.iter().map(|&d| d > 0.0).collect();
        let before = vec![false; w * h];
        let (mut tmp, mut out, mut table) = (Vec::new(), Vec::new(), Vec::new());
        open_torso_split(w, h, &z, &mask, &before, 5, shadow_step_mm, &mut tmp, &mut out, &mut table);
        let kept = |cols: std::ops::RangeInclusive<usize>, rows: std::ops::RangeInclusive<usize>| {
            rows.flat_map(|y| cols.clone().map(move |x| x + w * y)).filter(|&i| out[i] && mask[i]).count()
        };
        (kept(26..=29, 8..=33), kept(5..=19, 36..=45))
    }

    #[test]
    fn a_limb_cut_from_its_leg_falls_into_its_pieces() {
        // Two legs from the image's bottom edge, which cuts the far one 150
        // mm higher (levelled), and a hand hanging beside the near one,
        // touching it below the torso's bottom (y = -40).
        let (w, h) = (20, 30);
        let mut q = vec![DVec3::ZERO; w * h];
        let mut cells = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let i = x + w * y;
                let p = DVec3::new(x as f64 * 20.0, -(y as f64) * 20.0, 2000.0);
                q[i] = match x {
                    1..=2 if y < 15 => p,
                    3..=4 if y == 12 => p,
                    5..=8 if y >= 10 => p,
                    12..=15 if y >= 10 => p + DVec3::Y * 150.0,
                    _ => continue,
                };
                cells.push(i);
            }
        }
        let z = vec![2000.0; w * h];
        let sizes = |cells: &[usize], z: &[f64]| pieces(w, h, cells, z, 60.0).iter().map(Vec::len).collect::<Vec<_>>();
        assert_eq!(sizes(&cells, &z), vec![2 * 15 + 2 + 4 * 20, 4 * 20], "the arm joined to the near leg, the far leg");
        // The cut takes the near leg under the limb's lowest cells.
        let kept = cut_leg(&cells, &q, -40.0, 20.0);
        assert_eq!(
            sizes(&kept, &z),
            vec![2 * 15 + 1, 4 * 20],
            "the arm (less a contact cell in the leg's range), the far leg apart"
        );
    }

    #[test]
    fn a_slanted_surface_with_the_scene_below_it_is_no_floor() {
        // The lower half: a floor at y = -1000 on the left; on the right, a
        // surface tilted 30 degrees with more cells than the floor (an arm
        // held towards the camera, the legs below it, seen together at a
        // slant), and below it the shins standing on the floor.
        let (w, h) = (60, 40);
        let mut g = Grid { w, h, cell: 1, z: vec![0.0; w * h], p: vec![DVec3::ZERO; w * h] };
        let slant = 30f64.to_radians().tan();
        for y in h / 2..h {
            for x in 0..w {
                let px = (x as f64 - 30.0) * 20.0;
                let p = if x < 20 {
                    DVec3::new(px, -1000.0, 1800.0 + 40.0 * (h - 1 - y) as f64)
                } else if y < h - 2 {
                    let z = 1000.0 + 20.0 * (y - h / 2) as f64;
                    DVec3::new(px, -300.0 - slant * (z - 1000.0), z)
                } else {
                    DVec3::new(px, -750.0 + 50.0 * (h - 1 - y) as f64, 1000.0)
                };
                g.p[x + w * y] = p;
                g.z[x + w * y] = p.z;
            }
        }
        let (nrm, d) = floor_plane(&g).expect("the floor shows");
        assert!(nrm.y > 0.999, "the floor's normal is the vertical, not {nrm}");
        assert!((d - 1000.0).abs() < 1.0, "the floor lies 1000 mm below, not {d}");
    }

    #[test]
    fn the_opening_bridges_a_shadow_within_one_surface_not_one_beside_an_arm() {
        let legs = 2 * 7 * 10;
        // The arm 100 mm before the hip: the shadow between them is no hole
        // in one surface, and the arm is no torso; the legs still are.
        assert_eq!(opened(1900.0, 60.0), (0, legs));
        // Bridging every hole keeps most of the arm in the torso.
        assert!(opened(1900.0, f64::INFINITY).0 > 60);
        // A hole within one surface is bridged.
        assert_eq!(opened(2010.0, 60.0).1, legs);
        assert!(opened(2010.0, 60.0).0 > 60);
    }

    #[test]
    fn a_waist_narrower_than_the_opening_is_given_back_to_the_torso_an_arm_beside_it_is_not() {
        // A 30x30 body: the chest (rows 0-9) and the hips (rows 16-29) are
        // torso, 20 cells wide (columns 5-24); the waist between them (rows
        // 10-15) is at the torso's depth but was opened away. An arm hangs
        // beside the hips (columns 26-27, rows 12-25), apart from them by a
        // column, and a hand lies beside the waist on the left (columns 2-3,
        // rows 12-13), touching it.
        let (w, h) = (30, 30);
        let mut band = vec![false; w * h];
        let mut torso = vec![false; w * h];
        for y in 0..h {
            for x in 5..25 {
                band[x + w * y] = true;
                torso[x + w * y] = !(10..16).contains(&y);
            }
        }
        for y in 12..26 {
            band[26 + w * y] = true;
            band[27 + w * y] = true;
        }
        let mut with_hand = band.clone();
        for y in 12..14 {
            for x in 2..5 {
                with_hand[x + w * y] = true;
            }
        }
        let mut t = torso.clone();
        assert_eq!(fill_waist(w, h, &band, &mut t, 9, 4), 6 * 20, "the whole waist is given back");
        assert!((12..26).all(|y| !t[26 + w * y]), "the arm stays no torso");
        // A gap taller than the reach stays: no waist is so tall.
        let mut t = torso.clone();
        assert_eq!(fill_waist(w, h, &band, &mut t, 4, 4), 2 * 20, "only the rows within reach of both");
        // The rows the hand runs into do not reach the body's outline.
        let mut t = torso;
        assert_eq!(fill_waist(w, h, &with_hand, &mut t, 9, 4), 4 * 20);
        assert!(!t[2 + w * 12] && !t[10 + w * 12], "the rows the hand touches stay");
    }
}
