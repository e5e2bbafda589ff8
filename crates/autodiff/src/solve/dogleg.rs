//! Powell's dogleg with the Gauss–Newton Hessian approximation, following chumpy's
//! `_minimize_dogleg` (Lourakis & Argyros 2005) step for step.

use super::{
    check_x0, cost_at, dot, norm, norm_inf, Callback, Linearization, Progress, SolveReport,
    Termination,
};
use crate::linsolve::{LinearSolver, NormalEquations};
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
    let n = problem.num_params();
    check_x0(x0, n)?;
    if let Some(d) = opts.delta_0 {
        if !(d > 0.0 && d.is_finite()) {
            return Err(AutodiffError::invalid(
                "DoglegOptions::delta_0",
                "must be > 0",
            ));
        }
    }
    let mut x = x0.to_vec();
    let mut lin = Linearization::at(problem, &x)?;
    let mut normal = NormalEquations::new(opts.linear_solver, n);
    normal.set_jacobian(&lin.j);
    let initial_cost = lin.cost;
    let mut evaluations = 1;
    let mut delta = opts.delta_0;
    let mut k = 0;
    let progress = |k: usize, lin: &Linearization, x: &[f64]| {
        opts.progress.call(&Progress {
            iteration: k,
            cost: lin.cost,
            gradient_norm: norm_inf(&lin.g),
            x,
        })
    };
    let report = |x: Vec<f64>, k, cost, termination, evaluations| SolveReport {
        x,
        iterations: k,
        initial_cost,
        final_cost: cost,
        termination,
        evaluations,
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
    while k < opts.max_iter {
        k += 1;
        let d_sd = cauchy_step(&lin)?;
        let mut d_gn: Option<Vec<f64>> = None;
        loop {
            let d_dl = match delta {
                Some(dl) if norm(&d_sd) >= dl => scaled(&d_sd, dl / norm(&d_sd)),
                _ => {
                    let gn = match &d_gn {
                        Some(gn) => gn,
                        None => d_gn.insert(gauss_newton_step(&mut normal, &lin, &d_sd)),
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
            if step <= opts.e_2 * norm(&x) {
                return Ok(report(
                    x,
                    k,
                    lin.cost,
                    Termination::StepTolerance,
                    evaluations,
                ));
            }
            let x_new: Vec<f64> = x.iter().zip(&d_dl).map(|(a, b)| a + b).collect();
            let new_cost = cost_at(problem, &x_new)?;
            evaluations += 1;
            let actual = lin.cost - new_cost;
            // As in chumpy, ρ keeps the sign of the actual decrease.
            let rho = if actual > 0.0 {
                let predicted = lin.predicted_decrease(&d_dl)?;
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
                x = x_new;
                let old_cost = lin.cost;
                lin = Linearization::at(problem, &x)?;
                evaluations += 1;
                normal.set_jacobian(&lin.j);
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
                if (old_cost - lin.cost) / old_cost < opts.e_3 {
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
            }
            let dl = update_radius(rho, delta.unwrap_or(step), step);
            delta = Some(dl);
            if dl <= opts.e_2 * norm(&x) {
                let t = Termination::TrustRegionCollapsed;
                return Ok(report(x, k, lin.cost, t, evaluations));
            }
            if improved {
                break;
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

/// Steepest-descent minimiser of the Gauss–Newton model: (‖g‖² / ‖J g‖²) g.
fn cauchy_step(lin: &Linearization) -> Result<Vec<f64>, AutodiffError> {
    let jg = lin.j.mul_vec(&lin.g)?;
    let jg2 = dot(&jg, &jg);
    let alpha = if jg2 > 0.0 {
        dot(&lin.g, &lin.g) / jg2
    } else {
        0.0
    };
    Ok(scaled(&lin.g, alpha))
}

/// Solves JᵀJ d = g; if singular, retries with growing diagonal damping and finally
/// falls back to the Cauchy step (chumpy falls back to a least-squares solve).
fn gauss_newton_step(normal: &mut NormalEquations, lin: &Linearization, d_sd: &[f64]) -> Vec<f64> {
    let diag = normal.gram_diagonal(&lin.j);
    let scale = diag
        .iter()
        .fold(0.0f64, |m, v| m.max(*v))
        .max(f64::MIN_POSITIVE);
    let mut damp = vec![0.0; diag.len()];
    for mu in [0.0, 1e-12, 1e-9, 1e-6] {
        damp.iter_mut().for_each(|d| *d = mu * scale);
        if let Ok(d) = normal.solve(&lin.j, &damp, &lin.g) {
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
