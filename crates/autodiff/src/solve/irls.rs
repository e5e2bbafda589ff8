//! Robust least squares by iteratively reweighted least squares (IRLS).
//!
//! Each outer round freezes the weights wᵦ = ρ′(‖r_b‖²) at the current point and
//! minimises ½ Σ wᵦ ‖r_b‖² with [`dogleg`]; a fixed point is a stationary point of the
//! robust cost ½ Σ ρ(‖r_b‖²).

use super::{check_x0, dogleg, norm, DoglegOptions, SolveReport, Termination};
use crate::loss::RobustLoss;
use crate::problem::evaluate_checked;
use crate::{AutodiffError, Csr, LeastSquares};

/// Options of [`irls`].
#[derive(Clone, Debug)]
pub struct IrlsOptions {
    /// The loss applied to each block.
    pub loss: RobustLoss,
    /// Residuals per block (e.g. 3 for a 3D point distance); must divide the count.
    pub block_size: usize,
    /// Maximum reweighting rounds (default 20).
    pub max_rounds: usize,
    /// Stop when a round moves x by ≤ tol·(‖x‖ + tol) (default 1e-10).
    pub tol: f64,
    /// Options of the inner dogleg solves.
    pub inner: DoglegOptions,
}

impl Default for IrlsOptions {
    fn default() -> Self {
        IrlsOptions {
            loss: RobustLoss::Huber { delta: 1.0 },
            block_size: 1,
            max_rounds: 20,
            tol: 1e-10,
            inner: DoglegOptions::default(),
        }
    }
}

/// The robust cost ½ Σ_b ρ(‖r_b‖²) of residuals `r`.
pub fn robust_cost(r: &[f64], loss: RobustLoss, block_size: usize) -> f64 {
    0.5 * r
        .chunks(block_size.max(1))
        .map(|b| loss.rho(b.iter().map(|v| v * v).sum()))
        .sum::<f64>()
}

/// The problem with residual rows scaled by fixed √wᵦ.
struct Weighted<'a, P: ?Sized> {
    problem: &'a P,
    sqrt_w: Vec<f64>,
}

impl<P: LeastSquares + ?Sized> LeastSquares for Weighted<'_, P> {
    fn num_params(&self) -> usize {
        self.problem.num_params()
    }
    fn num_residuals(&self) -> usize {
        self.problem.num_residuals()
    }
    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let (mut r, mut j) = self.problem.evaluate(x, jacobian)?;
        crate::error::check_len("weighted residuals", self.sqrt_w.len(), r.len())?;
        r.iter_mut().zip(&self.sqrt_w).for_each(|(v, w)| *v *= w);
        if let Some(j) = &mut j {
            j.scale_rows(&self.sqrt_w)?;
        }
        Ok((r, j))
    }
}

/// Minimises the robust cost ½ Σ_b ρ(‖r_b‖²) from `x0`. The report's costs are robust
/// costs and `iterations` counts inner dogleg iterations over all rounds.
pub fn irls<P: LeastSquares + ?Sized>(
    problem: &P,
    x0: &[f64],
    opts: &IrlsOptions,
) -> Result<SolveReport, AutodiffError> {
    check_x0(x0, problem.num_params())?;
    opts.loss.validate()?;
    let bs = opts.block_size;
    let m = problem.num_residuals();
    if bs == 0 || !m.is_multiple_of(bs) {
        return Err(AutodiffError::invalid(
            "IrlsOptions::block_size",
            format!("{bs} does not divide {m} residuals"),
        ));
    }
    let mut x = x0.to_vec();
    let (mut r, _) = evaluate_checked(problem, &x, false)?;
    let initial_cost = robust_cost(&r, opts.loss, bs);
    let (mut iterations, mut evaluations) = (0, 1);
    let mut termination = Termination::MaxIterations;
    for _ in 0..opts.max_rounds {
        let sqrt_w = r
            .chunks(bs)
            .flat_map(|b| {
                let w = opts.loss.weight(b.iter().map(|v| v * v).sum()).sqrt();
                std::iter::repeat_n(w, b.len())
            })
            .collect();
        let weighted = Weighted { problem, sqrt_w };
        let inner = dogleg(&weighted, &x, &opts.inner)?;
        iterations += inner.iterations;
        evaluations += inner.evaluations + 1;
        let moved: f64 = norm(
            &inner
                .x
                .iter()
                .zip(&x)
                .map(|(a, b)| a - b)
                .collect::<Vec<_>>(),
        );
        x = inner.x;
        r = evaluate_checked(problem, &x, false)?.0;
        if inner.termination == Termination::Interrupted {
            termination = Termination::Interrupted;
            break;
        }
        if moved <= opts.tol * (norm(&x) + opts.tol) {
            termination = Termination::StepTolerance;
            break;
        }
    }
    Ok(SolveReport {
        final_cost: robust_cost(&r, opts.loss, bs),
        x,
        iterations,
        initial_cost,
        termination,
        evaluations,
    })
}
