//! Differentiation of the graph: forward accumulation of sparse (or, with few columns,
//! dense) Jacobians, and reverse accumulation for vector–Jacobian products and gradients.

use super::kernels::{one_per_row, owned, Fwd};
use super::{Array, Inner, Kind};
use crate::error::{check_len, AutodiffError};
use crate::Csr;
use std::collections::HashMap;
use std::rc::Rc;

/// Forward Jacobians with at most this many columns are accumulated as dense rows
/// (tall-skinny problems such as rigid alignment), avoiding index bookkeeping.
const DENSE_JACOBIAN_COLS: usize = 32;

impl Array {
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
    pub(super) fn forward_jacobian(
        &self,
        wrt: &[&Array],
    ) -> Result<(usize, Option<Fwd>), AutodiffError> {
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
