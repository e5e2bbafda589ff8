//! `bodykit mosh-synthetic`: MoSh's accuracy on synthetic captures of known bodies
//! ([`bodykit_mosh::benchmark`]), as a table and optionally JSON.

use std::path::PathBuf;

use bodykit_io::atomic::write_bytes;
use bodykit_mosh::benchmark::{self, Settings, SubjectErrors};
use bodykit_mosh::stage1::Stage1Options;
use bodykit_mosh::synth;

/// Measure MoSh's shape, pose and marker errors on synthetic captures of known bodies.
#[derive(clap::Args)]
pub struct Args {
    /// Marker set placed on the default model: cmu41 or ext67.
    #[arg(long, default_value = "cmu41")]
    pub markerset: String,
    /// Number of synthetic subjects (seeds 1..=N).
    #[arg(long, default_value_t = 3)]
    pub subjects: u64,
    /// Frames per capture (120 Hz; 720 = 6 s, about the length of CMU 85_02).
    #[arg(long, default_value_t = 720)]
    pub frames: usize,
    /// Labels held out of the fit, only used to measure prediction error: markers of the set
    /// (then fitted without them) or of ext67 (then worn in addition to the set).
    #[arg(long, value_delimiter = ',', default_value = synth::HELD_OUT)]
    pub holdout: Vec<String>,
    /// Stage I's random frames, from which shape and marker placement are estimated (12 in the
    /// thesis; more frames give a better shape, stage I's time grows about linearly).
    #[arg(long, default_value_t = Stage1Options::default().num_frames, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub shape_frames: usize,
    /// Also estimate soft-tissue deviations β_t.
    #[arg(long)]
    pub soft_tissue: bool,
    /// Write the per-subject and mean errors as JSON.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(path) = &args.output {
        bodykit_io::atomic::check_writable(path)?;
    }
    let settings = Settings {
        markerset: args.markerset,
        subjects: args.subjects,
        frames: args.frames,
        heldout_labels: args.holdout,
        shape_frames: args.shape_frames,
        soft_tissue: args.soft_tissue,
    };
    println!(
        "{:>4} {:>10} {:>10} {:>12} {:>10} {:>10} {:>8} {:>9}",
        "seed", "shape mm", "(mean)", "per-frame mm", "obs mm", "held mm", "stage I", "frames/s"
    );
    let report = benchmark::run(&settings, &mut |e| println!("{:>4} {}", e.seed, row(e)))?;
    println!(
        "mean {}   ({} fitted markers, {} held out)",
        row(&report.mean),
        report.fitted_markers,
        settings.heldout_labels.len()
    );
    if let Some(path) = &args.output {
        write_bytes(
            path,
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )?;
    }
    Ok(())
}

/// A table row of `e` after its seed column.
fn row(e: &SubjectErrors) -> String {
    format!(
        "{:>10.2} {:>10.1} {:>12.2} {:>10.2} {:>10.2} {:>7.2}s {:>9.0}",
        e.shape_v2v_mm,
        e.mean_shape_v2v_mm,
        e.per_frame_v2v_mm,
        e.observed_mm,
        e.heldout_mm,
        e.stage1_s,
        e.stage2_frames_per_s
    )
}
