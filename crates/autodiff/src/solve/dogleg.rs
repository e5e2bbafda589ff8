//! Powell's dogleg with the Gauss–Newton Hessian approximation, following chumpy's
//! `_minimize_dogleg` (Lourakis & Argyros 2005) step for step.

use super::iterate::{Iterate, Stopping};
use super::{dot, norm, Callback, SolveReport, Termination};
use crate::linsolve::LinearSolver;
use crate::{AutodiffError, LeastSquares};

/// Options of [`dogleg`]; names and defaults follow chumpy.
#[derive(Clone, Debug)]
pub struct DoglegOptions {
    /// Maximum outer iterations (chumpy `maxiter`, default 200).
    pub max_iter: usize,
    /// Stop when ‖Jᵀr‖∞ < e_1 (default 1e-15).
    pub e_1: f64,
    /// Stop when the step, or the trust radius, is ≤ e_2·‖x‖ (default 1e-15).
    pub e_2: f64,
    /// Stop when an accepted step lowers ‖r‖² by a fraction < e_3 (default 0: off).
    pub e_3: f64,
    /// Initial trust radius; `None` (chumpy's default) takes the first Gauss–Newton
    /// step in full and uses its length.
    pub delta_0: Option<f64>,
    /// How the normal equations are solved.
    pub linear_solver: LinearSolver,
    /// Called at the start and after every accepted step.
    pub progress: Callback,
}

impl Default for DoglegOptions {
    fn default() -> Self {
        DoglegOptions {
            max_iter: 200,
            e_1: 1e-15,
            e_2: 1e-15,
            e_3: 0.0,
            delta_0: None,
            linear_solver: LinearSolver::Auto,
            progress: Callback::default(),
        }
    }
}

/// Minimises ½‖r(x)‖² from `x0` with Powell's dogleg.
///
/// Errors are reserved for bad input (shapes, NaN/inf in `x0`, residuals or Jacobian)
/// and failing evaluations; running out of iterations is [`Termination::MaxIterations`].
/// A singular Gauss–Newton system is regularised, falling back to the Cauchy step.
pub fn dogleg<P: LeastSquares + ?Sized>(
    problem: &P,
    x0: &[f64],
    opts: &DoglegOptions,
) -> Result<SolveReport, AutodiffError> {
    if let Some(d) = opts.delta_0 {
        if !(d > 0.0 && d.is_finite()) {
            return Err(AutodiffError::invalid(
                "DoglegOptions::delta_0",
                "must be > 0",
            ));
        }
    }
    let stopping = Stopping {
        e_1: opts.e_1,
        e_3: opts.e_3,
        progress: &opts.progress,
    };
    let mut it = Iterate::start(problem, x0, opts.linear_solver, stopping)?;
    if let Some(t) = it.stop_at_start() {
        return Ok(it.finish(0, t));
    }
    let mut delta = opts.delta_0;
    for k in 1..=opts.max_iter {
        let d_sd = cauchy_step(&it)?;
        let mut d_gn: Option<Vec<f64>> = None;
        loop {
            let d_dl = match delta {
                Some(dl) if norm(&d_sd) >= dl => scaled(&d_sd, dl / norm(&d_sd)),
                _ => {
                    let gn = match &d_gn {
                        Some(gn) => gn,
                        None => d_gn.insert(gauss_newton_step(&mut it, &d_sd)),
                    };
                    match delta {
                        Some(dl) if norm(gn) > dl => blend(&d_sd, gn, dl),
                        _ => {
                            delta.get_or_insert(norm(gn));
                            gn.clone()
                        }
                    }
                }
            };
            let step = norm(&d_dl);
            if step <= opts.e_2 * norm(&it.x) {
                return Ok(it.finish(k, Termination::StepTolerance));
            }
            let x_new: Vec<f64> = it.x.iter().zip(&d_dl).map(|(a, b)| a + b).collect();
            let trial = it.trial_cost(&x_new)?;
            let actual = it.cost - trial;
            // As in chumpy, ρ keeps the sign of the actual decrease.
            let rho = if actual > 0.0 {
                let predicted = it.predicted_decrease(&d_dl)?;
                if predicted > 0.0 {
                    actual / predicted
                } else {
                    1.0
                }
            } else {
                actual
            };
            let improved = rho > 0.0;
            if improved {
                if let Some(t) = it.accept(x_new, trial, k)? {
                    return Ok(it.finish(k, t));
                }
            }
            let dl = update_radius(rho, delta.unwrap_or(step), step);
            delta = Some(dl);
            if dl <= opts.e_2 * norm(&it.x) {
                return Ok(it.finish(k, Termination::TrustRegionCollapsed));
            }
            if improved {
                break;
            }
        }
    }
    Ok(it.finish(opts.max_iter, Termination::MaxIterations))
}

/// Steepest-descent minimiser of the Gauss–Newton model: (‖g‖² / ‖J g‖²) g.
fn cauchy_step<P: LeastSquares + ?Sized>(it: &Iterate<P>) -> Result<Vec<f64>, AutodiffError> {
    let jg2 = it.jacobian_sq_norm(&it.g)?;
    let alpha = if jg2 > 0.0 {
        dot(&it.g, &it.g) / jg2
    } else {
        0.0
    };
    Ok(scaled(&it.g, alpha))
}

/// Solves JᵀJ d = g; if singular, retries with growing diagonal damping and finally
/// falls back to the Cauchy step (chumpy falls back to a least-squares solve).
fn gauss_newton_step<P: LeastSquares + ?Sized>(it: &mut Iterate<P>, d_sd: &[f64]) -> Vec<f64> {
    let diag = it.gram_diagonal();
    let scale = diag
        .iter()
        .fold(0.0f64, |m, v| m.max(*v))
        .max(f64::MIN_POSITIVE);
    let mut damp = vec![0.0; diag.len()];
    for mu in [0.0, 1e-12, 1e-9, 1e-6] {
        damp.iter_mut().for_each(|d| *d = mu * scale);
        if let Ok(d) = it.solve(&damp) {
            return d;
        }
    }
    d_sd.to_vec()
}

/// The point where the segment d_sd → d_gn leaves the trust region of radius `delta`
/// (chumpy's β formula).
fn blend(d_sd: &[f64], d_gn: &[f64], delta: f64) -> Vec<f64> {
    let diff: Vec<f64> = d_gn.iter().zip(d_sd).map(|(a, b)| a - b).collect();
    let sd2 = dot(d_sd, d_sd);
    let d2 = delta * delta;
    let disc = dot(&diff, &diff) * d2 + dot(d_gn, d_sd).powi(2) - dot(d_gn, d_gn) * sd2;
    let beta = (d2 - sd2) / (dot(&diff, d_sd) + disc.max(0.0).sqrt());
    d_sd.iter()
        .zip(&diff)
        .map(|(s, df)| s + beta * df)
        .collect()
}

/// chumpy's `updateRadius`: grow on very good agreement, shrink on poor.
fn update_radius(rho: f64, delta: f64, step: f64) -> f64 {
    if rho > 0.9 {
        delta.max(2.5 * step)
    } else if rho < 0.05 {
        delta * 0.25
    } else {
        delta
    }
}

fn scaled(v: &[f64], s: f64) -> Vec<f64> {
    v.iter().map(|x| x * s).collect()
}
