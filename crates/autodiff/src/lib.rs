//! bodykit-autodiff: the Rust counterpart of Chumpy (Loper 2017, Sec 4.4.4).
//!
//! - [`Scalar`], [`Jet`], [`DynJet`]: dual numbers so small functions ([`rotation`],
//!   projections) are written once and differentiated exactly.
//! - [`sparse::Csr`]: sparse Jacobians and the chain rule.
//! - [`LeastSquares`] / [`Node`]: residuals or sub-functions with their Jacobians.
//! - [`DenseNormal`]: JᵀJ and Jᵀr summed from residual rows in parallel, never storing
//!   J, for the dense solvers of problems with few parameters (Ceres style).
//! - [`solve`]: Powell's dogleg (chumpy's method), Levenberg–Marquardt.
//! - [`RobustLoss`]: robust losses ρ(‖r‖²) and their reweighting scales (MoSh's Cauchy).
//! - [`random::SplitMix64`]: the seeded generator behind every crate's synthetic data.
//! - [`check`]: central finite-difference Jacobian checks for every crate's tests.

#![warn(missing_docs)]

mod array;
pub mod check;
mod dual;
mod dynjet;
pub mod error;
mod jet;
pub mod linsolve;
pub mod loss;
mod node;
mod normal;
mod problem;
pub mod problems;
pub mod random;
mod residual_fn;
pub mod rotation;
mod scalar;
pub mod solve;
pub mod sparse;

pub use array::{Array, ArrayProblem};
pub use check::{compare, fd_jacobian, JacobianDiff};
pub use dynjet::DynJet;
pub use error::AutodiffError;
pub use jet::{jet_jacobian, Jet};
pub use linsolve::{solve_spd, LinearSolver};
pub use loss::RobustLoss;
pub use node::Node;
pub use normal::{DenseNormal, NormalRows};
pub use problem::{cost, evaluate_checked, normal_equations_checked, LeastSquares, NodeResiduals};
pub use residual_fn::{AutoDiff, FixedAutoDiff, ResidualFn};
pub use scalar::Scalar;
pub use solve::{dogleg, levenberg_marquardt, DoglegOptions, LmOptions, SolveReport, Termination};
pub use sparse::Csr;

/// Alias of [`check`] under the name used in the shared contract.
pub use check as jacobian_check;
