//! `bodykit demo`: the main job end to end on the embedded default model ([`bodykit_mosh::demo`]):
//! a synthetic CMU-41 capture of a known body is written as a C3D file, MoSh recovers shape,
//! pose and marker placement from that file alone, and the result is compared with the truth.

use std::path::PathBuf;

/// Run the main pipeline (MoSh on a synthetic capture) on the embedded default model.
#[derive(clap::Args)]
pub struct Args {
    /// Folder for every file the demo writes.
    #[arg(short, long, default_value = "bodykit-demo")]
    pub out: PathBuf,
    /// Frames of synthetic motion (120 Hz).
    #[arg(long, default_value_t = 240)]
    pub frames: usize,
    /// Seed of the synthetic subject and motion.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let demo = bodykit_mosh::demo::run(&args.out, args.frames, args.seed, &mut |line| {
        println!("{line}")
    })?;
    let report = &demo.report;
    println!(
        "3. recovered shape: mean vertex error {:.1} mm against the true body \
         (the mean shape is {:.1} mm off)",
        1000.0 * demo.shape_error,
        1000.0 * demo.mean_shape_error
    );
    println!(
        "   observed marker error {:.2} cm, held-out marker error {:.2} cm, stage II {:.0} frames/s",
        report.observed_error_cm,
        report.heldout_error_cm.unwrap_or(f64::NAN),
        report.frames_per_s
    );
    let job = &demo.job;
    let shown = |p: &Option<PathBuf>| {
        p.as_ref()
            .map_or(String::new(), |p| p.display().to_string())
    };
    println!(
        "4. outputs: {} (AMASS npz), {} (animated body), {} (markers: observed green \
         balls, simulated red rings), {} (report), {} (fitted rest mesh), {} (fitted body \
         posed as in frame {})",
        job.npz.display(),
        shown(&job.glb),
        shown(&job.png),
        shown(&job.report),
        demo.rest_obj.display(),
        demo.posed_obj.display(),
        demo.mid_frame
    );
    Ok(())
}
