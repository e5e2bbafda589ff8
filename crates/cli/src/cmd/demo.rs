//! `bodykit demo`: the main job end to end on the embedded default model. A synthetic
//! CMU-41 capture of a known body is written as a C3D file, MoSh recovers shape, pose and
//! marker placement from that file alone, and the result is compared with the truth.

use std::path::{Path, PathBuf};

use anyhow::Context;
use bodykit_c3d::{PointKind, Points, WriteOptions};
use bodykit_io::npz::{expect_array, read_npz};
use bodykit_mosh::energy::Placement;
use bodykit_mosh::markerset_default;
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_smpl::{export, Model, Skinning};

/// Markers held out of the fit to measure prediction error, as in the thesis.
const HOLDOUT: &[&str] = &["LUPA", "RTHI", "T10", "LSHN", "RFRM"];

/// Run the main pipeline (MoSh on a synthetic capture) on the embedded default model.
#[derive(clap::Args)]
pub struct Args {
    /// Folder for every file the demo writes.
    #[arg(short, long, default_value = "bodykit-demo")]
    pub out: PathBuf,
    /// Frames of synthetic motion (120 Hz).
    #[arg(long, default_value_t = 240)]
    pub frames: usize,
    /// Seed of the synthetic subject and motion.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let model = Model::load("default")?;
    let layout = markerset_default::place(&model)?;
    let (labels, placements) = Placement::from_layout(&layout);
    let prior = PosePrior::for_joints(model.num_joints());
    let opts = SynthOptions {
        num_frames: args.frames,
        fps: 120.0,
        seed: args.seed,
        ..SynthOptions::default()
    };
    let truth = synth::generate(&model, &labels, &placements, &prior, &opts)?;
    let c3d_path = args.out.join("synthetic_cmu41.c3d");
    write_c3d(&c3d_path, &labels, &truth.data.frames, opts.fps)?;
    println!(
        "1. wrote {}: a random default-model body (seed {}), {} frames at {} Hz, {} CMU-41 markers \
         9.5 mm off the skin, ±{} cm placement error, {} mm noise, {:.0} % samples missing",
        c3d_path.display(),
        args.seed,
        opts.num_frames,
        opts.fps,
        labels.len(),
        opts.placement_error * 100.0,
        opts.noise * 1000.0,
        opts.missing * 100.0
    );

    let npz = args.out.join("mosh.npz");
    let report = args.out.join("mosh_report.json");
    let (glb, png) = (args.out.join("mosh.glb"), args.out.join("mosh_markers.png"));
    println!(
        "2. bodykit mosh {} --model default --gender neutral --holdout {}",
        c3d_path.display(),
        HOLDOUT.join(",")
    );
    super::mosh::run(super::mosh::Args {
        c3d: c3d_path,
        markerset: None,
        model: "default".into(),
        gender: "neutral".into(),
        soft_tissue: false,
        frames: None,
        shape_frames: bodykit_mosh::stage1::Stage1Options::default().num_frames,
        holdout: HOLDOUT.iter().map(|s| s.to_string()).collect(),
        output: npz.clone(),
        glb: Some(glb.clone()),
        up: super::export::Up::Auto,
        report: Some(report.clone()),
        png: Some(png.clone()),
    })?;

    let fields = read_npz(&npz)?;
    let betas = &expect_array(&fields, &npz.display().to_string(), "betas")?.data;
    let shape_mm = 1000.0 * synth::shape_v2v(&model, betas, &truth.betas);
    let mean_mm = 1000.0 * synth::shape_v2v(&model, &vec![0.0; model.num_betas], &truth.betas);
    let rest = model.forward(
        betas,
        &vec![0.0; 3 * model.num_joints()],
        [0.0; 3],
        Skinning::Lbs,
    )?;
    let obj = args.out.join("fitted_rest.obj");
    export::obj::write(&obj, &rest.vertices, &model.faces)?;
    // The fitted body posed as in the middle frame of the capture.
    let poses = expect_array(&fields, &npz.display().to_string(), "poses")?;
    let trans = &expect_array(&fields, &npz.display().to_string(), "trans")?.data;
    let (frames, width) = (poses.shape[0], poses.shape[1]);
    let mid = frames / 2;
    let posed = model.forward(
        betas,
        &poses.data[mid * width..mid * width + 3 * model.num_joints()],
        [trans[3 * mid], trans[3 * mid + 1], trans[3 * mid + 2]],
        Skinning::Lbs,
    )?;
    let posed_obj = args.out.join("fitted_posed.obj");
    export::obj::write(&posed_obj, &posed.vertices, &model.faces)?;
    let summary: serde_json::Value = serde_json::from_slice(
        &std::fs::read(&report).with_context(|| format!("reading {}", report.display()))?,
    )?;
    println!(
        "3. recovered shape: mean vertex error {shape_mm:.1} mm against the true body \
         (the mean shape is {mean_mm:.1} mm off)"
    );
    let num = |key: &str| summary[key].as_f64().unwrap_or(f64::NAN);
    println!(
        "   observed marker error {:.2} cm, held-out marker error {:.2} cm, stage II {:.0} frames/s",
        num("observed_error_cm"),
        num("heldout_error_cm"),
        num("frames_per_s")
    );
    println!(
        "4. outputs: {} (AMASS npz), {} (animated body), {} (markers: observed green \
         balls, simulated red rings), {} (report), {} (fitted rest mesh), {} (fitted body \
         posed as in frame {mid})",
        npz.display(),
        glb.display(),
        png.display(),
        report.display(),
        obj.display(),
        posed_obj.display()
    );
    Ok(())
}

/// Writes marker frames (metres, `None` = missing) as a millimetre C3D file.
fn write_c3d(
    path: &Path,
    labels: &[String],
    frames: &[Vec<Option<glam::DVec3>>],
    rate: f64,
) -> anyhow::Result<()> {
    let positions = frames
        .iter()
        .flat_map(|f| f.iter().map(|m| m.map_or([f64::NAN; 3], |p| p.to_array())))
        .collect();
    let points = Points {
        labels: labels.to_vec(),
        descriptions: vec![String::new(); labels.len()],
        kinds: vec![PointKind::Marker; labels.len()],
        rate,
        first_frame: 0,
        n_frames: frames.len(),
        declared_frames: frames.len(),
        units: "mm".into(),
        positions,
    };
    bodykit_c3d::write(path, &points, &WriteOptions::default())?;
    Ok(())
}
