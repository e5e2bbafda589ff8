//! `bodykit mosh-synthetic`: MoSh's accuracy on synthetic captures of known bodies
//! (`bodykit_mosh::synth`: a random default-model shape, a smooth motion drawn from the pose
//! prior, markers 9.5 mm off the skin with ±1 cm placement error, 1 mm noise, 2 % dropouts).
//! The subject also wears the held-out markers, which are not fitted. Shape error on the
//! rest-pose vertices, per-frame vertex error of the posed body, observed and held-out marker
//! error, per subject and on average.

use std::path::PathBuf;

use anyhow::Context;
use bodykit_io::atomic::write_bytes;
use bodykit_mosh::pipeline::{self, MoshOptions};
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::stage1::Stage1Options;
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_smpl::Model;
use serde::Serialize;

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

/// Errors of one subject, millimetres.
#[derive(Clone, Debug, Default, Serialize)]
struct SubjectErrors {
    seed: u64,
    shape_v2v_mm: f64,
    mean_shape_v2v_mm: f64,
    per_frame_v2v_mm: f64,
    observed_mm: f64,
    heldout_mm: f64,
    stage1_s: f64,
    stage2_frames_per_s: f64,
}

#[derive(Serialize)]
struct Report<'a> {
    markerset: &'a str,
    fitted_markers: usize,
    heldout_labels: &'a [String],
    frames: usize,
    shape_frames: usize,
    soft_tissue: bool,
    subjects: Vec<SubjectErrors>,
    mean: SubjectErrors,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let model = Model::load("default")?;
    let (labels, placements) = synth::worn_markers(&model, &args.markerset, &args.holdout)
        .context("--markerset/--holdout")?;
    let fitted_markers = labels.iter().filter(|l| !args.holdout.contains(l)).count();
    let prior = PosePrior::for_joints(model.num_joints());
    let mut opts = MoshOptions::default();
    opts.stage1.num_frames = args.shape_frames;
    opts.stage2.soft_tissue = args.soft_tissue;
    let mut subjects = Vec::new();
    println!(
        "{:>4} {:>10} {:>10} {:>12} {:>10} {:>10} {:>8} {:>9}",
        "seed", "shape mm", "(mean)", "per-frame mm", "obs mm", "held mm", "stage I", "frames/s"
    );
    for seed in 1..=args.subjects {
        let synth_opts = SynthOptions {
            num_frames: args.frames,
            fps: 120.0,
            seed,
            ..SynthOptions::default()
        };
        let truth = synth::generate(&model, &labels, &placements, &prior, &synth_opts)?;
        let fit = truth.data.select(|l| !args.holdout.iter().any(|h| h == l));
        let held = truth.data.select(|l| args.holdout.iter().any(|h| h == l));
        let result = pipeline::run(&model, &fit, Some(&held), &prior, &opts)
            .with_context(|| format!("MoSh on synthetic subject {seed}"))?;
        let zero = vec![0.0; model.num_betas];
        let mut frame_err = Vec::new();
        for (t, f) in result.fits.iter().enumerate() {
            let Some(f) = f else { continue };
            let betas = result.frame_betas(f);
            frame_err.push(synth::posed_v2v(
                &model,
                (&betas, &f.pose, f.trans),
                (&truth.betas, &truth.poses[t], truth.trans[t]),
            )?);
        }
        let sim: Vec<_> = result
            .fits
            .iter()
            .map(|f| f.as_ref().map_or_else(Vec::new, |f| f.simulated.clone()))
            .collect();
        let mm = |m: Option<f64>| 1000.0 * m.unwrap_or(f64::NAN);
        let e = SubjectErrors {
            seed,
            shape_v2v_mm: 1000.0 * synth::shape_v2v(&model, &result.shape.betas, &truth.betas),
            mean_shape_v2v_mm: 1000.0 * synth::shape_v2v(&model, &zero, &truth.betas),
            per_frame_v2v_mm: 1000.0 * frame_err.iter().sum::<f64>()
                / frame_err.len().max(1) as f64,
            observed_mm: mm(pipeline::marker_errors(&sim, &fit.frames).1),
            heldout_mm: mm(pipeline::marker_errors(&result.heldout_sim, &held.frames).1),
            stage1_s: result.stage1_s,
            stage2_frames_per_s: result.fits.len() as f64 / result.stage2_s.max(1e-9),
        };
        println!(
            "{:>4} {:>10.2} {:>10.1} {:>12.2} {:>10.2} {:>10.2} {:>7.2}s {:>9.0}",
            seed,
            e.shape_v2v_mm,
            e.mean_shape_v2v_mm,
            e.per_frame_v2v_mm,
            e.observed_mm,
            e.heldout_mm,
            e.stage1_s,
            e.stage2_frames_per_s
        );
        subjects.push(e);
    }
    let n = subjects.len().max(1) as f64;
    let avg = |f: fn(&SubjectErrors) -> f64| subjects.iter().map(f).sum::<f64>() / n;
    let mean = SubjectErrors {
        seed: 0,
        shape_v2v_mm: avg(|e| e.shape_v2v_mm),
        mean_shape_v2v_mm: avg(|e| e.mean_shape_v2v_mm),
        per_frame_v2v_mm: avg(|e| e.per_frame_v2v_mm),
        observed_mm: avg(|e| e.observed_mm),
        heldout_mm: avg(|e| e.heldout_mm),
        stage1_s: avg(|e| e.stage1_s),
        stage2_frames_per_s: avg(|e| e.stage2_frames_per_s),
    };
    println!(
        "mean {:>10.2} {:>10.1} {:>12.2} {:>10.2} {:>10.2} {:>7.2}s {:>9.0}   ({} fitted markers, {} held out)",
        mean.shape_v2v_mm,
        mean.mean_shape_v2v_mm,
        mean.per_frame_v2v_mm,
        mean.observed_mm,
        mean.heldout_mm,
        mean.stage1_s,
        mean.stage2_frames_per_s,
        fitted_markers,
        labels.len() - fitted_markers
    );
    if let Some(path) = &args.output {
        let report = Report {
            markerset: &args.markerset,
            fitted_markers,
            heldout_labels: &args.holdout,
            frames: args.frames,
            shape_frames: args.shape_frames,
            soft_tissue: args.soft_tissue,
            subjects,
            mean,
        };
        write_bytes(
            path,
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )?;
    }
    Ok(())
}
