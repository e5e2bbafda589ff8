//! `Csr`: compressed sparse row f64 matrices, the currency of Jacobians in this crate.
//!
//! Invariants (checked by [`Csr::new`], kept by every constructor): `indptr.len() ==
//! nrows + 1`, `indptr` non-decreasing from 0 to `nnz`, and column indices strictly
//! increasing within each row and `< ncols`.

use crate::error::{check_len, AutodiffError};
use rayon::prelude::*;
use std::ops::Range;

/// Rows per parallel task in the row-parallel loops.
const PAR_ROWS: usize = 4096;

/// A sparse matrix in CSR form; row `i` holds `indices/values[indptr[i]..indptr[i+1]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Csr {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Row start offsets, `nrows + 1` entries.
    pub indptr: Vec<usize>,
    /// Column index of each stored entry.
    pub indices: Vec<usize>,
    /// Value of each stored entry.
    pub values: Vec<f64>,
}

impl Csr {
    /// Builds a matrix from raw CSR arrays after validating the invariants.
    pub fn new(
        nrows: usize,
        ncols: usize,
        indptr: Vec<usize>,
        indices: Vec<usize>,
        values: Vec<f64>,
    ) -> Result<Csr, AutodiffError> {
        let m = Csr {
            nrows,
            ncols,
            indptr,
            indices,
            values,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks the CSR invariants (needed because the fields are public).
    pub fn validate(&self) -> Result<(), AutodiffError> {
        let (nrows, ncols) = (self.nrows, self.ncols);
        let (indptr, indices) = (&self.indptr, &self.indices);
        check_len("Csr indptr", nrows + 1, indptr.len())?;
        check_len("Csr values", indices.len(), self.values.len())?;
        if indptr[0] != 0 || indptr[nrows] != indices.len() {
            return Err(AutodiffError::invalid(
                "Csr indptr",
                "must start at 0 and end at nnz",
            ));
        }
        for r in 0..nrows {
            let (s, e) = (indptr[r], indptr[r + 1]);
            if e < s {
                return Err(AutodiffError::invalid("Csr indptr", "decreasing"));
            }
            for k in s..e {
                if indices[k] >= ncols {
                    return Err(AutodiffError::IndexOutOfRange {
                        context: format!("Csr column in row {r}"),
                        index: indices[k],
                        len: ncols,
                    });
                }
                if k > s && indices[k] <= indices[k - 1] {
                    return Err(AutodiffError::invalid(
                        "Csr indices",
                        format!("row {r} columns not strictly increasing"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// An all-zero matrix with no stored entries.
    pub fn zeros(nrows: usize, ncols: usize) -> Csr {
        Csr {
            nrows,
            ncols,
            indptr: vec![0; nrows + 1],
            indices: Vec::new(),
            values: Vec::new(),
        }
    }

    /// The n×n identity.
    pub fn identity(n: usize) -> Csr {
        Csr::diagonal(&vec![1.0; n])
    }

    /// A square diagonal matrix with `d` on the diagonal.
    pub fn diagonal(d: &[f64]) -> Csr {
        let n = d.len();
        Csr {
            nrows: n,
            ncols: n,
            indptr: (0..=n).collect(),
            indices: (0..n).collect(),
            values: d.to_vec(),
        }
    }

    /// Builds from `(row, col, value)` triplets in any order; duplicates are summed.
    pub fn from_triplets(
        nrows: usize,
        ncols: usize,
        triplets: &[(usize, usize, f64)],
    ) -> Result<Csr, AutodiffError> {
        let mut counts = vec![0usize; nrows + 1];
        for &(r, c, _) in triplets {
            if r >= nrows || c >= ncols {
                let (index, len) = if r >= nrows { (r, nrows) } else { (c, ncols) };
                return Err(AutodiffError::IndexOutOfRange {
                    context: "Csr::from_triplets".into(),
                    index,
                    len,
                });
            }
            counts[r + 1] += 1;
        }
        for r in 0..nrows {
            counts[r + 1] += counts[r];
        }
        let mut next = counts.clone();
        let mut cols = vec![0usize; triplets.len()];
        let mut vals = vec![0.0; triplets.len()];
        for &(r, c, v) in triplets {
            cols[next[r]] = c;
            vals[next[r]] = v;
            next[r] += 1;
        }
        let mut indptr = Vec::with_capacity(nrows + 1);
        let mut indices = Vec::with_capacity(triplets.len());
        let mut values = Vec::with_capacity(triplets.len());
        indptr.push(0);
        let mut row: Vec<(usize, f64)> = Vec::new();
        for r in 0..nrows {
            row.clear();
            row.extend((counts[r]..counts[r + 1]).map(|k| (cols[k], vals[k])));
            row.sort_unstable_by_key(|e| e.0);
            for &(c, v) in &row {
                if indices.len() > indptr[r] && *indices.last().unwrap() == c {
                    *values.last_mut().unwrap() += v;
                } else {
                    indices.push(c);
                    values.push(v);
                }
            }
            indptr.push(indices.len());
        }
        Ok(Csr {
            nrows,
            ncols,
            indptr,
            indices,
            values,
        })
    }

    /// Builds from a dense row-major array, storing only non-zero entries.
    pub fn from_dense(nrows: usize, ncols: usize, dense: &[f64]) -> Result<Csr, AutodiffError> {
        check_len("Csr::from_dense", nrows * ncols, dense.len())?;
        Ok(Csr::from_dense_rows(nrows, ncols, |r| {
            &dense[r * ncols..(r + 1) * ncols]
        }))
    }

    /// CSR of the dense rows `row(0..nrows)`, each `ncols` long, exact zeros dropped; row
    /// blocks are filled in parallel. A Jacobian held as per-residual gradients (Jets)
    /// needs no intermediate dense copy.
    pub(crate) fn from_dense_rows<'a>(
        nrows: usize,
        ncols: usize,
        row: impl Fn(usize) -> &'a [f64] + Sync,
    ) -> Csr {
        let mut indptr = Vec::with_capacity(nrows + 1);
        indptr.push(0);
        let counts: Vec<usize> = (0..nrows)
            .into_par_iter()
            .with_min_len(PAR_ROWS)
            .map(|r| row(r).iter().filter(|v| **v != 0.0).count())
            .collect();
        for c in counts {
            indptr.push(indptr.last().copied().unwrap_or(0) + c);
        }
        let nnz = indptr[nrows];
        let (mut indices, mut values) = (vec![0usize; nnz], vec![0.0; nnz]);
        let blocks = split_rows(&indptr, &mut indices, &mut values);
        blocks.into_par_iter().for_each(|(rows, cols, vals)| {
            let mut k = 0;
            for r in rows {
                for (c, &v) in row(r).iter().enumerate() {
                    if v != 0.0 {
                        (cols[k], vals[k]) = (c, v);
                        k += 1;
                    }
                }
            }
        });
        Csr {
            nrows,
            ncols,
            indptr,
            indices,
            values,
        }
    }

    /// Dense row-major copy (`nrows * ncols` entries).
    pub fn to_dense(&self) -> Vec<f64> {
        let mut d = vec![0.0; self.nrows * self.ncols];
        for r in 0..self.nrows {
            for k in self.indptr[r]..self.indptr[r + 1] {
                d[r * self.ncols + self.indices[k]] += self.values[k];
            }
        }
        d
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// `(column, value)` pairs of row `r` (empty if `r` is out of range).
    pub fn row(&self, r: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (s, e) = if r < self.nrows {
            (self.indptr[r], self.indptr[r + 1])
        } else {
            (0, 0)
        };
        self.indices[s..e]
            .iter()
            .copied()
            .zip(self.values[s..e].iter().copied())
    }

    /// Entry `(r, c)`, zero when not stored or out of range.
    pub fn get(&self, r: usize, c: usize) -> f64 {
        if r >= self.nrows {
            return 0.0;
        }
        let (s, e) = (self.indptr[r], self.indptr[r + 1]);
        match self.indices[s..e].binary_search(&c) {
            Ok(k) => self.values[s + k],
            Err(_) => 0.0,
        }
    }

    /// Matrix–vector product `A x` (rows in parallel when there are many).
    pub fn mul_vec(&self, x: &[f64]) -> Result<Vec<f64>, AutodiffError> {
        check_len("Csr::mul_vec", self.ncols, x.len())?;
        Ok((0..self.nrows)
            .into_par_iter()
            .with_min_len(PAR_ROWS)
            .map(|r| {
                let (s, e) = (self.indptr[r], self.indptr[r + 1]);
                let (cols, vals) = (&self.indices[s..e], &self.values[s..e]);
                cols.iter().zip(vals).map(|(&c, v)| v * x[c]).sum()
            })
            .collect())
    }

    /// Transposed product `Aᵀ y` without forming the transpose (J^T r for gradients);
    /// row blocks are summed in parallel when there are many.
    pub fn tr_mul_vec(&self, y: &[f64]) -> Result<Vec<f64>, AutodiffError> {
        check_len("Csr::tr_mul_vec", self.nrows, y.len())?;
        let n = self.ncols;
        let add_rows = |mut out: Vec<f64>, r: usize| {
            let (s, e) = (self.indptr[r], self.indptr[r + 1]);
            for (&c, v) in self.indices[s..e].iter().zip(&self.values[s..e]) {
                out[c] += v * y[r];
            }
            out
        };
        Ok((0..self.nrows)
            .into_par_iter()
            .with_min_len(PAR_ROWS)
            .fold(|| vec![0.0; n], add_rows)
            .reduce(|| vec![0.0; n], add_assign))
    }

    /// Transpose (CSR of Aᵀ, i.e. the CSC of A).
    pub fn transpose(&self) -> Csr {
        let mut counts = vec![0usize; self.ncols + 1];
        for &c in &self.indices {
            counts[c + 1] += 1;
        }
        for c in 0..self.ncols {
            counts[c + 1] += counts[c];
        }
        let mut next = counts.clone();
        let mut indices = vec![0usize; self.nnz()];
        let mut values = vec![0.0; self.nnz()];
        for r in 0..self.nrows {
            for (c, v) in self.row(r) {
                indices[next[c]] = r;
                values[next[c]] = v;
                next[c] += 1;
            }
        }
        Csr {
            nrows: self.ncols,
            ncols: self.nrows,
            indptr: counts,
            indices,
            values,
        }
    }

    /// Sparse product `A B` (Gustavson's row-by-row algorithm).
    pub fn matmul(&self, b: &Csr) -> Result<Csr, AutodiffError> {
        if self.ncols != b.nrows {
            return Err(AutodiffError::shape(
                "Csr::matmul",
                format!("rhs with {} rows", self.ncols),
                format!("{}x{}", b.nrows, b.ncols),
            ));
        }
        let mut acc = vec![0.0; b.ncols];
        let mut mark = vec![usize::MAX; b.ncols];
        let mut indptr = Vec::with_capacity(self.nrows + 1);
        let mut indices = Vec::new();
        let mut values = Vec::new();
        indptr.push(0);
        for r in 0..self.nrows {
            let start = indices.len();
            for (k, a) in self.row(r) {
                for (c, bv) in b.row(k) {
                    if mark[c] != r {
                        mark[c] = r;
                        acc[c] = 0.0;
                        indices.push(c);
                    }
                    acc[c] += a * bv;
                }
            }
            indices[start..].sort_unstable();
            values.extend(indices[start..].iter().map(|&c| acc[c]));
            indptr.push(indices.len());
        }
        Ok(Csr {
            nrows: self.nrows,
            ncols: b.ncols,
            indptr,
            indices,
            values,
        })
    }

    /// Sum `A + B` of equally shaped matrices.
    pub fn add(&self, b: &Csr) -> Result<Csr, AutodiffError> {
        self.lincomb(1.0, b, 1.0)
    }

    /// Linear combination `α A + β B` of equally shaped matrices (sorted merge per row).
    pub fn lincomb(&self, alpha: f64, b: &Csr, beta: f64) -> Result<Csr, AutodiffError> {
        if (self.nrows, self.ncols) != (b.nrows, b.ncols) {
            return Err(AutodiffError::shape(
                "Csr::lincomb",
                format!("{}x{}", self.nrows, self.ncols),
                format!("{}x{}", b.nrows, b.ncols),
            ));
        }
        let mut indptr = Vec::with_capacity(self.nrows + 1);
        let mut indices = Vec::with_capacity(self.nnz() + b.nnz());
        let mut values = Vec::with_capacity(self.nnz() + b.nnz());
        indptr.push(0);
        for r in 0..self.nrows {
            let (mut i, ie) = (self.indptr[r], self.indptr[r + 1]);
            let (mut j, je) = (b.indptr[r], b.indptr[r + 1]);
            while i < ie || j < je {
                let ci = if i < ie { self.indices[i] } else { usize::MAX };
                let cj = if j < je { b.indices[j] } else { usize::MAX };
                if ci < cj {
                    indices.push(ci);
                    values.push(alpha * self.values[i]);
                    i += 1;
                } else if cj < ci {
                    indices.push(cj);
                    values.push(beta * b.values[j]);
                    j += 1;
                } else {
                    indices.push(ci);
                    values.push(alpha * self.values[i] + beta * b.values[j]);
                    i += 1;
                    j += 1;
                }
            }
            indptr.push(indices.len());
        }
        Ok(Csr {
            nrows: self.nrows,
            ncols: self.ncols,
            indptr,
            indices,
            values,
        })
    }

    /// Multiplies every entry by `s`.
    pub fn scale(&mut self, s: f64) {
        self.values.iter_mut().for_each(|v| *v *= s);
    }

    /// Left-multiplies by `diag(d)`: row `r` is scaled by `d[r]`.
    pub fn scale_rows(&mut self, d: &[f64]) -> Result<(), AutodiffError> {
        check_len("Csr::scale_rows", self.nrows, d.len())?;
        for (r, &s) in d.iter().enumerate() {
            let (a, b) = (self.indptr[r], self.indptr[r + 1]);
            self.values[a..b].iter_mut().for_each(|v| *v *= s);
        }
        Ok(())
    }

    /// Stacks matrices with equal column counts on top of each other.
    pub fn vstack(blocks: &[&Csr]) -> Result<Csr, AutodiffError> {
        let ncols = blocks.first().map_or(0, |b| b.ncols);
        let mut out = Csr::zeros(0, ncols);
        for b in blocks {
            if b.ncols != ncols {
                return Err(AutodiffError::shape(
                    "Csr::vstack",
                    format!("{ncols} columns"),
                    format!("{} columns", b.ncols),
                ));
            }
            let base = out.nnz();
            out.indices.extend_from_slice(&b.indices);
            out.values.extend_from_slice(&b.values);
            out.indptr.extend(b.indptr[1..].iter().map(|p| p + base));
            out.nrows += b.nrows;
        }
        Ok(out)
    }

    /// Places matrices with equal row counts side by side.
    pub fn hstack(blocks: &[&Csr]) -> Result<Csr, AutodiffError> {
        let nrows = blocks.first().map_or(0, |b| b.nrows);
        if let Some(b) = blocks.iter().find(|b| b.nrows != nrows) {
            return Err(AutodiffError::shape(
                "Csr::hstack",
                format!("{nrows} rows"),
                format!("{} rows", b.nrows),
            ));
        }
        let ncols = blocks.iter().map(|b| b.ncols).sum();
        let nnz = blocks.iter().map(|b| b.nnz()).sum();
        let mut indptr = Vec::with_capacity(nrows + 1);
        let mut indices = Vec::with_capacity(nnz);
        let mut values = Vec::with_capacity(nnz);
        indptr.push(0);
        for r in 0..nrows {
            let mut offset = 0;
            for b in blocks {
                for (c, v) in b.row(r) {
                    indices.push(c + offset);
                    values.push(v);
                }
                offset += b.ncols;
            }
            indptr.push(indices.len());
        }
        Ok(Csr {
            nrows,
            ncols,
            indptr,
            indices,
            values,
        })
    }

    /// The rows listed in `rows` (in that order, repeats allowed).
    pub fn select_rows(&self, rows: &[usize]) -> Result<Csr, AutodiffError> {
        let mut indptr = Vec::with_capacity(rows.len() + 1);
        let mut indices = Vec::new();
        let mut values = Vec::new();
        indptr.push(0);
        for &r in rows {
            if r >= self.nrows {
                return Err(AutodiffError::IndexOutOfRange {
                    context: "Csr::select_rows".into(),
                    index: r,
                    len: self.nrows,
                });
            }
            let (s, e) = (self.indptr[r], self.indptr[r + 1]);
            indices.extend_from_slice(&self.indices[s..e]);
            values.extend_from_slice(&self.values[s..e]);
            indptr.push(indices.len());
        }
        Ok(Csr {
            nrows: rows.len(),
            ncols: self.ncols,
            indptr,
            indices,
            values,
        })
    }

    /// Gram matrix `AᵀA` (the Gauss–Newton approximation of the Hessian).
    pub fn gram(&self) -> Csr {
        self.transpose()
            .matmul(self)
            .expect("AᵀA shapes always agree")
    }
}

/// `a += b` element-wise, returning `a` (the reduction of parallel partial sums).
pub(crate) fn add_assign(mut a: Vec<f64>, b: Vec<f64>) -> Vec<f64> {
    a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
    a
}

/// One parallel task of [`Csr::from_dense_rows`]: its rows and their entries' slices.
type RowBlock<'a> = (Range<usize>, &'a mut [usize], &'a mut [f64]);

/// Cuts `indices`/`values` into the disjoint slices of consecutive [`PAR_ROWS`]-row blocks.
fn split_rows<'a>(
    indptr: &[usize],
    mut indices: &'a mut [usize],
    mut values: &'a mut [f64],
) -> Vec<RowBlock<'a>> {
    let nrows = indptr.len() - 1;
    (0..nrows.div_ceil(PAR_ROWS))
        .map(|b| {
            let rows = b * PAR_ROWS..((b + 1) * PAR_ROWS).min(nrows);
            let len = indptr[rows.end] - indptr[rows.start];
            let (cols, rest_i) = std::mem::take(&mut indices).split_at_mut(len);
            let (vals, rest_v) = std::mem::take(&mut values).split_at_mut(len);
            (indices, values) = (rest_i, rest_v);
            (rows, cols, vals)
        })
        .collect()
}
