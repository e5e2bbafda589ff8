//! `bodykit export --model MODEL --params P.npz -o OUT.{glb,gltf,obj,ply} [--fps F] [--frame I]`:
//! the whole sequence as a skinned, animated glTF, or one posed frame (`--frame`, OBJ/PLY, or
//! a file of one frame) as a static mesh. glTF is written +Y up from the parameters' world
//! (`--up`; AMASS files are Z-up), OBJ/PLY in that world as it is
//! ([`bodykit_smpl::export::write_params`]).

use std::path::PathBuf;

use anyhow::Context;
use bodykit_smpl::export::{self, Exported, ParamsExport, Up};
use bodykit_smpl::{Model, Params};

#[derive(clap::Args)]
pub struct Args {
    /// Model file (.pkl, .npz) or built-in name.
    #[arg(long)]
    model: String,
    /// Parameters: `betas`, `poses` (B, ≥3K), `trans`; AMASS motion files as they are.
    #[arg(long)]
    params: PathBuf,
    /// Output file: .glb/.gltf (animated, or static for --frame or a one-frame file), .obj or
    /// .ply (one frame).
    #[arg(short, long)]
    output: PathBuf,
    /// Animation frame rate [default: the file's `mocap_framerate`/`fps`, else 30].
    #[arg(long)]
    fps: Option<f64>,
    /// Export only this frame (0-based), posed, as a static mesh [OBJ/PLY default: 0].
    #[arg(long)]
    frame: Option<usize>,
    /// Leave the pose blend shapes out of an animated glTF (smaller; viewers show plain LBS).
    #[arg(long)]
    no_pose_correctives: bool,
    /// Up axis of the parameters' world (x, y, z, -x, -y, -z), turned to glTF's +Y; `auto`
    /// takes the body's mean pelvis-to-head direction (AMASS files: +z). OBJ/PLY keep the
    /// world as it is.
    #[arg(long, default_value = "auto")]
    up: Up,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let params = Params::load(&args.params)?;
    let options = ParamsExport {
        fps: args.fps,
        frame: args.frame,
        pose_correctives: !args.no_pose_correctives,
        up: args.up,
    };
    let path = args.output.display();
    match export::write_params(&model, &params, &args.output, &options)? {
        Exported::Animated {
            doc,
            frames,
            fps,
            up: (up, how),
        } => {
            if doc.max_dropped_weight() > 0.0 {
                eprintln!(
                    "note: skin limited to {} joints per vertex; largest dropped weight {:.4}",
                    export::skin::MAX_INFLUENCES,
                    doc.max_dropped_weight()
                );
            }
            println!(
                "wrote {path} ({frames} frames at {fps} fps, {} joints, {} morph targets, \
                 {:.1} MB; up axis {up} ({how}) turned to glTF +y)",
                model.num_joints(),
                doc.num_morph_targets(),
                doc.bin().len() as f64 / 1e6
            );
        }
        Exported::Frame {
            frame,
            vertices,
            up,
        } => {
            let up = up.map_or(String::new(), |(up, how)| {
                format!("; up axis {up} ({how}) turned to glTF +y")
            });
            println!("wrote {path} (frame {frame}, {vertices} vertices, static{up})");
        }
    }
    Ok(())
}
