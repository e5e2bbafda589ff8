//! `bodykit forward --model MODEL --params P.npz -o OUT.npz [--skinning lbs|dqbs]`:
//! posed vertices (B, N, 3) and joints (B, K, 3) as f32.

use std::path::{Path, PathBuf};

use anyhow::Context;
use bodykit_io::atomic::is_stdout;
use bodykit_io::npz::write_f32_npz;
use bodykit_smpl::{BatchModel, Model, Params, Skinning};

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SkinningArg {
    Lbs,
    Dqbs,
}

#[derive(clap::Args)]
pub struct Args {
    /// Model file (.pkl, .npz) or built-in name.
    #[arg(long)]
    model: String,
    /// Parameters: `betas`, `poses` (B, ≥3K), `trans`; AMASS motion files as they are.
    #[arg(long)]
    params: PathBuf,
    /// Output .npz with `vertices` and `joints` (`-` for stdout).
    #[arg(short, long)]
    output: PathBuf,
    #[arg(long, value_enum, default_value = "lbs")]
    skinning: SkinningArg,
}

/// Bodies per call of the batched forward pass (bounds memory on long motions).
const CHUNK: usize = 1024;

pub fn run(args: Args) -> anyhow::Result<()> {
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let params = Params::load(&args.params)?;
    let skinning = match args.skinning {
        SkinningArg::Lbs => Skinning::Lbs,
        SkinningArg::Dqbs => Skinning::Dqbs,
    };
    write_posed(&model, &params, skinning, &args.output)
}

/// Poses every body of `params` (batched, f32) and writes `vertices` (B, N, 3) and `joints`
/// (B, K, 3) to `output` (`-` for stdout).
pub fn write_posed(
    model: &Model,
    params: &Params,
    skinning: Skinning,
    output: &Path,
) -> anyhow::Result<()> {
    let (n, k) = (model.num_vertices(), model.num_joints());
    let b = params.num_bodies();
    let nb = params.num_betas.min(model.num_betas);
    let batch = BatchModel::<f32>::new(model);
    let mut vertices = Vec::with_capacity(b * n * 3);
    let mut joints = Vec::with_capacity(b * k * 3);
    for start in (0..b).step_by(CHUNK) {
        let end = (start + CHUNK).min(b);
        let mut betas = Vec::with_capacity((end - start) * nb);
        let mut poses = Vec::with_capacity((end - start) * 3 * k);
        for i in start..end {
            let body = params.body(i, model)?;
            betas.extend_from_slice(&body.betas);
            poses.extend_from_slice(&body.pose);
        }
        let trans = bodykit_smpl::points::flat(&params.trans[start..end]);
        let out = batch.forward(&betas, nb, &poses, trans, skinning)?;
        vertices.extend(out.vertices);
        joints.extend(out.joints);
    }
    let (b64, n64, k64) = (b as u64, n as u64, k as u64);
    write_f32_npz(
        output,
        &[
            ("vertices", &[b64, n64, 3], &vertices),
            ("joints", &[b64, k64, 3], &joints),
        ],
    )
    .with_context(|| format!("writing {}", output.display()))?;
    let summary = format!(
        "wrote {} ({b} bodies, {n} vertices, {k} joints)",
        output.display()
    );
    // With `-o -` stdout carries the npz, so the summary goes to stderr.
    if is_stdout(output) {
        eprintln!("{summary}");
    } else {
        println!("{summary}");
    }
    Ok(())
}
