//! `bodykit measure`: body measurements (cm) of a parameter file's body as JSON
//! (`bodykit_smpl::measure`: height, chest/waist/hip girths, inseam, arm length).

use std::path::PathBuf;

use anyhow::{bail, Context};
use bodykit_io::atomic::{is_stdout, write_bytes};
use bodykit_smpl::measure::{measure, measure_shape};
use bodykit_smpl::{Model, Params, Skinning};

/// Measure a body of a parameter file.
#[derive(clap::Args)]
pub struct Args {
    /// Model file (.pkl/.npz) or built-in name ("default", "default-female", "default-male").
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Parameter file (`betas`, optional `poses`, `trans`; e.g. a `FIT.npz`).
    #[arg(long)]
    pub params: PathBuf,
    /// Which body (row) of the file.
    #[arg(long, default_value_t = 0)]
    pub body: usize,
    /// Measure the shape in the model's rest pose instead of the file's pose.
    #[arg(long)]
    pub rest_pose: bool,
    /// Also write the JSON to this file (`-`: to stdout only, printed once).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let params = Params::load(&args.params)?;
    if args.body >= params.num_bodies() {
        bail!(
            "{}: --body {} but the file has {} bodies",
            args.params.display(),
            args.body,
            params.num_bodies()
        );
    }
    let body = params.body(args.body, &model)?;
    let m = if args.rest_pose {
        measure_shape(&model, &body.betas)?
    } else {
        let out = model.forward(&body, Skinning::Lbs)?;
        measure(&out.vertices, &model.faces, &out.joints)?
    };
    let json = serde_json::json!({
        "model": args.model,
        "params": args.params.display().to_string(),
        "body": args.body,
        "pose": if args.rest_pose { "rest" } else { "params" },
        "units": "cm",
        "measurements": m,
    });
    let text = serde_json::to_string_pretty(&json)? + "\n";
    if let Some(path) = &args.output {
        write_bytes(path, text.as_bytes())?;
    }
    if !args.output.as_deref().is_some_and(is_stdout) {
        print!("{text}");
    }
    Ok(())
}
