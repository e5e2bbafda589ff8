//! `bodykit model info MODEL` and `bodykit model convert IN -o OUT.npz|OUT.pkl|OUT.bkm`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use bodykit_smpl::{Model, ModelFormat};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Print counts, dimensions, gender, joint names and source of a model.
    Info {
        /// Model file (.pkl, .npz) or built-in name.
        model: String,
    },
    /// Convert a model to an .npz (smplx / AMASS layout), an SMPL .pkl (smplx, official code) or
    /// a compact .bkm.
    ///
    /// The output's extension picks the format. `.npz`: the smplx/AMASS layout, dense
    /// `J_regressor`. `.bkm`: bodykit's compact f32 format (the default model: 2.7 MB, its npz
    /// 79 MB). `.pkl`: a protocol-2 pickle of numpy arrays as the official SMPL files hold
    /// them (`J_regressor` a scipy `csc_matrix`, no chumpy), which `smplx.create(path,
    /// model_type='smpl')` and `pickle.load(f, encoding='latin1')` load as they are. smplx takes
    /// the model type of a file path from its name (the text before the first `_`): name it
    /// `SMPL_NEUTRAL.pkl` (or _FEMALE/_MALE), in a folder `smpl/` for `smplx.create(folder,
    /// model_type='smpl', gender='neutral')`.
    ///
    /// smplx's SMPL class (0.1.28, `SMPL.SHAPE_SPACE_DIM = 300`) uses `num_betas` shape components,
    /// 10 by default: when the file holds fewer than 300 it prints "You are using a SMPL model,
    /// with only 10 shape coefficients" and uses at most 10, silently ignoring the rest even when
    /// asked for more; with 300 or more it uses up to 300. It slices `shapedirs[:, :, :num_betas]`
    /// and sizes its `betas` by `num_betas`, so a file with fewer components than it uses fails at
    /// the first forward pass. `--betas 10` writes exactly the 10 that stock smplx uses.
    #[command(verbatim_doc_comment)]
    Convert {
        /// Model file (.pkl, .npz) or built-in name.
        input: String,
        /// Output path: .npz, .pkl or .bkm (compact, as the built-in models are stored).
        #[arg(short, long)]
        output: PathBuf,
        /// Keep only the first JOINTS joints (e.g. 22 for the body of SMPL+H).
        #[arg(long)]
        joints: Option<usize>,
        /// Keep only the first N shape components (e.g. 10 for stock smplx).
        #[arg(long, value_name = "N")]
        betas: Option<usize>,
    },
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Info { model } => {
            let m = Model::load(&model).with_context(|| format!("loading model {model}"))?;
            let k = m.num_joints();
            let nnz_w = m.weights.iter().filter(|&&w| w != 0.0).count();
            let nnz_j: usize = m.j_regressor.iter().map(Vec::len).sum();
            println!("source:        {}", m.source);
            println!("type:          {}", m.model_type().as_str());
            println!("gender:        {}", m.gender.as_str());
            println!("vertices:      {}", m.num_vertices());
            println!("faces:         {}", m.faces.len());
            println!("joints:        {k}");
            println!("shape betas:   {}", m.num_shape_betas());
            if m.family.num_expression > 0 {
                println!("expression:    {}", m.family.num_expression);
            }
            if let Some([l, r]) = &m.family.hands {
                println!(
                    "hand PCA:      {} + {} components",
                    l.num_components(),
                    r.num_components()
                );
            }
            if let Some(lmk) = &m.family.landmarks {
                let (bins, c) = lmk.dynamic_shape;
                println!(
                    "landmarks:     {} static, {bins} x {c} dynamic contour",
                    lmk.faces_idx.len()
                );
            }
            if let Some(tc) = &m.family.tex_coords {
                println!("uv:            {} vt", tc.vt.len());
            }
            println!("pose features: {}", m.num_pose_features());
            println!(
                "weights:       {nnz_w} nonzero ({:.2} per vertex)",
                nnz_w as f64 / m.num_vertices() as f64
            );
            println!("J_regressor:   {nnz_j} nonzero");
            println!("joint names:");
            for (j, name) in m.joint_names.iter().enumerate() {
                let parent = m.parents[j].map_or("-".to_string(), |p| m.joint_names[p].clone());
                println!("  {j:3} {name:<20} parent {parent}");
            }
            Ok(())
        }
        Command::Convert {
            input,
            output,
            joints,
            betas,
        } => {
            let format = ModelFormat::of(&output)?;
            let mut m = Model::load(&input).with_context(|| format!("loading model {input}"))?;
            if let Some(k) = joints {
                m = m.body_part(k)?;
            }
            if let Some(nb) = betas {
                m = m.first_betas(nb)?;
            }
            m.save(&output)
                .with_context(|| format!("writing {}", output.display()))?;
            println!(
                "wrote {} ({} vertices, {} joints, {} betas)",
                output.display(),
                m.num_vertices(),
                m.num_joints(),
                m.num_betas
            );
            if format == ModelFormat::Pkl {
                for note in smplx_notes(&output, &m) {
                    eprintln!("note: {note}");
                }
            }
            Ok(())
        }
    }
}

/// What a user of smplx needs to know about a written `.pkl`: smplx 0.1.28 takes the model type
/// of a file path from its name (the text before the first `_`), and caps SMPL's betas.
fn smplx_notes(path: &Path, m: &Model) -> Vec<String> {
    let mut notes = Vec::new();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let model_type = name.split('_').next().unwrap_or_default();
    if !model_type.eq_ignore_ascii_case("smpl") {
        notes.push(format!(
            "smplx.create(path) takes the model type from the file name: name it SMPL_{}.pkl \
             (in a folder smpl/ for smplx.create(folder, model_type='smpl', gender='{}'))",
            m.gender.as_str().to_ascii_uppercase(),
            m.gender.as_str()
        ));
    }
    if (11..300).contains(&m.num_betas) {
        notes.push(format!(
            "smplx's SMPL uses at most 10 of these {} shape components (its cap for files with \
             fewer than 300); --betas 10 writes exactly those",
            m.num_betas
        ));
    }
    if m.num_joints() != 24 {
        notes.push(format!(
            "smplx's SMPL class needs 24 joints, this model has {}",
            m.num_joints()
        ));
    }
    notes
}
