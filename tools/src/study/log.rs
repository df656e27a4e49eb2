//! The trial log: one CSV file per participant (`LOGS/ID.csv`), one row
//! per finished trial, appended as one write of the complete row and
//! synced before the next trial starts, so a crash loses at most the trial
//! in progress. Reading it back gives the trials already done: `study run`
//! resumes after them; a torn last row (a crash inside the write) is cut
//! off first. Files only; no GPU code.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};

use super::file::{Experiment, Interface};
use super::protocol::Trial;

pub const HEADER: &str = "participant,experiment,interface,block,trial,training,target,error,error_unit,time_s,input";

/// One finished trial.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub participant: String,
    pub experiment: Experiment,
    pub interface: Interface,
    pub block: u32,
    pub trial: u32,
    pub training: bool,
    pub target: String,
    pub error: f64,
    pub error_unit: String,
    pub time_s: f64,
    /// What drove it: mouse, kinect, or simulated:SEED.
    pub input: String,
}

impl Row {
    pub fn of(participant: &str, t: &Trial, error: f64, unit: &str, time_s: f64, input: &str) -> Row {
        Row {
            participant: participant.into(),
            experiment: t.experiment,
            interface: t.interface,
            block: t.block,
            trial: t.index,
            training: t.training,
            target: t.target.label(),
            error,
            error_unit: unit.into(),
            time_s,
            input: input.into(),
        }
    }

    pub fn line(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{:.9},{},{:.6},{}\n",
            self.participant,
            self.experiment.name(),
            self.interface.name(),
            self.block,
            self.trial,
            self.training,
            self.target,
            self.error,
            self.error_unit,
            self.time_s,
            self.input
        )
    }

    fn parse(line: &str) -> Option<Row> {
        let f: Vec<&str> = line.split(',').collect();
        let [p, e, i, b, t, tr, target, err, unit, time, input] = f.as_slice() else { return None };
        Some(Row {
            participant: p.to_string(),
            experiment: Experiment::parse(e)?,
            interface: Interface::parse(i)?,
            block: b.parse().ok()?,
            trial: t.parse().ok()?,
            training: tr.parse().ok()?,
            target: target.to_string(),
            error: err.parse().ok().filter(|x: &f64| x.is_finite())?,
            error_unit: unit.to_string(),
            time_s: time.parse().ok().filter(|x: &f64| x.is_finite())?,
            input: input.to_string(),
        })
    }
}

/// A participant's log, open for appending.
pub struct TrialLog {
    pub path: PathBuf,
    pub rows: Vec<Row>,
}

/// Reads every row of a log; names the file and line of a bad one.
pub fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if n == 0 {
            if line != HEADER {
                bail!("{}:1: expected the header {HEADER:?}, found {line:?}", path.display());
            }
            continue;
        }
        match Row::parse(line) {
            Some(r) => rows.push(r),
            None => bail!("{}:{}: not a trial row: {line:?}", path.display(), n + 1),
        }
    }
    Ok(rows)
}

impl TrialLog {
    /// Opens (or starts) `DIR/ID.csv`, cutting a torn last row.
    pub fn open(dir: &Path, id: &str) -> Result<TrialLog> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(format!("{id}.csv"));
        if !path.exists() {
            loupe_engine::files::write_atomic(&path, format!("{HEADER}\n").as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
        }
        let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
        if let Some(end) = bytes.iter().rposition(|&b| b == b'\n') {
            if end + 1 < bytes.len() {
                // A row cut short by a crash: that trial is done again.
                let f = OpenOptions::new().write(true).open(&path)?;
                f.set_len(end as u64 + 1)?;
                f.sync_all()?;
            }
        }
        let rows = read_rows(&path)?;
        Ok(TrialLog { path, rows })
    }

    /// Checks the rows against the schedule: same trials in the same order.
    pub fn check(&self, schedule: &[Trial], id: &str) -> Result<()> {
        for (r, t) in self.rows.iter().zip(schedule) {
            let same = r.participant == id
                && (r.experiment, r.interface, r.block, r.trial, r.training)
                    == (t.experiment, t.interface, t.block, t.index, t.training)
                && r.target == t.target.label();
            if !same {
                bail!(
                    "{}: trial {} was {} {} {} but the study file now schedules {} {} {}: a log belongs to one study file",
                    self.path.display(),
                    r.trial,
                    r.experiment.name(),
                    r.interface.name(),
                    r.target,
                    t.experiment.name(),
                    t.interface.name(),
                    t.target.label()
                );
            }
        }
        if self.rows.len() > schedule.len() {
            bail!(
                "{}: {} rows, more than the {} trials scheduled",
                self.path.display(),
                self.rows.len(),
                schedule.len()
            );
        }
        Ok(())
    }

    /// Appends a finished trial: one write of the whole row, then fsync.
    pub fn append(&mut self, row: Row) -> Result<()> {
        let mut f = OpenOptions::new()
            .append(true)
            .open(&self.path)
            .with_context(|| format!("opening {}", self.path.display()))?;
        f.write_all(row.line().as_bytes())
            .and_then(|_| f.sync_data())
            .with_context(|| format!("appending to {}", self.path.display()))?;
        self.rows.push(row);
        Ok(())
    }
}
