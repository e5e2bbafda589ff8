//! `ResidualFn`: write residuals once, generic over [`Scalar`], and get a
//! [`LeastSquares`] problem whose Jacobian comes from forward-mode dual numbers
//! (Ceres' `DynamicAutoDiffCostFunction` / `AutoDiffCostFunction`).

use crate::{AutodiffError, Csr, DenseNormal, DynJet, LeastSquares, Scalar};
use std::ops::Range;

/// Residuals r(x) written generically so they can be evaluated with dual numbers.
///
/// Problems made of many independent terms sharing few parameters (one per point, say)
/// also declare those terms as blocks (implement both block methods), so
/// [`FixedAutoDiff`] can evaluate runs of blocks in parallel.
pub trait ResidualFn {
    /// Length of x.
    fn num_params(&self) -> usize;
    /// Length of r.
    fn num_residuals(&self) -> usize;
    /// r(x).
    fn residuals<S: Scalar>(&self, x: &[S]) -> Vec<S>;
    /// How many blocks r is made of, in order (default 1: the whole vector).
    fn num_blocks(&self) -> usize {
        1
    }
    /// Appends the residuals of `blocks`, a sub-range of `0..num_blocks()`, to `out`;
    /// work that depends on x alone (a rotation matrix) is done once per call. The
    /// default serves the single default block.
    fn block_residuals<S: Scalar>(&self, x: &[S], blocks: Range<usize>, out: &mut Vec<S>) {
        if !blocks.is_empty() {
            out.extend(self.residuals(x));
        }
    }
}

/// Residual rows per parallel task of [`FixedAutoDiff::normal_equations`]: a few
/// hundred points, so a task's Jets stay in cache and tasks outnumber threads.
const ROWS_PER_TASK: usize = 1024;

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

impl<const N: usize, F: ResidualFn + Sync> LeastSquares for FixedAutoDiff<N, F> {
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

    /// Evaluates runs of residual blocks with `Jet<N>`s in parallel, each task summing
    /// its rows into JᵀJ and Jᵀr at once: J is never stored.
    fn normal_equations(&self, x: &[f64]) -> Result<DenseNormal, AutodiffError> {
        crate::error::check_len("FixedAutoDiff x", N, x.len())?;
        crate::error::check_len("FixedAutoDiff num_params", N, self.0.num_params())?;
        let mut xa = [0.0; N];
        xa.copy_from_slice(x);
        let vars = crate::Jet::vars(xa);
        let blocks = self.0.num_blocks();
        let rows_per_block = self.0.num_residuals().div_ceil(blocks.max(1)).max(1);
        let per_task = (ROWS_PER_TASK / rows_per_block).max(1);
        Ok(DenseNormal::accumulate(N, blocks, per_task, |run, acc| {
            let mut out = Vec::with_capacity(run.len() * rows_per_block);
            self.0.block_residuals(&vars, run, &mut out);
            acc.add_jets(&out);
        }))
    }
}
