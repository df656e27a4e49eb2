//! The protocol: every participant's list of trials, drawn from the study's
//! seed and the participant's place in its list, so the same study file
//! gives the same orders on every machine. Interface orders are
//! counterbalanced: within each complete group of n! participants every
//! order of the n interfaces is given once (so each interface is first,
//! second, … equally often), the groups' decks shuffled independently; each
//! repetition has its own deck. Targets run in a random order per block.
//! Also the Experiment II volumes (a bright target sphere at one of the
//! locations among smaller distractors), generated here. No GPU code.

use glam::DVec3;
use loupe_engine::rng::SplitMix64;
use loupe_engine::volume::{Volume, Voxels};

use super::file::{Experiment, ExperimentSpec, Interface, Study};

/// What a trial asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// Experiment I: the object rotated `x_deg` about x, then `y_deg` about y.
    Rotation { x_deg: f64, y_deg: f64 },
    /// Experiment II: the target sphere at location `site` (of the layout's candidates).
    Location { site: usize },
}

impl Target {
    /// The CSV's `target` column.
    pub fn label(&self) -> String {
        match self {
            Target::Rotation { x_deg, y_deg } => format!("x{x_deg}y{y_deg}"),
            Target::Location { site } => format!("site{site}"),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// Its place in the participant's sequence, from 0 (the CSV's `trial`).
    pub index: u32,
    pub experiment: Experiment,
    pub interface: Interface,
    /// Which repetition of the interface's block (from 0).
    pub block: u32,
    pub training: bool,
    pub target: Target,
}

/// A seed for one purpose, from the study's seed and words naming the purpose.
pub fn derive_seed(seed: u64, words: &[&str]) -> u64 {
    // FNV-1a over the words, mixed into the seed by SplitMix64.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in words {
        for b in w.bytes().chain([0xff]) {
            h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    SplitMix64::new(seed ^ h).next_u64()
}

fn shuffle<T>(items: &mut [T], rng: &mut SplitMix64) {
    for i in (1..items.len()).rev() {
        items.swap(i, rng.below(i + 1));
    }
}

fn permutations(items: &[Interface]) -> Vec<Vec<Interface>> {
    if items.len() <= 1 {
        return vec![items.to_vec()];
    }
    let mut out = Vec::new();
    for (i, &first) in items.iter().enumerate() {
        let mut rest = items.to_vec();
        rest.remove(i);
        for mut p in permutations(&rest) {
            p.insert(0, first);
            out.push(p);
        }
    }
    out
}

/// The interface order of participant number `p` in repetition `rep`.
pub fn interface_order(study: &Study, e: &ExperimentSpec, p: usize, rep: u32) -> Vec<Interface> {
    let mut deck = permutations(&e.interfaces);
    let group = (p / deck.len()).to_string();
    let mut rng = SplitMix64::new(derive_seed(study.seed, &["order", e.experiment.name(), &rep.to_string(), &group]));
    shuffle(&mut deck, &mut rng);
    deck[p % deck.len()].clone()
}

/// The block's targets: every rotation pair or location, once.
pub fn targets(e: &ExperimentSpec) -> Vec<Target> {
    match e.experiment {
        Experiment::Rotation => e
            .angles_deg
            .iter()
            .flat_map(|&x| e.angles_deg.iter().map(move |&y| Target::Rotation { x_deg: x, y_deg: y }))
            .collect(),
        Experiment::Localization => (0..e.locations as usize).map(|site| Target::Location { site }).collect(),
    }
}

/// Participant `id`'s trials, in order; `None` if the study does not list the id.
pub fn schedule(study: &Study, id: &str) -> Option<Vec<Trial>> {
    let p = study.participants.iter().position(|q| q == id)?;
    let mut out = Vec::new();
    for e in &study.experiments {
        let all = targets(e);
        for rep in 0..e.repetitions {
            for interface in interface_order(study, e, p, rep) {
                let words = [id, e.experiment.name(), interface.name(), &rep.to_string()];
                let mut rng = SplitMix64::new(derive_seed(study.seed, &words));
                let mut push = |training: bool, target: Target| {
                    let index = out.len() as u32;
                    out.push(Trial { index, experiment: e.experiment, interface, block: rep, training, target });
                };
                if rep == 0 {
                    for _ in 0..e.training_trials {
                        push(true, *rng.pick(&all));
                    }
                }
                let mut block = all.clone();
                shuffle(&mut block, &mut rng);
                block.truncate(e.max_trials.map_or(block.len(), |m| m as usize));
                for t in block {
                    push(false, t);
                }
            }
        }
    }
    Some(out)
}

/// Experiment II's layout: sphere centres (index space) and radii (voxels);
/// the first `locations` sites are where the target may be.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub side: u32,
    pub sites: Vec<DVec3>,
    pub target_radius: f64,
    pub distractor_radius: f64,
    pub locations: usize,
}

/// Sites spread through the body's inner part, at least two target radii
/// apart, from `seed` (training gets another seed: another dataset).
pub fn layout(e: &ExperimentSpec, seed: u64) -> Layout {
    let side = e.side as f64;
    let (target_radius, distractor_radius) = (side * 0.07, side * 0.04);
    let n = (e.locations + e.distractors) as usize;
    let mut rng = SplitMix64::new(seed);
    let mut sites: Vec<DVec3> = Vec::new();
    let mut gap = target_radius * 2.6;
    while sites.len() < n {
        // Each failed round relaxes the spacing, so a crowded layout still ends.
        for _ in 0..2000 {
            let p = DVec3::new(rng.range(0.28, 0.72), rng.range(0.28, 0.72), rng.range(0.22, 0.78)) * side;
            if sites.iter().all(|q| (p - *q).length() >= gap) {
                sites.push(p);
                if sites.len() == n {
                    break;
                }
            }
        }
        gap *= 0.9;
    }
    Layout { side: e.side, sites, target_radius, distractor_radius, locations: e.locations as usize }
}

/// Voxel values: the body's shell (opaque in the 3D view), its inside, the spheres.
pub const SHELL: u8 = 90;
pub const INSIDE: u8 = 40;
pub const SPHERE: u8 = 240;

/// The volume of a trial with the target at `site`: a rounded body (an
/// ellipsoid) whose shell hides the inside, the target sphere and the
/// smaller distractors at the sites past the candidates. 1 mm voxels, origin at 0.
pub fn localization_volume(l: &Layout, site: usize) -> Volume {
    let n = l.side as usize;
    let c = DVec3::splat((n as f64 - 1.0) * 0.5);
    let semi = DVec3::new(0.46, 0.46, 0.49) * n as f64;
    let mut v = vec![0u8; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = DVec3::new(i as f64, j as f64, k as f64);
                let r = ((p - c) / semi).length();
                let mut value = if r < 0.9 {
                    INSIDE
                } else if r <= 1.0 {
                    SHELL
                } else {
                    0
                };
                for (s, q) in l.sites.iter().enumerate() {
                    // The other candidate locations stay empty: one target, the distractors.
                    let radius = match s {
                        s if s == site => l.target_radius,
                        s if s >= l.locations => l.distractor_radius,
                        _ => continue,
                    };
                    if (p - *q).length() <= radius {
                        value = SPHERE;
                    }
                }
                v[i + n * (j + n * k)] = value;
            }
        }
    }
    let mut vol = Volume::axis_aligned([l.side; 3], [1.0; 3], [0.0; 3], Voxels::U8(v));
    vol.source = format!("study target volume (site {site})");
    vol
}
