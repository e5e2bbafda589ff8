//! `bodykit forward --model MODEL --params P.npz -o OUT.npz [--skinning lbs|dqbs]`:
//! posed vertices (B, N, 3) and joints (B, K, 3) as f32, and SMPL-X's landmarks (B, L, 3).

use std::path::{Path, PathBuf};

use anyhow::Context;
use bodykit_io::atomic::is_stdout;
use bodykit_io::npz::{read_npz, write_f32_npz};
use bodykit_smpl::family::HAND_DIM;
use bodykit_smpl::{BatchModel, BodyParams, FamilyParams, HandOptions, Model, Params, Skinning};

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
    /// Parameters: `betas`, `poses` (B, ≥3K), `trans` (AMASS motion files as they are), or
    /// smplx's keywords `betas`, `global_orient`, `body_pose`, `left_hand_pose`,
    /// `right_hand_pose`, `jaw_pose`, `leye_pose`, `reye_pose`, `expression`, `transl`, each
    /// (B, …), interpreted as smplx does.
    #[arg(long)]
    params: PathBuf,
    /// Hand keywords are this many PCA coefficients per hand (smplx's `num_pca_comps` with
    /// `use_pca=True`); default: as many as their width, 45 meaning axis-angle.
    #[arg(long, value_name = "N")]
    num_pca_comps: Option<usize>,
    /// Hand keywords are relative to a flat hand, not the model's `hands_mean` (smplx's
    /// `flat_hand_mean`; AMASS's and moshpp's files need it).
    #[arg(long)]
    flat_hand_mean: bool,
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
    let skinning = match args.skinning {
        SkinningArg::Lbs => Skinning::Lbs,
        SkinningArg::Dqbs => Skinning::Dqbs,
    };
    let file = args.params.display().to_string();
    let fields = read_npz(&args.params)?;
    let bodies = match FamilyParams::from_fields(&fields, &file)? {
        Some(keywords) if !fields.contains_key("poses") => {
            let width = keywords.first().map_or(HAND_DIM, |b| {
                b.left_hand_pose.len().max(b.right_hand_pose.len())
            });
            let comps = args.num_pca_comps.unwrap_or(width);
            let hands = HandOptions {
                use_pca: args.num_pca_comps.is_some() || width != HAND_DIM,
                num_pca_comps: comps,
                flat_hand_mean: args.flat_hand_mean,
            };
            keywords
                .iter()
                .map(|k| k.body_params(&model, &hands))
                .collect::<Result<Vec<_>, _>>()
                .with_context(|| format!("{file}: smplx keywords for {}", args.model))?
        }
        _ => params_bodies(&model, &Params::from_fields(&fields, &file)?)?,
    };
    write_bodies(&model, &bodies, skinning, &args.output)
}

/// The bodies of a parameter file for `model`.
fn params_bodies(model: &Model, params: &Params) -> anyhow::Result<Vec<BodyParams>> {
    Ok((0..params.num_bodies())
        .map(|i| params.body(i, model))
        .collect::<Result<_, _>>()?)
}

/// Poses every body of `params` (batched, f32) and writes `vertices` (B, N, 3) and `joints`
/// (B, K, 3) to `output` (`-` for stdout).
pub fn write_posed(
    model: &Model,
    params: &Params,
    skinning: Skinning,
    output: &Path,
) -> anyhow::Result<()> {
    write_bodies(model, &params_bodies(model, params)?, skinning, output)
}

/// Poses `bodies` (batched, f32) and writes `vertices` (B, N, 3), `joints` (B, K, 3) and, for
/// a model with face landmarks, `landmarks` (B, L, 3) to `output` (`-` for stdout).
fn write_bodies(
    model: &Model,
    bodies: &[BodyParams],
    skinning: Skinning,
    output: &Path,
) -> anyhow::Result<()> {
    let (n, k) = (model.num_vertices(), model.num_joints());
    let b = bodies.len();
    let nb = bodies.first().map_or(0, |p| p.betas.len());
    let batch = BatchModel::<f32>::new(model);
    let mut vertices = Vec::with_capacity(b * n * 3);
    let mut joints = Vec::with_capacity(b * k * 3);
    let mut landmarks = Vec::new();
    for chunk in bodies.chunks(CHUNK) {
        let betas: Vec<f64> = chunk.iter().flat_map(|p| p.betas.iter().copied()).collect();
        let poses: Vec<f64> = chunk.iter().flat_map(|p| p.pose.iter().copied()).collect();
        let trans: Vec<f64> = chunk.iter().flat_map(|p| p.trans.to_array()).collect();
        let out = batch.forward(&betas, nb, &poses, &trans, skinning)?;
        if let Some(lmk) = &model.family.landmarks {
            for posed in out.vertices.chunks_exact(3 * n) {
                let v: Vec<glam::DVec3> = posed
                    .chunks_exact(3)
                    .map(|p| glam::DVec3::new(p[0].into(), p[1].into(), p[2].into()))
                    .collect();
                let points = lmk.points(&model.faces, &v);
                landmarks.extend(points.iter().flat_map(|p| p.as_vec3().to_array()));
            }
        }
        vertices.extend(out.vertices);
        joints.extend(out.joints);
    }
    let (b64, n64, k64) = (b as u64, n as u64, k as u64);
    let l64 = model
        .family
        .landmarks
        .as_ref()
        .map_or(0, |l| l.faces_idx.len() as u64);
    let shapes = [[b64, n64, 3], [b64, k64, 3], [b64, l64, 3]];
    let mut arrays: Vec<(&str, &[u64], &[f32])> = vec![
        ("vertices", &shapes[0], &vertices),
        ("joints", &shapes[1], &joints),
    ];
    if model.family.landmarks.is_some() {
        arrays.push(("landmarks", &shapes[2], &landmarks));
    }
    write_f32_npz(output, &arrays).with_context(|| format!("writing {}", output.display()))?;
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
