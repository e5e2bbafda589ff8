//! Levenberg–Marquardt with Marquardt's diagonal scaling and Nielsen's damping update.

use super::{
    check_x0, cost_at, norm, norm_inf, Callback, Linearization, Progress, SolveReport, Termination,
};
use crate::linsolve::{LinearSolver, NormalEquations};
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
    let n = problem.num_params();
    check_x0(x0, n)?;
    let mut x = x0.to_vec();
    let mut lin = Linearization::at(problem, &x)?;
    let mut normal = NormalEquations::new(opts.linear_solver, n);
    normal.set_jacobian(&lin.j);
    let initial_cost = lin.cost;
    let mut evaluations = 1;
    let report = |x: Vec<f64>, k, cost, termination, evaluations| SolveReport {
        x,
        iterations: k,
        initial_cost,
        final_cost: cost,
        termination,
        evaluations,
    };
    let progress = |k: usize, lin: &Linearization, x: &[f64]| {
        opts.progress.call(&Progress {
            iteration: k,
            cost: lin.cost,
            gradient_norm: norm_inf(&lin.g),
            x,
        })
    };
    if !progress(0, &lin, &x) {
        return Ok(report(
            x,
            0,
            lin.cost,
            Termination::Interrupted,
            evaluations,
        ));
    }
    if norm_inf(&lin.g) < opts.e_1 {
        return Ok(report(
            x,
            0,
            lin.cost,
            Termination::GradientTolerance,
            evaluations,
        ));
    }
    let mut diag = scaling(&normal.gram_diagonal(&lin.j));
    let mut lambda = opts.tau;
    let mut nu = 2.0;
    let mut k = 0;
    while k < opts.max_iter {
        k += 1;
        loop {
            let damp: Vec<f64> = diag.iter().map(|d| lambda * d).collect();
            let step = normal.solve(&lin.j, &damp, &lin.g);
            let Ok(d) = step else {
                // Not positive definite at this damping: damp harder.
                lambda *= nu;
                nu *= 2.0;
                if lambda > MAX_DAMPING {
                    step?;
                }
                continue;
            };
            if norm(&d) <= opts.e_2 * norm(&x) {
                return Ok(report(
                    x,
                    k,
                    lin.cost,
                    Termination::StepTolerance,
                    evaluations,
                ));
            }
            let x_new: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + b).collect();
            let new_cost = cost_at(problem, &x_new)?;
            evaluations += 1;
            let predicted = lin.predicted_decrease(&d)?;
            let actual = lin.cost - new_cost;
            if actual > 0.0 {
                let rho = if predicted > 0.0 {
                    actual / predicted
                } else {
                    1.0
                };
                lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                nu = 2.0;
                x = x_new;
                let old_cost = lin.cost;
                lin = Linearization::at(problem, &x)?;
                evaluations += 1;
                normal.set_jacobian(&lin.j);
                diag = scaling(&normal.gram_diagonal(&lin.j));
                if !progress(k, &lin, &x) {
                    return Ok(report(
                        x,
                        k,
                        lin.cost,
                        Termination::Interrupted,
                        evaluations,
                    ));
                }
                if lin.cost == 0.0 {
                    return Ok(report(x, k, lin.cost, Termination::ZeroCost, evaluations));
                }
                if actual / old_cost < opts.e_3 {
                    return Ok(report(
                        x,
                        k,
                        lin.cost,
                        Termination::CostTolerance,
                        evaluations,
                    ));
                }
                if norm_inf(&lin.g) < opts.e_1 {
                    return Ok(report(
                        x,
                        k,
                        lin.cost,
                        Termination::GradientTolerance,
                        evaluations,
                    ));
                }
                break;
            }
            lambda *= nu;
            nu *= 2.0;
            if lambda > MAX_DAMPING {
                let t = Termination::TrustRegionCollapsed;
                return Ok(report(x, k, lin.cost, t, evaluations));
            }
        }
    }
    Ok(report(
        x,
        k,
        lin.cost,
        Termination::MaxIterations,
        evaluations,
    ))
}

/// Marquardt's scaling diag(JᵀJ), clamped like Ceres to [1e-6, 1e32] so zero columns
/// still get damped.
fn scaling(gram_diag: &[f64]) -> Vec<f64> {
    gram_diag.iter().map(|d| d.clamp(1e-6, 1e32)).collect()
}
