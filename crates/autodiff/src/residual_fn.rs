//! `ResidualFn`: write residuals once, generic over [`Scalar`], and get a
//! [`LeastSquares`] problem whose Jacobian comes from forward-mode dual numbers
//! (Ceres' `DynamicAutoDiffCostFunction`).

use crate::{AutodiffError, Csr, DynJet, LeastSquares, Scalar};

/// Residuals r(x) written generically so they can be evaluated with [`DynJet`]s.
pub trait ResidualFn {
    /// Length of x.
    fn num_params(&self) -> usize;
    /// Length of r.
    fn num_residuals(&self) -> usize;
    /// r(x).
    fn residuals<S: Scalar>(&self, x: &[S]) -> Vec<S>;
}

/// A [`LeastSquares`] problem from a [`ResidualFn`]; the Jacobian is dense (one
/// [`DynJet`] pass), so this suits problems with few parameters.
pub struct AutoDiff<F>(pub F);

impl<F: ResidualFn> LeastSquares for AutoDiff<F> {
    fn num_params(&self) -> usize {
        self.0.num_params()
    }
    fn num_residuals(&self) -> usize {
        self.0.num_residuals()
    }
    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        crate::error::check_len("AutoDiff x", self.0.num_params(), x.len())?;
        if !jacobian {
            return Ok((self.0.residuals(x), None));
        }
        let (r, j) = DynJet::jacobian(x, |v| self.0.residuals(v));
        let j = Csr::from_dense(r.len(), x.len(), &j)?;
        Ok((r, Some(j)))
    }
}
