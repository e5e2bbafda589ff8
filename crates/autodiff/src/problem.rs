//! `LeastSquares`: the residual-vector interface every solver minimises (cost = ½‖r‖²).

use crate::error::{check_finite, check_len};
use crate::{AutodiffError, Csr, Node};

/// A nonlinear least-squares problem: residuals `r(x)` and their Jacobian `∂r/∂x`.
pub trait LeastSquares {
    /// Number of parameters (length of `x`).
    fn num_params(&self) -> usize;
    /// Number of residuals (length of `r`).
    fn num_residuals(&self) -> usize;
    /// Residuals at `x` and, when `jacobian` is true, the `num_residuals × num_params`
    /// Jacobian.
    fn evaluate(&self, x: &[f64], jacobian: bool)
        -> Result<(Vec<f64>, Option<Csr>), AutodiffError>;
}

/// Wraps a [`Node`] as a least-squares problem whose residuals are its outputs.
pub struct NodeResiduals<N>(pub N);

impl<N: Node> LeastSquares for NodeResiduals<N> {
    fn num_params(&self) -> usize {
        self.0.input_len()
    }
    fn num_residuals(&self) -> usize {
        self.0.output_len()
    }
    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        self.0.eval(x, jacobian)
    }
}

/// Evaluates `problem` and checks the result: lengths and shapes as declared, every
/// value finite, Jacobian present when asked for. Solvers call this, never `evaluate`.
pub fn evaluate_checked<P: LeastSquares + ?Sized>(
    problem: &P,
    x: &[f64],
    jacobian: bool,
) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
    let (r, j) = problem.evaluate(x, jacobian)?;
    check_len("residuals", problem.num_residuals(), r.len())?;
    check_finite("residuals", &r)?;
    if let Some(j) = &j {
        if (j.nrows, j.ncols) != (problem.num_residuals(), problem.num_params()) {
            return Err(AutodiffError::shape(
                "jacobian",
                format!("{}x{}", problem.num_residuals(), problem.num_params()),
                format!("{}x{}", j.nrows, j.ncols),
            ));
        }
        check_finite("jacobian", &j.values)?;
    } else if jacobian {
        return Err(AutodiffError::invalid(
            "LeastSquares::evaluate",
            "jacobian requested but not returned",
        ));
    }
    Ok((r, j))
}

/// Cost ½‖r‖².
pub fn cost(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}
