//! L-BFGS for scalar objectives f(x) given a gradient callback, with a weak-Wolfe
//! bisection line search (Lewis & Overton).

use super::{check_x0, dot, norm, norm_inf, Callback, Progress, SolveReport, Termination};
use crate::error::{check_finite, check_len};
use crate::problem::{cost, evaluate_checked};
use crate::{AutodiffError, LeastSquares};
use std::collections::VecDeque;

/// Options of [`lbfgs`].
#[derive(Clone, Debug)]
pub struct LbfgsOptions {
    /// Maximum iterations (default 500).
    pub max_iter: usize,
    /// History length m (default 10).
    pub memory: usize,
    /// Stop when ‖∇f‖∞ < e_1 (default 1e-10).
    pub e_1: f64,
    /// Stop when the step is ≤ e_2·‖x‖ (default 1e-15).
    pub e_2: f64,
    /// Stop when |Δf| / max(|f|, 1) < e_3 (default 0: off).
    pub e_3: f64,
    /// Maximum function evaluations per line search (default 40).
    pub max_line_search: usize,
    /// Called at the start and after every iteration.
    pub progress: Callback,
}

impl Default for LbfgsOptions {
    fn default() -> Self {
        LbfgsOptions {
            max_iter: 500,
            memory: 10,
            e_1: 1e-10,
            e_2: 1e-15,
            e_3: 0.0,
            max_line_search: 40,
            progress: Callback::default(),
        }
    }
}

/// Minimises `f` from `x0`. `f(x, grad)` returns f(x) and writes ∇f(x) into `grad`.
pub fn lbfgs<F>(mut f: F, x0: &[f64], opts: &LbfgsOptions) -> Result<SolveReport, AutodiffError>
where
    F: FnMut(&[f64], &mut [f64]) -> Result<f64, AutodiffError>,
{
    let n = x0.len();
    check_x0(x0, n)?;
    let mut evaluations = 0;
    let mut eval = |x: &[f64], g: &mut [f64]| -> Result<f64, AutodiffError> {
        evaluations += 1;
        let v = f(x, g)?;
        check_finite("objective", &[v])?;
        check_finite("gradient", g)?;
        Ok(v)
    };
    let mut x = x0.to_vec();
    let mut g = vec![0.0; n];
    let mut fx = eval(&x, &mut g)?;
    let initial_cost = fx;
    let mut history: VecDeque<(Vec<f64>, Vec<f64>, f64)> = VecDeque::new();
    let mut k = 0;
    let keep_going = |k, fx, g: &[f64], x: &[f64]| {
        opts.progress.call(&Progress {
            iteration: k,
            cost: fx,
            gradient_norm: norm_inf(g),
            x,
        })
    };
    let termination = 'outer: {
        if !keep_going(0, fx, &g, &x) {
            break 'outer Termination::Interrupted;
        }
        while k < opts.max_iter {
            if norm_inf(&g) < opts.e_1 {
                break 'outer Termination::GradientTolerance;
            }
            k += 1;
            let mut d = two_loop(&g, &history);
            if dot(&d, &g) >= 0.0 {
                // Curvature information went bad: restart from steepest descent.
                history.clear();
                d = g.iter().map(|v| -v).collect();
            }
            let Some((t, f_new, g_new)) =
                line_search(&mut eval, &x, fx, &g, &d, opts.max_line_search)?
            else {
                break 'outer Termination::LineSearchFailed;
            };
            let s: Vec<f64> = d.iter().map(|v| t * v).collect();
            let x_new: Vec<f64> = x.iter().zip(&s).map(|(a, b)| a + b).collect();
            let y: Vec<f64> = g_new.iter().zip(&g).map(|(a, b)| a - b).collect();
            let sy = dot(&s, &y);
            if sy > 1e-16 * norm(&s) * norm(&y) {
                if history.len() == opts.memory.max(1) {
                    history.pop_front();
                }
                history.push_back((s.clone(), y, 1.0 / sy));
            }
            let df = fx - f_new;
            x = x_new;
            fx = f_new;
            g = g_new;
            if !keep_going(k, fx, &g, &x) {
                break 'outer Termination::Interrupted;
            }
            if norm(&s) <= opts.e_2 * norm(&x) {
                break 'outer Termination::StepTolerance;
            }
            if df.abs() / fx.abs().max(1.0) < opts.e_3 {
                break 'outer Termination::CostTolerance;
            }
        }
        if norm_inf(&g) < opts.e_1 {
            Termination::GradientTolerance
        } else {
            Termination::MaxIterations
        }
    };
    Ok(SolveReport {
        x,
        iterations: k,
        initial_cost,
        final_cost: fx,
        termination,
        evaluations,
    })
}

/// The L-BFGS direction −H g by the two-loop recursion.
fn two_loop(g: &[f64], history: &VecDeque<(Vec<f64>, Vec<f64>, f64)>) -> Vec<f64> {
    let mut q: Vec<f64> = g.iter().map(|v| -v).collect();
    let mut alphas = Vec::with_capacity(history.len());
    for (s, y, rho) in history.iter().rev() {
        let a = rho * dot(s, &q);
        q.iter_mut().zip(y).for_each(|(qi, yi)| *qi -= a * yi);
        alphas.push(a);
    }
    if let Some((s, y, _)) = history.back() {
        let gamma = dot(s, y) / dot(y, y);
        q.iter_mut().for_each(|v| *v *= gamma);
    }
    for ((s, y, rho), a) in history.iter().zip(alphas.iter().rev()) {
        let b = rho * dot(y, &q);
        q.iter_mut().zip(s).for_each(|(qi, si)| *qi += (a - b) * si);
    }
    q
}

type Eval<'a> = dyn FnMut(&[f64], &mut [f64]) -> Result<f64, AutodiffError> + 'a;

/// Weak-Wolfe line search by bracketing and bisection; `None` if no step satisfies
/// both conditions within `max_evals` evaluations.
fn line_search(
    eval: &mut Eval<'_>,
    x: &[f64],
    fx: f64,
    g: &[f64],
    d: &[f64],
    max_evals: usize,
) -> Result<Option<(f64, f64, Vec<f64>)>, AutodiffError> {
    const C1: f64 = 1e-4;
    const C2: f64 = 0.9;
    let slope = dot(g, d);
    let (mut lo, mut hi) = (0.0, f64::INFINITY);
    let mut t = if slope.abs() > 0.0 && norm(d) > 0.0 {
        1.0
    } else {
        return Ok(None);
    };
    let mut xt = vec![0.0; x.len()];
    let mut gt = vec![0.0; x.len()];
    for _ in 0..max_evals {
        xt.iter_mut()
            .zip(x.iter().zip(d))
            .for_each(|(xi, (a, b))| *xi = a + t * b);
        // A step into a region where f is undefined counts as too long.
        let ft = match eval(&xt, &mut gt) {
            Ok(v) => v,
            Err(AutodiffError::NonFinite { .. }) => f64::INFINITY,
            Err(e) => return Err(e),
        };
        if ft > fx + C1 * t * slope {
            hi = t;
        } else if dot(&gt, d) < C2 * slope {
            lo = t;
        } else {
            return Ok(Some((t, ft, gt)));
        }
        t = if hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            2.0 * lo
        };
    }
    Ok(None)
}

/// The scalar objective ½‖r(x)‖² of a least-squares problem with its gradient Jᵀr,
/// accumulated by a transpose product (no dense Jacobian), for use with [`lbfgs`].
pub fn least_squares_objective<P: LeastSquares + ?Sized>(
    problem: &P,
) -> impl FnMut(&[f64], &mut [f64]) -> Result<f64, AutodiffError> + '_ {
    move |x, grad| {
        check_len("gradient buffer", problem.num_params(), grad.len())?;
        let (r, j) = evaluate_checked(problem, x, true)?;
        let j = j.ok_or_else(|| AutodiffError::invalid("evaluate", "missing jacobian"))?;
        grad.copy_from_slice(&j.tr_mul_vec(&r)?);
        Ok(cost(&r))
    }
}
