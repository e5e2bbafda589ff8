#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! Differentiable values:
//! - `scalar.rs`: [`Scalar`], a small function written once for `f64` and for dual numbers.
//! - `jet.rs`, `dynjet.rs`, `dual.rs`: [`Jet`] (fixed gradient width), [`DynJet`] (run-time
//!   width) and the derivative rules they share.
//! - `rotation.rs`: [`rotation`], Rodrigues' formula, quaternions and 3×3 helpers over `Scalar`.
//! - `array/`: [`Array`], Chumpy's differentiable arrays (`mod.rs` the value, `ops.rs` the
//!   graph's operations, `kernels.rs` local Jacobians, `accumulation.rs` forward and reverse
//!   passes, `problem.rs` [`ArrayProblem`], chumpy's `minimize`).
//! - `node.rs`: [`Node`], a sub-function with a hand-derived Jacobian inside an array graph.
//!
//! Problems and solvers:
//! - `sparse.rs`: [`Csr`], sparse Jacobians and the chain rule.
//! - `problem.rs`: [`LeastSquares`], the residual interface every solver minimises.
//! - `residual_fn.rs`: [`ResidualFn`], residuals over `Scalar` with Jacobians from Jets.
//! - `normal.rs`: [`DenseNormal`], JᵀJ and Jᵀr summed row by row in parallel, never storing J.
//! - `linsolve.rs`: [`solve_spd`] and [`LinearSolver`], the damped normal-equation solves.
//! - `solve/`: [`dogleg`] (Powell's, chumpy's method) and [`levenberg_marquardt`], their options
//!   and [`SolveReport`].
//! - `loss.rs`: [`RobustLoss`], robust losses ρ(‖r‖²) and their reweighting (MoSh's Cauchy).
//!
//! Support:
//! - `check.rs`: [`check`], central finite-difference Jacobian checks for every crate's tests.
//! - `problems.rs`: [`problems`], seeded benchmark problems (bundle adjustment, alignment).
//! - `random.rs`: [`random::SplitMix64`], the workspace's one seeded generator.
//! - `error.rs`: [`AutodiffError`], shapes, non-finite values, failed solves.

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
