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

/// Like [`AutoDiff`] for exactly `N` parameters, evaluated with stack-allocated
/// [`Jet<N>`](crate::Jet)s instead of arena-backed [`DynJet`]s: the fast path for
/// small problems such as rigid alignment or camera calibration.
pub struct FixedAutoDiff<const N: usize, F>(pub F);

impl<const N: usize, F: ResidualFn> LeastSquares for FixedAutoDiff<N, F> {
    fn num_params(&self) -> usize {
        N
    }
    fn num_residuals(&self) -> usize {
        self.0.num_residuals()
    }
    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        crate::error::check_len("FixedAutoDiff x", N, x.len())?;
        crate::error::check_len("FixedAutoDiff num_params", N, self.0.num_params())?;
        if !jacobian {
            return Ok((self.0.residuals(x), None));
        }
        let mut xa = [0.0; N];
        xa.copy_from_slice(x);
        let out = self.0.residuals(&crate::Jet::vars(xa));
        let j = Csr::from_dense_rows(out.len(), N, |r| &out[r].d[..]);
        Ok((out.iter().map(|v| v.v).collect(), Some(j)))
    }
}
