//! The index of a batch, read from its output tree: every trial's status (done, running,
//! failed, pending), error, seconds and the report's headline numbers, written as `batch.json`
//! and `batch.csv`.

use serde::Serialize;

use crate::batch::claim::Lease;
use crate::batch::plan::TrialId;
use crate::batch::record::{Failure, Record};
use crate::batch::work::Worker;
use crate::MoshError;

/// Where a trial stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Its completion record matches.
    Done,
    /// A live claim holds it.
    Running,
    /// Its last attempt, or its subject's stage I, failed.
    Failed,
    /// Not yet run, or its record no longer matches.
    Pending,
}

/// One trial's row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Entry {
    /// `subject/trial`.
    pub trial: String,
    /// Its C3D file.
    pub c3d: String,
    /// Where it stands.
    pub status: Status,
    /// The error of a failed trial.
    pub error: Option<String>,
    /// Seconds of stage II (done) or until the failure.
    pub seconds: Option<f64>,
    /// Frames (done).
    pub frames: Option<usize>,
    /// Mean observed marker error, cm (done).
    pub observed_error_cm: Option<f64>,
    /// Mean held-out marker error, cm (done, with held-out markers).
    pub heldout_error_cm: Option<f64>,
    /// Gender fitted (done).
    pub gender: Option<String>,
}

/// The whole index.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Index {
    /// Trials done.
    pub done: usize,
    /// Trials running.
    pub running: usize,
    /// Trials failed.
    pub failed: usize,
    /// Trials pending.
    pub pending: usize,
    /// One entry per trial, in plan order.
    pub trials: Vec<Entry>,
}

impl Index {
    /// Reads every trial's status from the output tree.
    pub fn read(worker: &Worker) -> Index {
        let trials: Vec<Entry> = worker
            .plan
            .trial_ids()
            .into_iter()
            .map(|id| entry(worker, id))
            .collect();
        let count = |s: Status| trials.iter().filter(|e| e.status == s).count();
        Index {
            done: count(Status::Done),
            running: count(Status::Running),
            failed: count(Status::Failed),
            pending: count(Status::Pending),
            trials,
        }
    }

    /// Writes `batch.json` and `batch.csv` atomically.
    pub fn write(&self, worker: &Worker) -> Result<(), MoshError> {
        let json = serde_json::to_string_pretty(self).expect("index serialises") + "\n";
        bodykit_io::atomic::write_bytes(&worker.files.index_json(), json.as_bytes())?;
        Ok(bodykit_io::atomic::write_bytes(
            &worker.files.index_csv(),
            self.csv().as_bytes(),
        )?)
    }

    /// The index as CSV, one row per trial.
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "trial,c3d,status,error,seconds,frames,observed_error_cm,heldout_error_cm,gender\n",
        );
        let num = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x:.4}"));
        for e in &self.trials {
            let row = [
                csv_cell(&e.trial),
                csv_cell(&e.c3d),
                format!("{:?}", e.status).to_lowercase(),
                csv_cell(e.error.as_deref().unwrap_or("")),
                num(e.seconds),
                e.frames.map_or(String::new(), |f| f.to_string()),
                num(e.observed_error_cm),
                num(e.heldout_error_cm),
                csv_cell(e.gender.as_deref().unwrap_or("")),
            ];
            out += &(row.join(",") + "\n");
        }
        out
    }
}

/// A CSV cell, quoted when it holds a comma, quote or line break.
fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Trial `id`'s entry.
fn entry(worker: &Worker, id: TrialId) -> Entry {
    let (plan, files) = (worker.plan, &worker.files);
    let mut e = Entry {
        trial: plan.trial_name(id),
        c3d: plan.subjects[id.0].trials[id.1].c3d.display().to_string(),
        status: Status::Pending,
        error: None,
        seconds: None,
        frames: None,
        observed_error_cm: None,
        heldout_error_cm: None,
        gender: None,
    };
    if worker.trial_done(id) {
        let record = Record::load(&files.trial(plan, id, ".done.json"));
        let headline = record
            .as_ref()
            .and_then(|r| r.headline.clone())
            .unwrap_or_default();
        e.status = Status::Done;
        e.seconds = record.map(|r| r.seconds);
        e.frames = Some(headline.frames);
        e.observed_error_cm = Some(headline.observed_error_cm);
        e.heldout_error_cm = headline.heldout_error_cm;
        e.gender = Some(headline.gender);
    } else if Lease::load(&files.trial(plan, id, ".claim")).is_some_and(|l| !l.stale()) {
        e.status = Status::Running;
    } else if let Some(f) = Failure::load(&files.trial(plan, id, ".failed.json")) {
        e.status = Status::Failed;
        e.error = Some(f.error);
        e.seconds = Some(f.seconds);
    }
    e
}
