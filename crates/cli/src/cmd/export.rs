//! `bodykit export --model MODEL --params P.npz -o OUT.{glb,gltf,obj,ply} [--fps F] [--frame I]`:
//! the whole sequence as a skinned, animated glTF, or one posed frame (`--frame`, OBJ/PLY, or
//! a file of one frame) as a static mesh. glTF is written +Y up from the parameters' world
//! (`--up`; AMASS files are Z-up), OBJ/PLY in that world as it is.

use std::path::PathBuf;

use anyhow::{bail, Context};
use bodykit_smpl::export::{self, Axis, GltfDocument, GltfOptions, Motion, Up};
use bodykit_smpl::{Model, Params, Skinning};

/// Frame rate used when neither `--fps` nor the parameter file gives one.
const DEFAULT_FPS: f64 = 30.0;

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

/// The up axis `up` names (see [`Up::resolve`]), with the flag to give in the error when the
/// body cannot tell it.
pub fn resolve_up(
    up: Up,
    screen: Option<Axis>,
    model: &Model,
    motion: &Motion,
) -> anyhow::Result<(Axis, &'static str)> {
    up.resolve(screen, model, motion)
        .context("inferring the up axis (give --up)")
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let params = Params::load(&args.params)?;
    let frames = params.num_bodies();
    if frames == 0 {
        bail!("{}: no frames to export", params.source);
    }
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let single = matches!(ext.as_str(), "obj" | "ply");
    if args.frame.is_some() || single || frames == 1 {
        return export_frame(&args, &model, &params, args.frame.unwrap_or(0), &ext);
    }
    if !matches!(ext.as_str(), "glb" | "gltf") {
        bail!(
            "{}: unknown output format (expected .glb, .gltf, .obj or .ply)",
            args.output.display()
        );
    }
    let betas = params.betas_for(0, &model);
    if let Some(t) = (1..frames).find(|&t| params.betas_for(t, &model) != betas) {
        bail!(
            "{}: betas of frame {t} differ from frame 0, but an animated glTF holds one subject; \
             export single frames with --frame",
            params.source
        );
    }
    let mut poses = Vec::with_capacity(frames * 3 * model.num_joints());
    for t in 0..frames {
        poses.extend_from_slice(params.pose_for(t, &model)?);
    }
    let fps = args.fps.or(params.framerate).unwrap_or(DEFAULT_FPS);
    let motion = Motion {
        betas,
        poses: &poses,
        trans: &params.trans,
        fps,
    };
    let (up, how) = resolve_up(args.up, None, &model, &motion)?;
    let options = GltfOptions {
        pose_correctives: !args.no_pose_correctives,
        up,
    };
    let doc = GltfDocument::animated(&model, &motion, &options)?;
    doc.write(&args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    if doc.max_dropped_weight() > 0.0 {
        eprintln!(
            "note: skin limited to {} joints per vertex; largest dropped weight {:.4}",
            export::skin::MAX_INFLUENCES,
            doc.max_dropped_weight()
        );
    }
    println!(
        "wrote {} ({frames} frames at {fps} fps, {} joints, {} morph targets, {:.1} MB; \
         up axis {up} ({how}) turned to glTF +y)",
        args.output.display(),
        model.num_joints(),
        doc.num_morph_targets(),
        doc.bin().len() as f64 / 1e6
    );
    Ok(())
}

/// Writes frame `t`, posed by the forward pass (LBS), as a static mesh in the format of
/// extension `ext`: glTF turned +Y up from the world's up axis, OBJ/PLY as they are.
fn export_frame(
    args: &Args,
    model: &Model,
    params: &Params,
    t: usize,
    ext: &str,
) -> anyhow::Result<()> {
    let frames = params.num_bodies();
    if t >= frames {
        bail!("--frame {t}: {} has {frames} frames", params.source);
    }
    let (betas, pose) = (params.betas_for(t, model), params.pose_for(t, model)?);
    let trans = &params.trans[t..t + 1];
    let posed = model.forward(betas, pose, trans[0], Skinning::Lbs)?;
    let writing = || format!("writing {}", args.output.display());
    let up = match ext {
        "glb" | "gltf" => {
            let motion = Motion {
                betas,
                poses: pose,
                trans,
                fps: DEFAULT_FPS,
            };
            let (up, how) = resolve_up(args.up, None, model, &motion)?;
            GltfDocument::static_mesh(&posed.vertices, &model.faces, up)?
                .write(&args.output)
                .with_context(writing)?;
            format!("; up axis {up} ({how}) turned to glTF +y")
        }
        _ => {
            export::write_mesh(&args.output, &posed.vertices, &model.faces)
                .with_context(writing)?;
            String::new()
        }
    };
    println!(
        "wrote {} (frame {t}, {} vertices, static{up})",
        args.output.display(),
        posed.vertices.len()
    );
    Ok(())
}
