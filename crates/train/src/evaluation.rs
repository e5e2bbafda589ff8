//! Model evaluation (thesis Sec 5.5.1) by mean absolute vertex-to-vertex distance to
//! registrations the model was not trained on:
//! - model generalisation (Fig 5-12): fit β (the first k coefficients), θ and t to each
//!   registration;
//! - pose generalisation (Fig 5-13): per subject, keep the β fitted to its first registration and
//!   fit only θ and t to its other registrations.
//!
//! Both as a function of k, with CSV, PNG and JSON reports.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicUsize, Ordering};

use bodykit_smpl::{BodyParams, Model};
use rayon::prelude::*;

use crate::default_model::Progress;
use crate::error::{Result, TrainError};
use crate::fit::{self, Edges, FitOptions};
use crate::registrations::Registrations;
use bodykit_dr::image::Image;
use bodykit_smpl::kinematics::mean_distance;

/// What to evaluate.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EvalOptions {
    /// Numbers of shape coefficients k to evaluate, ascending (each fit starts from the previous
    /// k's); `None`: 0..=|β|.
    pub components: Option<Vec<usize>>,
    /// How each registration is fitted (Levenberg–Marquardt iterations and stopping).
    pub fit: FitOptions,
}

/// Errors per number of shape coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalReport {
    /// Where the model came from.
    pub model: String,
    /// Registrations evaluated.
    pub registrations: usize,
    /// Distinct subjects among them.
    pub subjects: usize,
    /// Numbers of shape coefficients evaluated.
    pub components: Vec<usize>,
    /// Mean vertex error of the β, θ, t fits (mm), per entry of `components`.
    pub model_generalisation_mm: Vec<f64>,
    /// Mean vertex error of the θ, t fits at a subject's fixed β (mm); NaN when no subject has
    /// two registrations.
    pub pose_generalisation_mm: Vec<f64>,
}

/// Evaluates `model` on `registrations`. `progress` sees ("model generalisation", done, R) and
/// ("pose generalisation", done, R); a break stops with [`TrainError::Interrupted`].
pub fn evaluate(
    model: &Model,
    registrations: &Registrations,
    opts: &EvalOptions,
    progress: Progress,
) -> Result<EvalReport> {
    let n = model.num_vertices();
    registrations.require_vertices(n)?;
    let components = opts
        .components
        .clone()
        .unwrap_or_else(|| (0..=model.num_betas).collect());
    if let Some(&k) = components.iter().find(|&&k| k > model.num_betas) {
        return Err(TrainError::setting(
            "components",
            format!(
                "{k} exceeds the model's {} shape coefficients",
                model.num_betas
            ),
        ));
    }
    if !components.windows(2).all(|w| w[0] < w[1]) {
        return Err(TrainError::setting(
            "components",
            "must be strictly ascending",
        ));
    }
    let edges = Edges::new(&model.faces, n);
    let r_total = registrations.len();
    let tick = |stage: &'static str| {
        let done = AtomicUsize::new(0);
        move || match progress(stage, done.fetch_add(1, Ordering::SeqCst) + 1, r_total) {
            ControlFlow::Continue(()) => Ok(()),
            ControlFlow::Break(()) => Err(TrainError::Interrupted),
        }
    };
    let step = tick("model generalisation");
    // fits[r][i]: registration r with components[i] coefficients.
    let fits: Vec<Vec<BodyParams>> = registrations
        .vertices
        .par_iter()
        .map(|target| {
            let mut prev = fit::initial_fit(model, &edges, &[], target, &opts.fit)?;
            let fits = components
                .iter()
                .map(|&k| {
                    prev = fit::fit_vertices(model, k, target, &prev, &opts.fit)?;
                    Ok(prev.clone())
                })
                .collect::<Result<Vec<BodyParams>>>()?;
            step()?;
            Ok(fits)
        })
        .collect::<Result<_>>()?;
    let error = |r: usize, f: &BodyParams| -> Result<f64> {
        Ok(mean_distance(
            &fit::posed(model, f)?,
            &registrations.vertices[r],
        ))
    };
    let mut model_mm = vec![0.0; components.len()];
    for (r, fr) in fits.iter().enumerate() {
        for (i, f) in fr.iter().enumerate() {
            model_mm[i] += error(r, f)? * 1e3 / r_total as f64;
        }
    }
    // Pose generalisation: every registration but each subject's first, at that first one's β.
    let subjects = registrations.subjects();
    let others: Vec<(usize, usize)> = subjects
        .iter()
        .flat_map(|&s| {
            let regs = registrations.of_subject(s);
            let first = regs[0];
            regs.into_iter().skip(1).map(move |r| (first, r))
        })
        .collect();
    let step = tick("pose generalisation");
    let pose_errors: Vec<Vec<f64>> = others
        .par_iter()
        .map(|&(first, r)| {
            let target = &registrations.vertices[r];
            let errs = fits[r]
                .iter()
                .zip(&fits[first])
                .map(|(own, reference)| {
                    let f =
                        fit::fit_pose_vertices(model, &reference.betas, target, own, &opts.fit)?;
                    error(r, &f)
                })
                .collect::<Result<Vec<f64>>>()?;
            step()?;
            Ok(errs)
        })
        .collect::<Result<_>>()?;
    let pose_mm = (0..components.len())
        .map(|i| {
            let sum: f64 = pose_errors.iter().map(|e| e[i]).sum();
            sum * 1e3 / pose_errors.len() as f64 // NaN without any
        })
        .collect();
    Ok(EvalReport {
        model: model.source.clone(),
        registrations: r_total,
        subjects: subjects.len(),
        components,
        model_generalisation_mm: model_mm,
        pose_generalisation_mm: pose_mm,
    })
}

impl EvalReport {
    /// `components,model_generalisation_mm,pose_generalisation_mm`, one row per k.
    pub fn csv(&self) -> String {
        let mut s = String::from("components,model_generalisation_mm,pose_generalisation_mm\n");
        for (i, k) in self.components.iter().enumerate() {
            s.push_str(&format!(
                "{k},{:.4},{:.4}\n",
                self.model_generalisation_mm[i], self.pose_generalisation_mm[i]
            ));
        }
        s
    }

    /// The report as JSON; errors are arrays aligned with `components` (null where undefined).
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "model": self.model,
            "registrations": self.registrations,
            "subjects": self.subjects,
            "components": self.components,
            "model_generalisation_mm": self.model_generalisation_mm,
            "pose_generalisation_mm": self.pose_generalisation_mm,
        })
    }

    /// Figs 5-12 and 5-13 in one chart: mean vertex error (mm, log scale) against k; model
    /// generalisation red, pose generalisation blue (drawn over it), straight between the
    /// evaluated k.
    pub fn chart(&self) -> Image {
        let width = self.components.last().map_or(1, |&k| k + 1);
        let series = |values: &[f64]| {
            let mut ys = vec![f64::NAN; width];
            for (w, v) in self.components.windows(2).zip(values.windows(2)) {
                for (x, y) in ys.iter_mut().enumerate().take(w[1] + 1).skip(w[0]) {
                    let t = (x - w[0]) as f64 / (w[1] - w[0]) as f64;
                    *y = v[0] + t * (v[1] - v[0]);
                }
            }
            if let (Some(&k), Some(&v)) = (self.components.last(), values.last()) {
                ys[k] = v;
            }
            ys
        };
        crate::chart::log_lines(
            &[
                ([0.82, 0.16, 0.16], series(&self.model_generalisation_mm)),
                ([0.16, 0.31, 0.82], series(&self.pose_generalisation_mm)),
            ],
            0.1,
            100.0,
            (640, 400),
        )
    }
}
