//! Typed errors of the autodiff crate: shapes, non-finite values, failed linear solves.

use thiserror::Error;

/// Everything that can go wrong while building, differentiating or solving.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AutodiffError {
    /// Two operands (or an operand and a declared size) disagree in shape.
    #[error("shape mismatch in {context}: expected {expected}, found {found}")]
    ShapeMismatch {
        /// Which operation or argument noticed the mismatch.
        context: String,
        /// The shape that was required, in words (e.g. `"3x4"`, `"len 12"`).
        expected: String,
        /// The shape that was given.
        found: String,
    },
    /// An index (row, column, gather index, ...) lies outside its range.
    #[error("index out of range in {context}: {index} >= {len}")]
    IndexOutOfRange {
        /// Which operation noticed the index.
        context: String,
        /// The offending index.
        index: usize,
        /// The exclusive upper bound.
        len: usize,
    },
    /// A value, residual, Jacobian entry or parameter is NaN or infinite.
    #[error("non-finite value in {context} at index {index}: {value}")]
    NonFinite {
        /// Where the value was found (e.g. `"residuals"`, `"jacobian"`, `"x0"`).
        context: String,
        /// Flat index of the first non-finite entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The normal equations (JᵀJ + damping) could not be factorised or solved.
    #[error("linear solve failed ({context}): {reason}")]
    LinearSolve {
        /// Which solver path failed (e.g. `"sparse cholesky"`).
        context: String,
        /// Why, e.g. "matrix is not positive definite".
        reason: String,
    },
    /// A structurally invalid input such as an unsorted CSR or a bad option value.
    #[error("invalid input in {context}: {reason}")]
    Invalid {
        /// Which function or field.
        context: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl AutodiffError {
    /// Shorthand for [`AutodiffError::ShapeMismatch`].
    pub fn shape(context: &str, expected: impl ToString, found: impl ToString) -> Self {
        AutodiffError::ShapeMismatch {
            context: context.to_string(),
            expected: expected.to_string(),
            found: found.to_string(),
        }
    }

    /// Shorthand for [`AutodiffError::Invalid`].
    pub fn invalid(context: &str, reason: impl ToString) -> Self {
        AutodiffError::Invalid {
            context: context.to_string(),
            reason: reason.to_string(),
        }
    }
}

/// Returns [`AutodiffError::NonFinite`] naming the first NaN/inf in `values`.
pub fn check_finite(context: &str, values: &[f64]) -> Result<(), AutodiffError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(AutodiffError::NonFinite {
            context: context.to_string(),
            index,
            value: values[index],
        }),
    }
}

/// Returns [`AutodiffError::ShapeMismatch`] unless `found == expected`.
pub fn check_len(context: &str, expected: usize, found: usize) -> Result<(), AutodiffError> {
    if expected == found {
        Ok(())
    } else {
        Err(AutodiffError::shape(
            context,
            format!("len {expected}"),
            format!("len {found}"),
        ))
    }
}
