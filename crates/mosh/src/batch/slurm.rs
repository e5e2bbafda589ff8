//! Slurm job arrays: a stage-I array over the subjects left to fit, then a stage-II array over
//! the trials left, `--dependency=afterok` on the first; many trials are dealt to at most
//! `max_tasks` tasks. Each submission gets a folder `slurm/<n>/` with its lists, scripts, one
//! log per task and `jobs.json`; [`queue`] reads the batch's jobs back from `squeue`/`sacct`.
//!
//! A task runs `<command> shape|trials <list> <tasks>`, the worker command reading its index
//! from `$SLURM_ARRAY_TASK_ID`; it exits 0 once its share is done or recorded failed, so that a
//! failed trial holds up nothing (its error is in the output tree), and non-zero only when the
//! worker itself could not work.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use crate::batch::record::{io_error, sha256};
use crate::batch::work::Worker;
use crate::MoshError;

/// What to ask Slurm for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` of a task (Slurm's formats, `HH:MM:SS`...).
    pub time: Option<String>,
    /// `--mem` of a task (`4G`...).
    pub mem: Option<String>,
    /// Array throttle: tasks running at once (`%N`).
    pub throttle: Option<usize>,
    /// Most tasks per array; trials beyond it are chunked.
    pub max_tasks: usize,
    /// Extra `#SBATCH` lines' options (`--account=x`).
    pub extra: Vec<String>,
}

/// A submission's record, `slurm/<n>/jobs.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    /// Its folder.
    pub dir: PathBuf,
    /// Job id of the stage-I array, if any subject was left.
    pub shape_job: Option<String>,
    /// Job id of the stage-II array, if any trial was left.
    pub trials_job: Option<String>,
    /// Subjects and trials submitted.
    pub subjects: usize,
    /// See `subjects`.
    pub trials: usize,
}

/// Writes the scripts of what is left of `worker`'s plan and submits them; `command` is the
/// worker command (absolute program path first).
pub fn submit(
    worker: &Worker,
    command: &[String],
    opts: &SlurmOptions,
) -> Result<Submission, MoshError> {
    let plan = worker.plan;
    let subjects: Vec<String> = (0..plan.subjects.len())
        .filter(|&s| !worker.shape_done(s))
        .map(|s| plan.subjects[s].name.clone())
        .collect();
    let trials: Vec<String> = (plan.trial_ids().into_iter())
        .filter(|&id| !worker.trial_done(id))
        .map(|id| plan.trial_name(id))
        .collect();
    let dir = next_dir(&worker.files.slurm())?;
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| io_error(&logs, e))?;
    let prefix = job_prefix(&worker.files.root);
    let submit_array =
        |stage: &str, items: &[String], after: Option<&str>| -> Result<Option<String>, MoshError> {
            if items.is_empty() {
                return Ok(None);
            }
            let list = dir.join(format!("{stage}.txt"));
            bodykit_io::atomic::write_bytes(&list, (items.join("\n") + "\n").as_bytes())?;
            let tasks = items.len().min(opts.max_tasks.max(1));
            let script = dir.join(format!("{stage}.sbatch"));
            let name = format!("{prefix}-{stage}");
            let text = script_text(&name, tasks, &logs, opts, command, stage, &list);
            bodykit_io::atomic::write_bytes(&script, text.as_bytes())?;
            let mut sbatch = Command::new("sbatch");
            sbatch.arg("--parsable");
            if let Some(job) = after {
                sbatch
                    .arg(format!("--dependency=afterok:{job}"))
                    .arg("--kill-on-invalid-dep=yes");
            }
            let out = sbatch
                .arg(&script)
                .output()
                .map_err(|e| io_error(Path::new("sbatch"), e))?;
            if !out.status.success() {
                return Err(MoshError::Input(format!(
                    "sbatch {}: {}",
                    script.display(),
                    String::from_utf8_lossy(&out.stderr).trim()
                )));
            }
            let id = String::from_utf8_lossy(&out.stdout)
                .trim()
                .split(';')
                .next()
                .unwrap_or("")
                .to_string();
            Ok(Some(id))
        };
    let shape_job = submit_array("shape", &subjects, None)?;
    let trials_job = submit_array("trials", &trials, shape_job.as_deref())?;
    let submission = Submission {
        dir: dir.clone(),
        shape_job,
        trials_job,
        subjects: subjects.len(),
        trials: trials.len(),
    };
    let json = serde_json::to_string_pretty(&submission).expect("submission serialises") + "\n";
    bodykit_io::atomic::write_bytes(&dir.join("jobs.json"), json.as_bytes())?;
    Ok(submission)
}

/// The first `root/<n>` that does not exist, created.
fn next_dir(root: &Path) -> Result<PathBuf, MoshError> {
    std::fs::create_dir_all(root).map_err(|e| io_error(root, e))?;
    for n in 1.. {
        let dir = root.join(n.to_string());
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io_error(&dir, e)),
        }
    }
    unreachable!("some folder number is free")
}

/// `bodykit-<8 hex of the output folder>`: names this batch's jobs apart from others'.
fn job_prefix(root: &Path) -> String {
    let abs = std::fs::canonicalize(root).unwrap_or_else(|_| root.to_path_buf());
    format!("bodykit-{}", &sha256(abs.to_string_lossy().as_bytes())[..8])
}

/// One array's sbatch script.
fn script_text(
    name: &str,
    tasks: usize,
    logs: &Path,
    opts: &SlurmOptions,
    command: &[String],
    stage: &str,
    list: &Path,
) -> String {
    let throttle = opts.throttle.map_or(String::new(), |t| format!("%{t}"));
    let mut lines = vec![
        "#!/bin/bash".to_string(),
        format!("#SBATCH --job-name={name}"),
        format!("#SBATCH --array=0-{}{throttle}", tasks - 1),
        format!("#SBATCH --output={}/{stage}-%A_%a.log", logs.display()),
        "#SBATCH --ntasks=1".to_string(),
    ];
    let given = [
        ("partition", &opts.partition),
        ("time", &opts.time),
        ("mem", &opts.mem),
    ];
    for (key, value) in given {
        if let Some(v) = value {
            lines.push(format!("#SBATCH --{key}={v}"));
        }
    }
    lines.extend(opts.extra.iter().map(|e| format!("#SBATCH {e}")));
    let mut args: Vec<String> = command.iter().map(|a| quote(a)).collect();
    args.extend([
        stage.to_string(),
        quote(&list.display().to_string()),
        tasks.to_string(),
    ]);
    lines.push("set -euo pipefail".into());
    lines.push(format!("exec {}", args.join(" ")));
    lines.join("\n") + "\n"
}

/// A single-quoted shell word.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A job or array task id and its state, as `squeue`/`sacct` print them.
pub type JobState = (String, String);

/// The batch's Slurm jobs as the scheduler sees them: `(job or task id, state)` from `squeue`
/// (queued and running) and, where accounting is on, `sacct` (finished too). `None` for a
/// source that is absent or refused.
pub fn queue(worker: &Worker) -> (Option<Vec<JobState>>, Option<Vec<JobState>>) {
    let prefix = job_prefix(&worker.files.root);
    let names = format!("{prefix}-shape,{prefix}-trials");
    let squeue = run(Command::new("squeue").args([
        "--noheader",
        "--format=%i|%T",
        &format!("--name={names}"),
    ]));
    let ids: Vec<String> = submissions(worker)
        .iter()
        .flat_map(|s| [s.shape_job.clone(), s.trials_job.clone()])
        .flatten()
        .collect();
    let sacct = match ids.is_empty() {
        true => None,
        false => run(Command::new("sacct").args([
            "--noheader",
            "--parsable2",
            "--format=JobID,State",
            &format!("--jobs={}", ids.join(",")),
        ])),
    };
    let sacct = sacct.map(|rows| {
        rows.into_iter()
            .filter(|(id, _)| !id.contains('.'))
            .collect()
    });
    (squeue, sacct)
}

/// The batch's submissions, oldest first.
pub fn submissions(worker: &Worker) -> Vec<Submission> {
    let mut found: Vec<(usize, Submission)> = std::fs::read_dir(worker.files.slurm())
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().to_str()?.parse().ok()?;
            let json = std::fs::read(e.path().join("jobs.json")).ok()?;
            Some((n, serde_json::from_slice(&json).ok()?))
        })
        .collect();
    found.sort_by_key(|(n, _)| *n);
    found.into_iter().map(|(_, s)| s).collect()
}

/// `a|b` rows of a command's output, or `None` if it could not run or failed.
fn run(command: &mut Command) -> Option<Vec<JobState>> {
    let out = command.output().ok().filter(|o| o.status.success())?;
    Some(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| l.split_once('|'))
            .map(|(a, b)| (a.trim().to_string(), b.trim().to_string()))
            .collect(),
    )
}
