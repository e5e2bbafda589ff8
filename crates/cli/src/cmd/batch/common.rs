//! What every `bodykit batch` command shares: the archive, the output folder and `mosh`'s
//! options, the plan they make, a worker on it, and the index with its contact sheet.

use std::path::{Path, PathBuf};
use std::time::Duration;

use bodykit_mosh::batch::contact_sheet::{contact_sheet, PAGE};
use bodykit_mosh::batch::files::Files;
use bodykit_mosh::batch::index::Index;
use bodykit_mosh::batch::plan::{Plan, Settings, Views};
use bodykit_mosh::batch::work::Worker;
use bodykit_mosh::stage1::Stage1Options;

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
    /// Also write each trial's animated body as `<trial>.glb`.
    #[arg(long)]
    pub glb: bool,
    /// Also write each trial's fit preview as `<trial>_fit.png` (see `bodykit mosh --png`).
    #[arg(long)]
    pub png: bool,
    /// Seconds a claim lasts unrenewed before another worker takes its trial over.
    #[arg(long, default_value_t = 120)]
    pub lease: u64,
}

impl Common {
    /// The plan, written to OUT/plan.json, and a worker on it.
    pub fn plan(&self) -> anyhow::Result<Plan> {
        let defaults = Settings {
            model: self.model.clone(),
            gender: self.gender.clone(),
            markerset: self.markerset.clone(),
            holdout: self.holdout.clone(),
            shape_frames: self.shape_frames,
            seed: self.seed,
            soft_tissue: self.soft_tissue,
        };
        let mut plan = Plan::read(&self.input, &defaults)?;
        plan.views = Views {
            glb: self.glb,
            png: self.png,
        };
        std::fs::create_dir_all(&self.output)?;
        bodykit_io::atomic::write_bytes(
            &Files::new(&self.output).plan(),
            plan.to_json().as_bytes(),
        )?;
        Ok(plan)
    }
}

/// A worker on `plan` writing to `out`.
pub fn worker<'a>(plan: &'a Plan, out: &Path, lease_s: u64) -> Worker<'a> {
    Worker {
        plan,
        files: Files::new(out),
        lease: Duration::from_secs(lease_s),
    }
}

/// Writes the index and the contact sheet (`run` and `status` do; Slurm tasks leave it to
/// `status`, so that a thousand tasks do not each read the whole tree); returns the index.
pub fn write_index(w: &Worker) -> anyhow::Result<Index> {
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
