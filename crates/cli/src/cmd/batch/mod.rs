//! `bodykit batch plan|run|submit|status`: MoSh over a whole archive, one shape per subject,
//! resumable, locally or as Slurm job arrays ([`bodykit_mosh::batch`]).

mod common;
mod progress;
mod slurm;

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use bodykit_mosh::batch::files::Files;
use bodykit_mosh::batch::index::Index;
use bodykit_mosh::batch::plan::Plan;
use bodykit_mosh::batch::run::{self, Stage};

use common::{worker, write_index, Common};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Write the job list (OUT/plan.json) and say what a run would do.
    Plan(Common),
    /// Process the archive here, `--jobs` trials at a time.
    Run {
        #[command(flatten)]
        common: Common,
        /// Trials fitted at once.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// Submit the archive as Slurm job arrays (stage I, then stage II after it).
    Submit(slurm::SubmitArgs),
    /// Done / running / failed / pending trials, the failures' errors and the Slurm queue.
    Status(Common),
    /// Write a synthetic archive of known subjects (`OUT/synthetic/subjectNN/trialNN.c3d`).
    Synthetic {
        /// Output folder.
        out: PathBuf,
        #[arg(long, default_value_t = 3)]
        subjects: usize,
        #[arg(long, default_value_t = 4)]
        trials: usize,
        /// Frames per trial (120 Hz).
        #[arg(long, default_value_t = 120)]
        frames: usize,
    },
    /// One Slurm array task (what the submitted scripts run).
    #[command(hide = true)]
    Work {
        /// Seconds a claim lasts unrenewed.
        #[arg(long, default_value_t = 120)]
        lease: u64,
        out: PathBuf,
        #[arg(value_parser = ["shape", "trials"])]
        stage: String,
        list: PathBuf,
        tasks: usize,
    },
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Plan(c) => {
            let plan = c.plan()?;
            let w = worker(&plan, &c.output, c.lease);
            let shapes = (0..plan.subjects.len())
                .filter(|&s| !w.shape_done(s))
                .count();
            let index = Index::read(&w);
            println!(
                "{} subjects, {} trials: {shapes} shapes to fit (stage I), {} trials to fit \
                 (stage II), {} done; plan in {}",
                plan.subjects.len(),
                plan.num_trials(),
                plan.num_trials() - index.done,
                index.done,
                w.files.plan().display()
            );
            Ok(())
        }
        Command::Run { common: c, jobs } => {
            let plan = c.plan()?;
            let w = worker(&plan, &c.output, c.lease);
            let bar = progress::Bar::new(plan.num_trials());
            let stop = progress::interrupt()?;
            let counts = run::run_local(
                &w,
                jobs,
                &|what, line| bar.log(what, line),
                &|c| bar.show(c),
                &stop,
            )?;
            bar.finish();
            write_index(&w)?;
            if stop.load(Ordering::SeqCst) {
                eprintln!(
                    "interrupted: {} done, {} failed, {} left; run again to go on",
                    counts.done,
                    counts.failed,
                    counts.left()
                );
                std::process::exit(130);
            }
            println!(
                "{} done, {} failed, {} left to other workers; index in {}",
                counts.done,
                counts.failed,
                counts.busy,
                w.files.index_json().display()
            );
            anyhow::ensure!(
                counts.failed == 0,
                "{} trials failed (errors in {})",
                counts.failed,
                w.files.index_csv().display()
            );
            Ok(())
        }
        Command::Submit(args) => slurm::submit(args),
        Command::Status(c) => slurm::status(&c.plan()?, &c),
        Command::Synthetic {
            out,
            subjects,
            trials,
            frames,
        } => {
            let files =
                bodykit_mosh::batch::synthetic::write_archive(&out, subjects, trials, frames)?;
            println!(
                "wrote {} C3D files under {}",
                files.len(),
                out.join("synthetic").display()
            );
            Ok(())
        }
        Command::Work {
            lease,
            out,
            stage,
            list,
            tasks,
        } => {
            let plan = Plan::load(&Files::new(&out).plan())?;
            let task: usize = std::env::var("SLURM_ARRAY_TASK_ID")?.parse()?;
            let w = worker(&plan, &out, lease);
            let stage = if stage == "shape" {
                Stage::Shape
            } else {
                Stage::Trials
            };
            let counts = run::run_task(&w, stage, &list, task, tasks, &|what, line| {
                eprintln!("{what}: {line}")
            })?;
            eprintln!(
                "task {task}: {} done, {} failed, {} claimed elsewhere",
                counts.done, counts.failed, counts.busy
            );
            Ok(())
        }
    }
}
