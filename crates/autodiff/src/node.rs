//! `Node`: a function with a hand-derived Jacobian that plugs into differentiable arrays.

use crate::{AutodiffError, Csr};

/// A vector function `y = f(x)` that supplies its own Jacobian `∂y/∂x`
/// (`output_len × input_len`), e.g. the SMPL body model or the renderer.
pub trait Node {
    /// Length of the input vector `x`.
    fn input_len(&self) -> usize;
    /// Length of the output vector `y`.
    fn output_len(&self) -> usize;
    /// Evaluates `y = f(x)` and, when `jacobian` is true, `∂y/∂x` as a CSR matrix.
    fn eval(&self, x: &[f64], jacobian: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError>;
}
