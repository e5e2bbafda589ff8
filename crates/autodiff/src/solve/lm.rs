//! Levenberg–Marquardt with Marquardt's diagonal scaling and Nielsen's damping update.

use super::iterate::{Iterate, Stopping};
use super::{norm, Callback, SolveReport, Termination};
use crate::linsolve::LinearSolver;
use crate::{AutodiffError, LeastSquares};

/// Damping above this means no step can reduce the cost any more.
const MAX_DAMPING: f64 = 1e32;

/// Options of [`levenberg_marquardt`]; tolerances mean the same as in
/// [`super::DoglegOptions`].
#[derive(Clone, Debug)]
pub struct LmOptions {
    /// Maximum outer iterations (default 200).
    pub max_iter: usize,
    /// Stop when ‖Jᵀr‖∞ < e_1 (default 1e-15).
    pub e_1: f64,
    /// Stop when the step is ≤ e_2·‖x‖ (default 1e-15).
    pub e_2: f64,
    /// Stop when an accepted step lowers the cost by a fraction < e_3 (default 0: off).
    pub e_3: f64,
    /// Initial damping λ in (JᵀJ + λ diag(JᵀJ)) d = −Jᵀr (default 1e-3).
    pub tau: f64,
    /// How the normal equations are solved.
    pub linear_solver: LinearSolver,
    /// Called at the start and after every accepted step.
    pub progress: Callback,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iter: 200,
            e_1: 1e-15,
            e_2: 1e-15,
            e_3: 0.0,
            tau: 1e-3,
            linear_solver: LinearSolver::Auto,
            progress: Callback::default(),
        }
    }
}

/// Minimises ½‖r(x)‖² from `x0`: steps solve (JᵀJ + λ D) d = −Jᵀr with
/// D = diag(JᵀJ) (floored to stay positive definite).
pub fn levenberg_marquardt<P: LeastSquares + ?Sized>(
    problem: &P,
    x0: &[f64],
    opts: &LmOptions,
) -> Result<SolveReport, AutodiffError> {
    let stopping = Stopping {
        e_1: opts.e_1,
        e_3: opts.e_3,
        progress: &opts.progress,
    };
    let mut it = Iterate::start(problem, x0, opts.linear_solver, stopping)?;
    if let Some(t) = it.stop_at_start() {
        return Ok(it.finish(0, t));
    }
    let mut diag = scaling(&it.gram_diagonal());
    let mut lambda = opts.tau;
    let mut nu = 2.0;
    for k in 1..=opts.max_iter {
        loop {
            let damp: Vec<f64> = diag.iter().map(|d| lambda * d).collect();
            let step = it.solve(&damp);
            let Ok(d) = step else {
                // Not positive definite at this damping: damp harder.
                lambda *= nu;
                nu *= 2.0;
                if lambda > MAX_DAMPING {
                    step?;
                }
                continue;
            };
            if norm(&d) <= opts.e_2 * norm(&it.x) {
                return Ok(it.finish(k, Termination::StepTolerance));
            }
            let x_new: Vec<f64> = it.x.iter().zip(&d).map(|(a, b)| a + b).collect();
            let trial = it.trial_cost(&x_new)?;
            let actual = it.cost - trial;
            if actual > 0.0 {
                let predicted = it.predicted_decrease(&d)?;
                let rho = if predicted > 0.0 {
                    actual / predicted
                } else {
                    1.0
                };
                lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                nu = 2.0;
                if let Some(t) = it.accept(x_new, trial, k)? {
                    return Ok(it.finish(k, t));
                }
                diag = scaling(&it.gram_diagonal());
                break;
            }
            lambda *= nu;
            nu *= 2.0;
            if lambda > MAX_DAMPING {
                return Ok(it.finish(k, Termination::TrustRegionCollapsed));
            }
        }
    }
    Ok(it.finish(opts.max_iter, Termination::MaxIterations))
}

/// Marquardt's scaling diag(JᵀJ), clamped like Ceres to [1e-6, 1e32] so zero columns
/// still get damped.
fn scaling(gram_diag: &[f64]) -> Vec<f64> {
    gram_diag.iter().map(|d| d.clamp(1e-6, 1e32)).collect()
}
