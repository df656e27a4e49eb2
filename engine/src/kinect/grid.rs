//! The tracker's working image: a depth frame downsampled to about 160
//! cells across (whatever the camera resolution, so tracking costs the same
//! at 320x240 and 640x480), each cell a camera-space point in mm, with the
//! few image operations the tracker needs: connected components with a
//! depth-continuity test, and square erosion / dilation through a
//! summed-area table (linear time whatever the radius).

use glam::DVec3;

use super::frame::{DepthFrame, Intrinsics};

/// Cells across the grid, for any frame width.
pub const GRID_COLUMNS: u32 = 160;

pub struct Grid {
    pub w: usize,
    pub h: usize,
    /// Camera pixels per cell side.
    pub cell: u32,
    /// Depth in mm (0 = no reading) and the camera-space point of each cell.
    pub z: Vec<f64>,
    pub p: Vec<DVec3>,
}

impl Grid {
    pub fn new() -> Grid {
        Grid { w: 0, h: 0, cell: 1, z: Vec::new(), p: Vec::new() }
    }

    /// Fills the grid from a frame: each cell holds the lower median of its
    /// valid pixels (a median keeps edges sharp where a mean would blend a
    /// hand into the torso behind it), or 0 when fewer than a quarter are
    /// valid. Cells wider than 8 pixels are sampled on an 8x8 lattice.
    pub fn fill(&mut self, f: &DepthFrame, k: &Intrinsics, max_range_mm: f64) {
        let cell = (f.width / GRID_COLUMNS).max(1);
        self.cell = cell;
        self.w = (f.width / cell) as usize;
        self.h = (f.height / cell) as usize;
        let n = self.w * self.h;
        self.z.clear();
        self.z.resize(n, 0.0);
        self.p.clear();
        self.p.resize(n, DVec3::ZERO);
        let c = cell as usize;
        let step = c.div_ceil(8);
        let samples = c.div_ceil(step) * c.div_ceil(step);
        let fw = f.width as usize;
        let max = max_range_mm.min(u16::MAX as f64) as u16;
        let centre = (c as f64 - 1.0) * 0.5;
        let mut buf = [0u16; 64];
        for gy in 0..self.h {
            for gx in 0..self.w {
                // Every sample goes in; one with no reading (or past the
                // range) as u16::MAX, so it sorts after every valid one.
                // Branch-free, as dropout is random and a branch mispredicts.
                let mut j = 0;
                let mut m = 0;
                for y in (gy * c..gy * c + c).step_by(step) {
                    let row = &f.depth[y * fw + gx * c..y * fw + gx * c + c];
                    for &d in row.iter().step_by(step) {
                        let valid = d.wrapping_sub(1) < max; // 0 < d <= max
                        buf[j] = if valid { d } else { u16::MAX };
                        j += 1;
                        m += usize::from(valid);
                    }
                }
                if m == 0 || m * 4 < samples {
                    continue;
                }
                let z = if j <= 16 {
                    buf[j..16].fill(u16::MAX);
                    lower_median16(buf[..16].try_into().expect("16 samples"), m)
                } else {
                    *buf[..j].select_nth_unstable((m - 1) / 2).1
                };
                let z = z as f64;
                let i = gx + self.w * gy;
                self.z[i] = z;
                self.p[i] = k.unproject(gx as f64 * c as f64 + centre, gy as f64 * c as f64 + centre, z);
            }
        }
    }

    /// Side of one cell in mm at depth `z`.
    pub fn cell_mm(&self, k: &Intrinsics, z: f64) -> f64 {
        k.pixel_mm(z) * self.cell as f64
    }
}

impl Default for Grid {
    fn default() -> Self {
        Grid::new()
    }
}

/// The lower median of the `m` valid samples of `a`, the others being
/// u16::MAX so that they sort last. Sorted by Batcher's odd-even merge
/// network: 63 fixed compare-exchanges, unrolled and branch-free, where a
/// comparison sort of 16 random depths mispredicts on every cell.
fn lower_median16(mut a: [u16; 16], m: usize) -> u16 {
    sort16(&mut a);
    a[(m - 1) / 2]
}

fn sort16(a: &mut [u16; 16]) {
    const N: usize = 16;
    let mut p = 1;
    while p < N {
        let mut k = p;
        while k >= 1 {
            let mut j = k % p;
            while j + k < N {
                for i in 0..k.min(N - j - k) {
                    if (i + j) / (2 * p) == (i + j + k) / (2 * p) {
                        let (x, y) = (a[i + j], a[i + j + k]);
                        a[i + j] = x.min(y);
                        a[i + j + k] = x.max(y);
                    }
                }
                j += 2 * k;
            }
            k /= 2;
        }
        p *= 2;
    }
}

/// Whether two neighbouring depths belong to one surface: the allowed jump
/// grows with depth because the sensor's depth step grows with its square.
pub fn continuous(a: f64, b: f64, base_mm: f64) -> bool {
    (a - b).abs() < base_mm + 0.02 * a.min(b)
}

/// Labels the connected components of `mask` (8-connected, depth-continuous);
/// `labels[i]` is the component index or `u32::MAX`. Returns the cell count per component.
pub fn components(
    w: usize,
    h: usize,
    mask: &[bool],
    z: &[f64],
    base_mm: f64,
    labels: &mut Vec<u32>,
    stack: &mut Vec<usize>,
) -> Vec<usize> {
    labels.clear();
    labels.resize(w * h, u32::MAX);
    let mut sizes = Vec::new();
    for start in 0..w * h {
        if !mask[start] || labels[start] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut count = 0;
        labels[start] = id;
        stack.clear();
        stack.push(start);
        while let Some(i) = stack.pop() {
            count += 1;
            let (x, y) = ((i % w) as isize, (i / w) as isize);
            for dy in -1..=1isize {
                for dx in -1..=1isize {
                    let (nx, ny) = (x + dx, y + dy);
                    if (dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                        continue;
                    }
                    let j = nx as usize + w * ny as usize;
                    if mask[j] && labels[j] == u32::MAX && continuous(z[i], z[j], base_mm) {
                        labels[j] = id;
                        stack.push(j);
                    }
                }
            }
        }
        sizes.push(count);
    }
    sizes
}

/// Of the edge of component `l`, the share that meets a nearer surface
/// (the first read cell past its edge, across up to `reach` unread cells,
/// nearer by more than the continuity jump) among the edge that meets any
/// other depth. A person stands before what is around them; a piece of the
/// wall seen between a person and a cabinet meets them, nearer, all round.
pub fn nearer_share(w: usize, h: usize, z: &[f64], labels: &[u32], l: u32, base_mm: f64, reach: usize) -> f64 {
    let (mut nearer, mut other) = (0usize, 0usize);
    for i in (0..w * h).filter(|&i| labels[i] == l) {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        for (dx, dy) in [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)] {
            let first = (1..=reach as isize + 1).find_map(|s| {
                let (nx, ny) = (x + dx * s, y + dy * s);
                if nx < 0 || ny < 0 || nx >= w as isize || ny >= h as isize {
                    return Some(None);
                }
                let j = nx as usize + w * ny as usize;
                (z[j] > 0.0).then_some(Some(j))
            });
            let Some(Some(j)) = first else { continue };
            if labels[j] == l || continuous(z[i], z[j], base_mm) {
                continue;
            }
            other += 1;
            nearer += (z[j] < z[i]) as usize;
        }
    }
    if other == 0 {
        0.0
    } else {
        nearer as f64 / other as f64
    }
}

/// Joins the components that a nearer surface cuts apart: a forearm held
/// across the chest splits the person's own surface into the part above it
/// and the part below, though the two meet behind it. Two cells of
/// different components, one above the other in a column with at most
/// `max_gap_mm` between them (cells of `cell_mm_at_1m` at 1 m, growing with
/// depth), are joined when every cell between is nearer than both (by more
/// than the continuity jump) or unread, at least one is nearer, and their
/// own depths differ by no more than a surface turned 35 degrees would
/// across that gap. Only down the columns: side by side, the person and a
/// cabinet behind their outstretched hands are not one surface. Relabels
/// `labels` in place; returns the new sizes.
#[allow(clippy::too_many_arguments)]
pub fn bridge_occluders(
    w: usize,
    h: usize,
    mask: &[bool],
    z: &[f64],
    base_mm: f64,
    max_gap_mm: f64,
    cell_mm_at_1m: f64,
    labels: &mut [u32],
    sizes: &[usize],
) -> Vec<usize> {
    let mut parent: Vec<u32> = (0..sizes.len() as u32).collect();
    fn find(parent: &mut [u32], mut a: u32) -> u32 {
        while parent[a as usize] != a {
            parent[a as usize] = parent[parent[a as usize] as usize];
            a = parent[a as usize];
        }
        a
    }
    let mut joined = false;
    for a in 0..w * h {
        let la = labels[a];
        if la == u32::MAX {
            continue;
        }
        let za = z[a];
        let cell = cell_mm_at_1m * za * 1e-3;
        let reach = ((max_gap_mm / cell).ceil() as usize).max(1) + 1;
        let mut occluded = false;
        for s in 1..=reach {
            let j = a + w * s;
            if j >= w * h {
                break;
            }
            let zj = z[j];
            if zj > 0.0 && zj < za - base_mm - 0.02 * zj && mask[j] {
                occluded = true;
                continue;
            }
            if zj == 0.0 {
                continue;
            }
            let lj = labels[j];
            if lj != u32::MAX && lj != la && occluded && s > 1 {
                let gap = (s - 1) as f64 * cell;
                if (za - zj).abs() < base_mm + 0.02 * za.min(zj) + 0.7 * gap {
                    let (ra, rj) = (find(&mut parent, la), find(&mut parent, lj));
                    if ra != rj {
                        parent[ra.max(rj) as usize] = ra.min(rj);
                        joined = true;
                    }
                }
            }
            break;
        }
    }
    if !joined {
        return sizes.to_vec();
    }
    let mut id = vec![u32::MAX; sizes.len()];
    let mut out = Vec::new();
    for l in 0..sizes.len() as u32 {
        let r = find(&mut parent, l) as usize;
        if id[r] == u32::MAX {
            id[r] = out.len() as u32;
            out.push(0);
        }
        id[l as usize] = id[r];
        out[id[r] as usize] += sizes[l as usize];
    }
    for l in labels.iter_mut().filter(|l| **l != u32::MAX) {
        *l = id[*l as usize];
    }
    out
}

/// Cells on a surface seen at a grazing angle (a cabinet's side): the
/// depth steps to both neighbours along a row, or along a column, go the
/// same way and together are steeper than `ratio` cells' breadth per cell
/// (`cell_1m` is a cell's side at 1 m; two steps together, as the sensor's
/// depth steps make single ones uneven). Such a surface rises in depth
/// faster than any part of a person but the outline's last cell, which
/// has only one steep step.
pub fn grazing(w: usize, h: usize, z: &[f64], cell_1m: f64, ratio: f64, base_mm: f64, out: &mut Vec<bool>) {
    out.clear();
    out.resize(w * h, false);
    let steep = |a: f64, b: f64, c: f64| {
        let (d0, d1) = (b - a, c - b);
        a > 0.0
            && c > 0.0
            && d0 * d1 > 0.0
            && (c - a).abs() > 2.0 * ratio * cell_1m * b * 1e-3
            && continuous(a, b, base_mm)
            && continuous(b, c, base_mm)
    };
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let i = x + w * y;
            out[i] = z[i] > 0.0 && (steep(z[i - 1], z[i], z[i + 1]) || steep(z[i - w], z[i], z[i + w]));
        }
    }
    // And the surface's last cells, a steep step from a grazing neighbour
    // (the far edge of a cabinet's side, which has no neighbour beyond).
    let inner = out.clone();
    for i in (0..w * h).filter(|&i| z[i] > 0.0 && !inner[i]) {
        let (x, y) = (i % w, i / w);
        let limit = ratio * cell_1m * z[i] * 1e-3;
        let next =
            [(x > 0).then(|| i - 1), (x + 1 < w).then(|| i + 1), (y > 0).then(|| i - w), (y + 1 < h).then(|| i + w)];
        out[i] = next
            .into_iter()
            .flatten()
            .any(|j| inner[j] && (z[j] - z[i]).abs() > limit && continuous(z[i], z[j], base_mm));
    }
}

/// Cuts a surface too large for a person where it is thin: a person whose
/// hand rests on a cabinet, or who stands against its edge while its side
/// meets the wall, is one surface with them. The cells of component `l`
/// whose (2r+1)² square lies wholly in it (with `filler`, the pieces before
/// it, counting as in it, and holes of a cell or two closed) are its cores;
/// cores of at least `min_core` cells each take the cells within `r` steps
/// of them, nearest first. What no core reaches (an arm, the neck, a leg:
/// the thin parts) goes back to the one region it touches, and stays a
/// piece of its own where it touches two (the hand between the person and
/// the cabinet). Cells in `grazing` (a cabinet's side the person's arm lies
/// against) hold no core and are reached by none: they go back as the thin
/// parts do, in pieces of their own, and a thin part beside them stays a
/// piece of its own (it may be the side's edge). Returns
/// whether it cut: with fewer than two cores `labels` and `sizes` are left
/// as they were; otherwise the first region keeps `l` and the others get
/// new labels.
#[allow(clippy::too_many_arguments)]
pub fn split_thin(
    w: usize,
    h: usize,
    z: &[f64],
    base_mm: f64,
    l: u32,
    r: usize,
    min_core: usize,
    filler: &[bool],
    grazing: &[bool],
    labels: &mut [u32],
    sizes: &mut Vec<usize>,
) -> bool {
    let n = w * h;
    let inside: Vec<bool> = labels.iter().map(|&x| x == l).collect();
    let open: Vec<bool> = (0..n).map(|i| inside[i] && !grazing[i]).collect();
    let solid: Vec<bool> = (0..n).map(|i| open[i] || filler[i]).collect();
    let (mut table, mut grown, mut closed, mut eroded) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    dilate(w, h, &solid, 1, &mut table, &mut grown);
    erode(w, h, &grown, 1, &mut table, &mut closed);
    erode(w, h, &closed, r, &mut table, &mut eroded);
    let core: Vec<bool> = (0..n).map(|i| eroded[i] && open[i]).collect();
    let (mut cores, mut stack) = (Vec::new(), Vec::new());
    let core_sizes = components(w, h, &core, z, base_mm, &mut cores, &mut stack);
    let big: Vec<usize> = (0..core_sizes.len()).filter(|&c| core_sizes[c] >= min_core).collect();
    if big.len() < 2 {
        return false;
    }
    // Region of each cell: u32::MAX until a core reaches it.
    let mut region = vec![u32::MAX; n];
    let mut frontier = Vec::new();
    for i in (0..n).filter(|&i| core[i]) {
        if let Some(k) = big.iter().position(|&c| c == cores[i] as usize) {
            region[i] = k as u32;
            frontier.push(i);
        }
    }
    let neighbours = |i: usize| {
        let (x, y) = ((i % w) as isize, (i / w) as isize);
        (-1..=1isize).flat_map(move |dy| (-1..=1isize).map(move |dx| (x + dx, y + dy))).filter_map(move |(nx, ny)| {
            let inside_grid = nx >= 0 && ny >= 0 && nx < w as isize && ny < h as isize;
            let j = inside_grid.then(|| nx as usize + w * ny as usize);
            j.filter(|&j| j != i)
        })
    };
    for _ in 0..r {
        let mut next = Vec::new();
        for &i in &frontier {
            for j in neighbours(i) {
                if open[j] && region[j] == u32::MAX && continuous(z[i], z[j], base_mm) {
                    region[j] = region[i];
                    next.push(j);
                }
            }
        }
        frontier = next;
    }
    // The thin parts: each goes to the one region it touches, or stays apart.
    // Grazing cells make pieces of their own, so that an arm lying along a
    // cabinet's side is not one piece with the side.
    let rest: Vec<bool> = (0..n).map(|i| inside[i] && region[i] == u32::MAX).collect();
    let thin: Vec<bool> = (0..n).map(|i| rest[i] && !grazing[i]).collect();
    let steep: Vec<bool> = (0..n).map(|i| rest[i] && grazing[i]).collect();
    let mut rest_sizes = components(w, h, &thin, z, base_mm, &mut cores, &mut stack);
    let mut steep_pieces = Vec::new();
    let first_steep = rest_sizes.len() as u32;
    rest_sizes.extend(components(w, h, &steep, z, base_mm, &mut steep_pieces, &mut stack));
    for i in (0..n).filter(|&i| steep[i]) {
        cores[i] = first_steep + steep_pieces[i];
    }
    const APART: u32 = u32::MAX - 1;
    let mut touches = vec![u32::MAX; rest_sizes.len()];
    for i in (0..n).filter(|&i| rest[i]) {
        let p = cores[i] as usize;
        for j in neighbours(i) {
            let rj = region[j];
            if !continuous(z[i], z[j], base_mm) {
                continue;
            }
            if rj != u32::MAX && !rest[j] {
                touches[p] = match touches[p] {
                    u32::MAX => rj,
                    t if t == rj => t,
                    _ => APART,
                };
            } else if thin[i] && steep[j] {
                // Beside a grazing surface, a thin part may be its edge:
                // it stays a piece of its own, to be judged as one.
                touches[p] = APART;
            }
        }
    }
    let first_new = sizes.len() as u32;
    let id_of_region = |k: u32| if k == 0 { l } else { first_new + k - 1 };
    sizes[l as usize] = 0;
    sizes.extend(std::iter::repeat_n(0, big.len() - 1));
    let mut piece_id = vec![u32::MAX; rest_sizes.len()];
    for i in (0..n).filter(|&i| inside[i]) {
        let id = if rest[i] {
            let p = cores[i] as usize;
            match touches[p] {
                k if k < APART => id_of_region(k),
                _ => {
                    if piece_id[p] == u32::MAX {
                        piece_id[p] = sizes.len() as u32;
                        sizes.push(0);
                    }
                    piece_id[p]
                }
            }
        } else {
            id_of_region(region[i])
        };
        labels[i] = id;
        sizes[id as usize] += 1;
    }
    true
}

/// Summed-area table of a mask, (w+1) x (h+1).
fn sat(w: usize, h: usize, mask: &[bool], out: &mut Vec<u32>) {
    out.clear();
    out.resize((w + 1) * (h + 1), 0);
    for y in 0..h {
        let mut row = 0u32;
        for x in 0..w {
            row += mask[x + w * y] as u32;
            out[(x + 1) + (w + 1) * (y + 1)] = out[(x + 1) + (w + 1) * y] + row;
        }
    }
}

fn window(t: &[u32], w: usize, h: usize, x: usize, y: usize, r: usize) -> u32 {
    let (x0, y0) = (x.saturating_sub(r), y.saturating_sub(r));
    let (x1, y1) = ((x + r + 1).min(w), (y + r + 1).min(h));
    let s = |x: usize, y: usize| t[x + (w + 1) * y];
    s(x1, y1) + s(x0, y0) - s(x0, y1) - s(x1, y0)
}

/// Erosion by a (2r+1)² square: a cell survives when the whole square lies
/// in the mask (squares that leave the grid fail).
pub fn erode(w: usize, h: usize, mask: &[bool], r: usize, table: &mut Vec<u32>, out: &mut Vec<bool>) {
    sat(w, h, mask, table);
    let full = ((2 * r + 1) * (2 * r + 1)) as u32;
    out.clear();
    out.extend((0..w * h).map(|i| window(table, w, h, i % w, i / w, r) == full));
}

/// Dilation by a (2r+1)² square.
pub fn dilate(w: usize, h: usize, mask: &[bool], r: usize, table: &mut Vec<u32>, out: &mut Vec<bool>) {
    sat(w, h, mask, table);
    out.clear();
    out.extend((0..w * h).map(|i| window(table, w, h, i % w, i / w, r) > 0));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinect::frame::PixelFormat;

    #[test]
    fn the_median_network_sorts_every_input() {
        // The 0-1 principle: a comparator network that sorts every input of
        // zeros and ones sorts every input; there are 2^16 of them.
        for bits in 0..1u32 << 16 {
            let mut a: [u16; 16] = std::array::from_fn(|i| (bits >> i & 1) as u16);
            sort16(&mut a);
            assert!(a.is_sorted(), "{bits:016b} gives {a:?}");
        }
    }

    #[test]
    fn each_cell_holds_the_lower_median_of_its_valid_pixels() {
        // Cells of 4x4 (16 samples, the network), 2x2 and 16x16 sampled on
        // 8x8 (64, a selection), with a third of the pixels unread or past range.
        let mut rng = crate::rng::SplitMix64::new(7);
        for width in [320, 640, 2560] {
            let height = 48;
            let depth: Vec<u16> = (0..width * height)
                .map(|_| match rng.below(6) {
                    0 => 0,
                    1 => 9000,
                    _ => 500 + rng.below(3000) as u16,
                })
                .collect();
            let f = DepthFrame { width, height, timestamp_us: 0, index: 0, format: PixelFormat::Depth1Mm, depth };
            let k = Intrinsics::kinect_v1(width, height);
            let mut g = Grid::new();
            g.fill(&f, &k, 8000.0);
            let (c, w) = (g.cell as usize, width as usize);
            let step = c.div_ceil(8);
            for gy in 0..g.h {
                for gx in 0..g.w {
                    let mut v: Vec<u16> = (0..c)
                        .step_by(step)
                        .flat_map(|y| (0..c).step_by(step).map(move |x| (x, y)))
                        .map(|(x, y)| f.depth[gx * c + x + w * (gy * c + y)])
                        .filter(|&d| d != 0 && d <= 8000)
                        .collect();
                    let samples = c.div_ceil(step).pow(2);
                    v.sort_unstable();
                    let want = if v.is_empty() || v.len() * 4 < samples { 0.0 } else { v[(v.len() - 1) / 2] as f64 };
                    assert_eq!(g.z[gx + g.w * gy], want, "width {width}, cell ({gx}, {gy}) of {c} pixels");
                }
            }
        }
    }

    #[test]
    fn opening_removes_thin_parts_and_keeps_blocks() {
        let (w, h) = (30, 20);
        let mut m = vec![false; w * h];
        for y in 2..18 {
            for x in 2..14 {
                m[x + w * y] = true; // a 12x16 block
            }
        }
        for x in 14..28 {
            m[x + w * 10] = true; // a one-cell arm
        }
        let (mut t, mut e, mut o) = (Vec::new(), Vec::new(), Vec::new());
        erode(w, h, &m, 3, &mut t, &mut e);
        dilate(w, h, &e, 3, &mut t, &mut o);
        assert!(o[8 + w * 10] && o[2 + w * 2] && o[13 + w * 17], "the block survives whole");
        assert!(!o[20 + w * 10], "the arm is gone");
        assert_eq!(o.iter().filter(|&&b| b).count(), 12 * 16);
    }

    #[test]
    fn a_surface_cut_by_a_nearer_band_is_joined_and_one_behind_a_gap_is_not() {
        // One column: a chest at 2000 mm, a forearm 300 mm before it over 5
        // cells (one unread, its shadow), the chest again below.
        let (w, h) = (1, 12);
        let chest_below = |d: f64| [d, d + 4.0, d + 8.0, d + 12.0];
        let column = |between: f64, below: f64| -> Vec<f64> {
            let mut z = vec![2000.0, 2004.0, 2008.0];
            z.extend([between, between + 2.0, 0.0, between + 4.0, between + 6.0]);
            z.extend(chest_below(below));
            z
        };
        let mask: Vec<bool> = column(1700.0, 2030.0).iter().map(|&d| d > 0.0).collect();
        let (mut labels, mut stack) = (Vec::new(), Vec::new());
        let mut run = |z: &[f64]| {
            let sizes = components(w, h, &mask, z, 60.0, &mut labels, &mut stack);
            assert_eq!(sizes.len(), 4, "chest, forearm (cut by its shadow), chest: {labels:?}");
            // Cells of 10 mm at 1 m (20 mm at 2 m): the 5 cells between are 100 mm, within 160.
            let joined = bridge_occluders(w, h, &mask, z, 60.0, 160.0, 10.0, &mut labels, &sizes);
            (joined, labels.clone())
        };
        let (sizes, l) = run(&column(1700.0, 2030.0));
        assert_eq!(sizes, vec![7, 2, 2], "{l:?}");
        assert!(l[0] == l[11] && l[0] != l[3], "{l:?}");
        // The same gap with a wall behind it instead of a forearm before: not joined.
        assert_eq!(run(&column(3000.0, 2030.0)).0.len(), 4);
        // Nor a surface 400 mm behind the first.
        assert_eq!(run(&column(1700.0, 2430.0)).0.len(), 4);
    }

    #[test]
    fn a_person_stands_before_what_is_around_them_and_the_wall_between_two_does_not() {
        // A wall at 4000 mm; before it, from the image's top to its bottom,
        // a person (3000 mm) and a cabinet (2800 mm) 6 cells apart, each
        // casting a shadow 2 cells wide on the wall to its left.
        let (w, h) = (30, 20);
        let mut z = vec![4000.0; w * h];
        for y in 0..h {
            for x in 6..12 {
                z[x + w * y] = 3000.0;
            }
            for x in 18..26 {
                z[x + w * y] = 2800.0;
            }
            for x in [4, 5, 16, 17] {
                z[x + w * y] = 0.0;
            }
        }
        let mask: Vec<bool> = z.iter().map(|&d| d > 0.0).collect();
        let (mut labels, mut stack) = (Vec::new(), Vec::new());
        components(w, h, &mask, &z, 60.0, &mut labels, &mut stack);
        let share = |x: usize, reach: usize| nearer_share(w, h, &z, &labels, labels[x + w * 10], 60.0, reach);
        assert_eq!(share(8, 4), 0.0, "the person meets only the wall behind them, past its shadow");
        assert_eq!(share(22, 4), 0.0, "so does the cabinet");
        assert_eq!(share(14, 4), 1.0, "the wall between them meets them, nearer, on both sides");
        assert_eq!(share(0, 4), 1.0, "the wall beside the person meets them past the shadow");
        // Within a reach of one cell, the shadows hide what is past them.
        assert_eq!(share(0, 1), 0.0);
        assert_eq!(share(8, 1), 0.0);
    }

    #[test]
    fn a_surface_joined_by_a_thin_contact_is_cut_there() {
        // Two 10x10 blocks at one depth joined by a one-cell bar (a hand on
        // a cabinet), one of them with a thin arm hanging free.
        let (w, h) = (30, 14);
        let mut z = vec![0.0; w * h];
        for y in 2..12 {
            for x in (1..11).chain(17..27) {
                z[x + w * y] = 2000.0;
            }
        }
        for x in 11..17 {
            z[x + w * 6] = 2000.0;
        }
        for y in 12..14 {
            z[3 + w * y] = 2000.0;
        }
        let mask: Vec<bool> = z.iter().map(|&d| d > 0.0).collect();
        let (mut labels, mut stack) = (Vec::new(), Vec::new());
        let mut sizes = components(w, h, &mask, &z, 60.0, &mut labels, &mut stack);
        assert_eq!(sizes.len(), 1);
        let none = vec![false; w * h];
        assert!(split_thin(w, h, &z, 60.0, 0, 2, 10, &none, &none, &mut labels, &mut sizes));
        let (a, b, bar, arm) = (labels[5 + w * 6], labels[22 + w * 6], labels[14 + w * 6], labels[3 + w * 13]);
        assert_ne!(a, b, "{labels:?}");
        assert!(bar != a && bar != b, "the bar between is a piece of its own");
        assert_eq!(arm, a, "the arm touching one block only goes back to it");
        assert_eq!(sizes.iter().sum::<usize>(), mask.iter().filter(|&&m| m).count());
        // One block alone is not cut.
        let one: Vec<f64> = (0..w * h).map(|i| if i % w < 12 { z[i] } else { 0.0 }).collect();
        let mask: Vec<bool> = one.iter().map(|&d| d > 0.0).collect();
        let mut sizes = components(w, h, &mask, &one, 60.0, &mut labels, &mut stack);
        let before = labels.clone();
        assert!(!split_thin(w, h, &one, 60.0, 0, 2, 10, &none, &none, &mut labels, &mut sizes));
        assert_eq!(labels, before);
    }

    #[test]
    fn an_arm_against_a_cabinets_side_is_cut_from_it() {
        // A person (3 m away) and a cabinet's front (2.55 m), joined by the
        // cabinet's side seen at a grazing angle, 60 mm deeper per 20 mm cell:
        // one surface, with nothing thin to cut.
        let (w, h, cell_1m) = (30, 14, 20.0 / 3.0);
        let mut z = vec![0.0; w * h];
        for y in 1..13 {
            for x in 1..29 {
                z[x + w * y] = match x {
                    ..=10 => 3000.0,
                    11..=17 => 3000.0 - 60.0 * (x - 10) as f64,
                    _ => 2550.0,
                };
            }
        }
        let mut steep = Vec::new();
        grazing(w, h, &z, cell_1m, 2.5, 60.0, &mut steep);
        for x in 11..=17 {
            assert!(steep[x + w * 6], "the side's cell {x} is grazing");
        }
        for x in (2..10).chain(19..28) {
            assert!(!steep[x + w * 6], "the fronts' cell {x} is not");
        }
        let mask: Vec<bool> = z.iter().map(|&d| d > 0.0).collect();
        let (mut labels, mut stack) = (Vec::new(), Vec::new());
        let mut sizes = components(w, h, &mask, &z, 60.0, &mut labels, &mut stack);
        assert_eq!(sizes.len(), 1, "one surface");
        let none = vec![false; w * h];
        let before = labels.clone();
        assert!(!split_thin(w, h, &z, 60.0, 0, 2, 10, &none, &none, &mut labels, &mut sizes), "nothing thin");
        assert_eq!(labels, before);
        assert!(split_thin(w, h, &z, 60.0, 0, 2, 10, &none, &steep, &mut labels, &mut sizes));
        let (person, cabinet, side) = (labels[5 + w * 6], labels[24 + w * 6], labels[14 + w * 6]);
        assert_ne!(person, cabinet);
        assert!(side != person && side != cabinet, "the side, touching both, is a piece of its own");
    }

    #[test]
    fn components_split_on_depth_jumps() {
        let (w, h) = (6, 1);
        let m = vec![true; 6];
        let z = vec![1000.0, 1010.0, 1020.0, 1500.0, 1505.0, 1510.0];
        let (mut labels, mut stack) = (Vec::new(), Vec::new());
        let sizes = components(w, h, &m, &z, 60.0, &mut labels, &mut stack);
        assert_eq!(sizes, vec![3, 3]);
        assert_eq!(labels, vec![0, 0, 0, 1, 1, 1]);
    }
}
