//! `bodykit fit rgbd`: body shape, pose, albedo, light and the colour–depth offset from colour +
//! depth images (thesis Sec 4.6.1), written as `FIT.npz` (and optionally the Fig 4-9 panels).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use bodykit_rgbd::panels::panels;
use bodykit_rgbd::{fit, Capture, FitOptions};
use bodykit_smpl::measure::measure_shape;
use bodykit_smpl::Model;

use super::stage_bars::StageBars;

/// Model fits to sensor data.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Fit a body model, SH light, per-vertex albedo and the colour camera offset to colour and
    /// 16-bit millimetre depth images of a person in several views plus a background depth shot.
    Rgbd(RgbdArgs),
}

/// Inputs and outputs of `bodykit fit rgbd`.
#[derive(clap::Args)]
pub struct RgbdArgs {
    /// Colour PNG of a view (repeat once per view, in the order of `--depth`).
    #[arg(long, required = true)]
    pub color: Vec<PathBuf>,
    /// 16-bit depth PNG in millimetres of a view (repeat once per view).
    #[arg(long, required = true)]
    pub depth: Vec<PathBuf>,
    /// 16-bit depth PNG of the scene without the person.
    #[arg(long)]
    pub background_depth: PathBuf,
    /// `CAM.json` with the depth and colour cameras.
    #[arg(long)]
    pub camera: PathBuf,
    /// Body model: `default` or a path to an SMPL .pkl/.npz file.
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Output `.npz`: betas, poses, trans, albedo, sh, color_offset.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the Fig 4-9 panels (observed, simulated, point cloud with body) per view.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Also write the fitted shape's body measurements (cm, rest pose; as `bodykit measure
    /// --rest-pose` gives them) as JSON. They are printed either way.
    #[arg(long)]
    pub measurements: Option<PathBuf>,
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Rgbd(args) => rgbd(args),
    }
}

fn rgbd(args: RgbdArgs) -> anyhow::Result<()> {
    super::check_outputs([
        Some(args.output.as_path()),
        args.png.as_deref(),
        args.measurements.as_deref(),
    ])?;
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let color: Vec<&std::path::Path> = args.color.iter().map(PathBuf::as_path).collect();
    let depth: Vec<&std::path::Path> = args.depth.iter().map(PathBuf::as_path).collect();
    let capture = Capture::load(&color, &depth, &args.background_depth, &args.camera)
        .context("reading the capture")?;
    let bars = Arc::new(StageBars::new()?);
    let shown = bars.clone();
    let progress = Arc::new(move |stage: &str, done: usize, total: usize| {
        shown.report(stage, done, total).is_continue()
    });
    let opts = FitOptions {
        progress: Some(progress),
        ..FitOptions::default()
    };
    let started = std::time::Instant::now();
    let result = fit(&model, &capture, &opts);
    bars.close();
    let result = result.context("fitting")?;
    if result.interrupted {
        anyhow::bail!("interrupted: nothing written");
    }
    for s in &result.stages {
        println!(
            "{:32} {:6.2} s  {:3} iterations  cost {:.4e} -> {:.4e}",
            s.name, s.seconds, s.solve.iterations, s.solve.initial_cost, s.solve.final_cost
        );
    }
    println!(
        "fitted {} views in {:.1} s; colour offset {:?} m",
        capture.num_views(),
        started.elapsed().as_secs_f64(),
        result.color_offset
    );
    result
        .save_npz(&args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    println!("wrote {}", args.output.display());
    let measured = measure_shape(&model, &result.betas).context("measuring the fitted shape")?;
    let text = serde_json::to_string_pretty(&serde_json::json!({
        "model": args.model,
        "pose": "rest",
        "units": "cm",
        "measurements": measured,
    }))? + "\n";
    print!("{text}");
    if let Some(path) = &args.measurements {
        bodykit_io::atomic::write_bytes(path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(png) = &args.png {
        panels(&model, &capture, &result)?.save_png(png)?;
        println!("wrote {}", png.display());
    }
    Ok(())
}
