//! `bodykit batch submit --slurm` and `bodykit batch status`.

use anyhow::Context;

use bodykit_mosh::batch::index::Status;
use bodykit_mosh::batch::plan::Plan;
use bodykit_mosh::batch::slurm::{self, SlurmOptions};

use super::common::{worker, write_index, Common};

#[derive(clap::Args)]
pub struct SubmitArgs {
    #[command(flatten)]
    pub common: Common,
    /// Submit to Slurm (the one scheduler supported).
    #[arg(long, required = true)]
    pub slurm: bool,
    /// `#SBATCH --partition`.
    #[arg(long)]
    pub partition: Option<String>,
    /// `#SBATCH --time` of each array task.
    #[arg(long)]
    pub time: Option<String>,
    /// `#SBATCH --mem` of each array task.
    #[arg(long)]
    pub mem: Option<String>,
    /// Array tasks running at once (`--array=...%N`).
    #[arg(long)]
    pub throttle: Option<usize>,
    /// Most tasks per array: more trials are dealt out among them.
    #[arg(long, default_value_t = 1000)]
    pub max_tasks: usize,
    /// Extra `#SBATCH` line, e.g. `--sbatch=--account=lab` (repeatable).
    #[arg(long = "sbatch")]
    pub extra: Vec<String>,
}

pub fn submit(args: SubmitArgs) -> anyhow::Result<()> {
    let c = &args.common;
    let plan = c.plan()?;
    let w = worker(&plan, &c.output, c.lease);
    let exe = std::env::current_exe().context("locating the bodykit program for the scripts")?;
    let out = std::fs::canonicalize(&c.output)?;
    let command = [
        exe.display().to_string(),
        "batch".into(),
        "work".into(),
        "--lease".into(),
        c.lease.to_string(),
        out.display().to_string(),
    ];
    let opts = SlurmOptions {
        partition: args.partition,
        time: args.time,
        mem: args.mem,
        throttle: args.throttle,
        max_tasks: args.max_tasks,
        extra: args.extra,
    };
    let s = slurm::submit(&w, &command, &opts)?;
    let job = |j: &Option<String>| j.clone().unwrap_or_else(|| "none".into());
    println!(
        "submitted {} subjects (stage I job {}) and {} trials (stage II job {}); scripts and \
         logs in {}",
        s.subjects,
        job(&s.shape_job),
        s.trials,
        job(&s.trials_job),
        s.dir.display()
    );
    Ok(())
}

pub fn status(plan: &Plan, c: &Common) -> anyhow::Result<()> {
    let w = worker(plan, &c.output, c.lease);
    let index = write_index(&w)?;
    println!(
        "{} done, {} running, {} failed, {} pending",
        index.done, index.running, index.failed, index.pending
    );
    for e in index.trials.iter().filter(|e| e.status == Status::Failed) {
        println!("failed {}: {}", e.trial, e.error.as_deref().unwrap_or(""));
    }
    let (squeue, sacct) = slurm::queue(&w);
    for (source, rows) in [("squeue", squeue), ("sacct", sacct)] {
        if let Some(rows) = rows.filter(|r| !r.is_empty()) {
            let line: Vec<String> = rows
                .iter()
                .map(|(id, state)| format!("{id} {state}"))
                .collect();
            println!("{source}: {}", line.join(", "));
        }
    }
    Ok(())
}
