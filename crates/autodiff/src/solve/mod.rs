//! Nonlinear least-squares solvers, with shared options and reports.
//!
//! [`dogleg`] is Powell's dogleg with the Gauss–Newton Hessian (chumpy's `minimize`
//! with `method='dogleg'`, options `e_1, e_2, e_3, delta_0, max_iter`);
//! [`levenberg_marquardt`] the damped alternative.

mod dogleg;
mod iterate;
mod lm;

pub use dogleg::{dogleg, DoglegOptions};
pub use lm::{levenberg_marquardt, LmOptions};

use std::fmt;
use std::sync::Arc;

/// What a progress callback sees after every accepted step (and once at the start).
#[derive(Clone, Copy, Debug)]
pub struct Progress<'a> {
    /// Outer iterations completed so far.
    pub iteration: usize,
    /// Current cost ½‖r‖².
    pub cost: f64,
    /// ‖g‖∞ of the current gradient; NaN at a final point that stopped on its cost
    /// (zero or below e_3) and so was not linearised again.
    pub gradient_norm: f64,
    /// Current parameters.
    pub x: &'a [f64],
}

/// A progress callback: return `false` to stop (reported as [`Termination::Interrupted`]).
pub type ProgressFn = Arc<dyn Fn(&Progress<'_>) -> bool + Send + Sync>;

/// Why a solver stopped. Non-convergence is a reason, not an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// ‖g‖∞ < e_1.
    GradientTolerance,
    /// Step length ≤ e_2·‖x‖.
    StepTolerance,
    /// Trust region radius shrank below e_2·‖x‖ (dogleg) or damping overflowed (LM).
    TrustRegionCollapsed,
    /// Relative cost decrease of an accepted step below e_3.
    CostTolerance,
    /// The cost reached exactly zero.
    ZeroCost,
    /// `max_iter` iterations were used up without meeting a tolerance.
    MaxIterations,
    /// The progress callback asked to stop.
    Interrupted,
}

impl Termination {
    /// True for the reasons that mean a (local) minimum was reached.
    pub fn converged(self) -> bool {
        matches!(
            self,
            Termination::GradientTolerance
                | Termination::StepTolerance
                | Termination::CostTolerance
                | Termination::ZeroCost
                | Termination::TrustRegionCollapsed
        )
    }
}

/// Result of a solve.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveReport {
    /// Final parameters (the best point found).
    pub x: Vec<f64>,
    /// Outer iterations performed.
    pub iterations: usize,
    /// Cost at `x0`.
    pub initial_cost: f64,
    /// Cost at `x`.
    pub final_cost: f64,
    /// Why the solver stopped.
    pub termination: Termination,
    /// Residual evaluations, including those of rejected steps.
    pub evaluations: usize,
}

/// Wraps an optional callback so option structs can derive `Debug` and `Clone`.
#[derive(Clone, Default)]
pub struct Callback(pub Option<ProgressFn>);

impl Callback {
    /// A callback from a closure.
    pub fn new(f: impl Fn(&Progress<'_>) -> bool + Send + Sync + 'static) -> Self {
        Callback(Some(Arc::new(f)))
    }

    /// Calls the callback (if any); `true` means keep going.
    pub(crate) fn call(&self, p: &Progress<'_>) -> bool {
        self.0.as_ref().is_none_or(|f| f(p))
    }
}

impl fmt::Debug for Callback {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(if self.0.is_some() {
            "Callback(Some)"
        } else {
            "Callback(None)"
        })
    }
}

/// Checks the starting point: length `n` and finite.
pub(crate) fn check_x0(x0: &[f64], n: usize) -> Result<(), crate::AutodiffError> {
    crate::error::check_len("x0", n, x0.len())?;
    crate::error::check_finite("x0", x0)
}

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

pub(crate) fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
