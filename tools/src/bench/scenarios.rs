//! What `loupe bench` can run: the scenario table. A scenario has a name,
//! the base scenario it is a variant of (run interleaved with it, reported
//! as `name/base`), and a [`Recipe`]: which builder of
//! [`super::workloads`] turns the dataset's scene into something that
//! renders frames, with what parameters. The families that run at each
//! proxy hull size (plain-N, edit-N, stroke-N, held-N) and each brush size are
//! generated from [`HULL_SIZES`] and [`BRUSH_SIZES`], one constructor per
//! family. Scenarios the issue names whose features do not exist yet are
//! listed in [`PLANNED`] with what they need, so `--help` and the error
//! for an unknown name can say so; adding one is adding its entry to
//! [`table`] and removing it from [`PLANNED`]. A `--scene` file gets a
//! table of its own, derived from its regions and selections
//! ([`for_scene`]).

use std::sync::LazyLock;

use loupe_engine::gpu::{Context, GpuError};
use loupe_engine::render::Method;
use loupe_engine::scene::{IntervalSource, Scene, SceneError};

use super::datasets::DATASETS;
use super::workloads::{self, Built, Motion};

/// How a scenario is built: the builder and its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Recipe {
    /// The dataset's scene as it is.
    Plain,
    /// Its bounding box as the proxy.
    PlainBox,
    /// `lenses` spherical lenses over the context, drawn with `method`.
    Regions {
        lenses: usize,
        method: Method,
    },
    Roofline,
    /// The plain scene over a proxy hull of this vertex budget.
    PlainHull {
        vertices: u32,
    },
    /// A selection on a hull of `vertices` brushed every frame.
    Edit {
        vertices: u32,
        radius_frac: f64,
        motion: Motion,
    },
    /// A scene file's own regions (only its lenses if `lenses_only`), its
    /// selections removed, drawn with `method`.
    SceneRegions {
        lenses_only: bool,
        method: Method,
    },
    /// A scene file's first selection, its regions removed, brushed every
    /// frame by the medium brush.
    SceneEdit {
        motion: Motion,
    },
}

#[derive(Clone)]
pub struct Scenario {
    pub name: String,
    /// The scenario this one is a variant of.
    pub base: Option<String>,
    pub about: String,
    /// Runs whenever its base runs, so their ratio is in every result
    /// (`plain-box` with `plain`); otherwise only when asked for.
    pub with_base: bool,
    pub recipe: Recipe,
}

impl std::fmt::Debug for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name)
    }
}

impl Scenario {
    fn new(name: &str, base: Option<&str>, about: impl Into<String>, recipe: Recipe) -> Scenario {
        Scenario { name: name.into(), base: base.map(String::from), about: about.into(), with_base: false, recipe }
    }

    /// Builds the scenario's workload on the dataset's scene; the recipes
    /// that add their own lenses or selection get it without the scene's.
    pub fn build(&self, ctx: &Context, scene: Scene, progress: &dyn Fn(u64, u64)) -> Result<Built, GpuError> {
        let own = matches!(self.recipe, Recipe::SceneRegions { .. } | Recipe::SceneEdit { .. });
        let scene = if own { scene } else { workloads::stripped(scene) };
        match self.recipe {
            Recipe::SceneRegions { lenses_only, method } => {
                workloads::build_scene_regions(ctx, scene, progress, lenses_only, method)
            }
            Recipe::SceneEdit { motion } => workloads::build_scene_edit(ctx, scene, progress, EDIT_RADIUS, motion),
            Recipe::Plain => workloads::build_plain(ctx, scene, progress),
            Recipe::PlainBox => workloads::build_plain_box(ctx, scene, progress),
            Recipe::Regions { lenses, method } => workloads::build_regions(ctx, scene, progress, lenses, method),
            Recipe::Roofline => workloads::build_roofline(ctx, scene, progress),
            Recipe::PlainHull { vertices } => {
                workloads::build_plain(ctx, workloads::with_hull(scene, vertices), progress)
            }
            Recipe::Edit { vertices, radius_frac, motion } => {
                workloads::build_edit(ctx, scene, progress, vertices, radius_frac, motion)
            }
        }
    }
}

/// The proxy hull sizes the plain-N, edit-N and stroke-N families run at:
/// the suffix of their names and the vertex budget.
pub const HULL_SIZES: [(&str, u32); 4] = [("8k", 7800), ("30k", 30218), ("59k", 59042), ("95k", 95000)];
/// The brush-SIZE family: strokes on the 30k selection with these radii (×
/// the volume's smallest extent).
pub const BRUSH_SIZES: [(&str, f64); 3] = [("small", 0.05), ("medium", 0.2), ("large", 0.45)];
/// The hull of the brush-SIZE family (its base is its stroke-N).
const BRUSH_HULL: (&str, u32) = HULL_SIZES[1];
/// The edit and stroke families' brush radius: the medium brush.
const EDIT_RADIUS: f64 = 0.2;

/// Every scenario that can run now, in [`table`]'s order.
pub static SCENARIOS: LazyLock<Vec<Scenario>> = LazyLock::new(table);

/// The scenario table: the fixed scenarios, then the plain-N family, the
/// edit-N and stroke-N families size by size, the brush-SIZE family.
pub fn table() -> Vec<Scenario> {
    let segmented = |lenses| Recipe::Regions { lenses, method: Method::Segmented };
    let branching = |lenses| Recipe::Regions { lenses, method: Method::Branching };
    let mask = |lenses| Recipe::Regions { lenses, method: Method::Mask { resolution: MASK_RESOLUTION } };
    let mut t = vec![
        Scenario::new(
            "plain",
            None,
            "plain raycasting inside the proxy hull (the dataset's scene as it is)",
            Recipe::Plain,
        ),
        Scenario {
            with_base: true,
            ..Scenario::new(
                "plain-box",
                Some("plain"),
                "plain raycasting with the bounding box as the proxy instead of the hull",
                Recipe::PlainBox,
            )
        },
        Scenario::new(
            "lens",
            Some("plain"),
            "one spherical Magic Lens (another transfer function inside), segmented raycast: 2 regions",
            segmented(1),
        ),
        Scenario::new(
            "regions-3",
            Some("plain"),
            "3 regions (2 lenses over the context), segmented raycast",
            segmented(2),
        ),
        Scenario::new(
            "regions-8",
            Some("plain"),
            "8 regions (7 lenses over the context), segmented raycast",
            segmented(7),
        ),
        Scenario::new(
            "branching-1",
            Some("lens"),
            "the lens scene, per-sample analytic inside test instead of segments",
            branching(1),
        ),
        Scenario::new(
            "branching-3",
            Some("regions-3"),
            "the 3-region scene, per-sample analytic inside tests instead of segments",
            branching(2),
        ),
        Scenario::new(
            "branching-8",
            Some("regions-8"),
            "the 8-region scene, per-sample analytic inside tests instead of segments",
            branching(7),
        ),
        Scenario::new(
            "mask-1",
            Some("lens"),
            "the lens scene, a 256-voxel label volume looked up per sample instead of segments",
            mask(1),
        ),
        Scenario::new(
            "mask-3",
            Some("regions-3"),
            "the 3-region scene, a 256-voxel label volume looked up per sample",
            mask(2),
        ),
        Scenario::new(
            "mask-8",
            Some("regions-8"),
            "the 8-region scene, a 256-voxel label volume looked up per sample",
            mask(7),
        ),
        Scenario::new(
            ROOFLINE,
            Some("plain"),
            "the limit: plain's raycast samples (same rays, step, count), each only a fetch and a transfer-function lookup; roofline/plain raycast time is the efficiency",
            Recipe::Roofline,
        ),
    ];
    t.extend(HULL_SIZES.iter().map(|&(size, vertices)| plain_hull(size, vertices)));
    for &(size, vertices) in &HULL_SIZES {
        t.push(edit(size, vertices));
        t.push(stroke(size, vertices));
        t.push(held(size, vertices));
    }
    t.extend(BRUSH_SIZES.iter().map(|&(size, radius_frac)| brush(size, radius_frac)));
    t
}

/// The scenarios `--scene FILE` derives from a scene file: `plain` (its
/// regions and selections removed), `plain-box`, `lens` (its own lenses,
/// or one added at the volume centre), `regions-N` (the scene's regions as
/// written, N counting the context) when it has regions, `branching` and
/// `mask` (over its lenses) when it has lenses, `plain-S`, `edit-S`,
/// `stroke-S`, `held-S` (S its first selection's vertex budget) when it
/// has selections, and the `roofline`. Leaked: the table lives as long as
/// the run, like [`SCENARIOS`].
pub fn for_scene(scene: &Scene) -> &'static [Scenario] {
    let t = table();
    let fixed = |n: &str| t.iter().find(|s| s.name == n).cloned();
    let mut out: Vec<Scenario> = ["plain", "plain-box"].into_iter().filter_map(fixed).collect();
    let lenses = scene.regions.iter().filter(|r| matches!(r.source, IntervalSource::Lens(_))).count();
    let own = |method| Recipe::SceneRegions { lenses_only: true, method };
    if lenses > 0 {
        out.push(Scenario::new(
            "lens",
            Some("plain"),
            format!("the scene's {lenses} lens region(s) over the context, segmented raycast"),
            own(Method::Segmented),
        ));
    } else {
        out.extend(fixed("lens"));
    }
    if !scene.regions.is_empty() {
        let n = scene.regions.len() + 1;
        out.push(Scenario::new(
            &format!("regions-{n}"),
            Some("plain"),
            format!("the scene's {n} regions as written (selections removed), segmented raycast"),
            Recipe::SceneRegions { lenses_only: false, method: Method::Segmented },
        ));
    }
    if lenses > 0 {
        out.push(Scenario::new(
            "branching",
            Some("lens"),
            "the lens scene, per-sample analytic inside tests instead of segments",
            own(Method::Branching),
        ));
        out.push(Scenario::new(
            "mask",
            Some("lens"),
            format!("the lens scene, a {MASK_RESOLUTION}-voxel label volume looked up per sample"),
            own(Method::Mask { resolution: MASK_RESOLUTION }),
        ));
    }
    if let Some(sel) = scene.selections.first() {
        let size = size_label(sel.vertices);
        let on = format!("the scene's selection {} ({} vertices)", sel.name, sel.vertices);
        out.push(plain_hull(&size, sel.vertices));
        for (family, motion, what) in [
            ("edit", Motion::Held, "the medium brush held at one pose, its pass run every frame"),
            ("stroke", Motion::Moving, "the medium brush moving across the front surface"),
            ("held", Motion::HeldSkipped, "the medium brush held still, its pass skipped"),
        ] {
            out.push(Scenario::new(
                &format!("{family}-{size}"),
                Some(&format!("plain-{size}")),
                format!("{on}: {what}"),
                Recipe::SceneEdit { motion },
            ));
        }
    }
    out.extend(fixed(ROOFLINE));
    out.leak()
}

/// A vertex budget as the families' names give it: 59042 → 59k.
fn size_label(vertices: u32) -> String {
    if vertices >= 1000 {
        format!("{}k", (vertices + 500) / 1000)
    } else {
        vertices.to_string()
    }
}

/// plain-N: the plain scene over an N-vertex hull, the base of edit-N.
fn plain_hull(size: &str, vertices: u32) -> Scenario {
    Scenario::new(
        &format!("plain-{size}"),
        None,
        format!("plain raycasting inside a {vertices}-vertex proxy hull (the base of edit-{size})"),
        Recipe::PlainHull { vertices },
    )
}

/// edit-N: the medium brush held at one pose on the selection on the hull.
fn edit(size: &str, vertices: u32) -> Scenario {
    Scenario::new(
        &format!("edit-{size}"),
        Some(&format!("plain-{size}")),
        format!(
            "editing on a {vertices}-vertex proxy hull, as the dissertation measured it: every frame a medium brush \
             at one fixed pose on the front surface is applied to the selection built on the hull (its pass runs \
             although it moves nothing more), then the frame renders (the selection shows the context's transfer \
             function, so the image is plain-{size}'s)"
        ),
        Recipe::Edit { vertices, radius_frac: EDIT_RADIUS, motion: Motion::Held },
    )
}

/// held-N: edit-N's brush held still as a user holds it: its pass skipped.
fn held(size: &str, vertices: u32) -> Scenario {
    Scenario::new(
        &format!("held-{size}"),
        Some(&format!("plain-{size}")),
        format!(
            "edit-{size} with the brush held still as a user holds it: its pass is skipped (it would move nothing), \
             so the frame is plain-{size}'s with the selection drawn"
        ),
        Recipe::Edit { vertices, radius_frac: EDIT_RADIUS, motion: Motion::HeldSkipped },
    )
}

/// stroke-N: the medium brush moving across the selection on the hull.
fn stroke(size: &str, vertices: u32) -> Scenario {
    Scenario::new(
        &format!("stroke-{size}"),
        Some(&format!("plain-{size}")),
        format!(
            "a stroke in progress on a {vertices}-vertex proxy hull: every frame the medium brush moves on along a \
             path across the front surface and carves, then the frame renders (the image is plain-{size}'s)"
        ),
        Recipe::Edit { vertices, radius_frac: EDIT_RADIUS, motion: Motion::Moving },
    )
}

/// brush-SIZE: a stroke on the 30k selection with a brush of that radius.
fn brush(size: &str, radius_frac: f64) -> Scenario {
    let (hull, vertices) = BRUSH_HULL;
    Scenario::new(
        &format!("brush-{size}"),
        Some(&format!("stroke-{hull}")),
        format!(
            "a stroke on the {hull}-vertex selection with a brush of radius {radius_frac} × the volume's smallest extent"
        ),
        Recipe::Edit { vertices, radius_frac, motion: Motion::Moving },
    )
}

/// Label volume resolution of the mask baseline (voxels, longest side).
pub const MASK_RESOLUTION: u32 = 256;

/// A scenario the issue names that waits for a feature.
pub struct Planned {
    pub name: &'static str,
    pub needs: &'static str,
}

/// Empty now that every scenario the issue names exists; kept so that a
/// new scenario can be announced before it runs.
pub const PLANNED: &[Planned] = &[];

/// The roofline scenario: a group holding it states the efficiency of its
/// base's raycast (see [`super::json::Group::efficiency`]).
pub const ROOFLINE: &str = "roofline";
/// The metric the efficiency is the ratio of: the raycast pass's GPU time.
pub const EFFICIENCY_METRIC: &str = "raycast";

/// `--builtin dissertation`: the dissertation's experiments, in order.
/// Names not in [`SCENARIOS`] yet are skipped and listed in the result.
pub const DISSERTATION: &[&str] = &[
    "plain",
    "plain-box",
    "lens",
    "edit-8k",
    "edit-30k",
    "edit-59k",
    "edit-95k",
    "stroke-8k",
    "stroke-30k",
    "stroke-59k",
    "stroke-95k",
    "brush-small",
    "brush-medium",
    "brush-large",
    "regions-3",
    "regions-8",
    "branching-1",
    "branching-3",
    "branching-8",
    "mask-1",
    "mask-3",
    "mask-8",
    "roofline",
];

pub const BUILTINS: &[(&str, &[&str])] = &[("dissertation", DISSERTATION)];

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("--scenario {name}: unknown or not yet available scenario ({why}); available: {available}")]
    Unknown { name: String, why: String, available: String },
    #[error("--builtin {name}: unknown builtin; expected one of: {expected}")]
    UnknownBuiltin { name: String, expected: String },
    #[error("--dataset {name}: unknown dataset; expected one of: {expected}")]
    UnknownDataset { name: String, expected: String },
    #[error("dataset {dataset}: {source}")]
    Scene {
        dataset: String,
        #[source]
        source: Box<SceneError>,
    },
    #[error("dataset {dataset}: {path} not found (expected a file; run datasets-scripts/fetch)")]
    Missing { dataset: String, path: String },
}

pub fn available_names() -> String {
    SCENARIOS.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", ")
}

pub fn find(name: &str) -> Result<&'static Scenario, ScenarioError> {
    if let Some(s) = SCENARIOS.iter().find(|s| s.name == name) {
        return Ok(s);
    }
    let why = match PLANNED.iter().find(|p| p.name == name) {
        Some(p) => format!("not yet available: needs {}", p.needs),
        None => "no scenario of that name".into(),
    };
    Err(ScenarioError::Unknown { name: name.into(), why, available: available_names() })
}

/// The scenarios of a derived table ([`for_scene`]) that `names` asks for
/// (all of them when it is empty).
pub fn find_in(
    table: &'static [Scenario],
    names: &[String],
    scene_file: &str,
) -> Result<Vec<&'static Scenario>, ScenarioError> {
    if names.is_empty() {
        return Ok(table.iter().collect());
    }
    let available = || table.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", ");
    names
        .iter()
        .map(|n| {
            table.iter().find(|s| &s.name == n).ok_or_else(|| ScenarioError::Unknown {
                name: n.clone(),
                why: format!("not derived from {scene_file}"),
                available: available(),
            })
        })
        .collect()
}

/// The text under `loupe bench --help`.
pub fn help_text() -> String {
    let mut s = String::from("Scenarios:\n");
    for sc in SCENARIOS.iter() {
        let base = match (&sc.base, sc.with_base) {
            (Some(b), true) => format!(" [variant of {b}; runs interleaved with it whenever {b} runs]"),
            (Some(b), false) => format!(" [variant of {b}, run interleaved with it]"),
            (None, _) => String::new(),
        };
        s += &format!("  {:<14} {}{base}\n", sc.name, sc.about);
    }
    if !PLANNED.is_empty() {
        s += "Not yet available:\n";
        for p in PLANNED {
            s += &format!("  {:<14} needs {}\n", p.name, p.needs);
        }
    }
    s += "Datasets:\n";
    for d in DATASETS {
        s += &format!("  {:<14} {}\n", d.name, d.about);
    }
    s += "Scene files (--scene FILE.toml): plain (the scene without its regions and selections), plain-box, \
          lens (the scene's lenses, else one at the volume centre), regions-N (its regions as written, N counting \
          the context) if it has regions, branching and mask (over its lenses) if it has lenses, plain-S, edit-S, \
          stroke-S, held-S (on its first selection, S its vertex budget) if it has selections, roofline\n";
    s += "Builtins:\n  dissertation   every scenario above on phantom and head-ct (those not yet available are skipped and listed)\n";
    s
}

/// A base scenario and its variants, in run order.
pub struct GroupPlan {
    pub members: Vec<&'static Scenario>,
}

/// Groups the requested scenarios: each variant joins its base's group
/// (pulling the base in when it was not asked for), in order of first
/// mention, and every `with_base` variant of a group's base joins too;
/// duplicates are dropped.
pub fn plan(requested: &[&'static Scenario]) -> Vec<GroupPlan> {
    plan_in(&SCENARIOS, requested)
}

/// [`plan`] over another table (a scene file's, [`for_scene`]).
pub fn plan_in(table: &'static [Scenario], requested: &[&'static Scenario]) -> Vec<GroupPlan> {
    let mut groups: Vec<GroupPlan> = Vec::new();
    for &s in requested {
        let root = root_of(table, s);
        let gi = match groups.iter().position(|g| g.members[0].name == root.name) {
            Some(i) => i,
            None => {
                groups.push(GroupPlan { members: vec![root] });
                groups.len() - 1
            }
        };
        // The whole chain of bases joins too (branching-8 needs regions-8),
        // each before its variants.
        let mut chain = vec![s];
        while let Some(b) = chain.last().and_then(|c| c.base.as_ref()).and_then(|b| table.iter().find(|x| &x.name == b))
        {
            chain.push(b);
        }
        for m in chain.into_iter().rev() {
            if !groups[gi].members.iter().any(|x| x.name == m.name) {
                groups[gi].members.push(m);
            }
        }
    }
    for g in &mut groups {
        let mut i = 0;
        while i < g.members.len() {
            let name = g.members[i].name.as_str();
            for v in table.iter().filter(|v| v.with_base && v.base.as_deref() == Some(name)) {
                if !g.members.iter().any(|m| m.name == v.name) {
                    g.members.push(v);
                }
            }
            i += 1;
        }
    }
    groups
}

fn root_of(table: &'static [Scenario], s: &'static Scenario) -> &'static Scenario {
    let mut cur = s;
    // The table is small and acyclic; the bound guards a mistaken entry.
    for _ in 0..table.len() {
        match cur.base.as_ref().and_then(|b| table.iter().find(|x| &x.name == b)) {
            Some(b) => cur = b,
            None => break,
        }
    }
    cur
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_bases_exist() {
        let mut names: Vec<&str> =
            SCENARIOS.iter().map(|s| s.name.as_str()).chain(PLANNED.iter().map(|p| p.name)).collect();
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n, "a name is both available and planned, or listed twice");
        for s in SCENARIOS.iter() {
            if let Some(b) = &s.base {
                assert!(SCENARIOS.iter().any(|x| &x.name == b), "{}: base {b} missing", s.name);
            }
        }
        for d in DISSERTATION {
            assert!(names.contains(d), "dissertation scenario {d} is neither available nor planned");
        }
    }

    #[test]
    fn a_variant_alone_brings_its_base() {
        let g = plan(&[find("plain-box").unwrap()]);
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].members.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["plain", "plain-box"]);
        let g = plan(&[find("plain").unwrap(), find("plain-box").unwrap(), find("plain").unwrap()]);
        assert_eq!(g[0].members.len(), 2);
        // A base brings the variants that always run with it.
        let g = plan(&[find("plain").unwrap()]);
        assert_eq!(g[0].members.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["plain", "plain-box"]);
    }

    #[test]
    fn unknown_names_say_why_and_the_roofline_runs_with_plain() {
        let e = find("nope").unwrap_err().to_string();
        assert!(e.contains("unknown or not yet available scenario") && e.contains("no scenario of that name"), "{e}");
        assert!(e.contains("available: plain, plain-box, lens") && e.contains("roofline"), "{e}");
        assert!(help_text().contains("edit-30k") && help_text().contains("roofline"));
        assert!(!help_text().contains("Not yet available"));
        let g = plan(&[find(ROOFLINE).unwrap()]);
        assert_eq!(g[0].members.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["plain", ROOFLINE, "plain-box"]);
    }

    #[test]
    fn a_scene_file_derives_its_scenarios_from_its_regions_and_selections() {
        let scene = |extra: &str| {
            let text = format!(
                "[dataset]\nphantom = {{ dims = [8, 8, 8], spacing = [1.0, 1.0, 1.0] }}\n\
                 [transfer]\ncolor = [[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]]\nopacity = [[0.0, 0.0], [1.0, 1.0]]\n{extra}"
            );
            loupe_engine::scene::parse_scene(&text, std::path::Path::new("."), "t.toml").unwrap()
        };
        let names = |s: &Scene| for_scene(s).iter().map(|x| x.name.as_str()).collect::<Vec<_>>();
        let tf = "color = [[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]]\nopacity = [[0.0, 0.0], [1.0, 1.0]]\n";
        let lens =
            format!("[[region]]\nname = \"l\"\nlens = {{ shape = \"sphere\", radius = 2 }}\n[region.transfer]\n{tf}");
        let selection =
            format!("[[selection]]\nname = \"s\"\nmode = \"select\"\nvertices = 59042\n[selection.transfer]\n{tf}");
        // Nothing to derive from: the built-in lens at the volume centre.
        let bare = scene("");
        assert_eq!(names(&bare), ["plain", "plain-box", "lens", "roofline"]);
        assert_eq!(for_scene(&bare)[2].recipe, find("lens").unwrap().recipe);
        let s = scene(&format!("{lens}{lens}{selection}"));
        assert_eq!(
            names(&s),
            [
                "plain",
                "plain-box",
                "lens",
                "regions-3",
                "branching",
                "mask",
                "plain-59k",
                "edit-59k",
                "stroke-59k",
                "held-59k",
                "roofline"
            ]
        );
        let t = for_scene(&s);
        assert_eq!(t[2].recipe, Recipe::SceneRegions { lenses_only: true, method: Method::Segmented });
        assert_eq!(t[7].recipe, Recipe::SceneEdit { motion: Motion::Held });
        assert_eq!(t[6].recipe, Recipe::PlainHull { vertices: 59042 });
        // Groups as the built-in table's: plain-box with plain, the editing family on plain-S.
        let all: Vec<_> = t.iter().collect();
        let groups: Vec<Vec<&str>> =
            plan_in(t, &all).iter().map(|g| g.members.iter().map(|m| m.name.as_str()).collect()).collect();
        assert_eq!(groups[0][..2], ["plain", "plain-box"]);
        assert_eq!(groups[1], ["plain-59k", "edit-59k", "stroke-59k", "held-59k"]);
        let e = find_in(t, &["edit-30k".into()], "t.toml").unwrap_err().to_string();
        assert!(e.contains("not derived from t.toml") && e.contains("held-59k"), "{e}");
        assert!(help_text().contains("--scene FILE.toml"));
    }

    #[test]
    fn the_generated_table_keeps_its_names_bases_and_recipes_in_order() {
        let t: Vec<(&str, Option<&str>, bool)> =
            SCENARIOS.iter().map(|s| (s.name.as_str(), s.base.as_deref(), s.with_base)).collect();
        // Today's table as it was written out by hand: name, base, with_base.
        let expected: &[(&str, Option<&str>, bool)] = &[
            ("plain", None, false),
            ("plain-box", Some("plain"), true),
            ("lens", Some("plain"), false),
            ("regions-3", Some("plain"), false),
            ("regions-8", Some("plain"), false),
            ("branching-1", Some("lens"), false),
            ("branching-3", Some("regions-3"), false),
            ("branching-8", Some("regions-8"), false),
            ("mask-1", Some("lens"), false),
            ("mask-3", Some("regions-3"), false),
            ("mask-8", Some("regions-8"), false),
            ("roofline", Some("plain"), false),
            ("plain-8k", None, false),
            ("plain-30k", None, false),
            ("plain-59k", None, false),
            ("plain-95k", None, false),
            ("edit-8k", Some("plain-8k"), false),
            ("stroke-8k", Some("plain-8k"), false),
            ("held-8k", Some("plain-8k"), false),
            ("edit-30k", Some("plain-30k"), false),
            ("stroke-30k", Some("plain-30k"), false),
            ("held-30k", Some("plain-30k"), false),
            ("edit-59k", Some("plain-59k"), false),
            ("stroke-59k", Some("plain-59k"), false),
            ("held-59k", Some("plain-59k"), false),
            ("edit-95k", Some("plain-95k"), false),
            ("stroke-95k", Some("plain-95k"), false),
            ("held-95k", Some("plain-95k"), false),
            ("brush-small", Some("stroke-30k"), false),
            ("brush-medium", Some("stroke-30k"), false),
            ("brush-large", Some("stroke-30k"), false),
        ];
        assert_eq!(t, expected);
        let recipe = |n: &str| find(n).unwrap().recipe;
        assert_eq!(recipe("plain-59k"), Recipe::PlainHull { vertices: 59042 });
        assert_eq!(recipe("edit-95k"), Recipe::Edit { vertices: 95000, radius_frac: 0.2, motion: Motion::Held });
        assert_eq!(recipe("stroke-8k"), Recipe::Edit { vertices: 7800, radius_frac: 0.2, motion: Motion::Moving });
        assert_eq!(recipe("held-59k"), Recipe::Edit { vertices: 59042, radius_frac: 0.2, motion: Motion::HeldSkipped });
        assert_eq!(recipe("brush-small"), Recipe::Edit { vertices: 30218, radius_frac: 0.05, motion: Motion::Moving });
        assert_eq!(recipe("brush-large"), Recipe::Edit { vertices: 30218, radius_frac: 0.45, motion: Motion::Moving });
        assert_eq!(recipe("mask-3"), Recipe::Regions { lenses: 2, method: Method::Mask { resolution: 256 } });
        assert_eq!(recipe("branching-8"), Recipe::Regions { lenses: 7, method: Method::Branching });
        assert!(find("brush-medium").unwrap().about.contains("radius 0.2 × the volume"));
    }
}
