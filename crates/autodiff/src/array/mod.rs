//! `Array`: Chumpy-style differentiable arrays — a value plus the means to get its
//! sparse Jacobian with respect to chosen free variables.
//!
//! Evaluation is eager: every operation computes its value at once and, when an operand
//! depends on a variable, the sparse local Jacobian ∂out/∂operand. [`Array::jacobian`]
//! chains local Jacobians forward (sparse products, as chumpy does);
//! [`Array::vjp`] / [`Array::gradient`] run the reverse (transpose) accumulation, which
//! for scalar objectives with very many parameters never forms a Jacobian wider than
//! one row. Operations return `Result` because shapes are checked at run time.
//!
//! The module reads top-down: this file holds the graph (nodes, leaves, accessors);
//! `ops` the operations that build it; `kernels` the local Jacobians and their dense
//! and sparse products; `accumulation` the forward and reverse passes; `problem`
//! chumpy's `minimize` as a [`LeastSquares`](crate::LeastSquares) problem.

mod accumulation;
mod kernels;
mod ops;
mod problem;

pub use problem::ArrayProblem;

use crate::error::AutodiffError;
use kernels::Local;
use std::rc::Rc;
use std::sync::atomic::{AtomicU64, Ordering};

static NEXT_VARIABLE: AtomicU64 = AtomicU64::new(1);

/// A differentiable n-d array (row-major); cloning is cheap (shared graph node).
#[derive(Clone)]
pub struct Array(Rc<Inner>);

struct Inner {
    value: Vec<f64>,
    shape: Vec<usize>,
    kind: Kind,
}

enum Kind {
    Constant,
    Variable(u64),
    /// Operands that depend on a variable, each with ∂self/∂operand.
    Op(Vec<(Array, Local)>),
}

impl std::fmt::Debug for Array {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Array")
            .field("shape", &self.0.shape)
            .field("live", &self.is_live())
            .field("value", &self.0.value)
            .finish()
    }
}

fn shape_str(s: &[usize]) -> String {
    format!("{s:?}")
}

impl Array {
    fn make(value: Vec<f64>, shape: Vec<usize>, kind: Kind) -> Array {
        Array(Rc::new(Inner { value, shape, kind }))
    }

    fn op(value: Vec<f64>, shape: Vec<usize>, parents: Vec<(Array, Local)>) -> Array {
        let kind = if parents.is_empty() {
            Kind::Constant
        } else {
            Kind::Op(parents)
        };
        Array::make(value, shape, kind)
    }

    fn checked_shape(context: &str, len: usize, shape: &[usize]) -> Result<(), AutodiffError> {
        let want: usize = shape.iter().product();
        if want != len {
            return Err(AutodiffError::shape(
                context,
                format!("{} values for shape {}", want, shape_str(shape)),
                format!("{len} values"),
            ));
        }
        Ok(())
    }

    /// A constant array of the given shape.
    pub fn constant(value: Vec<f64>, shape: &[usize]) -> Result<Array, AutodiffError> {
        Self::checked_shape("Array::constant", value.len(), shape)?;
        Ok(Array::make(value, shape.to_vec(), Kind::Constant))
    }

    /// A free variable: a leaf whose Jacobian columns can be requested.
    pub fn variable(value: Vec<f64>, shape: &[usize]) -> Result<Array, AutodiffError> {
        Self::checked_shape("Array::variable", value.len(), shape)?;
        let id = NEXT_VARIABLE.fetch_add(1, Ordering::Relaxed);
        Ok(Array::make(value, shape.to_vec(), Kind::Variable(id)))
    }

    /// A constant 1-D array.
    pub fn vector(value: Vec<f64>) -> Array {
        let n = value.len();
        Array::make(value, vec![n], Kind::Constant)
    }

    /// A constant scalar (shape `[]`, one value).
    pub fn scalar(v: f64) -> Array {
        Array::make(vec![v], vec![], Kind::Constant)
    }

    /// A constant (N, 3) array from points.
    pub fn points(p: &[[f64; 3]]) -> Array {
        Array::make(
            p.iter().flatten().copied().collect(),
            vec![p.len(), 3],
            Kind::Constant,
        )
    }

    /// The values, row-major.
    pub fn value(&self) -> &[f64] {
        &self.0.value
    }

    /// The shape.
    pub fn shape(&self) -> &[usize] {
        &self.0.shape
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.0.value.len()
    }

    /// True for zero elements.
    pub fn is_empty(&self) -> bool {
        self.0.value.is_empty()
    }

    /// True if the array depends on some variable.
    pub fn is_live(&self) -> bool {
        !matches!(self.0.kind, Kind::Constant)
    }

    fn id(&self) -> *const Inner {
        Rc::as_ptr(&self.0)
    }
}
