//! The main job end to end on the embedded default model, as `bodykit demo` runs it: a synthetic
//! CMU-41 capture of a known random body is written as a C3D file, MoSh ([`Job`]) recovers
//! shape, pose and marker placement from that file alone, and the shape is compared with the
//! truth. Every file goes into one folder.

use std::path::{Path, PathBuf};

use bodykit_c3d::{Points, WriteOptions};
use bodykit_smpl::export::{self, Up};
use bodykit_smpl::{metrics, Betas, BodyParams, Gender, Model, Skinning};

use crate::energy::Placement;
use crate::job::{GenderChoice, Job};
use crate::markerset_default;
use crate::output::Report;
use crate::pipeline::MoshOptions;
use crate::prior::PosePrior;
use crate::synth::{self, SynthOptions};
use crate::MoshError;

/// Markers held out of the fit to measure prediction error, as in the thesis.
pub const HOLDOUT: &[&str] = &["LUPA", "RTHI", "T10", "LSHN", "RFRM"];
/// Frame rate of the synthetic capture.
const FPS: f64 = 120.0;

/// What the demo wrote and found.
pub struct Demo {
    /// The synthetic capture.
    pub c3d: PathBuf,
    /// The synthetic subject's options (seed, noise, placement error...).
    pub synth: SynthOptions,
    /// Markers in the capture.
    pub markers: usize,
    /// MoSh's report on the capture.
    pub report: Report,
    /// Mean vertex distance of the recovered rest shape from the truth, metres.
    pub shape_error: f64,
    /// The same for the mean shape (β = 0), for scale.
    pub mean_shape_error: f64,
    /// The job MoSh ran (its output paths).
    pub job: Job,
    /// The fitted rest mesh, and the fitted body posed as in frame `mid_frame`.
    pub rest_obj: PathBuf,
    /// See `rest_obj`.
    pub posed_obj: PathBuf,
    /// The frame `posed_obj` shows.
    pub mid_frame: usize,
}

/// Runs the demo into folder `out` (created if missing) with `frames` frames of motion of the
/// subject `seed` draws; `log` receives progress lines.
pub fn run(
    out: &Path,
    frames: usize,
    seed: u64,
    log: &mut dyn FnMut(&str),
) -> Result<Demo, MoshError> {
    bodykit_io::atomic::check_not_stdout(out)?;
    std::fs::create_dir_all(out).map_err(|source| MoshError::Io {
        path: out.display().to_string(),
        source,
    })?;
    let model = Model::load("default")?;
    let layout = markerset_default::place(&model)?;
    let (labels, placements) = Placement::from_layout(&layout);
    let prior = PosePrior::for_joints(model.num_joints());
    let opts = SynthOptions {
        num_frames: frames,
        fps: FPS,
        seed,
        ..SynthOptions::default()
    };
    let truth = synth::generate(&model, &labels, &placements, &prior, &opts)?;
    let c3d_path = out.join("synthetic_cmu41.c3d");
    let positions = (truth.data.frames.iter())
        .flat_map(|f| f.iter().map(|m| m.map_or([f64::NAN; 3], |p| p.to_array())))
        .collect();
    let points = Points::markers(labels.clone(), FPS, positions);
    bodykit_c3d::write(&c3d_path, &points, &WriteOptions::default())?;
    log(&format!(
        "1. wrote {}: a random default-model body (seed {seed}), {frames} frames at {FPS} Hz, {} \
         CMU-41 markers 9.5 mm off the skin, ±{} cm placement error, {} mm noise, {:.0} % \
         samples missing",
        c3d_path.display(),
        labels.len(),
        opts.placement_error * 100.0,
        opts.noise * 1000.0,
        opts.missing * 100.0
    ));

    let job = Job {
        markerset: None,
        model: "default".into(),
        gender: GenderChoice::Given(Gender::Neutral),
        frames: None,
        holdout: HOLDOUT.iter().map(|s| s.to_string()).collect(),
        options: MoshOptions::default(),
        up: Up::Auto,
        npz: out.join("mosh.npz"),
        report: Some(out.join("mosh_report.json")),
        glb: Some(out.join("mosh.glb")),
        png: Some(out.join("mosh_markers.png")),
    };
    log(&format!(
        "2. bodykit mosh {} --model default --gender neutral --holdout {}",
        c3d_path.display(),
        HOLDOUT.join(",")
    ));
    let c3d = bodykit_c3d::C3d::read(&c3d_path)?;
    let (fitted, report) = job.run_fitted(&c3d, log)?;
    let betas = &fitted.result.shape.betas;

    let rest_obj = out.join("fitted_rest.obj");
    let rest = model.forward(&BodyParams::shaped(&model, betas.clone()), Skinning::Lbs)?;
    export::obj::write(&rest_obj, &rest.vertices, &model.faces)?;
    let mid_frame = frames / 2;
    let posed_obj = out.join("fitted_posed.obj");
    if let Some(f) = fitted.result.fit_or_nearest(mid_frame) {
        let posed = model.forward(&fitted.result.frame_body(f), Skinning::Lbs)?;
        export::obj::write(&posed_obj, &posed.vertices, &model.faces)?;
    }
    Ok(Demo {
        c3d: c3d_path,
        markers: labels.len(),
        shape_error: metrics::shape_v2v(&model, betas, &truth.betas),
        mean_shape_error: metrics::shape_v2v(&model, &Betas::zeros(model.num_betas), &truth.betas),
        synth: opts,
        report,
        job,
        rest_obj,
        posed_obj,
        mid_frame,
    })
}
