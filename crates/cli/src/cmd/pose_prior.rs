//! `bodykit pose-prior`: the Gaussian pose prior of MoSh (Eq 3.7) estimated from real mocap.
//! Each C3D file is MoSh'd under the hand-set ranges-of-motion prior, widened; the body-joint poses of every
//! `--every`-th fitted frame give the mean and covariance, plus a diagonal floor so that
//! directions the recordings never explore stay regularised.

use std::path::PathBuf;

use anyhow::{bail, Context};
use bodykit_io::atomic::write_bytes;
use bodykit_mosh::input;
use bodykit_mosh::pipeline::{self, MoshOptions};
use bodykit_mosh::prior::{PosePrior, PosePriorFile};
use bodykit_smpl::Model;

use bodykit_mosh::markerset_default::{default_layout, layout_on};

/// Estimate a pose prior (mean, covariance) from poses MoSh fits to C3D files.
#[derive(clap::Args)]
pub struct Args {
    /// C3D files with labelled markers.
    #[arg(required = true)]
    pub c3d: Vec<PathBuf>,
    /// Marker layout (as for `bodykit mosh`).
    #[arg(long)]
    pub markerset: Option<String>,
    /// Body model the poses are fitted with.
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Use every N-th fitted frame (neighbouring frames are nearly the same pose).
    #[arg(long, default_value_t = 4)]
    pub every: usize,
    /// Factor on every standard deviation of the hand-set prior used while fitting (> 1 makes
    /// it weaker, so the recordings, not the hand-set ranges, shape the estimate).
    #[arg(long, default_value_t = 2.0)]
    pub widen: f64,
    /// Standard deviation (radians) added in quadrature to every axis of the estimate.
    #[arg(long, default_value_t = 0.15)]
    pub floor_std: f64,
    /// Output JSON (`description`, `num_joints`, `mean`, `covariance`).
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if args.every == 0 || !positive(args.widen) || !positive(args.floor_std) {
        bail!("--every, --widen and --floor-std must be positive");
    }
    super::check_outputs([Some(args.output.as_path())])?;
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let layout_name = args
        .markerset
        .as_deref()
        .unwrap_or(default_layout(args.model == "default"));
    let layout = layout_on(&model, layout_name)?;
    if model.num_joints() != 24 {
        bail!(
            "{}: pose-prior fits the SMPL-24 joint tree, found {} joints",
            model.source,
            model.num_joints()
        );
    }
    let weak = PosePrior::handset(args.widen);
    let mut poses = Vec::new();
    let mut sources = Vec::new();
    for path in &args.c3d {
        let c3d = super::c3d::read(path)?;
        let inp = input::from_points(
            &c3d.points,
            &layout,
            layout_name,
            &[],
            0..c3d.points.n_frames,
        )
        .with_context(|| format!("{}: markers", path.display()))?;
        let result = pipeline::run(&model, &inp.fit, None, &weak, &MoshOptions::default())
            .with_context(|| format!("{}: MoSh", path.display()))?;
        let before = poses.len();
        poses.extend(
            result
                .fits
                .iter()
                .flatten()
                .step_by(args.every)
                .map(|f| f.pose.clone()),
        );
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into(),
        );
        eprintln!(
            "{name}: {} frames fitted, {} poses kept",
            result.fits.iter().flatten().count(),
            poses.len() - before
        );
        sources.push(format!("{name} ({} poses)", poses.len() - before));
    }
    let (mean, covariance) = PosePrior::estimate(&poses, args.floor_std.powi(2))?;
    // Validates positive definiteness before anything is written.
    PosePrior::from_covariance(mean.clone(), &covariance)?;
    let file = PosePriorFile {
        description: format!(
            "Gaussian over the {} body-joint axis-angle parameters (radians, relative to the model's \
             rest pose), estimated by `bodykit pose-prior` from {}: each recording MoSh'd with the \
             {layout_name} layout on model {} under the hand-set ranges-of-motion prior \
             (pose_prior_handset.json) with standard deviations x{}, every {}-th fitted frame kept; sample mean and covariance plus {} rad added in quadrature to every axis.",
            mean.len(),
            sources.join(", "),
            model.source,
            args.widen,
            args.every,
            args.floor_std
        ),
        num_joints: model.num_joints(),
        mean,
        covariance,
    };
    let text = serde_json::to_string(&file)? + "\n";
    write_bytes(&args.output, text.as_bytes())?;
    eprintln!(
        "{}: prior from {} poses",
        args.output.display(),
        poses.len()
    );
    Ok(())
}
