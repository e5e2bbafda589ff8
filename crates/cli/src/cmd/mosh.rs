//! `bodykit mosh`: body shape, pose and (optionally) soft tissue from a C3D file (thesis ch. 3).

use std::path::PathBuf;

use bodykit_mosh::input;
use bodykit_mosh::job::{GenderChoice, Job};
use bodykit_mosh::pipeline::MoshOptions;
use bodykit_mosh::stage1::Stage1Options;
use bodykit_smpl::export::Up;

/// Fit a body model to labelled mocap markers (MoSh).
#[derive(clap::Args)]
pub struct Args {
    /// C3D file with labelled markers.
    pub c3d: PathBuf,
    /// Marker layout: a built-in set placed on the model (`bodykit markers list`), a built-in
    /// layout (cmu41-smpl for SMPL files) or a moshpp JSON file. Default: the built-in set that
    /// matches the most of the capture's labels, named in the log.
    #[arg(long)]
    pub markerset: Option<String>,
    /// Body model: `default` or a path to an SMPL .pkl/.npz file.
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Gender of the default model; `auto` fits the neutral model and classifies its shape.
    #[arg(long, default_value = "auto")]
    pub gender: GenderChoice,
    /// Also estimate per-frame soft-tissue shape deviations β_t.
    #[arg(long)]
    pub soft_tissue: bool,
    /// Frame range `A:B` (0-based, end exclusive; either end may be omitted).
    #[arg(long)]
    pub frames: Option<String>,
    /// Stage I's random frames, from which shape and marker placement are estimated (12 in the
    /// thesis; more frames give a better shape, stage I's time grows about linearly).
    #[arg(long, default_value_t = Stage1Options::default().num_frames, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub shape_frames: usize,
    /// Comma-separated labels to hold out: not fitted, only used to measure error.
    #[arg(long, value_delimiter = ',')]
    pub holdout: Vec<String>,
    /// Output `.npz` (AMASS layout).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the animated body as GLB.
    #[arg(long)]
    pub glb: Option<PathBuf>,
    /// Up axis of the capture's world (x, y, z, -x, -y, -z), turned to the GLB's +Y as glTF
    /// requires; `auto`: the axis of the C3D's POINT:Y_SCREEN, signed from the fitted body's
    /// pelvis to its head, else the body's mean pelvis-to-head direction. The npz keeps the
    /// capture's world, as AMASS does.
    #[arg(long, default_value = "auto")]
    pub up: Up,
    /// Also write a JSON report with errors and timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Also write a PNG of the fitted body at three frames with observed (green balls) and
    /// simulated (red rings) markers, each panel captioned with its frame and marker errors.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let c3d = super::c3d::read(&args.c3d)?;
    let frames = match &args.frames {
        Some(spec) => Some(input::parse_frames(spec, c3d.points.n_frames)?),
        None => None,
    };
    let mut options = MoshOptions::default();
    options.stage1.num_frames = args.shape_frames;
    options.stage2.soft_tissue = args.soft_tissue;
    let job = Job {
        markerset: args.markerset,
        model: args.model,
        gender: args.gender,
        frames,
        holdout: args.holdout,
        options,
        up: args.up,
        npz: args.output,
        report: args.report,
        glb: args.glb,
        png: args.png,
    };
    let c3d_name = args.c3d.display().to_string();
    let report = job.run(&c3d, &mut |line| eprintln!("{c3d_name}: {line}"))?;
    eprintln!(
        "observed error {:.2} cm{}, stage I {:.2} s, stage II {:.2} s ({:.0} frames/s)",
        report.observed_error_cm,
        report
            .heldout_error_cm
            .map_or(String::new(), |h| format!(", held-out {h:.2} cm")),
        report.timings_s.stage1,
        report.timings_s.stage2,
        report.frames_per_s
    );
    if !report.skipped_frames.is_empty() {
        eprintln!(
            "skipped {} frames with too few markers",
            report.skipped_frames.len()
        );
    }
    Ok(())
}
