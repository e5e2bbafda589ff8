//! MoSh's accuracy on synthetic captures of known bodies ([`crate::synth`]: a random
//! default-model shape, a smooth motion drawn from the pose prior, markers 9.5 mm off the skin
//! with ±1 cm placement error, 1 mm noise, 2 % dropouts). The subject also wears the held-out
//! markers, which are not fitted. Shape error on the rest-pose vertices, per-frame vertex error
//! of the posed body, observed and held-out marker error, per subject and on average.

use bodykit_smpl::{metrics, Betas, Model};
use serde::Serialize;

use crate::pipeline::{self, MoshOptions};
use crate::prior::PosePrior;
use crate::synth::{self, SynthOptions};
use crate::MoshError;

/// Frame rate of the synthetic captures.
const FPS: f64 = 120.0;

/// What to measure.
#[derive(Clone, Debug, Serialize)]
pub struct Settings {
    /// Marker set placed on the default model: `cmu41` or `ext67`.
    pub markerset: String,
    /// Subjects, seeds `1..=subjects` (the report lists them).
    #[serde(skip)]
    pub subjects: u64,
    /// Frames per capture (120 Hz).
    pub frames: usize,
    /// Labels held out of the fit: markers of the set, or of ext67 (worn in addition).
    pub heldout_labels: Vec<String>,
    /// Stage I's random frames.
    pub shape_frames: usize,
    /// Also estimate soft-tissue deviations β_t.
    pub soft_tissue: bool,
}

/// Errors of one subject (millimetres) and MoSh's speed on it.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SubjectErrors {
    /// The subject's seed (0 for the mean).
    pub seed: u64,
    /// Recovered rest shape against the truth.
    pub shape_v2v_mm: f64,
    /// The mean shape (β = 0) against the truth, for scale.
    pub mean_shape_v2v_mm: f64,
    /// Posed body against the truth, mean over fitted frames.
    pub per_frame_v2v_mm: f64,
    /// Fitted markers.
    pub observed_mm: f64,
    /// Held-out markers.
    pub heldout_mm: f64,
    /// Stage I's time.
    pub stage1_s: f64,
    /// Stage II's speed.
    pub stage2_frames_per_s: f64,
}

/// Every subject's errors and their mean, with the settings that gave them.
#[derive(Debug, Serialize)]
pub struct Report {
    /// See [`Settings`].
    #[serde(flatten)]
    pub settings: Settings,
    /// Markers fitted (the set without the held-out ones).
    pub fitted_markers: usize,
    /// Per subject.
    pub subjects: Vec<SubjectErrors>,
    /// Their mean.
    pub mean: SubjectErrors,
}

/// Runs MoSh on `settings.subjects` synthetic subjects of the default model; `each` sees every
/// subject's errors as they come.
pub fn run(settings: &Settings, each: &mut dyn FnMut(&SubjectErrors)) -> Result<Report, MoshError> {
    let model = Model::load("default")?;
    let holdout = &settings.heldout_labels;
    let (labels, placements) = synth::worn_markers(&model, &settings.markerset, holdout)?;
    let fitted_markers = labels.iter().filter(|l| !holdout.contains(l)).count();
    let prior = PosePrior::for_joints(model.num_joints());
    let mut opts = MoshOptions::default();
    opts.stage1.num_frames = settings.shape_frames;
    opts.stage2.soft_tissue = settings.soft_tissue;
    let mut subjects = Vec::new();
    for seed in 1..=settings.subjects {
        let synth_opts = SynthOptions {
            num_frames: settings.frames,
            fps: FPS,
            seed,
            ..SynthOptions::default()
        };
        let truth = synth::generate(&model, &labels, &placements, &prior, &synth_opts)?;
        let fit = truth.data.select(|l| !holdout.iter().any(|h| h == l));
        let held = truth.data.select(|l| holdout.iter().any(|h| h == l));
        let result = pipeline::run(&model, &fit, Some(&held), &prior, &opts)?;
        let mut frame_err = Vec::new();
        for (t, f) in result.fits.iter().enumerate() {
            let Some(f) = f else { continue };
            frame_err.push(metrics::posed_v2v(
                &model,
                &result.frame_body(f),
                &truth.body(t),
            )?);
        }
        let sim: Vec<_> = (result.fits.iter())
            .map(|f| f.as_ref().map_or_else(Vec::new, |f| f.simulated.clone()))
            .collect();
        let mm = |m: Option<f64>| 1000.0 * m.unwrap_or(f64::NAN);
        let zero = Betas::zeros(model.num_betas);
        let e = SubjectErrors {
            seed,
            shape_v2v_mm: 1000.0 * metrics::shape_v2v(&model, &result.shape.betas, &truth.betas),
            mean_shape_v2v_mm: 1000.0 * metrics::shape_v2v(&model, &zero, &truth.betas),
            per_frame_v2v_mm: 1000.0 * frame_err.iter().sum::<f64>()
                / frame_err.len().max(1) as f64,
            observed_mm: mm(pipeline::marker_errors(&sim, &fit.frames).1),
            heldout_mm: mm(pipeline::marker_errors(&result.heldout_sim, &held.frames).1),
            stage1_s: result.stage1_s,
            stage2_frames_per_s: result.fits.len() as f64 / result.stage2_s.max(1e-9),
        };
        each(&e);
        subjects.push(e);
    }
    let mean = mean_of(&subjects);
    Ok(Report {
        settings: settings.clone(),
        fitted_markers,
        subjects,
        mean,
    })
}

/// The mean of every field over `subjects` (seed 0).
fn mean_of(subjects: &[SubjectErrors]) -> SubjectErrors {
    let n = subjects.len().max(1) as f64;
    let avg = |f: fn(&SubjectErrors) -> f64| subjects.iter().map(f).sum::<f64>() / n;
    SubjectErrors {
        seed: 0,
        shape_v2v_mm: avg(|e| e.shape_v2v_mm),
        mean_shape_v2v_mm: avg(|e| e.mean_shape_v2v_mm),
        per_frame_v2v_mm: avg(|e| e.per_frame_v2v_mm),
        observed_mm: avg(|e| e.observed_mm),
        heldout_mm: avg(|e| e.heldout_mm),
        stage1_s: avg(|e| e.stage1_s),
        stage2_frames_per_s: avg(|e| e.stage2_frames_per_s),
    }
}
