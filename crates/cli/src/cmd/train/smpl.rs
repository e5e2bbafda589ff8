//! `bodykit train smpl`: a model trained from registrations ([`bodykit_train::smpl_training`]).

use std::path::PathBuf;

use anyhow::Context;
use bodykit_smpl::Gender;
use bodykit_train::pose_training;
use bodykit_train::shape_training::ShapeOptions;

use super::{finish, load_model, load_registrations, StageBars};

#[derive(clap::Args)]
pub struct Args {
    /// Template model (path or built-in name): topology, kinematic tree and initial parameters.
    #[arg(long)]
    template: String,
    /// Multi-pose registrations: a folder of OBJ/PLY files (one subfolder per subject) or an
    /// .npz with `vertices` (R, N, 3) and `subject` (R,).
    #[arg(long)]
    multipose: PathBuf,
    /// Multi-shape registrations (same formats).
    #[arg(long)]
    multishape: PathBuf,
    /// Output model (.npz).
    #[arg(short, long)]
    output: PathBuf,
    /// Shape components |β| of the trained model.
    #[arg(long, default_value_t = ShapeOptions::default().components)]
    components: usize,
    /// Shape-training refinements: refit each multi-shape registration with the trained shape
    /// space, pose-normalise it at that pose and redo the PCA.
    #[arg(long, default_value_t = ShapeOptions::default().refinements)]
    shape_refinements: usize,
    /// Gender label of the trained model (female, male, neutral): pass one gender's
    /// registrations per run.
    #[arg(long, default_value = "neutral", value_parser = parse_gender)]
    gender: Gender,
    /// Most pose-training rounds; training stops earlier once a round lowers the energy by less
    /// than 0.1 %.
    #[arg(long, default_value_t = pose_training::Options::default().rounds)]
    rounds: usize,
    /// Weight λ_Y of the symmetry term E_Y (the thesis' 100). Eq 5.14's regularisers do not grow
    /// with the data, so sets much smaller than the thesis' 1786 registrations may want less.
    #[arg(long, default_value_t = pose_training::Options::default().lambda_y)]
    lambda_y: f64,
    /// Weight λ_J of the joint term E_J (the thesis' 100).
    #[arg(long, default_value_t = pose_training::Options::default().lambda_j)]
    lambda_j: f64,
    /// Weight λ_P of the pose-blend-shape ridge E_P (the thesis' 25).
    #[arg(long, default_value_t = pose_training::Options::default().lambda_p)]
    lambda_p: f64,
    /// Weight of the blend-weight term E_W (the thesis' 1).
    #[arg(long, default_value_t = pose_training::Options::default().lambda_w)]
    lambda_w: f64,
    /// Sparse SMPL (Sec 5.5.2): a vertex's pose blend shapes driven only by the joints that
    /// influence it.
    #[arg(long)]
    sparse: bool,
}

fn parse_gender(s: &str) -> Result<Gender, String> {
    Gender::parse(s).ok_or_else(|| format!("`{s}` is not female, male or neutral"))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.output.extension().is_none_or(|e| e != "npz") {
        anyhow::bail!(
            "{}: the output model must be an .npz",
            args.output.display()
        );
    }
    bodykit_io::atomic::check_writable(&args.output)?;
    let template = load_model(&args.template)?;
    let multipose = load_registrations(&args.multipose, &template)?;
    let multishape = load_registrations(&args.multishape, &template)?;
    let pose = pose_training::Options {
        rounds: args.rounds,
        lambda_y: args.lambda_y,
        lambda_j: args.lambda_j,
        lambda_p: args.lambda_p,
        lambda_w: args.lambda_w,
        sparse: args.sparse,
        ..pose_training::Options::default()
    };
    let shape = ShapeOptions {
        components: args.components,
        gender: args.gender,
        refinements: args.shape_refinements,
        ..ShapeOptions::default()
    };
    let bars = StageBars::new()?;
    let progress = |stage: &str, done: usize, total: usize| bars.report(stage, done, total);
    let started = std::time::Instant::now();
    let trained = finish(
        &bars,
        bodykit_train::smpl_training::train(
            &template,
            &multipose,
            &multishape,
            &pose,
            &shape,
            &progress,
        ),
        "training",
    )?;
    if let Some(e) = trained.pose.energies.last() {
        println!(
            "pose training: {} subjects, E_D {:.4e} m² after {} rounds",
            trained.pose.subjects.len(),
            e.data,
            trained.pose.energies.len(),
        );
    }
    let model = &trained.shape.model;
    model
        .save_npz(&args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    println!(
        "wrote {} ({} betas, {:.1} % of the shape variance; {:.1} s)",
        args.output.display(),
        model.num_betas,
        100.0 * trained.shape.explained.last().copied().unwrap_or(f64::NAN),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
