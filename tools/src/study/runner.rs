//! Walks one participant through the schedule: resumes after the trials
//! the log already has, runs each trial until the participant advances,
//! appends its row, then asks the questionnaire (answers rewritten
//! atomically after each one, so it resumes too). A simulated participant,
//! when asked for, adds its input every frame. No GPU code.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};
use loupe_engine::input::{InteractionSpace, MouseButton, MouseEvent};
use loupe_engine::screen::WindowRect;

use super::file::Study;
use super::log::{Row, TrialLog};
use super::protocol::{derive_seed, interface_order, schedule, Trial};
use super::sim::{Input, Participant};
use super::trial::{to_view, Screen, Stage, Task, Worlds};

pub struct Runner {
    pub study: Study,
    pub id: String,
    pub schedule: Vec<Trial>,
    log: TrialLog,
    pub worlds: Worlds,
    pub screen: Screen,
    pub stage: Stage,
    /// The simulated participant's seed, if one drives the study.
    sim_seed: Option<u64>,
    sim: Option<Participant>,
    input_name: String,
    answers: Vec<usize>,
    answers_path: PathBuf,
    logs: PathBuf,
    /// Test hook: stop inside this trial (after a few frames) until killed.
    pub pause_in_trial: Option<u32>,
    frames_in_trial: u32,
    /// When the running trial began, on the caller's clock.
    trial_origin: f64,
}

/// Where the answer boxes of an `n`-answer question lie.
pub fn answer_boxes(s: &Screen, n: usize) -> Vec<WindowRect> {
    let n32 = n.max(1) as u32;
    let w = s.width / (n32 + 1);
    let h = (s.hud.y / 5).max(8);
    (0..n32).map(|i| WindowRect::new(w / 2 + i * w + w / 10, s.hud.y / 2, w * 8 / 10, h)).collect()
}

pub const ANSWERS_HEADER: &str = "participant,question,answer,answer_text,input";

impl Runner {
    pub fn open(
        study: Study,
        id: &str,
        logs: &Path,
        screen: Screen,
        sim_seed: Option<u64>,
        input: &str,
    ) -> Result<Runner> {
        let Some(schedule) = schedule(&study, id) else {
            bail!(
                "--participant {id}: not among {}'s participants ({})",
                study.path.display(),
                study.participants.join(", ")
            );
        };
        let log = TrialLog::open(logs, id)?;
        log.check(&schedule, id)?;
        let p = study.participants.iter().position(|q| q == id).unwrap_or(0);
        let orders: Vec<_> = study
            .experiments
            .iter()
            .map(|e| {
                let reps: Vec<Vec<&str>> = (0..e.repetitions)
                    .map(|r| interface_order(&study, e, p, r).iter().map(|i| i.name()).collect())
                    .collect();
                serde_json::json!({"experiment": e.experiment.name(), "interface_orders": reps})
            })
            .collect();
        let record = serde_json::json!({"study": study.name, "study_file": study.path.display().to_string(),
            "seed": study.seed, "participant": id, "trials": schedule.len(), "orders": orders});
        let info = logs.join(format!("{id}.json"));
        loupe_engine::files::write_atomic(&info, serde_json::to_string_pretty(&record)?.as_bytes())
            .with_context(|| format!("writing {}", info.display()))?;
        let answers_path = logs.join(format!("{id}-questionnaire.csv"));
        let answers = read_answers(&answers_path)?;
        let worlds = Worlds::new(&study, logs);
        let input_name = match sim_seed {
            Some(s) => format!("simulated:{s}"),
            None => input.to_string(),
        };
        let mut r = Runner {
            study,
            id: id.to_string(),
            schedule,
            log,
            worlds,
            screen,
            stage: Stage::Done,
            sim_seed: sim_seed.map(|s| derive_seed(s, &[id])),
            sim: None,
            input_name,
            answers,
            answers_path,
            logs: logs.to_path_buf(),
            pause_in_trial: None,
            frames_in_trial: 0,
            trial_origin: 0.0,
        };
        r.next_stage(0.0)?;
        Ok(r)
    }

    pub fn done_trials(&self) -> usize {
        self.log.rows.len()
    }

    pub fn finished(&self) -> bool {
        matches!(self.stage, Stage::Done)
    }

    fn next_stage(&mut self, now: f64) -> Result<()> {
        let n = self.log.rows.len();
        self.stage = if let Some(trial) = self.schedule.get(n) {
            // Each trial runs on its own clock from 0, so a resumed trial is the same trial.
            self.trial_origin = now;
            let task = Task::new(trial.clone(), &mut self.worlds, &self.screen, 0.0)?;
            self.sim = self.sim_seed.map(|seed| {
                let v = self.screen.view;
                let sl = self.screen.slider;
                let view = (v.width as f64 * 0.5, v.height as f64 * 0.5, v.height as f64);
                let slider = ((sl.x + sl.width / 2) as f64, sl.y as f64 + 2.0, (sl.y + sl.height) as f64 - 2.0);
                let k = 1.0 / loupe_engine::input::MouseConfig::default().rotate_deg_per_px;
                Participant::new(self.study.sim, seed, trial.index, trial.interface, 0.0, view, slider, k)
            });
            self.frames_in_trial = 0;
            Stage::Trial(Box::new(task))
        } else if self.answers.len() < self.study.questions.len() {
            Stage::Question { n: self.answers.len(), chosen: 0, held_since: None }
        } else {
            Stage::Done
        };
        Ok(())
    }

    /// One frame at time `now` (seconds on the study's clock) with the
    /// person's inputs; returns whether the picture changed.
    pub fn frame(&mut self, now: f64, mut inputs: Vec<Input>) -> Result<bool> {
        let screen = self.screen;
        match &mut self.stage {
            Stage::Done => Ok(false),
            Stage::Trial(task) => {
                // A simulated participant's trial time counts its frames, whatever the caller's clock.
                let t = match self.sim {
                    Some(_) => self.frames_in_trial as f64 * super::SIM_DT,
                    None => now - self.trial_origin,
                };
                self.frames_in_trial += 1;
                if self.pause_in_trial == Some(task.trial.index) && self.frames_in_trial == 5 {
                    let marker = self.logs.join(".paused");
                    std::fs::write(&marker, task.trial.index.to_string())?;
                    loop {
                        std::thread::sleep(std::time::Duration::from_millis(50));
                    }
                }
                if let Some(p) = &mut self.sim {
                    inputs.extend(p.step(t, task.aim()));
                }
                let mut moved = false;
                for i in inputs {
                    let i = match i {
                        Input::Mouse(e) if task.trial.interface == super::file::Interface::Tmr => {
                            Input::Mouse(to_view(e, &screen))
                        }
                        other => other,
                    };
                    moved |= task.handle(i, t, &screen);
                }
                if task.advanced() {
                    let (error, unit) = task.error(&screen);
                    let row = Row::of(&self.id, &task.trial, error, unit, t - task.started, &self.input_name);
                    self.log.append(row)?;
                    self.next_stage(now)?;
                    return Ok(true);
                }
                Ok(moved)
            }
            Stage::Question { n, chosen, held_since } => {
                let q = self.study.questions[*n].clone();
                let boxes = answer_boxes(&screen, q.answers.len());
                if let Some(seed) = self.sim_seed {
                    // The simulated participant points at its answer, then clicks.
                    let a = Participant::answer(seed, *n, q.answers.len());
                    let b = boxes[a];
                    let (x, y) = ((b.x + b.width / 2) as f64, (b.y + b.height / 2) as f64);
                    inputs.push(Input::Mouse(MouseEvent::Moved { x, y, pick: None }));
                    if held_since.is_some_and(|t| now - t > 0.5) {
                        inputs.push(Input::Mouse(MouseEvent::Button { button: MouseButton::Left, pressed: true }));
                    }
                    held_since.get_or_insert(now);
                }
                let mut confirm = None;
                for i in inputs {
                    match i {
                        Input::Mouse(MouseEvent::Moved { x, y, .. }) => {
                            if let Some(k) = boxes.iter().position(|b| b.contains(x, y)) {
                                *chosen = k;
                            }
                        }
                        Input::Mouse(MouseEvent::Button { button: MouseButton::Left, pressed: true }) => {
                            confirm = Some("mouse")
                        }
                        Input::Body(b) => {
                            // The right hand's sideways place picks, the left hand raised confirms.
                            if let Some(h) = b.right {
                                let nx = InteractionSpace::default().normalize(&b, h.position).x;
                                let f = ((nx + 1.0) * 0.5).clamp(0.0, 0.999);
                                *chosen = (f * q.answers.len() as f64) as usize;
                            }
                            if b.left.is_some_and(|h| h.position.y > b.left_shoulder.y + 0.25 * b.shoulder_width_mm) {
                                confirm = Some("kinect");
                            }
                        }
                        Input::Advance => confirm = Some("key"),
                        _ => {}
                    }
                }
                if let Some(how) = confirm {
                    self.answers.push(*chosen);
                    let how = if self.sim_seed.is_some() { self.input_name.clone() } else { how.to_string() };
                    self.write_answers(&how)?;
                    self.next_stage(now)?;
                }
                Ok(true)
            }
        }
    }

    fn write_answers(&self, how: &str) -> Result<()> {
        let mut text = format!("{ANSWERS_HEADER}\n");
        for (i, &a) in self.answers.iter().enumerate() {
            let q = &self.study.questions[i];
            let label = q.answers.get(a).cloned().unwrap_or_default().replace(',', ";");
            text.push_str(&format!("{},{},{},{label},{how}\n", self.id, i + 1, a + 1));
        }
        loupe_engine::files::write_atomic(&self.answers_path, text.as_bytes())
            .with_context(|| format!("writing {}", self.answers_path.display()))
    }
}

/// The answers already given (0-based), from the questionnaire file.
fn read_answers(path: &Path) -> Result<Vec<usize>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .skip(1)
        .enumerate()
        .map(|(i, l)| {
            l.split(',')
                .nth(2)
                .and_then(|a| a.parse::<usize>().ok())
                .filter(|&a| a >= 1)
                .map(|a| a - 1)
                .with_context(|| format!("{}:{}: not an answer row: {l:?}", path.display(), i + 2))
        })
        .collect()
}
