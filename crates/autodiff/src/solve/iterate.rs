//! The iterate the least-squares solvers share: the point, its linearisation and normal
//! equations, the evaluation count, and the stopping tests every accepted step runs.

use super::{check_x0, dot, norm_inf, Callback, Progress, SolveReport, Termination};
use crate::linsolve::{LinearSolver, NormalEquations};
use crate::problem::{cost, evaluate_checked, normal_equations_checked};
use crate::{AutodiffError, LeastSquares};

/// The tolerances and callback checked after every accepted step.
pub(crate) struct Stopping<'a> {
    /// Stop when ‖g‖∞ < e_1.
    pub e_1: f64,
    /// Stop when an accepted step lowers the cost by a fraction < e_3.
    pub e_3: f64,
    /// Called at the start and after every accepted step; `false` stops.
    pub progress: &'a Callback,
}

/// The current point `x` with its gradient g = −Jᵀr, cost and normal equations (their
/// symbolic factorisation survives accepted steps).
pub(crate) struct Iterate<'a, P: ?Sized> {
    problem: &'a P,
    stopping: Stopping<'a>,
    normal: NormalEquations,
    initial_cost: f64,
    pub x: Vec<f64>,
    pub g: Vec<f64>,
    pub cost: f64,
    /// Residual evaluations so far, rejected trial points included.
    pub evaluations: usize,
}

impl<'a, P: LeastSquares + ?Sized> Iterate<'a, P> {
    /// Checks `x0` and linearises there.
    pub(crate) fn start(
        problem: &'a P,
        x0: &[f64],
        solver: LinearSolver,
        stopping: Stopping<'a>,
    ) -> Result<Self, AutodiffError> {
        check_x0(x0, problem.num_params())?;
        let mut normal = NormalEquations::new(solver, problem.num_params());
        let (g, cost) = linearise(problem, x0, &mut normal)?;
        Ok(Iterate {
            problem,
            stopping,
            normal,
            initial_cost: cost,
            x: x0.to_vec(),
            g,
            cost,
            evaluations: 1,
        })
    }

    /// Why to stop before the first step, if at all.
    pub(crate) fn stop_at_start(&self) -> Option<Termination> {
        if !self.report_progress(0, norm_inf(&self.g)) {
            Some(Termination::Interrupted)
        } else if norm_inf(&self.g) < self.stopping.e_1 {
            Some(Termination::GradientTolerance)
        } else {
            None
        }
    }

    /// Cost ½‖r‖² at a trial point (counted as an evaluation).
    pub(crate) fn trial_cost(&mut self, x: &[f64]) -> Result<f64, AutodiffError> {
        self.evaluations += 1;
        let (r, _) = evaluate_checked(self.problem, x, false)?;
        Ok(cost(&r))
    }

    /// Moves to `x` (cost `cost`, from [`Iterate::trial_cost`]) after iteration `k`
    /// accepted it; returns why to stop, if at all. As in chumpy, a step that stops on
    /// its cost (zero, or a relative decrease below e_3) is not linearised again, so the
    /// progress callback then sees a NaN gradient norm.
    pub(crate) fn accept(
        &mut self,
        x: Vec<f64>,
        cost: f64,
        k: usize,
    ) -> Result<Option<Termination>, AutodiffError> {
        let old_cost = self.cost;
        let stop = if cost == 0.0 {
            Some(Termination::ZeroCost)
        } else if (old_cost - cost) / old_cost < self.stopping.e_3 {
            Some(Termination::CostTolerance)
        } else {
            None
        };
        let gradient_norm = if stop.is_some() {
            (self.x, self.cost) = (x, cost);
            f64::NAN
        } else {
            let (g, cost) = linearise(self.problem, &x, &mut self.normal)?;
            (self.x, self.g, self.cost) = (x, g, cost);
            self.evaluations += 1;
            norm_inf(&self.g)
        };
        Ok(if !self.report_progress(k, gradient_norm) {
            Some(Termination::Interrupted)
        } else if stop.is_some() {
            stop
        } else if gradient_norm < self.stopping.e_1 {
            Some(Termination::GradientTolerance)
        } else {
            None
        })
    }

    /// Solves `(JᵀJ + diag(damp)) d = g`.
    pub(crate) fn solve(&mut self, damp: &[f64]) -> Result<Vec<f64>, AutodiffError> {
        self.normal.solve(damp, &self.g)
    }

    /// The diagonal of JᵀJ.
    pub(crate) fn gram_diagonal(&self) -> Vec<f64> {
        self.normal.gram_diagonal()
    }

    /// ‖J d‖², from JᵀJ when it is held densely (no pass over J).
    pub(crate) fn jacobian_sq_norm(&self, d: &[f64]) -> Result<f64, AutodiffError> {
        self.normal.jacobian_sq_norm(d)
    }

    /// Decrease of the Gauss–Newton model, ½‖r‖² − ½‖r + J d‖² = gᵀd − ½‖J d‖².
    pub(crate) fn predicted_decrease(&self, d: &[f64]) -> Result<f64, AutodiffError> {
        Ok(dot(&self.g, d) - 0.5 * self.jacobian_sq_norm(d)?)
    }

    /// The report of a solve that stopped after `k` iterations for `termination`.
    pub(crate) fn finish(self, k: usize, termination: Termination) -> SolveReport {
        SolveReport {
            x: self.x,
            iterations: k,
            initial_cost: self.initial_cost,
            final_cost: self.cost,
            termination,
            evaluations: self.evaluations,
        }
    }

    fn report_progress(&self, k: usize, gradient_norm: f64) -> bool {
        self.stopping.progress.call(&Progress {
            iteration: k,
            cost: self.cost,
            gradient_norm,
            x: &self.x,
        })
    }
}

/// g = −Jᵀr and the cost at `x`, with `normal` set to the new linearisation: dense
/// normal equations straight from the problem, or its (checked) Jacobian.
fn linearise<P: LeastSquares + ?Sized>(
    problem: &P,
    x: &[f64],
    normal: &mut NormalEquations,
) -> Result<(Vec<f64>, f64), AutodiffError> {
    if normal.is_dense() {
        let ne = normal_equations_checked(problem, x)?;
        normal.set_dense(ne.jtj)?;
        return Ok((ne.jtr.iter().map(|v| -v).collect(), ne.cost));
    }
    let (r, j) = evaluate_checked(problem, x, true)?;
    let j = j.ok_or_else(|| AutodiffError::invalid("evaluate", "missing jacobian"))?;
    let mut g = j.tr_mul_vec(&r)?;
    g.iter_mut().for_each(|v| *v = -*v);
    normal.set_jacobian(j);
    Ok((g, cost(&r)))
}
