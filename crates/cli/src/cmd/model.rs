//! `bodykit model info MODEL` and `bodykit model convert IN -o OUT.npz`.

use std::path::PathBuf;

use anyhow::Context;
use bodykit_smpl::Model;

#[derive(clap::Subcommand)]
pub enum Command {
    /// Print counts, dimensions, gender, joint names and source of a model.
    Info {
        /// Model file (.pkl, .npz) or built-in name.
        model: String,
    },
    /// Convert a model to an .npz in the smplx / AMASS layout.
    Convert {
        /// Model file (.pkl, .npz) or built-in name.
        input: String,
        /// Output .npz path.
        #[arg(short, long)]
        output: PathBuf,
        /// Keep only the first JOINTS joints (e.g. 22 for the body of SMPL+H).
        #[arg(long)]
        joints: Option<usize>,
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
            println!("gender:        {}", m.gender.as_str());
            println!("vertices:      {}", m.num_vertices());
            println!("faces:         {}", m.faces.len());
            println!("joints:        {k}");
            println!("shape betas:   {}", m.num_betas);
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
        } => {
            let mut m = Model::load(&input).with_context(|| format!("loading model {input}"))?;
            if let Some(k) = joints {
                m = m.body_part(k)?;
            }
            m.save_npz(&output)
                .with_context(|| format!("writing {}", output.display()))?;
            println!(
                "wrote {} ({} vertices, {} joints)",
                output.display(),
                m.num_vertices(),
                m.num_joints()
            );
            Ok(())
        }
    }
}
