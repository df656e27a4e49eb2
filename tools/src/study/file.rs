//! The study file: strict TOML like the scene files (every key known, every
//! bad value named as `file:line: key: expected …, found …`, the engine's
//! `FieldError`). It names the experiments, their interfaces, repetitions
//! and training trials, the datasets, the participants (ids only), the seed
//! and the questionnaire. Reads files only; no GPU code.

use std::path::{Path, PathBuf};

use loupe_engine::scene::FieldError;
use serde::Deserialize;
use toml::Spanned;

/// One of the dissertation's interfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Interface {
    /// Kinect two-hand rotation.
    K2hr,
    /// Traditional mouse rotation (drag).
    Tmr,
    /// Mouse slice (a slider).
    Ms,
    /// Kinect slice (right-hand height relative to the torso).
    Ks,
    /// Magic Lens moved by the right hand.
    Ml,
}

impl Interface {
    pub const ALL: [Interface; 5] = [Interface::K2hr, Interface::Tmr, Interface::Ms, Interface::Ks, Interface::Ml];

    pub fn name(self) -> &'static str {
        match self {
            Interface::K2hr => "K2HR",
            Interface::Tmr => "TMR",
            Interface::Ms => "MS",
            Interface::Ks => "KS",
            Interface::Ml => "ML",
        }
    }

    pub fn parse(s: &str) -> Option<Interface> {
        Interface::ALL.into_iter().find(|i| i.name() == s)
    }

    /// Gestures (true) or the mouse.
    pub fn gestures(self) -> bool {
        matches!(self, Interface::K2hr | Interface::Ks | Interface::Ml)
    }
}

/// Experiment I (rotation matching) or II (target localization).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Experiment {
    Rotation,
    Localization,
}

impl Experiment {
    pub fn name(self) -> &'static str {
        match self {
            Experiment::Rotation => "rotation",
            Experiment::Localization => "localization",
        }
    }

    pub fn parse(s: &str) -> Option<Experiment> {
        [Experiment::Rotation, Experiment::Localization].into_iter().find(|e| e.name() == s)
    }

    pub fn interfaces(self) -> &'static [Interface] {
        match self {
            Experiment::Rotation => &[Interface::K2hr, Interface::Tmr],
            Experiment::Localization => &[Interface::Ms, Interface::Ks, Interface::Ml],
        }
    }
}

/// What both experiments have.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentSpec {
    pub experiment: Experiment,
    pub interfaces: Vec<Interface>,
    /// Times each interface's block of targets is done (in independently random orders).
    pub repetitions: u32,
    /// Trials on the training dataset before an interface's first block.
    pub training_trials: u32,
    /// At most this many targets of each block (all of them when absent): for pilots and tests.
    pub max_trials: Option<u32>,
    /// Experiment I: the rotation angles about x and about y (degrees).
    pub angles_deg: Vec<f64>,
    /// Experiment I: the volume (a voxelized bunny) and the training volume.
    pub dataset: Option<PathBuf>,
    pub training_dataset: Option<PathBuf>,
    /// Experiment II: the generated volume's side (voxels), the target
    /// locations and the distractors.
    pub side: u32,
    pub locations: u32,
    pub distractors: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Question {
    pub text: String,
    /// The answers, from the first (1) to the last.
    pub answers: Vec<String>,
}

/// The simulated participants' model (`--simulate`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSpec {
    /// Mean reaction time, seconds.
    pub reaction_s: f64,
    /// Motor noise: the standard deviation of a stroke's relative error.
    pub noise: f64,
    /// Speed–accuracy: 0 hurried (accepts large errors, moves fast) to 1 careful.
    pub care: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    pub path: PathBuf,
    pub name: String,
    pub seed: u64,
    pub participants: Vec<String>,
    pub experiments: Vec<ExperimentSpec>,
    pub questions: Vec<Question>,
    pub sim: SimSpec,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    study: Option<Spanned<RawHead>>,
    rotation: Option<Spanned<RawExperiment>>,
    localization: Option<Spanned<RawExperiment>>,
    question: Option<Vec<Spanned<RawQuestion>>>,
    simulation: Option<Spanned<RawSim>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHead {
    name: Option<Spanned<String>>,
    seed: Option<Spanned<i64>>,
    participants: Option<Spanned<Vec<Spanned<String>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExperiment {
    interfaces: Option<Spanned<Vec<Spanned<String>>>>,
    repetitions: Option<Spanned<i64>>,
    training_trials: Option<Spanned<i64>>,
    max_trials: Option<Spanned<i64>>,
    angles_deg: Option<Spanned<Vec<f64>>>,
    dataset: Option<Spanned<String>>,
    training_dataset: Option<Spanned<String>>,
    side: Option<Spanned<i64>>,
    locations: Option<Spanned<i64>>,
    distractors: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawQuestion {
    text: Option<Spanned<String>>,
    answers: Option<Spanned<Vec<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSim {
    reaction_s: Option<Spanned<f64>>,
    noise: Option<Spanned<f64>>,
    care: Option<Spanned<f64>>,
}

struct Cx<'a> {
    file: &'a str,
    text: &'a str,
}

impl Cx<'_> {
    fn line(&self, at: usize) -> usize {
        self.text.as_bytes()[..at.min(self.text.len())].iter().filter(|&&b| b == b'\n').count() + 1
    }

    fn err(
        &self,
        at: Option<usize>,
        key: &str,
        expected: impl Into<String>,
        found: impl std::fmt::Display,
    ) -> FieldError {
        FieldError {
            file: self.file.into(),
            line: at.map(|a| self.line(a)),
            key: key.into(),
            expected: expected.into(),
            found: found.to_string(),
        }
    }

    fn int<T>(&self, v: &Option<Spanned<i64>>, key: &str, lo: i64, hi: i64, default: T) -> Result<T, FieldError>
    where
        T: TryFrom<i64>,
    {
        let Some(v) = v else { return Ok(default) };
        let x = *v.get_ref();
        if (lo..=hi).contains(&x) {
            T::try_from(x).map_err(|_| self.err(Some(v.span().start), key, format!("{lo} to {hi}"), x))
        } else {
            Err(self.err(Some(v.span().start), key, format!("a whole number from {lo} to {hi}"), x))
        }
    }

    fn real(&self, v: &Option<Spanned<f64>>, key: &str, lo: f64, hi: f64, default: f64) -> Result<f64, FieldError> {
        let Some(v) = v else { return Ok(default) };
        let x = *v.get_ref();
        if x.is_finite() && (lo..=hi).contains(&x) {
            Ok(x)
        } else {
            Err(self.err(Some(v.span().start), key, format!("a number from {lo} to {hi}"), x))
        }
    }
}

/// Reads and checks a study file; relative dataset paths are relative to its folder.
pub fn load_study(path: &Path) -> anyhow::Result<Study> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(parse_study(&text, path)?)
}

/// Checks a study file's text; `path` names it in messages and anchors its datasets.
pub fn parse_study(text: &str, path: &Path) -> Result<Study, FieldError> {
    let file = path.display().to_string();
    let cx = Cx { file: &file, text };
    let raw: RawStudy = toml::from_str(text).map_err(|e| {
        let msg = e.message().to_string();
        // serde names an unknown key as `name`; that key is the one at fault.
        let key = msg.split('`').nth(1).unwrap_or("(syntax)").to_string();
        cx.err(e.span().map(|s| s.start), &key, "a key and value this file takes", msg.replace('\n', " "))
    })?;
    let base = path.parent().unwrap_or(Path::new(""));
    let Some(head) = raw.study else {
        return Err(cx.err(None, "study", "a [study] table with seed and participants", "no [study] table"));
    };
    let at = head.span().start;
    let head = head.into_inner();
    let name = head.name.map(|n| n.into_inner()).unwrap_or_else(|| "Loupe user study".into());
    let seed = match head.seed {
        Some(s) if *s.get_ref() >= 0 => *s.get_ref() as u64,
        Some(s) => return Err(cx.err(Some(s.span().start), "study.seed", "a whole number >= 0", s.get_ref())),
        None => return Err(cx.err(Some(at), "study.seed", "the seed the orders are drawn from", "no seed")),
    };
    let Some(list) = head.participants else {
        return Err(cx.err(Some(at), "study.participants", "a list of participant ids", "no participants"));
    };
    let mut participants: Vec<String> = Vec::new();
    for p in list.get_ref() {
        let id = p.get_ref();
        let ok =
            !id.is_empty() && id.len() <= 32 && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok || participants.contains(id) {
            let why =
                if ok { "an id not listed before" } else { "an id of 1 to 32 letters, digits, - or _ (no names)" };
            return Err(cx.err(Some(p.span().start), "study.participants", why, format!("{id:?}")));
        }
        participants.push(id.clone());
    }
    if participants.is_empty() {
        return Err(cx.err(Some(list.span().start), "study.participants", "at least one id", "[]"));
    }
    let mut experiments = Vec::new();
    for (experiment, raw) in [(Experiment::Rotation, raw.rotation), (Experiment::Localization, raw.localization)] {
        if let Some(r) = raw {
            experiments.push(experiment_spec(&cx, experiment, r, base)?);
        }
    }
    if experiments.is_empty() {
        return Err(cx.err(None, "rotation", "a [rotation] or [localization] table", "neither"));
    }
    let mut questions = Vec::new();
    for (i, q) in raw.question.unwrap_or_default().into_iter().enumerate() {
        let at = q.span().start;
        let q = q.into_inner();
        let key = |k: &str| format!("question[{i}].{k}");
        let text = match q.text {
            Some(t) if !t.get_ref().trim().is_empty() => t.into_inner(),
            _ => return Err(cx.err(Some(at), &key("text"), "the question's text", "none")),
        };
        let answers = match q.answers {
            Some(a) if (2..=7).contains(&a.get_ref().len()) => a.into_inner(),
            Some(a) => return Err(cx.err(Some(a.span().start), &key("answers"), "2 to 7 answers", a.get_ref().len())),
            None => {
                ["Very easy", "Somewhat easy", "Neutral", "Somewhat difficult", "Difficult"].map(String::from).to_vec()
            }
        };
        questions.push(Question { text, answers });
    }
    let sim = match raw.simulation {
        Some(s) => {
            let s = s.into_inner();
            SimSpec {
                reaction_s: cx.real(&s.reaction_s, "simulation.reaction_s", 0.05, 3.0, 0.35)?,
                noise: cx.real(&s.noise, "simulation.noise", 0.0, 0.5, 0.12)?,
                care: cx.real(&s.care, "simulation.care", 0.0, 1.0, 0.5)?,
            }
        }
        None => SimSpec { reaction_s: 0.35, noise: 0.12, care: 0.5 },
    };
    Ok(Study { path: path.to_path_buf(), name, seed, participants, experiments, questions, sim })
}

fn experiment_spec(
    cx: &Cx,
    experiment: Experiment,
    raw: Spanned<RawExperiment>,
    base: &Path,
) -> Result<ExperimentSpec, FieldError> {
    let table = experiment.name();
    let at = raw.span().start;
    let r = raw.into_inner();
    let key = |k: &str| format!("{table}.{k}");
    let allowed = experiment.interfaces();
    let interfaces = match &r.interfaces {
        None => allowed.to_vec(),
        Some(list) => {
            let mut out = Vec::new();
            for s in list.get_ref() {
                match Interface::parse(s.get_ref()).filter(|i| allowed.contains(i) && !out.contains(i)) {
                    Some(i) => out.push(i),
                    None => {
                        let names: Vec<_> = allowed.iter().map(|i| format!("{:?}", i.name())).collect();
                        let expected = format!("each of {} at most once", names.join(", "));
                        return Err(cx.err(
                            Some(s.span().start),
                            &key("interfaces"),
                            expected,
                            format!("{:?}", s.get_ref()),
                        ));
                    }
                }
            }
            if out.len() < 2 {
                return Err(cx.err(Some(list.span().start), &key("interfaces"), "at least two interfaces", out.len()));
            }
            out
        }
    };
    let path = |v: &Option<Spanned<String>>, k: &str| -> Result<Option<PathBuf>, FieldError> {
        match v {
            Some(p) if p.get_ref().is_empty() => Err(cx.err(Some(p.span().start), &key(k), "a file name", "\"\"")),
            Some(p) => Ok(Some(base.join(p.get_ref()))),
            None => Ok(None),
        }
    };
    let (dataset, training_dataset) = (path(&r.dataset, "dataset")?, path(&r.training_dataset, "training_dataset")?);
    let rotation = experiment == Experiment::Rotation;
    let only = |present: bool, k: &str, span: Option<usize>| {
        if present {
            Err(cx.err(span, &key(k), format!("no `{k}` in [{table}]"), "one"))
        } else {
            Ok(())
        }
    };
    if rotation {
        if dataset.is_none() || training_dataset.is_none() {
            let what = if dataset.is_none() { "dataset" } else { "training_dataset" };
            return Err(cx.err(Some(at), &key(what), "the volume file (see datasets-scripts/fetch)", "none"));
        }
        only(r.side.is_some(), "side", r.side.as_ref().map(|s| s.span().start))?;
        only(r.locations.is_some(), "locations", r.locations.as_ref().map(|s| s.span().start))?;
        only(r.distractors.is_some(), "distractors", r.distractors.as_ref().map(|s| s.span().start))?;
    } else {
        only(dataset.is_some(), "dataset", r.dataset.as_ref().map(|s| s.span().start))?;
        only(r.angles_deg.is_some(), "angles_deg", r.angles_deg.as_ref().map(|s| s.span().start))?;
    }
    let angles_deg = match &r.angles_deg {
        Some(a) if !a.get_ref().is_empty() && a.get_ref().iter().all(|x| x.is_finite() && x.abs() <= 90.0) => {
            a.get_ref().clone()
        }
        Some(a) => {
            let found = format!("{:?}", a.get_ref());
            return Err(cx.err(Some(a.span().start), &key("angles_deg"), "1 or more angles from -90 to 90", found));
        }
        None => vec![-45.0, 0.0, 45.0],
    };
    Ok(ExperimentSpec {
        experiment,
        interfaces,
        repetitions: cx.int(&r.repetitions, &key("repetitions"), 1, 10, 2)?,
        training_trials: cx.int(&r.training_trials, &key("training_trials"), 0, 20, 2)?,
        max_trials: match &r.max_trials {
            Some(_) => Some(cx.int(&r.max_trials, &key("max_trials"), 1, 1000, 1)?),
            None => None,
        },
        angles_deg,
        dataset,
        training_dataset,
        side: cx.int(&r.side, &key("side"), 24, 256, 64)?,
        locations: cx.int(&r.locations, &key("locations"), 2, 9, 5)?,
        distractors: cx.int(&r.distractors, &key("distractors"), 0, 20, 9)?,
    })
}
