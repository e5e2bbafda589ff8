//! Running a plan's work: locally with N worker threads (every subject's stage I, then every
//! trial's stage II), or as one Slurm array task's share of a submitted list.

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::batch::plan::TrialId;
use crate::batch::work::{Outcome, Worker};
use crate::MoshError;

/// Trials done, failed and left, as the progress callback and the summary count them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counts {
    /// Done now or before.
    pub done: usize,
    /// Failed (recorded).
    pub failed: usize,
    /// Claimed by another worker, so left to it.
    pub busy: usize,
    /// Trials in all.
    pub total: usize,
}

impl Counts {
    /// Trials not yet accounted for.
    pub fn left(&self) -> usize {
        self.total - self.done - self.failed - self.busy
    }

    fn add(&mut self, outcome: &Outcome) {
        match outcome {
            Outcome::Done | Outcome::Skipped => self.done += 1,
            Outcome::Failed(_) => self.failed += 1,
            Outcome::Busy => self.busy += 1,
        }
    }
}

/// Every subject's stage I, then every trial's stage II, `jobs` at a time. `log` receives
/// `(what, line)` lines, `progress` the trial counts after each trial. Once `stop` is set
/// (Ctrl-C), nothing new starts and the work in flight finishes: a rerun goes on from there.
pub fn run_local(
    worker: &Worker,
    jobs: usize,
    log: &(dyn Fn(&str, &str) + Sync),
    progress: &(dyn Fn(&Counts) + Sync),
    stop: &AtomicBool,
) -> Result<Counts, MoshError> {
    let plan = worker.plan;
    let subjects: Vec<usize> = (0..plan.subjects.len()).collect();
    parallel(
        &subjects,
        jobs,
        &|&s| {
            let name = &plan.subjects[s].name;
            let outcome = worker.shape(s, &mut |line| log(name, line))?;
            if let Outcome::Failed(e) = &outcome {
                log(name, &format!("stage I failed: {e}"));
            }
            Ok(())
        },
        stop,
    )?;
    let counts = Mutex::new(Counts {
        total: plan.num_trials(),
        ..Counts::default()
    });
    progress(&counts.lock().unwrap_or_else(|e| e.into_inner()));
    parallel(
        &plan.trial_ids(),
        jobs,
        &|&id| {
            let outcome = trial(worker, id, log)?;
            let mut c = counts.lock().unwrap_or_else(|e| e.into_inner());
            c.add(&outcome);
            progress(&c);
            Ok(())
        },
        stop,
    )?;
    Ok(counts.into_inner().unwrap_or_else(|e| e.into_inner()))
}

/// Trial `id`'s stage II, its failure logged.
fn trial(
    worker: &Worker,
    id: TrialId,
    log: &(dyn Fn(&str, &str) + Sync),
) -> Result<Outcome, MoshError> {
    let name = worker.plan.trial_name(id);
    let outcome = worker.trial(id, &mut |line| log(&name, line))?;
    match &outcome {
        Outcome::Failed(e) => log(&name, &format!("failed: {e}")),
        Outcome::Busy => log(&name, "claimed by another worker: left to it"),
        _ => {}
    }
    Ok(outcome)
}

/// Which stage a Slurm array works on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Subjects' stage I; the list names subjects.
    Shape,
    /// Trials' stage II; the list names `subject/trial`s.
    Trials,
}

/// Array task `task` of `tasks`: the items of `list` (one name per line) at positions
/// `task, task + tasks, ...`, one after another. Returns the trial counts of its share.
pub fn run_task(
    worker: &Worker,
    stage: Stage,
    list: &Path,
    task: usize,
    tasks: usize,
    log: &(dyn Fn(&str, &str) + Sync),
) -> Result<Counts, MoshError> {
    let plan = worker.plan;
    let text =
        std::fs::read_to_string(list).map_err(|e| crate::batch::record::io_error(list, e))?;
    let names: Vec<&str> = text
        .lines()
        .filter(|l| !l.is_empty())
        .skip(task)
        .step_by(tasks.max(1))
        .collect();
    let mut counts = Counts {
        total: names.len(),
        ..Counts::default()
    };
    let unknown =
        |name: &str| MoshError::Input(format!("{}: {name} is not in the plan", list.display()));
    let subjects: HashMap<&str, usize> = (plan.subjects.iter().enumerate())
        .map(|(s, subject)| (subject.name.as_str(), s))
        .collect();
    let trials: HashMap<String, TrialId> = (plan.trial_ids().into_iter())
        .map(|id| (plan.trial_name(id), id))
        .collect();
    for name in names {
        let outcome = match stage {
            Stage::Shape => {
                let &s = subjects.get(name).ok_or_else(|| unknown(name))?;
                worker.shape(s, &mut |line| log(name, line))?
            }
            Stage::Trials => {
                let &id = trials.get(name).ok_or_else(|| unknown(name))?;
                trial(worker, id, log)?
            }
        };
        if let (Stage::Shape, Outcome::Failed(e)) = (stage, &outcome) {
            log(name, &format!("stage I failed: {e}"));
        }
        counts.add(&outcome);
    }
    Ok(counts)
}

/// Runs `each` on every item, `jobs` threads pulling the next one until `stop` is set; the
/// first error stops them.
fn parallel<T: Sync>(
    items: &[T],
    jobs: usize,
    each: &(dyn Fn(&T) -> Result<(), MoshError> + Sync),
    stop: &AtomicBool,
) -> Result<(), MoshError> {
    let next = AtomicUsize::new(0);
    let error = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, items.len().max(1)) {
            scope.spawn(|| {
                while let Some(item) = (!stop.load(Ordering::SeqCst))
                    .then(|| items.get(next.fetch_add(1, Ordering::SeqCst)))
                    .flatten()
                {
                    if let Err(e) = each(item) {
                        error
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .get_or_insert(e);
                        next.store(items.len(), Ordering::SeqCst);
                    }
                }
            });
        }
    });
    match error.into_inner().unwrap_or_else(|e| e.into_inner()) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
