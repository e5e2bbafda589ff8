//! `LeastSquares`: the residual-vector interface every solver minimises (cost = ½‖r‖²).

use crate::error::{check_finite, check_len};
use crate::{AutodiffError, Csr, DenseNormal, Node};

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

    /// Cost, JᵀJ and Jᵀr at `x`, for the dense solvers of problems with few parameters.
    /// The default sums them from [`LeastSquares::evaluate`]'s Jacobian; problems that
    /// can evaluate residual blocks in parallel override it and never store J.
    fn normal_equations(&self, x: &[f64]) -> Result<DenseNormal, AutodiffError> {
        let (r, j) = evaluate_checked(self, x, true)?;
        let j = j.ok_or_else(|| AutodiffError::invalid("evaluate", "missing jacobian"))?;
        DenseNormal::from_jacobian(&r, &j)
    }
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

/// [`LeastSquares::normal_equations`] checked like [`evaluate_checked`]: sizes as
/// declared and every value finite (non-finite residuals show as a non-finite cost).
pub fn normal_equations_checked<P: LeastSquares + ?Sized>(
    problem: &P,
    x: &[f64],
) -> Result<DenseNormal, AutodiffError> {
    let ne = problem.normal_equations(x)?;
    let n = problem.num_params();
    check_len("normal equations size", n, ne.n)?;
    check_len("normal equations JᵀJ", n * n, ne.jtj.len())?;
    check_len("normal equations Jᵀr", n, ne.jtr.len())?;
    check_finite("residuals (cost)", &[ne.cost])?;
    check_finite("JᵀJ", &ne.jtj)?;
    check_finite("Jᵀr", &ne.jtr)?;
    Ok(ne)
}

/// Cost ½‖r‖².
pub fn cost(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}
