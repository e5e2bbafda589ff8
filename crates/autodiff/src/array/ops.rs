//! The operations that build the graph: element-wise arithmetic with broadcasting, maps,
//! products, reshaping and indexing, reductions, Rodrigues, and custom [`Node`]s.

use super::kernels::{one_per_row, Local, MatmulDims, MatmulLocal};
use super::{shape_str, Array};
use crate::error::{check_len, AutodiffError};
use crate::{Csr, DynJet, Jet, Node};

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

impl Array {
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
}
