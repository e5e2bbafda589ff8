//! `DenseNormal`: the Gauss–Newton normal equations JᵀJ, Jᵀr and the cost ½‖r‖² of a
//! problem with few parameters, summed residual row by residual row in parallel so J
//! itself is never stored (Ceres' `DENSE_NORMAL_CHOLESKY` evaluation).

use crate::error::check_len;
use crate::{AutodiffError, Csr, Jet};
use rayon::prelude::*;
use std::ops::Range;

/// Normal equations at one point: JᵀJ (n×n, row-major, symmetric), Jᵀr and ½‖r‖².
#[derive(Clone, Debug, PartialEq)]
pub struct DenseNormal {
    /// Number of parameters n.
    pub n: usize,
    /// JᵀJ, row-major, both triangles.
    pub jtj: Vec<f64>,
    /// Jᵀr.
    pub jtr: Vec<f64>,
    /// ½‖r‖².
    pub cost: f64,
}

/// A partial sum over some residual rows (the upper triangle of JᵀJ only), one per
/// parallel task of [`DenseNormal::accumulate`].
pub struct NormalRows {
    n: usize,
    upper: Vec<f64>,
    jtr: Vec<f64>,
    sq: f64,
}

impl NormalRows {
    fn zeros(n: usize) -> Self {
        NormalRows {
            n,
            upper: vec![0.0; n * n],
            jtr: vec![0.0; n],
            sq: 0.0,
        }
    }

    /// Adds residual `r` with the dense gradient `d = ∂r/∂x` (n entries).
    #[inline]
    pub fn add_row(&mut self, r: f64, d: &[f64]) {
        let n = self.n;
        for ((a, &da), (row, g)) in d
            .iter()
            .enumerate()
            .zip(self.upper.chunks_exact_mut(n).zip(&mut self.jtr))
        {
            for (u, &db) in row[a..].iter_mut().zip(&d[a..]) {
                *u += da * db;
            }
            *g += da * r;
        }
        self.sq += r * r;
    }

    /// Adds residuals held as [`Jet`]s (value and gradient).
    pub fn add_jets<const N: usize>(&mut self, jets: &[Jet<N>]) {
        self.add_fixed(jets.iter().map(|j| (j.v, &j.d)));
    }

    /// Adds rows `(r, ∂r/∂x)` of a width known at compile time through a kernel the
    /// compiler unrolls and vectorises: full N×N outer products summed on the stack,
    /// folded into the upper triangle once per call.
    fn add_fixed<'a, const N: usize>(&mut self, rows: impl Iterator<Item = (f64, &'a [f64; N])>) {
        if self.n != N {
            rows.for_each(|(r, d)| self.add_row(r, d));
            return;
        }
        let mut g = [[0.0; N]; N];
        let mut t = [0.0; N];
        let mut sq = 0.0;
        for (r, d) in rows {
            for ((ga, ta), &da) in g.iter_mut().zip(&mut t).zip(d) {
                ga.iter_mut().zip(d).for_each(|(u, &db)| *u += da * db);
                *ta += da * r;
            }
            sq += r * r;
        }
        for (a, (ga, ta)) in g.iter().zip(&t).enumerate() {
            let row = &mut self.upper[a * N..a * N + N];
            row[a..].iter_mut().zip(&ga[a..]).for_each(|(u, v)| *u += v);
            self.jtr[a] += ta;
        }
        self.sq += sq;
    }

    /// Adds dense rows `j` (row-major, n wide) with residuals `r`, through
    /// [`NormalRows::add_fixed`] for the widths of small problems.
    fn add_dense(&mut self, r: &[f64], j: &[f64]) {
        fn fixed<const N: usize>(acc: &mut NormalRows, r: &[f64], j: &[f64]) {
            let rows = j
                .chunks_exact(N)
                .filter_map(|c| <&[f64; N]>::try_from(c).ok());
            acc.add_fixed(r.iter().copied().zip(rows));
        }
        let n = self.n;
        match n {
            1 => fixed::<1>(self, r, j),
            2 => fixed::<2>(self, r, j),
            3 => fixed::<3>(self, r, j),
            4 => fixed::<4>(self, r, j),
            5 => fixed::<5>(self, r, j),
            6 => fixed::<6>(self, r, j),
            7 => fixed::<7>(self, r, j),
            8 => fixed::<8>(self, r, j),
            9 => fixed::<9>(self, r, j),
            10 => fixed::<10>(self, r, j),
            11 => fixed::<11>(self, r, j),
            12 => fixed::<12>(self, r, j),
            _ => r
                .iter()
                .zip(j.chunks_exact(n.max(1)))
                .for_each(|(&ri, d)| self.add_row(ri, d)),
        }
    }

    /// Adds residual `r` with the sparse gradient `(cols, vals)`, columns increasing.
    fn add_sparse_row(&mut self, r: f64, cols: &[usize], vals: &[f64]) {
        let n = self.n;
        for (k, (&ca, &va)) in cols.iter().zip(vals).enumerate() {
            let row = &mut self.upper[ca * n..ca * n + n];
            for (&cb, &vb) in cols[k..].iter().zip(&vals[k..]) {
                row[cb] += va * vb;
            }
            self.jtr[ca] += va * r;
        }
        self.sq += r * r;
    }

    fn merge(mut self, o: NormalRows) -> NormalRows {
        let add = |a: &mut [f64], b: &[f64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        add(&mut self.upper, &o.upper);
        add(&mut self.jtr, &o.jtr);
        self.sq += o.sq;
        self
    }
}

impl DenseNormal {
    /// Sums rows in parallel: `0..items` is cut into runs of `chunk`, each run handed
    /// to `add` with a fresh partial sum; the partial sums are then merged and the lower
    /// triangle mirrored. Few parameters keep partial sums tiny, so tasks stay cheap.
    pub fn accumulate(
        n: usize,
        items: usize,
        chunk: usize,
        add: impl Fn(Range<usize>, &mut NormalRows) + Sync,
    ) -> DenseNormal {
        let chunk = chunk.max(1);
        let sum = (0..items.div_ceil(chunk))
            .into_par_iter()
            .fold(
                || NormalRows::zeros(n),
                |mut rows, t| {
                    add(t * chunk..((t + 1) * chunk).min(items), &mut rows);
                    rows
                },
            )
            .reduce(|| NormalRows::zeros(n), NormalRows::merge);
        let mut jtj = sum.upper;
        for a in 0..n {
            for b in 0..a {
                jtj[a * n + b] = jtj[b * n + a];
            }
        }
        DenseNormal {
            n,
            jtj,
            jtr: sum.jtr,
            cost: 0.5 * sum.sq,
        }
    }

    /// From residuals and their CSR Jacobian (the default of
    /// [`LeastSquares::normal_equations`](crate::LeastSquares::normal_equations)).
    pub fn from_jacobian(r: &[f64], j: &Csr) -> Result<DenseNormal, AutodiffError> {
        check_len("DenseNormal residuals", j.nrows, r.len())?;
        Ok(Self::accumulate(
            j.ncols,
            j.nrows,
            ROWS_PER_TASK,
            |rows, acc| {
                for i in rows {
                    let (s, e) = (j.indptr[i], j.indptr[i + 1]);
                    acc.add_sparse_row(r[i], &j.indices[s..e], &j.values[s..e]);
                }
            },
        ))
    }

    /// From residuals and their dense row-major Jacobian (`r.len()` rows of `n`).
    pub fn from_dense(r: &[f64], n: usize, j: &[f64]) -> Result<DenseNormal, AutodiffError> {
        check_len("DenseNormal jacobian", r.len() * n, j.len())?;
        Ok(Self::accumulate(n, r.len(), ROWS_PER_TASK, |rows, acc| {
            acc.add_dense(&r[rows.clone()], &j[rows.start * n..rows.end * n]);
        }))
    }

    /// The diagonal of JᵀJ.
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.jtj[i * self.n + i]).collect()
    }
}

/// Residual rows per parallel task when summing stored Jacobians.
const ROWS_PER_TASK: usize = 4096;
