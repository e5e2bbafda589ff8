//! `bodykit batch plan|run|submit|status`: MoSh over a whole archive, one shape per subject,
//! resumable, locally or as Slurm job arrays ([`bodykit_mosh::batch`]).

mod progress;
mod slurm;

use std::path::{Path, PathBuf};
use std::time::Duration;

use bodykit_mosh::batch::contact_sheet::{contact_sheet, PAGE};
use bodykit_mosh::batch::files::Files;
use bodykit_mosh::batch::index::Index;
use bodykit_mosh::batch::plan::{Plan, Settings};
use bodykit_mosh::batch::run::{self, Stage};
use bodykit_mosh::batch::work::Worker;
use bodykit_mosh::stage1::Stage1Options;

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

/// The archive, the output folder and `mosh`'s options for every trial.
#[derive(clap::Args)]
pub struct Common {
    /// Folder of C3D files (`<dataset>/<subject>/<trial>.c3d`) or a manifest CSV (columns path,
    /// subject, gender, markerset, holdout, options).
    pub input: PathBuf,
    /// Output folder; outputs mirror the input tree.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Marker layout (see `bodykit mosh --markerset`).
    #[arg(long)]
    pub markerset: Option<String>,
    /// Body model: `default` or an SMPL file.
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Gender of the default model: auto, female, male or neutral.
    #[arg(long, default_value = "auto")]
    pub gender: String,
    /// Also estimate soft-tissue deviations β_t.
    #[arg(long)]
    pub soft_tissue: bool,
    /// Stage I's random frames per subject, drawn across its trials.
    #[arg(long, default_value_t = Stage1Options::default().num_frames)]
    pub shape_frames: usize,
    /// Seed of that draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Comma-separated labels held out of the fit, only measured.
    #[arg(long, value_delimiter = ',')]
    pub holdout: Vec<String>,
    /// Seconds a claim lasts unrenewed before another worker takes its trial over.
    #[arg(long, default_value_t = 120)]
    pub lease: u64,
}

impl Common {
    /// The plan, written to OUT/plan.json, and a worker on it.
    fn plan(&self) -> anyhow::Result<Plan> {
        let defaults = Settings {
            model: self.model.clone(),
            gender: self.gender.clone(),
            markerset: self.markerset.clone(),
            holdout: self.holdout.clone(),
            shape_frames: self.shape_frames,
            seed: self.seed,
            soft_tissue: self.soft_tissue,
        };
        let plan = Plan::read(&self.input, &defaults)?;
        std::fs::create_dir_all(&self.output)?;
        bodykit_io::atomic::write_bytes(
            &Files::new(&self.output).plan(),
            plan.to_json().as_bytes(),
        )?;
        Ok(plan)
    }
}

/// A worker on `plan` writing to `out`.
fn worker<'a>(plan: &'a Plan, out: &Path, lease_s: u64) -> Worker<'a> {
    Worker {
        plan,
        files: Files::new(out),
        lease: Duration::from_secs(lease_s),
    }
}

/// Writes the index and the contact sheet (`run` and `status` do; Slurm tasks leave it to
/// `status`, so that a thousand tasks do not each read the whole tree); returns the index.
fn write_index(w: &Worker) -> anyhow::Result<Index> {
    let index = Index::read(w);
    index.write(w)?;
    let pages = w.plan.num_trials().div_ceil(PAGE);
    for page in 0..pages {
        if let Some(sheet) = contact_sheet(w, &index, page)? {
            sheet.save_png(&w.files.contact_sheet(page, pages))?;
        }
    }
    Ok(index)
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
            let counts = run::run_local(&w, jobs, &|what, line| bar.log(what, line), &|c| {
                bar.show(c)
            })?;
            bar.finish();
            write_index(&w)?;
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
