//! The synthetic benchmark (issue #9, thesis Sec 4.6.1): a folder of subject captures
//! ([`write_subject`] each) and the evaluation of fits to them ([`evaluate`]): shape v2v error
//! (rest pose), posed v2v error per view, colour-offset error, measurement errors and their
//! RMSE (rest pose), fit seconds. `bench/rgbd/README.md` says how the benchmark runs.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use bodykit_dr::Rasterizer;
use bodykit_io::array::Field;
use bodykit_io::npz::{expect_array, read_npz};
use bodykit_smpl::measure::{measure_shape, Measurements};
use bodykit_smpl::metrics::{posed_v2v, shape_v2v};
use bodykit_smpl::{Model, Params};
use glam::DVec3;
use serde::Serialize;

use crate::error::RgbdError;
use crate::synth::{self, SynthOptions};

/// Seconds the fit took, written next to the fit by `bench/rgbd/run.sh`.
pub const FIT_SECONDS: &str = "fit_seconds.txt";

/// Goals of issue #9: mean shape v2v (mm), every measurement's RMSE (cm), fit time (s).
const GOAL_V2V_MM: f64 = 10.0;
const GOAL_MEASUREMENT_CM: f64 = 1.5;
const GOAL_FIT_S: f64 = 20.0;

/// Folder of subject `i` inside the benchmark folder.
pub fn subject_dir(dir: &Path, i: usize) -> PathBuf {
    dir.join(format!("subject_{i:02}"))
}

/// Synthesises the capture of seed `seed` and writes it to `dir`.
pub fn write_subject(
    model: &Model,
    rasterizer: Box<dyn Rasterizer + Send + Sync>,
    seed: u64,
    dir: &Path,
) -> Result<(), RgbdError> {
    let opts = SynthOptions {
        seed,
        ..SynthOptions::default()
    };
    let context = |what: &str, e: RgbdError| RgbdError::invalid(what, e.to_string());
    let capture = synth::synthesize(model, rasterizer, &opts)
        .map_err(|e| context(&format!("synthesising subject seed {seed}"), e))?;
    capture
        .write(dir)
        .map_err(|e| context(&format!("writing {}", dir.display()), e))
}

/// Errors of one subject's fit.
#[derive(Clone, Debug, Serialize)]
pub struct SubjectResult {
    /// The subject folder's name.
    pub subject: String,
    /// Mean vertex distance of the rest-pose shapes (mm).
    pub shape_v2v_mm: f64,
    /// Mean over views of the posed vertex distance (mm).
    pub posed_v2v_mm: f64,
    /// |fitted − true colour-camera offset| (mm), when the fit has `color_offset`.
    pub color_offset_mm: Option<f64>,
    /// Fit time (s), when `fit_seconds.txt` is present.
    pub fit_s: Option<f64>,
    /// Measurements of the true shape (cm, rest pose).
    pub truth: Measurements,
    /// Measurements of the fitted shape (cm, rest pose).
    pub fit: Measurements,
}

/// The evaluation of every fitted subject of a benchmark folder.
#[derive(Debug, Serialize)]
pub struct Report {
    /// Per fitted subject, in folder order.
    pub subjects: Vec<SubjectResult>,
    /// Subject folders without a fit file.
    pub missing: Vec<String>,
    /// Mean over subjects of the shape v2v error (mm).
    pub mean_shape_v2v_mm: f64,
    /// Mean over subjects of the posed v2v error (mm).
    pub mean_posed_v2v_mm: f64,
    /// RMSE over subjects per measurement (cm), in `Measurements::NAMES` order.
    pub rmse_cm: Vec<(String, f64)>,
    /// Mean fit time (s) of the subjects with a timing.
    pub mean_fit_s: Option<f64>,
}

/// An error of the evaluation, about `path`.
fn invalid(path: &Path, e: impl std::fmt::Display) -> RgbdError {
    RgbdError::invalid("benchmark", format!("{}: {e}", path.display()))
}

/// Reads truth and fit of every `subject_*` folder in `dir` (fit file `fit_name`).
pub fn evaluate(model: &Model, dir: &Path, fit_name: &str) -> Result<Report, RgbdError> {
    let mut folders: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| invalid(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join(synth::TRUTH_NPZ).is_file())
        .collect();
    folders.sort();
    if folders.is_empty() {
        return Err(invalid(
            dir,
            format!(
                "no subject folders with {} (write them with `bodykit rgbd-synthetic -o {}`)",
                synth::TRUTH_NPZ,
                dir.display()
            ),
        ));
    }
    let mut subjects = Vec::new();
    let mut missing = Vec::new();
    for folder in &folders {
        let name = folder
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let fit_path = folder.join(fit_name);
        if !fit_path.is_file() {
            missing.push(name);
            continue;
        }
        subjects.push(
            evaluate_subject(model, folder, &fit_path, name)
                .map_err(|e| invalid(&fit_path, format!("evaluating: {e}")))?,
        );
    }
    if subjects.is_empty() {
        return Err(invalid(dir, format!("no subject folder has a {fit_name}")));
    }
    let n = subjects.len() as f64;
    let mean = |f: fn(&SubjectResult) -> f64| subjects.iter().map(f).sum::<f64>() / n;
    let rmse_cm = Measurements::NAMES
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let se: f64 = subjects
                .iter()
                .map(|s| (s.fit.values()[k] - s.truth.values()[k]).powi(2))
                .sum();
            (name.to_string(), (se / n).sqrt())
        })
        .collect();
    let times: Vec<f64> = subjects.iter().filter_map(|s| s.fit_s).collect();
    Ok(Report {
        mean_shape_v2v_mm: mean(|s| s.shape_v2v_mm),
        mean_posed_v2v_mm: mean(|s| s.posed_v2v_mm),
        rmse_cm,
        mean_fit_s: (!times.is_empty()).then(|| times.iter().sum::<f64>() / times.len() as f64),
        subjects,
        missing,
    })
}

/// Compares the fit at `fit_path` with the truth in `folder`.
fn evaluate_subject(
    model: &Model,
    folder: &Path,
    fit_path: &Path,
    subject: String,
) -> Result<SubjectResult, Box<dyn std::error::Error>> {
    let truth_path = folder.join(synth::TRUTH_NPZ);
    let truth_fields = read_npz(&truth_path)?;
    let truth = Params::from_fields(&truth_fields, &truth_path.display().to_string())?;
    let fit_fields = read_npz(fit_path)?;
    let fit = Params::from_fields(&fit_fields, &fit_path.display().to_string())?;
    if fit.num_bodies() != truth.num_bodies() {
        return Err(format!(
            "{} poses, but the capture has {} views",
            fit.num_bodies(),
            truth.num_bodies()
        )
        .into());
    }
    let (fit_betas, true_betas) = (fit.body(0, model)?.betas, truth.body(0, model)?.betas);
    let mut posed = 0.0;
    for v in 0..truth.num_bodies() {
        posed += posed_v2v(model, &fit.body(v, model)?, &truth.body(v, model)?)?;
    }
    let offset = |fields: &HashMap<String, Field>| {
        expect_array(fields, "", "color_offset")
            .ok()
            .filter(|a| a.data.len() == 3)
            .map(|a| DVec3::new(a.data[0], a.data[1], a.data[2]))
    };
    let color_offset_mm = match (offset(&fit_fields), offset(&truth_fields)) {
        (Some(a), Some(b)) => Some(1000.0 * a.distance(b)),
        _ => None,
    };
    let fit_s = std::fs::read_to_string(folder.join(FIT_SECONDS))
        .ok()
        .and_then(|t| t.trim().parse().ok());
    Ok(SubjectResult {
        subject,
        shape_v2v_mm: 1000.0 * shape_v2v(model, &fit_betas, &true_betas),
        posed_v2v_mm: 1000.0 * posed / truth.num_bodies() as f64,
        color_offset_mm,
        fit_s,
        truth: measure_shape(model, &true_betas)?,
        fit: measure_shape(model, &fit_betas)?,
    })
}

impl Report {
    /// A Markdown table: per subject errors (measurements: fit − truth, cm), then RMSE and the
    /// issue's goals.
    pub fn table(&self) -> String {
        let opt = |v: Option<f64>, prec: usize| v.map_or("-".into(), |v| format!("{v:.prec$}"));
        let mut s = format!(
            "| subject | shape v2v mm | posed v2v mm | offset mm | fit s | {} |\n|---|---:|---:|---:|---:|{}\n",
            Measurements::NAMES.join(" cm | ") + " cm",
            "---:|".repeat(Measurements::NAMES.len())
        );
        for r in &self.subjects {
            let diffs: Vec<String> = r
                .fit
                .values()
                .iter()
                .zip(r.truth.values())
                .map(|(f, t)| format!("{:+.2}", f - t))
                .collect();
            s += &format!(
                "| {} | {:.2} | {:.2} | {} | {} | {} |\n",
                r.subject,
                r.shape_v2v_mm,
                r.posed_v2v_mm,
                opt(r.color_offset_mm, 1),
                opt(r.fit_s, 1),
                diffs.join(" | ")
            );
        }
        let rmse: Vec<String> = self
            .rmse_cm
            .iter()
            .map(|(_, e)| format!("{e:.2}"))
            .collect();
        s += &format!(
            "| mean / RMSE | {:.2} | {:.2} | | {} | {} |\n",
            self.mean_shape_v2v_mm,
            self.mean_posed_v2v_mm,
            opt(self.mean_fit_s, 1),
            rmse.join(" | ")
        );
        let worst = self.rmse_cm.iter().map(|(_, e)| *e).fold(0.0, f64::max);
        let pass = |ok: bool| if ok { "met" } else { "NOT met" };
        s += &format!(
            "\ngoals: shape v2v ≤ {GOAL_V2V_MM} mm {}; every measurement RMSE ≤ {GOAL_MEASUREMENT_CM} cm {} (worst {worst:.2}); fit ≤ {GOAL_FIT_S} s {}\n",
            pass(self.mean_shape_v2v_mm <= GOAL_V2V_MM),
            pass(worst <= GOAL_MEASUREMENT_CM),
            self.mean_fit_s.map_or("(no timings)", |t| pass(t <= GOAL_FIT_S)),
        );
        if !self.missing.is_empty() {
            s += &format!("no fit in: {}\n", self.missing.join(", "));
        }
        s
    }
}
