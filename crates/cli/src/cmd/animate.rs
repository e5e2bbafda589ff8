//! `bodykit animate`: a MoSh result as posed meshes, with its soft tissue exaggerated
//! (thesis Sec 3.9.1) and optionally retargeted to a character mesh of the model's topology
//! (Sec 3.9.2).

use std::path::PathBuf;

use anyhow::{bail, Context};
use bodykit_io::npz::{expect_array, read_npz};
use bodykit_mosh::retarget;
use bodykit_smpl::{Model, Params, Skinning};

/// Pose a MoSh result (OUT.npz of `bodykit mosh`), exaggerating its soft tissue or moving it
/// onto another character of the same topology.
#[derive(clap::Args)]
pub struct Args {
    /// MoSh output `.npz` (`betas`, `poses`, `trans`, optional `betas_t`).
    pub motion: PathBuf,
    /// The body model the motion was fitted with.
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Multiply the soft-tissue deviations β_t by this factor (1 = as captured).
    #[arg(long, default_value_t = 1.0)]
    pub exaggerate: f64,
    /// Character mesh (OBJ or PLY, same vertex count and order as the model) to retarget onto: it
    /// replaces the mean shape, and only the motion's poses, translations and β_t are applied.
    #[arg(long)]
    pub character: Option<PathBuf>,
    /// Output `.npz` with `vertices` (T, N, 3) and `joints` (T, K, 3), f32.
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !args.exaggerate.is_finite() {
        bail!("--exaggerate {}: expected a finite factor", args.exaggerate);
    }
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let name = args.motion.display().to_string();
    let fields = read_npz(&args.motion)?;
    let mut params = Params::from_fields(&fields, &name)?;
    let betas_t = match fields.get("betas_t") {
        Some(_) => Some(expect_array(&fields, &name, "betas_t")?),
        None if args.exaggerate != 1.0 => {
            bail!(
                "{name}: --exaggerate needs soft tissue (betas_t; run bodykit mosh --soft-tissue)"
            )
        }
        None => None,
    };
    let (t, nb) = (params.num_bodies(), params.num_betas);
    if let Some(bt) = &betas_t {
        if bt.shape != [t, nb] {
            bail!(
                "{name}: betas_t has shape {}, expected ({t}, {nb})",
                bt.shape_str()
            );
        }
    }
    let model = match &args.character {
        Some(path) => {
            // In file order: tobj would renumber the vertices by first use in the faces.
            let character = bodykit_train::mesh_file::read_vertices(path)?;
            retarget::recentred(&model, &character, &path.display().to_string())?
        }
        None => model,
    };
    let zero = vec![0.0; nb];
    let mut betas = Vec::with_capacity(t * nb);
    for i in 0..t {
        let intrinsic = match args.character {
            Some(_) => &zero[..],
            None => &params.betas[i * nb..(i + 1) * nb],
        };
        let soft = betas_t.as_ref().map(|bt| &bt.data[i * nb..(i + 1) * nb]);
        betas.extend_from_slice(&retarget::frame_betas(intrinsic, soft, args.exaggerate));
    }
    params.betas = betas;
    super::forward::write_posed(&model, &params, Skinning::Lbs, &args.output)
}
