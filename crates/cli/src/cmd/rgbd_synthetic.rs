//! `bodykit rgbd-synthetic`: the synthetic benchmark of `bodykit fit rgbd` (issue #9, thesis
//! Sec 4.6.1; `bodykit_rgbd::benchmark`). `-o DIR` writes one capture folder per subject
//! (colour/depth PNGs of two views, the background shots, `CAM.json`, `truth.json`,
//! `truth.npz`); `--evaluate DIR` compares each folder's fit (`FIT.npz`) with its truth and
//! prints the table. `bench/rgbd/README.md` says how the benchmark runs.

use std::path::PathBuf;

use anyhow::Context;
use bodykit_dr::raster::Choice;
use bodykit_rgbd::benchmark::{evaluate, subject_dir, write_subject};
use bodykit_smpl::Model;

/// Write synthetic RGB-D captures of known bodies, or evaluate fits to them.
#[derive(clap::Args)]
pub struct Args {
    /// Write the captures here, one folder `subject_NN` per subject.
    #[arg(
        short,
        long,
        required_unless_present = "evaluate",
        conflicts_with = "evaluate"
    )]
    pub output: Option<PathBuf>,
    /// Number of subjects.
    #[arg(long, default_value_t = 5)]
    pub subjects: usize,
    /// Seed of subject 0 (subject i uses seed + i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rasteriser: `auto` (GPU on a hardware adapter, else CPU), `cpu` or `gpu`.
    #[arg(long, default_value = "auto", value_parser = ["auto", "cpu", "gpu"])]
    pub rasterizer: String,
    /// Evaluate the fits in the subject folders of this benchmark folder.
    #[arg(long)]
    pub evaluate: Option<PathBuf>,
    /// Name of the fit file inside each subject folder.
    #[arg(long, default_value = "FIT.npz")]
    pub fit: String,
    /// Write the evaluation as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_outputs([args.report.as_deref()])?;
    let model = Model::load("default")?;
    if let Some(dir) = &args.evaluate {
        let report = evaluate(&model, dir, &args.fit)?;
        // The file first, then the table (unless the report itself went to stdout).
        if let Some(path) = &args.report {
            let text = serde_json::to_string_pretty(&report)? + "\n";
            bodykit_io::atomic::write_bytes(path, text.as_bytes())?;
            if bodykit_io::atomic::is_stdout(path) {
                return Ok(());
            }
        }
        print!("{}", report.table());
        return Ok(());
    }
    let dir = args.output.as_ref().context("-o DIR or --evaluate DIR")?;
    bodykit_io::atomic::check_not_stdout(dir)?;
    let rasterizer: Choice = args.rasterizer.parse()?;
    for i in 0..args.subjects {
        let out = subject_dir(dir, i);
        write_subject(&model, rasterizer.open()?, args.seed + i as u64, &out)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}
