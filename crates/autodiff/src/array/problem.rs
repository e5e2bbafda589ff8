//! chumpy's `minimize` as a least-squares problem over free-variable arrays.

use super::kernels::Fwd;
use super::Array;
use crate::error::{check_len, AutodiffError};
use crate::{Csr, DenseNormal, LeastSquares};

/// chumpy's `ch.minimize(objective, x0=[free variables])` as a [`LeastSquares`]
/// problem: `build` maps the free variables (shapes `shapes`) to a residual array.
pub struct ArrayProblem<F> {
    shapes: Vec<Vec<usize>>,
    num_residuals: usize,
    build: F,
}

impl<F: Fn(&[Array]) -> Result<Array, AutodiffError>> ArrayProblem<F> {
    /// Wraps `build`; it is run once at `x` to learn the residual count.
    pub fn new(shapes: Vec<Vec<usize>>, build: F, x: &[f64]) -> Result<Self, AutodiffError> {
        let mut p = ArrayProblem {
            shapes,
            num_residuals: 0,
            build,
        };
        p.num_residuals = p.residual_array(x, false)?.0.len();
        Ok(p)
    }

    fn residual_array(&self, x: &[f64], live: bool) -> Result<(Array, Vec<Array>), AutodiffError> {
        check_len("ArrayProblem x", self.num_params(), x.len())?;
        let mut vars = Vec::with_capacity(self.shapes.len());
        let mut off = 0;
        for s in &self.shapes {
            let n: usize = s.iter().product();
            let v = x[off..off + n].to_vec();
            vars.push(if live {
                Array::variable(v, s)?
            } else {
                Array::constant(v, s)?
            });
            off += n;
        }
        Ok(((self.build)(&vars)?, vars))
    }
}

impl<F: Fn(&[Array]) -> Result<Array, AutodiffError>> LeastSquares for ArrayProblem<F> {
    fn num_params(&self) -> usize {
        self.shapes
            .iter()
            .map(|s| s.iter().product::<usize>())
            .sum()
    }
    fn num_residuals(&self) -> usize {
        self.num_residuals
    }
    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let (r, vars) = self.residual_array(x, jacobian)?;
        let j = if jacobian {
            let wrt: Vec<&Array> = vars.iter().collect();
            Some(r.jacobian(&wrt)?)
        } else {
            None
        };
        Ok((r.value().to_vec(), j))
    }

    /// With few parameters the forward Jacobian is dense rows, summed straight into
    /// JᵀJ and Jᵀr (no CSR copy).
    fn normal_equations(&self, x: &[f64]) -> Result<DenseNormal, AutodiffError> {
        let (r, vars) = self.residual_array(x, true)?;
        let wrt: Vec<&Array> = vars.iter().collect();
        match r.forward_jacobian(&wrt)? {
            (ncols, Some(Fwd::Dense(d))) => DenseNormal::from_dense(r.value(), ncols, &d),
            (_, Some(Fwd::Sparse(j))) => DenseNormal::from_jacobian(r.value(), &j),
            (ncols, None) => DenseNormal::from_jacobian(r.value(), &Csr::zeros(r.len(), ncols)),
        }
    }
}
