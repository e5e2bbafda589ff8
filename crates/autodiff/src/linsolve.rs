//! Normal-equation solves `(JᵀJ + diag(d)) x = b` for the Gauss–Newton family.
//!
//! Three paths: dense Cholesky (faer) of a JᵀJ the problem sums without storing J
//! ([`crate::DenseNormal`]) for few parameters, sparse Cholesky (faer, with the
//! symbolic factorisation reused while the sparsity pattern stays fixed) for many, and
//! matrix-free Jacobi-preconditioned conjugate gradients that never form JᵀJ for very
//! many. Failures (singular or indefinite matrices) are typed [`AutodiffError::LinearSolve`].

use crate::error::check_len;
use crate::{AutodiffError, Csr};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Mat, Side};

/// Parameter counts up to this use the dense path under [`LinearSolver::Auto`].
const DENSE_MAX_PARAMS: usize = 256;
/// Parameter counts above this use conjugate gradients under [`LinearSolver::Auto`].
const SPARSE_MAX_PARAMS: usize = 200_000;

/// Which linear solver handles the normal equations.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum LinearSolver {
    #[default]
    /// Dense for ≤ 256 parameters, sparse Cholesky up to 200k, CG beyond.
    Auto,
    /// Dense Cholesky of JᵀJ (faer).
    DenseCholesky,
    /// Sparse supernodal/simplicial Cholesky of JᵀJ (faer).
    SparseCholesky,
    /// Matrix-free preconditioned CG on JᵀJ; stops at `max_iter` or when the residual
    /// norm falls below `rel_tol` times that of the right-hand side.
    ConjugateGradient {
        /// Iteration cap.
        max_iter: usize,
        /// Relative residual tolerance.
        rel_tol: f64,
    },
}

impl LinearSolver {
    fn resolve(self, nparams: usize) -> LinearSolver {
        match self {
            LinearSolver::Auto if nparams <= DENSE_MAX_PARAMS => LinearSolver::DenseCholesky,
            LinearSolver::Auto if nparams <= SPARSE_MAX_PARAMS => LinearSolver::SparseCholesky,
            LinearSolver::Auto => LinearSolver::ConjugateGradient {
                max_iter: 500,
                rel_tol: 1e-10,
            },
            other => other,
        }
    }
}

/// Solves `a x = b` for a symmetric positive-definite CSR matrix (only its lower
/// triangle is read) by sparse Cholesky.
pub fn solve_spd(a: &Csr, b: &[f64]) -> Result<Vec<f64>, AutodiffError> {
    a.validate()?;
    let mut cache = None;
    sparse_cholesky(&mut cache, a, b)
}

/// The normal equations of one linearisation, solved repeatedly with different dampings.
///
/// Holds JᵀJ densely (the dense path never sees J), or J with its sparse JᵀJ, or J
/// alone for CG, and keeps the sparse symbolic factorisation across Jacobians with an
/// identical pattern.
pub(crate) struct NormalEquations {
    kind: LinearSolver,
    n: usize,
    system: System,
    symbolic: Option<(Vec<usize>, Vec<usize>, SymbolicLlt<usize>)>,
}

/// The linearisation in the form the chosen solver wants.
enum System {
    Unset,
    /// Row-major n×n JᵀJ.
    Dense(Vec<f64>),
    Sparse {
        j: Csr,
        gram: Csr,
    },
    /// CG applies Jᵀ(J v) and never forms JᵀJ.
    MatrixFree(Csr),
}

impl NormalEquations {
    /// A solver of the given kind for a problem with `nparams` parameters.
    pub(crate) fn new(kind: LinearSolver, nparams: usize) -> Self {
        NormalEquations {
            kind: kind.resolve(nparams),
            n: nparams,
            system: System::Unset,
            symbolic: None,
        }
    }

    /// True when solves need only JᵀJ (dense), so linearisations may skip J.
    pub(crate) fn is_dense(&self) -> bool {
        self.kind == LinearSolver::DenseCholesky
    }

    /// Prepares for solves with the dense JᵀJ `gram` (n×n row-major).
    pub(crate) fn set_dense(&mut self, gram: Vec<f64>) -> Result<(), AutodiffError> {
        check_len("normal equations JᵀJ", self.n * self.n, gram.len())?;
        self.system = System::Dense(gram);
        Ok(())
    }

    /// Prepares for solves with Jacobian `j` (the sparse and CG kinds).
    pub(crate) fn set_jacobian(&mut self, j: Csr) {
        self.system = match self.kind {
            LinearSolver::ConjugateGradient { .. } => System::MatrixFree(j),
            _ => System::Sparse { gram: j.gram(), j },
        };
    }

    /// The diagonal of JᵀJ (squared column norms of J).
    pub(crate) fn gram_diagonal(&self) -> Vec<f64> {
        match &self.system {
            System::Unset => Vec::new(),
            System::Dense(g) => (0..self.n).map(|i| g[i * self.n + i]).collect(),
            System::Sparse { gram, .. } => (0..gram.nrows).map(|i| gram.get(i, i)).collect(),
            System::MatrixFree(j) => column_sq_norms(j),
        }
    }

    /// ‖J d‖²: dᵀ(JᵀJ)d when JᵀJ is held densely (O(n²), no pass over J), else J d.
    pub(crate) fn jacobian_sq_norm(&self, d: &[f64]) -> Result<f64, AutodiffError> {
        check_len("jacobian_sq_norm", self.n, d.len())?;
        match &self.system {
            System::Dense(g) => Ok(d
                .iter()
                .zip(g.chunks_exact(self.n.max(1)))
                .map(|(di, row)| di * row.iter().zip(d).map(|(a, b)| a * b).sum::<f64>())
                .sum()),
            System::Sparse { j, .. } | System::MatrixFree(j) => {
                Ok(j.mul_vec(d)?.iter().map(|v| v * v).sum())
            }
            System::Unset => Err(unset()),
        }
    }

    /// Solves `(JᵀJ + diag(damp)) x = b` for the linearisation last set.
    pub(crate) fn solve(&mut self, damp: &[f64], b: &[f64]) -> Result<Vec<f64>, AutodiffError> {
        check_len("normal equations rhs", self.n, b.len())?;
        check_len("normal equations damping", self.n, damp.len())?;
        match (&self.system, self.kind) {
            (System::MatrixFree(j), LinearSolver::ConjugateGradient { max_iter, rel_tol }) => {
                conjugate_gradient(j, damp, b, max_iter, rel_tol)
            }
            (System::Dense(g), _) => dense_cholesky(g, damp, b),
            (System::Sparse { gram, .. }, _) => {
                let a = gram.add(&Csr::diagonal(damp))?;
                sparse_cholesky(&mut self.symbolic, &a, b)
            }
            _ => Err(unset()),
        }
    }
}

fn unset() -> AutodiffError {
    AutodiffError::invalid("normal equations", "no linearisation was set")
}

fn column_sq_norms(j: &Csr) -> Vec<f64> {
    let mut d = vec![0.0; j.ncols];
    for (&c, &v) in j.indices.iter().zip(&j.values) {
        d[c] += v * v;
    }
    d
}

fn not_pd(context: &str, detail: impl std::fmt::Debug) -> AutodiffError {
    AutodiffError::LinearSolve {
        context: context.into(),
        reason: format!("matrix is singular or not positive definite ({detail:?})"),
    }
}

fn dense_cholesky(gram: &[f64], damp: &[f64], b: &[f64]) -> Result<Vec<f64>, AutodiffError> {
    let n = b.len();
    let m = Mat::<f64>::from_fn(n, n, |r, c| {
        gram[r * n + c] + if r == c { damp[r] } else { 0.0 }
    });
    let llt = m
        .llt(Side::Lower)
        .map_err(|e| not_pd("dense cholesky", e))?;
    let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
    llt.solve_in_place(&mut rhs);
    finite_solution("dense cholesky", (0..n).map(|i| rhs[(i, 0)]).collect())
}

fn sparse_cholesky(
    cache: &mut Option<(Vec<usize>, Vec<usize>, SymbolicLlt<usize>)>,
    a: &Csr,
    b: &[f64],
) -> Result<Vec<f64>, AutodiffError> {
    if a.nrows != a.ncols {
        return Err(AutodiffError::shape(
            "sparse cholesky",
            "square matrix",
            format!("{}x{}", a.nrows, a.ncols),
        ));
    }
    check_len("sparse cholesky rhs", a.nrows, b.len())?;
    let n = a.nrows;
    // A symmetric matrix's CSR arrays are its CSC arrays.
    let sym = SymbolicSparseColMatRef::new_checked(n, n, &a.indptr, None, &a.indices);
    let same = matches!(cache, Some((p, i, _)) if *p == a.indptr && *i == a.indices);
    if !same {
        let symbolic = SymbolicLlt::try_new(sym, Side::Lower)
            .map_err(|e| not_pd("sparse cholesky (symbolic)", e))?;
        *cache = Some((a.indptr.clone(), a.indices.clone(), symbolic));
    }
    let symbolic = cache.as_ref().map(|c| c.2.clone()).ok_or_else(|| {
        AutodiffError::invalid("sparse cholesky", "missing symbolic factorisation")
    })?;
    let mat = SparseColMatRef::new(sym, &a.values);
    let llt = Llt::try_new_with_symbolic(symbolic, mat, Side::Lower)
        .map_err(|e| not_pd("sparse cholesky", e))?;
    let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
    llt.solve_in_place(&mut rhs);
    finite_solution("sparse cholesky", (0..n).map(|i| rhs[(i, 0)]).collect())
}

fn finite_solution(context: &str, x: Vec<f64>) -> Result<Vec<f64>, AutodiffError> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(not_pd(context, "non-finite solution"))
    }
}

/// Jacobi-preconditioned CG on `(JᵀJ + D) x = b`, applying JᵀJ as Jᵀ(J v).
fn conjugate_gradient(
    j: &Csr,
    damp: &[f64],
    b: &[f64],
    max_iter: usize,
    rel_tol: f64,
) -> Result<Vec<f64>, AutodiffError> {
    let n = j.ncols;
    let precond: Vec<f64> = column_sq_norms(j)
        .iter()
        .zip(damp)
        .map(|(g, d)| {
            let s = g + d;
            if s > 0.0 {
                1.0 / s
            } else {
                1.0
            }
        })
        .collect();
    let apply = |v: &[f64]| -> Result<Vec<f64>, AutodiffError> {
        let jv = j.mul_vec(v)?;
        let mut out = j.tr_mul_vec(&jv)?;
        out.iter_mut()
            .zip(damp.iter().zip(v))
            .for_each(|(o, (d, x))| *o += d * x);
        Ok(out)
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let b_norm = dot(b, b).sqrt();
    let mut x = vec![0.0; n];
    if b_norm == 0.0 {
        return Ok(x);
    }
    let mut r = b.to_vec();
    let mut z: Vec<f64> = r.iter().zip(&precond).map(|(a, p)| a * p).collect();
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    for it in 0..max_iter {
        let ap = apply(&p)?;
        let pap = dot(&p, &ap);
        if pap <= 0.0 || !pap.is_finite() {
            if it == 0 {
                return Err(not_pd("conjugate gradient", format!("pᵀAp = {pap}")));
            }
            break;
        }
        let alpha = rz / pap;
        x.iter_mut().zip(&p).for_each(|(xi, pi)| *xi += alpha * pi);
        r.iter_mut().zip(&ap).for_each(|(ri, ai)| *ri -= alpha * ai);
        if dot(&r, &r).sqrt() <= rel_tol * b_norm {
            break;
        }
        z.iter_mut()
            .zip(r.iter().zip(&precond))
            .for_each(|(zi, (ri, pi))| *zi = ri * pi);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        p.iter_mut()
            .zip(&z)
            .for_each(|(pi, zi)| *pi = zi + beta * *pi);
    }
    finite_solution("conjugate gradient", x)
}
