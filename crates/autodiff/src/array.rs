//! `Array`: Chumpy-style differentiable arrays — a value plus the means to get its
//! sparse Jacobian with respect to chosen free variables.
//!
//! Evaluation is eager: every operation computes its value at once and, when an operand
//! depends on a variable, the sparse local Jacobian ∂out/∂operand. [`Array::jacobian`]
//! chains local Jacobians forward (sparse products, as chumpy does);
//! [`Array::vjp`] / [`Array::gradient`] run the reverse (transpose) accumulation, which
//! for scalar objectives with very many parameters never forms a Jacobian wider than
//! one row. Operations return `Result` because shapes are checked at run time.

use crate::error::{check_len, AutodiffError};
use crate::{Csr, DenseNormal, DynJet, Jet, LeastSquares, Node};
use rayon::prelude::*;
use std::collections::HashMap;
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

/// Forward Jacobians with at most this many columns are accumulated as dense rows
/// (tall-skinny problems such as rigid alignment), avoiding index bookkeeping.
const DENSE_JACOBIAN_COLS: usize = 32;

/// Dense Jacobian entries per parallel task (forward chains of long arrays).
const PAR_ENTRIES: usize = 1 << 15;

/// A Jacobian during forward accumulation: dense row-major or CSR.
#[derive(Clone)]
enum Fwd {
    Dense(Vec<f64>),
    Sparse(Csr),
}

/// Takes a shared Jacobian out of its `Rc`, copying only if still shared.
fn owned(j: Rc<Fwd>) -> Fwd {
    Rc::try_unwrap(j).unwrap_or_else(|shared| (*shared).clone())
}

/// A local Jacobian ∂out/∂operand; the structured cases skip sparse products.
enum Local {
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
struct MatmulLocal {
    /// The other factor (B when X = A, A when X = B).
    other: Array,
    dims: MatmulDims,
}

/// Sizes of a product and which factor it is differentiated by.
#[derive(Clone, Copy)]
struct MatmulDims {
    m: usize,
    k: usize,
    n: usize,
    /// True for X = B (∂C_ij/∂B_lj = A_il), false for X = A (∂C_ij/∂A_il = B_lj).
    wrt_rhs: bool,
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
    fn chain(&self, j: Rc<Fwd>, ncols: usize) -> Result<Rc<Fwd>, AutodiffError> {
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
    fn chain_add(&self, j: &Fwd, acc: &mut Fwd, ncols: usize) -> Result<(), AutodiffError> {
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
    fn tr_mul_vec(&self, adj: &[f64]) -> Result<Vec<f64>, AutodiffError> {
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

impl std::fmt::Debug for Array {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Array")
            .field("shape", &self.0.shape)
            .field("live", &self.is_live())
            .field("value", &self.0.value)
            .finish()
    }
}

/// How an operand's elements map onto the output's in a broadcast.
#[derive(Clone, Copy)]
enum Bcast {
    Same,
    Scalar,
    /// Output (.., k) against a 1-D operand of length k.
    Row(usize),
}

impl Bcast {
    /// The operand indices of outputs 0, 1, 2, … (no division per element).
    fn indices(self) -> impl Iterator<Item = usize> {
        std::iter::successors(Some(0), move |&i| {
            Some(match self {
                Bcast::Same => i + 1,
                Bcast::Scalar => 0,
                Bcast::Row(k) if i + 1 >= k => 0,
                Bcast::Row(_) => i + 1,
            })
        })
    }
}

fn shape_str(s: &[usize]) -> String {
    format!("{s:?}")
}

/// The Jacobian of a map where output i depends only on input `col(i)` with
/// derivative `d[i]` (one entry per row).
fn one_per_row(ncols: usize, cols: impl Iterator<Item = usize>, d: Vec<f64>) -> Csr {
    let n = d.len();
    Csr {
        nrows: n,
        ncols,
        indptr: (0..=n).collect(),
        indices: cols.collect(),
        values: d,
    }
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

    // ---- element-wise ----------------------------------------------------------

    fn broadcast(
        &self,
        other: &Array,
        context: &str,
    ) -> Result<(Vec<usize>, Bcast, Bcast), AutodiffError> {
        let (sa, sb) = (self.shape(), other.shape());
        if sa == sb {
            return Ok((sa.to_vec(), Bcast::Same, Bcast::Same));
        }
        if other.len() == 1 {
            return Ok((sa.to_vec(), Bcast::Same, Bcast::Scalar));
        }
        if self.len() == 1 {
            return Ok((sb.to_vec(), Bcast::Scalar, Bcast::Same));
        }
        if sb.len() == 1 && sa.len() >= 2 && sa.last() == sb.first() {
            return Ok((sa.to_vec(), Bcast::Same, Bcast::Row(sb[0])));
        }
        if sa.len() == 1 && sb.len() >= 2 && sb.last() == sa.first() {
            return Ok((sb.to_vec(), Bcast::Row(sa[0]), Bcast::Same));
        }
        Err(AutodiffError::shape(context, shape_str(sa), shape_str(sb)))
    }

    /// Element-wise binary op with broadcasting; `f(a, b) -> (value, ∂/∂a, ∂/∂b)`.
    fn binary(
        &self,
        other: &Array,
        context: &str,
        f: impl Fn(f64, f64) -> (f64, f64, f64),
    ) -> Result<Array, AutodiffError> {
        let (shape, ba, bb) = self.broadcast(other, context)?;
        let n: usize = shape.iter().product();
        let (va, vb) = (self.value(), other.value());
        let mut value = Vec::with_capacity(n);
        let (mut da, mut db) = (Vec::new(), Vec::new());
        for (ia, ib) in ba.indices().zip(bb.indices()).take(n) {
            let (v, a, b) = f(va[ia], vb[ib]);
            value.push(v);
            if self.is_live() {
                da.push(a);
            }
            if other.is_live() {
                db.push(b);
            }
        }
        let local = |b: Bcast, len: usize, d: Vec<f64>| match b {
            Bcast::Same if d.iter().all(|&v| v == 1.0) => Local::Identity,
            Bcast::Same => Local::Diagonal(d),
            _ => Local::Broadcast { period: len, d },
        };
        let mut parents = Vec::new();
        if self.is_live() {
            parents.push((self.clone(), local(ba, self.len(), da)));
        }
        if other.is_live() {
            parents.push((other.clone(), local(bb, other.len(), db)));
        }
        Ok(Array::op(value, shape, parents))
    }

    /// `self + other` (broadcasting: equal shapes, a scalar, or a trailing row).
    pub fn add(&self, other: &Array) -> Result<Array, AutodiffError> {
        self.binary(other, "Array::add", |a, b| (a + b, 1.0, 1.0))
    }

    /// `self − other` (broadcasting as in [`Array::add`]).
    pub fn sub(&self, other: &Array) -> Result<Array, AutodiffError> {
        self.binary(other, "Array::sub", |a, b| (a - b, 1.0, -1.0))
    }

    /// Element-wise `self · other` (broadcasting as in [`Array::add`]).
    pub fn mul(&self, other: &Array) -> Result<Array, AutodiffError> {
        self.binary(other, "Array::mul", |a, b| (a * b, b, a))
    }

    /// Element-wise `self / other` (broadcasting as in [`Array::add`]).
    pub fn div(&self, other: &Array) -> Result<Array, AutodiffError> {
        self.binary(other, "Array::div", |a, b| (a / b, 1.0 / b, -a / (b * b)))
    }

    /// Applies a scalar function element-wise; `f` gets a [`Jet<1>`] so its derivative
    /// comes for free: `a.map(|x| x.sin() * 2.0)`.
    pub fn map(&self, f: impl Fn(Jet<1>) -> Jet<1>) -> Array {
        let n = self.len();
        let mut value = Vec::with_capacity(n);
        let mut d = Vec::with_capacity(if self.is_live() { n } else { 0 });
        for &v in self.value() {
            let j = f(Jet::variable(v, 0));
            value.push(j.v);
            if self.is_live() {
                d.push(j.d[0]);
            }
        }
        let parents = if self.is_live() {
            vec![(self.clone(), Local::Diagonal(d))]
        } else {
            Vec::new()
        };
        Array::op(value, self.shape().to_vec(), parents)
    }

    /// `c · self` for a constant c.
    pub fn scale(&self, c: f64) -> Array {
        self.map(|x| x * c)
    }

    /// Element-wise negation.
    pub fn neg(&self) -> Array {
        self.map(|x| -x)
    }

    /// Element-wise square.
    pub fn sq(&self) -> Array {
        self.map(|x| x * x)
    }

    // ---- linear algebra --------------------------------------------------------

    fn as_matrix(&self, context: &str) -> Result<(usize, usize), AutodiffError> {
        match *self.shape() {
            [r, c] => Ok((r, c)),
            [n] => Ok((n, 1)),
            _ => Err(AutodiffError::shape(
                context,
                "1-D or 2-D",
                shape_str(self.shape()),
            )),
        }
    }

    /// Matrix product of 2-D arrays (a 1-D right operand is a column vector, giving
    /// a 1-D result). Either side may be constant or live.
    pub fn matmul(&self, other: &Array) -> Result<Array, AutodiffError> {
        let (m, k) = match *self.shape() {
            [r, c] => (r, c),
            _ => {
                return Err(AutodiffError::shape(
                    "Array::matmul lhs",
                    "2-D",
                    shape_str(self.shape()),
                ))
            }
        };
        let (k2, n) = other.as_matrix("Array::matmul rhs")?;
        if k != k2 {
            return Err(AutodiffError::shape(
                "Array::matmul",
                format!("rhs with {k} rows"),
                shape_str(other.shape()),
            ));
        }
        let (a, b) = (self.value(), other.value());
        let mut value = vec![0.0; m * n];
        for (c_row, a_row) in value
            .chunks_exact_mut(n.max(1))
            .zip(a.chunks_exact(k.max(1)))
        {
            for (&ail, b_row) in a_row.iter().zip(b.chunks_exact(n.max(1))) {
                c_row
                    .iter_mut()
                    .zip(b_row)
                    .for_each(|(c, &bv)| *c += ail * bv);
            }
        }
        let mut parents = Vec::new();
        let local = |other: &Array, wrt_rhs| {
            Local::Matmul(MatmulLocal {
                other: other.clone(),
                dims: MatmulDims { m, k, n, wrt_rhs },
            })
        };
        if self.is_live() {
            parents.push((self.clone(), local(other, false)));
        }
        if other.is_live() {
            parents.push((other.clone(), local(self, true)));
        }
        let shape = if other.shape().len() == 1 {
            vec![m]
        } else {
            vec![m, n]
        };
        Ok(Array::op(value, shape, parents))
    }

    /// `M · self` for a constant sparse matrix M: a 1-D self gives M x; a 2-D (k, c)
    /// self gives the (rows(M), c) product (e.g. a joint regressor times vertices).
    pub fn sparse_matmul(m: &Csr, x: &Array) -> Result<Array, AutodiffError> {
        let (k, c) = x.as_matrix("Array::sparse_matmul rhs")?;
        if m.ncols != k {
            return Err(AutodiffError::shape(
                "Array::sparse_matmul",
                format!("rhs with {} rows", m.ncols),
                shape_str(x.shape()),
            ));
        }
        let xv = x.value();
        let mut value = vec![0.0; m.nrows * c];
        for r in 0..m.nrows {
            for (l, v) in m.row(r) {
                for j in 0..c {
                    value[r * c + j] += v * xv[l * c + j];
                }
            }
        }
        let mut parents = Vec::new();
        if x.is_live() {
            // ∂Y_rj/∂X_lj = M_rl (M ⊗ I_c).
            let mut indptr = Vec::with_capacity(m.nrows * c + 1);
            let mut indices = Vec::with_capacity(m.nnz() * c);
            let mut values = Vec::with_capacity(m.nnz() * c);
            indptr.push(0);
            for r in 0..m.nrows {
                for j in 0..c {
                    for (l, v) in m.row(r) {
                        indices.push(l * c + j);
                        values.push(v);
                    }
                    indptr.push(indices.len());
                }
            }
            parents.push((
                x.clone(),
                Local::Sparse(Csr {
                    nrows: m.nrows * c,
                    ncols: k * c,
                    indptr,
                    indices,
                    values,
                }),
            ));
        }
        let shape = if x.shape().len() == 1 {
            vec![m.nrows]
        } else {
            vec![m.nrows, c]
        };
        Ok(Array::op(value, shape, parents))
    }

    /// Transpose of a 2-D array.
    pub fn transpose(&self) -> Result<Array, AutodiffError> {
        let (r, c) = match *self.shape() {
            [r, c] => (r, c),
            _ => {
                return Err(AutodiffError::shape(
                    "Array::transpose",
                    "2-D",
                    shape_str(self.shape()),
                ))
            }
        };
        // Output (j, i) comes from input (i, j).
        let src: Vec<usize> = (0..r * c).map(|o| (o % r) * c + o / r).collect();
        self.gather_flat(&src, vec![c, r])
    }

    // ---- structure -------------------------------------------------------------

    /// The same values with a new shape of equal size.
    pub fn reshape(&self, shape: &[usize]) -> Result<Array, AutodiffError> {
        Self::checked_shape("Array::reshape", self.len(), shape)?;
        let parents = if self.is_live() {
            vec![(self.clone(), Local::Identity)]
        } else {
            Vec::new()
        };
        Ok(Array::op(self.value().to_vec(), shape.to_vec(), parents))
    }

    fn gather_flat(&self, src: &[usize], shape: Vec<usize>) -> Result<Array, AutodiffError> {
        if let Some(&bad) = src.iter().find(|&&i| i >= self.len()) {
            return Err(AutodiffError::IndexOutOfRange {
                context: "Array gather".into(),
                index: bad,
                len: self.len(),
            });
        }
        let value = src.iter().map(|&i| self.value()[i]).collect();
        let parents = if self.is_live() {
            vec![(
                self.clone(),
                Local::Sparse(one_per_row(
                    self.len(),
                    src.iter().copied(),
                    vec![1.0; src.len()],
                )),
            )]
        } else {
            Vec::new()
        };
        Ok(Array::op(value, shape, parents))
    }

    /// Elements at flat indices (repeats allowed), as a 1-D array.
    pub fn take(&self, indices: &[usize]) -> Result<Array, AutodiffError> {
        self.gather_flat(indices, vec![indices.len()])
    }

    /// Rows of a 2-D array (repeats allowed), e.g. selected vertices of an (N, 3) array.
    pub fn rows(&self, rows: &[usize]) -> Result<Array, AutodiffError> {
        let (nr, c) = match *self.shape() {
            [r, c] => (r, c),
            _ => {
                return Err(AutodiffError::shape(
                    "Array::rows",
                    "2-D",
                    shape_str(self.shape()),
                ))
            }
        };
        if let Some(&bad) = rows.iter().find(|&&r| r >= nr) {
            return Err(AutodiffError::IndexOutOfRange {
                context: "Array::rows".into(),
                index: bad,
                len: nr,
            });
        }
        let src: Vec<usize> = rows
            .iter()
            .flat_map(|&r| (0..c).map(move |j| r * c + j))
            .collect();
        self.gather_flat(&src, vec![rows.len(), c])
    }

    /// Concatenation of the flattened arrays (1-D result), chumpy's
    /// `ch.concatenate([a.ravel(), ...])`.
    pub fn concat(parts: &[&Array]) -> Array {
        let n: usize = parts.iter().map(|p| p.len()).sum();
        let value: Vec<f64> = parts
            .iter()
            .flat_map(|p| p.value().iter().copied())
            .collect();
        let mut parents = Vec::new();
        let mut offset = 0;
        for p in parts {
            if p.is_live() {
                // Output rows offset..offset+len each pick one input element.
                let len = p.len();
                let indptr = (0..=n)
                    .map(|r| r.clamp(offset, offset + len) - offset)
                    .collect();
                let j = Csr {
                    nrows: n,
                    ncols: len,
                    indptr,
                    indices: (0..len).collect(),
                    values: vec![1.0; len],
                };
                parents.push(((*p).clone(), Local::Sparse(j)));
            }
            offset += p.len();
        }
        Array::op(value, vec![n], parents)
    }

    /// Stacks arrays along rows: 2-D parts contribute their rows, 1-D parts one row;
    /// all must have the same number of columns.
    pub fn vstack(parts: &[&Array]) -> Result<Array, AutodiffError> {
        let mut cols = None;
        let mut rows = 0;
        for p in parts {
            let (r, c) = match *p.shape() {
                [r, c] => (r, c),
                [c] => (1, c),
                _ => {
                    return Err(AutodiffError::shape(
                        "Array::vstack",
                        "1-D or 2-D",
                        shape_str(p.shape()),
                    ))
                }
            };
            let want = *cols.get_or_insert(c);
            if want != c {
                return Err(AutodiffError::shape(
                    "Array::vstack",
                    format!("{want} columns"),
                    shape_str(p.shape()),
                ));
            }
            rows += r;
        }
        Array::concat(parts).reshape(&[rows, cols.unwrap_or(0)])
    }

    /// Sum of all elements (scalar result).
    pub fn sum(&self) -> Array {
        let parents = if self.is_live() {
            let n = self.len();
            vec![(
                self.clone(),
                Local::Sparse(Csr {
                    nrows: 1,
                    ncols: n,
                    indptr: vec![0, n],
                    indices: (0..n).collect(),
                    values: vec![1.0; n],
                }),
            )]
        } else {
            Vec::new()
        };
        Array::op(vec![self.value().iter().sum()], vec![], parents)
    }

    /// Mean of all elements (scalar result; NaN for an empty array).
    pub fn mean(&self) -> Array {
        self.sum().scale(1.0 / self.len() as f64)
    }

    /// Rotation matrix (3, 3) of an axis-angle array of 3 elements.
    pub fn rodrigues(&self) -> Result<Array, AutodiffError> {
        check_len("Array::rodrigues", 3, self.len())?;
        let v = self.value();
        let (m, jac) = crate::rotation::rodrigues_with_jacobian([v[0], v[1], v[2]]);
        let parents = if self.is_live() {
            let dense: Vec<f64> = jac.iter().flatten().copied().collect();
            vec![(self.clone(), Local::Sparse(Csr::from_dense(9, 3, &dense)?))]
        } else {
            Vec::new()
        };
        Ok(Array::op(m.to_vec(), vec![3, 3], parents))
    }

    /// A small vector function written with [`DynJet`]s (dense local Jacobian), for
    /// custom operations on few inputs.
    pub fn map_dyn(
        &self,
        f: impl FnOnce(&[DynJet]) -> Vec<DynJet>,
    ) -> Result<Array, AutodiffError> {
        let (value, jac) = DynJet::jacobian(self.value(), f);
        let m = value.len();
        let parents = if self.is_live() {
            vec![(
                self.clone(),
                Local::Sparse(Csr::from_dense(m, self.len(), &jac)?),
            )]
        } else {
            Vec::new()
        };
        Ok(Array::op(value, vec![m], parents))
    }

    /// Applies a [`Node`] (hand-derived Jacobian, e.g. a body model) to the flattened
    /// array; the output is 1-D of length `node.output_len()`.
    pub fn apply(&self, node: &dyn Node) -> Result<Array, AutodiffError> {
        check_len("Array::apply input", node.input_len(), self.len())?;
        let (value, j) = node.eval(self.value(), self.is_live())?;
        check_len("Array::apply output", node.output_len(), value.len())?;
        let parents = match (self.is_live(), j) {
            (false, _) => Vec::new(),
            (true, Some(j)) if (j.nrows, j.ncols) == (value.len(), self.len()) => {
                vec![(self.clone(), Local::Sparse(j))]
            }
            (true, Some(j)) => {
                return Err(AutodiffError::shape(
                    "Array::apply jacobian",
                    format!("{}x{}", value.len(), self.len()),
                    format!("{}x{}", j.nrows, j.ncols),
                ))
            }
            (true, None) => {
                return Err(AutodiffError::invalid(
                    "Array::apply",
                    "node returned no jacobian",
                ))
            }
        };
        Ok(Array::op(value, vec![node.output_len()], parents))
    }

    // ---- differentiation -------------------------------------------------------

    /// Live nodes reachable from `self`, parents before children.
    fn topo_order(&self) -> Vec<Array> {
        let mut order = Vec::new();
        let mut seen: HashMap<*const Inner, ()> = HashMap::new();
        let mut stack: Vec<(Array, bool)> = vec![(self.clone(), false)];
        while let Some((node, expanded)) = stack.pop() {
            if expanded {
                order.push(node);
                continue;
            }
            if !node.is_live() || seen.insert(node.id(), ()).is_some() {
                continue;
            }
            stack.push((node.clone(), true));
            if let Kind::Op(parents) = &node.0.kind {
                for (p, _) in parents {
                    stack.push((p.clone(), false));
                }
            }
        }
        order
    }

    fn column_offsets(wrt: &[&Array]) -> Result<(HashMap<u64, usize>, usize), AutodiffError> {
        let mut offsets = HashMap::new();
        let mut total = 0;
        for (k, v) in wrt.iter().enumerate() {
            let Kind::Variable(id) = v.0.kind else {
                return Err(AutodiffError::invalid(
                    "Array::jacobian",
                    format!("wrt[{k}] is not a variable"),
                ));
            };
            if offsets.insert(id, total).is_some() {
                return Err(AutodiffError::invalid(
                    "Array::jacobian",
                    format!("wrt[{k}] listed twice"),
                ));
            }
            total += v.len();
        }
        Ok((offsets, total))
    }

    /// Sparse Jacobian of the flattened value with respect to the concatenated
    /// flattened variables `wrt` (forward accumulation of sparse products).
    pub fn jacobian(&self, wrt: &[&Array]) -> Result<Csr, AutodiffError> {
        match self.forward_jacobian(wrt)? {
            (ncols, None) => Ok(Csr::zeros(self.len(), ncols)),
            (_, Some(Fwd::Sparse(j))) => Ok(j),
            (ncols, Some(Fwd::Dense(d))) => Csr::from_dense(self.len(), ncols, &d),
        }
    }

    /// The forward-accumulated Jacobian with its column count (`None`: constant),
    /// dense rows when there are few columns.
    fn forward_jacobian(&self, wrt: &[&Array]) -> Result<(usize, Option<Fwd>), AutodiffError> {
        let (offsets, ncols) = Self::column_offsets(wrt)?;
        let dense = ncols <= DENSE_JACOBIAN_COLS;
        let order = self.topo_order();
        // How many operations still read each node's Jacobian: the last one takes it,
        // so element-wise chains scale or add in place instead of copying.
        let mut uses: HashMap<*const Inner, usize> = HashMap::new();
        for node in &order {
            if let Kind::Op(parents) = &node.0.kind {
                for (p, _) in parents {
                    *uses.entry(p.id()).or_default() += 1;
                }
            }
        }
        let mut jac: HashMap<*const Inner, Rc<Fwd>> = HashMap::new();
        for node in order {
            let j = match &node.0.kind {
                Kind::Constant => None,
                Kind::Variable(id) => offsets.get(id).map(|&off| {
                    let n = node.len();
                    if dense {
                        let mut d = vec![0.0; n * ncols];
                        (0..n).for_each(|i| d[i * ncols + off + i] = 1.0);
                        Rc::new(Fwd::Dense(d))
                    } else {
                        Rc::new(Fwd::Sparse(one_per_row(ncols, off..off + n, vec![1.0; n])))
                    }
                }),
                Kind::Op(parents) => {
                    let mut acc: Option<Rc<Fwd>> = None;
                    for (p, local) in parents {
                        let Some(jp) = take_use(&mut jac, &mut uses, p.id()) else {
                            continue;
                        };
                        acc = Some(match acc {
                            None => local.chain(jp, ncols)?,
                            Some(a) => {
                                let mut a = owned(a);
                                local.chain_add(&jp, &mut a, ncols)?;
                                Rc::new(a)
                            }
                        });
                    }
                    acc
                }
            };
            if let Some(j) = j {
                jac.insert(node.id(), j);
            }
        }
        Ok((ncols, jac.remove(&self.id()).map(owned)))
    }

    /// Vector–Jacobian product vᵀ J with respect to `wrt` by reverse accumulation.
    pub fn vjp(&self, v: &[f64], wrt: &[&Array]) -> Result<Vec<f64>, AutodiffError> {
        check_len("Array::vjp", self.len(), v.len())?;
        let (offsets, ncols) = Self::column_offsets(wrt)?;
        let mut out = vec![0.0; ncols];
        let mut adjoint: HashMap<*const Inner, Vec<f64>> = HashMap::new();
        adjoint.insert(self.id(), v.to_vec());
        for node in self.topo_order().iter().rev() {
            let Some(adj) = adjoint.remove(&node.id()) else {
                continue;
            };
            match &node.0.kind {
                Kind::Constant => {}
                Kind::Variable(id) => {
                    if let Some(&off) = offsets.get(id) {
                        out[off..off + adj.len()]
                            .iter_mut()
                            .zip(&adj)
                            .for_each(|(o, a)| *o += a);
                    }
                }
                Kind::Op(parents) => {
                    for (p, local) in parents {
                        let contrib = local.tr_mul_vec(&adj)?;
                        match adjoint.get_mut(&p.id()) {
                            Some(a) => a.iter_mut().zip(&contrib).for_each(|(x, c)| *x += c),
                            None => {
                                adjoint.insert(p.id(), contrib);
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }

    /// Gradient of a single-element array with respect to `wrt` (reverse mode).
    pub fn gradient(&self, wrt: &[&Array]) -> Result<Vec<f64>, AutodiffError> {
        check_len("Array::gradient (scalar output)", 1, self.len())?;
        self.vjp(&[1.0], wrt)
    }
}

/// A node's forward Jacobian for one more reader: moved out on its last use.
fn take_use(
    jac: &mut HashMap<*const Inner, Rc<Fwd>>,
    uses: &mut HashMap<*const Inner, usize>,
    id: *const Inner,
) -> Option<Rc<Fwd>> {
    let left = uses.get_mut(&id).map(|u| {
        *u = u.saturating_sub(1);
        *u
    });
    if left == Some(0) {
        jac.remove(&id)
    } else {
        jac.get(&id).cloned()
    }
}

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
