//! Local Jacobians ∂out/∂operand and their products with forward Jacobians (dense rows or
//! CSR) and with reverse adjoints, the loops the accumulation passes run.

use super::Array;
use crate::error::{check_len, AutodiffError};
use crate::Csr;
use rayon::prelude::*;
use std::rc::Rc;

/// Dense Jacobian entries per parallel task (forward chains of long arrays).
const PAR_ENTRIES: usize = 1 << 15;

/// A Jacobian during forward accumulation: dense row-major or CSR.
#[derive(Clone)]
pub(super) enum Fwd {
    Dense(Vec<f64>),
    Sparse(Csr),
}

/// Takes a shared Jacobian out of its `Rc`, copying only if still shared.
pub(super) fn owned(j: Rc<Fwd>) -> Fwd {
    Rc::try_unwrap(j).unwrap_or_else(|shared| (*shared).clone())
}

/// A local Jacobian ∂out/∂operand; the structured cases skip sparse products.
pub(super) enum Local {
    /// Same length, ∂out_i/∂in_i = 1 (reshape, addition); shares the operand's Jacobian.
    Identity,
    /// Same length, ∂out_i/∂in_i = d_i (element-wise maps and ops).
    Diagonal(Vec<f64>),
    /// An operand broadcast over the output (a scalar, or a row repeated along the
    /// leading axes): ∂out_i/∂in_(i mod period) = d_i, the operand having `period`
    /// elements.
    Broadcast { period: usize, d: Vec<f64> },
    /// One factor of a matrix product (its entries are the other factor's values).
    Matmul(MatmulLocal),
    /// Anything else.
    Sparse(Csr),
}

/// ∂C/∂X of C = A·B (A: m×k, B: k×n) for one factor X, reading the other factor's
/// values in place instead of materialising the (m·n × size of X) CSR each evaluation.
pub(super) struct MatmulLocal {
    /// The other factor (B when X = A, A when X = B).
    pub(super) other: Array,
    pub(super) dims: MatmulDims,
}

/// Sizes of a product and which factor it is differentiated by.
#[derive(Clone, Copy)]
pub(super) struct MatmulDims {
    pub(super) m: usize,
    pub(super) k: usize,
    pub(super) n: usize,
    /// True for X = B (∂C_ij/∂B_lj = A_il), false for X = A (∂C_ij/∂A_il = B_lj).
    pub(super) wrt_rhs: bool,
}

/// A [`MatmulLocal`] borrowed for (parallel) reading.
struct MatmulRows<'a> {
    other: &'a [f64],
    dims: MatmulDims,
}

impl MatmulLocal {
    fn rows(&self) -> MatmulRows<'_> {
        MatmulRows {
            other: self.other.value(),
            dims: self.dims,
        }
    }
}

/// A local Jacobian read row by row: CSR or structured.
trait Rows: Sync {
    /// (rows, columns).
    fn shape(&self) -> (usize, usize);
    /// Calls `f(column, value)` for the entries of row `r`.
    fn for_row(&self, r: usize, f: impl FnMut(usize, f64));
}

impl Rows for Csr {
    fn shape(&self) -> (usize, usize) {
        (self.nrows, self.ncols)
    }
    fn for_row(&self, r: usize, mut f: impl FnMut(usize, f64)) {
        self.row(r).for_each(|(c, v)| f(c, v));
    }
}

impl Rows for MatmulRows<'_> {
    fn shape(&self) -> (usize, usize) {
        let MatmulDims { m, k, n, wrt_rhs } = self.dims;
        (m * n, if wrt_rhs { k * n } else { m * k })
    }
    #[inline]
    fn for_row(&self, r: usize, mut f: impl FnMut(usize, f64)) {
        let MatmulDims { k, n, wrt_rhs, .. } = self.dims;
        let (i, j) = (r / n.max(1), r % n.max(1));
        for l in 0..k {
            if wrt_rhs {
                f(l * n + j, self.other[i * k + l]);
            } else {
                f(i * k + l, self.other[l * n + j]);
            }
        }
    }
}

impl MatmulRows<'_> {
    fn to_csr(&self) -> Csr {
        let (nrows, ncols) = self.shape();
        let k = self.dims.k;
        let mut indices = Vec::with_capacity(nrows * k);
        let mut values = Vec::with_capacity(nrows * k);
        for r in 0..nrows {
            self.for_row(r, |c, v| {
                indices.push(c);
                values.push(v);
            });
        }
        Csr {
            nrows,
            ncols,
            indptr: (0..=nrows).map(|r| r * k).collect(),
            indices,
            values,
        }
    }
}

/// Rows of `ncols` entries per parallel task in the dense forward loops.
fn rows_per_task(ncols: usize) -> usize {
    (PAR_ENTRIES / ncols.max(1)).max(1)
}

/// `out += m · j` for a row-readable `m` and dense row-major `j` (`ncols` columns).
fn add_rows_dense(
    m: &impl Rows,
    j: &[f64],
    out: &mut [f64],
    ncols: usize,
) -> Result<(), AutodiffError> {
    let (nrows, mcols) = m.shape();
    check_len("Array jacobian (sparse)", mcols * ncols, j.len())?;
    check_len("Array jacobian (sparse) rows", nrows * ncols, out.len())?;
    out.par_chunks_mut(ncols.max(1))
        .with_min_len(rows_per_task(ncols))
        .enumerate()
        .for_each(|(r, row)| {
            m.for_row(r, |k, v| {
                let src = &j[k * ncols..k * ncols + ncols];
                row.iter_mut().zip(src).for_each(|(o, s)| *o += v * s);
            });
        });
    Ok(())
}

/// `mᵀ · adj` for a row-readable `m`.
fn tr_rows(m: &impl Rows, adj: &[f64]) -> Result<Vec<f64>, AutodiffError> {
    let (nrows, ncols) = m.shape();
    check_len("Array vjp", nrows, adj.len())?;
    let mut out = vec![0.0; ncols];
    for (r, &a) in adj.iter().enumerate() {
        m.for_row(r, |c, v| out[c] += v * a);
    }
    Ok(out)
}

/// `out += B · j` for a broadcast local B: out row i adds d_i × row (i mod period) of
/// `j`, walking both in step (no index arithmetic per row).
fn add_broadcast_dense(
    period: usize,
    d: &[f64],
    j: &[f64],
    out: &mut [f64],
    ncols: usize,
) -> Result<(), AutodiffError> {
    let (period, w) = (period.max(1), ncols.max(1));
    check_len("Array jacobian (broadcast)", period * ncols, j.len())?;
    check_len(
        "Array jacobian (broadcast) rows",
        d.len() * ncols,
        out.len(),
    )?;
    out.par_chunks_mut(period * w)
        .with_min_len((rows_per_task(ncols) / period).max(1))
        .zip(d.par_chunks(period))
        .for_each(|(o, d)| {
            for ((orow, &s), jrow) in o.chunks_exact_mut(w).zip(d).zip(j.chunks_exact(w)) {
                orow.iter_mut().zip(jrow).for_each(|(o, v)| *o += s * v);
            }
        });
    Ok(())
}

/// The CSR form of a broadcast local (for sparse forward Jacobians).
fn broadcast_csr(period: usize, d: &[f64]) -> Csr {
    one_per_row(period, (0..period.max(1)).cycle().take(d.len()), d.to_vec())
}

impl Local {
    /// `self · j` for the operand's forward Jacobian `j` (`ncols` columns), reusing
    /// `j`'s storage when no other node still needs it.
    pub(super) fn chain(&self, j: Rc<Fwd>, ncols: usize) -> Result<Rc<Fwd>, AutodiffError> {
        let out = match (self, &*j) {
            (Local::Identity, _) => return Ok(j),
            (Local::Diagonal(d), _) => match owned(j) {
                Fwd::Sparse(mut m) => {
                    m.scale_rows(d)?;
                    Fwd::Sparse(m)
                }
                Fwd::Dense(mut v) => {
                    check_len("Array jacobian (diagonal)", d.len() * ncols, v.len())?;
                    v.par_chunks_mut(ncols.max(1))
                        .with_min_len(rows_per_task(ncols))
                        .zip(d)
                        .for_each(|(row, &s)| row.iter_mut().for_each(|v| *v *= s));
                    Fwd::Dense(v)
                }
            },
            (Local::Sparse(m), Fwd::Sparse(js)) => Fwd::Sparse(m.matmul(js)?),
            (Local::Broadcast { period, d }, Fwd::Sparse(js)) => {
                Fwd::Sparse(broadcast_csr(*period, d).matmul(js)?)
            }
            (Local::Broadcast { period, d }, Fwd::Dense(jd)) => {
                let mut out = vec![0.0; d.len() * ncols];
                add_broadcast_dense(*period, d, jd, &mut out, ncols)?;
                Fwd::Dense(out)
            }
            (Local::Matmul(m), Fwd::Sparse(js)) => Fwd::Sparse(m.rows().to_csr().matmul(js)?),
            (Local::Sparse(m), Fwd::Dense(jd)) => {
                let mut out = vec![0.0; m.nrows * ncols];
                add_rows_dense(m, jd, &mut out, ncols)?;
                Fwd::Dense(out)
            }
            (Local::Matmul(m), Fwd::Dense(jd)) => {
                let m = m.rows();
                let mut out = vec![0.0; m.shape().0 * ncols];
                add_rows_dense(&m, jd, &mut out, ncols)?;
                Fwd::Dense(out)
            }
        };
        Ok(Rc::new(out))
    }

    /// `acc += self · j`, with no temporary for dense Jacobians.
    pub(super) fn chain_add(
        &self,
        j: &Fwd,
        acc: &mut Fwd,
        ncols: usize,
    ) -> Result<(), AutodiffError> {
        match (j, acc) {
            (Fwd::Dense(j), Fwd::Dense(acc)) => {
                let len = acc.len();
                let rows = acc
                    .par_chunks_mut(ncols.max(1))
                    .with_min_len(rows_per_task(ncols));
                match self {
                    Local::Identity => {
                        check_len("Array jacobian sum", len, j.len())?;
                        rows.zip(j.par_chunks(ncols.max(1))).for_each(|(a, b)| {
                            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                        });
                    }
                    Local::Diagonal(d) => {
                        check_len("Array jacobian sum", len, j.len())?;
                        check_len("Array jacobian (diagonal)", d.len() * ncols, j.len())?;
                        rows.zip(j.par_chunks(ncols.max(1)))
                            .zip(d)
                            .for_each(|((a, b), &s)| {
                                a.iter_mut().zip(b).for_each(|(x, y)| *x += s * y);
                            });
                    }
                    Local::Sparse(m) => add_rows_dense(m, j, acc, ncols)?,
                    Local::Broadcast { period, d } => {
                        add_broadcast_dense(*period, d, j, acc, ncols)?
                    }
                    Local::Matmul(m) => add_rows_dense(&m.rows(), j, acc, ncols)?,
                }
                Ok(())
            }
            (Fwd::Sparse(j), Fwd::Sparse(acc)) => {
                *acc = match self {
                    Local::Identity => acc.add(j)?,
                    Local::Diagonal(d) => {
                        let mut t = j.clone();
                        t.scale_rows(d)?;
                        acc.add(&t)?
                    }
                    Local::Sparse(m) => acc.add(&m.matmul(j)?)?,
                    Local::Broadcast { period, d } => {
                        acc.add(&broadcast_csr(*period, d).matmul(j)?)?
                    }
                    Local::Matmul(m) => acc.add(&m.rows().to_csr().matmul(j)?)?,
                };
                Ok(())
            }
            _ => Err(AutodiffError::invalid(
                "Array jacobian",
                "mixed representations",
            )),
        }
    }

    /// `selfᵀ · adj` for reverse accumulation.
    pub(super) fn tr_mul_vec(&self, adj: &[f64]) -> Result<Vec<f64>, AutodiffError> {
        match self {
            Local::Identity => Ok(adj.to_vec()),
            Local::Diagonal(d) => {
                check_len("Array vjp", d.len(), adj.len())?;
                Ok(d.iter().zip(adj).map(|(a, b)| a * b).collect())
            }
            Local::Broadcast { period, d } => {
                check_len("Array vjp", d.len(), adj.len())?;
                let mut out = vec![0.0; *period];
                for (o, (&di, &a)) in (0..*period).cycle().zip(d.iter().zip(adj)) {
                    out[o] += di * a;
                }
                Ok(out)
            }
            Local::Matmul(m) => tr_rows(&m.rows(), adj),
            Local::Sparse(m) => m.tr_mul_vec(adj),
        }
    }
}

/// The Jacobian of a map where output i depends only on input `col(i)` with
/// derivative `d[i]` (one entry per row).
pub(super) fn one_per_row(ncols: usize, cols: impl Iterator<Item = usize>, d: Vec<f64>) -> Csr {
    let n = d.len();
    Csr {
        nrows: n,
        ncols,
        indptr: (0..=n).collect(),
        indices: cols.collect(),
        values: d,
    }
}
