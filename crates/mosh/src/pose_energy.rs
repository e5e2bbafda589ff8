//! Stage II's objective: one frame's data term (Eq 3.3), pose prior (Eq 3.7), velocity
//! constancy (Eq 3.8) and soft-tissue term (Eq 3.10). Its normal equations are summed
//! densely: per linearisation only the data rows change, while the regularisers are linear
//! with a constant JᵀJ (the prior's `PᵀP` is computed once per tracker, not per iteration).

use bodykit_autodiff::{AutodiffError, Csr, DenseNormal, LeastSquares};
use bodykit_smpl::{Betas, BodyParams};
use glam::DVec3;

use crate::body::{Body, PosedVertices};
use crate::energy::{chain_corners, push3, MarkerTriangles, Weights, CM};
use crate::latent::Attachment;
use crate::prior::PosePrior;

/// Stage II: one frame's pose and translation (and soft-tissue β_t) given the shape β and the
/// markers' attachments. Parameters `[pose (3K) | trans (3) | β_t (|β|, soft tissue only)]`.
pub struct PoseProblem<'a> {
    /// Body model.
    pub body: &'a Body<'a>,
    /// Markers fixed to their triangles (from stage I).
    pub attachments: &'a [Attachment],
    /// The vertices those triangles need.
    pub triangles: &'a MarkerTriangles,
    /// Intrinsic shape β.
    pub betas: &'a Betas,
    /// Observed markers of this frame.
    pub observed: &'a [Option<DVec3>],
    /// Per-marker data weights (robust down-weighting; 1 = full).
    pub marker_weights: &'a [f64],
    /// Pose prior.
    pub prior: &'a PosePrior,
    /// `prior.gram()`, the prior's constant JᵀJ at unit weight.
    pub prior_gram: &'a [f64],
    /// λ values.
    pub weights: Weights,
    /// Poses of the two previous frames `[θ_{t-1}, θ_{t-2}]` for E_u (Eq 3.8), if known.
    pub history: Option<[&'a [f64]; 2]>,
    /// Whether β_t is optimised (Eq 3.10).
    pub soft_tissue: bool,
}

impl PoseProblem<'_> {
    /// Simulated markers at parameters `x`.
    pub fn simulate(&self, x: &[f64]) -> Result<Vec<DVec3>, AutodiffError> {
        let posed = self.posed(x, false)?;
        Ok(self
            .attachments
            .iter()
            .enumerate()
            .map(|(i, a)| a.position(self.triangles.corners(&posed, i)))
            .collect())
    }

    /// The markers' triangle vertices posed at parameters `x` (with their Jacobian when
    /// `jacobian` is set).
    fn posed(&self, x: &[f64], jacobian: bool) -> Result<PosedVertices, AutodiffError> {
        let np = self.body.num_pose();
        let nb = self.body.num_betas();
        let trans = DVec3::from_slice(&x[np..np + 3]);
        let betas: Betas = if self.soft_tissue {
            (self.betas.iter())
                .zip(&x[np + 3..np + 3 + nb])
                .map(|(a, b)| a + b)
                .collect()
        } else {
            self.betas.clone()
        };
        self.body
            .posed(
                &BodyParams::new(betas, x[..np].to_vec(), trans),
                &self.triangles.vertices,
                jacobian,
            )
            .map_err(|e| AutodiffError::invalid("mosh stage II body model", e))
    }

    /// E_D (Eq 3.3): the observed markers' residuals and, with `jacobian`, their rows of the
    /// Jacobian (all parameter columns; zeros, i.e. joints off a marker's chain, not stored).
    fn data(&self, x: &[f64], jacobian: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let np = self.body.num_pose();
        let nb = self.body.num_betas();
        let n = self.num_params();
        let posed = self.posed(x, jacobian)?;
        let sd = self.weights.data.sqrt() * CM;
        let mut r = Vec::with_capacity(3 * self.attachments.len());
        let (mut indptr, mut indices, mut values) = (vec![0], Vec::new(), Vec::new());
        let mut block = vec![0.0; 3 * n];
        for (i, (a, obs)) in self.attachments.iter().zip(self.observed).enumerate() {
            let Some(obs) = obs else { continue };
            let s = sd * self.marker_weights[i];
            let (pos, grad) = a.simulate(self.triangles.corners(&posed, i));
            push3(&mut r, pos - *obs, s);
            if !jacobian {
                continue;
            }
            // Rows `[pose | trans | β_t]` from the body's `[β | pose | trans]` columns.
            let slots = self.triangles.slots[i];
            let (pose_cols, beta_cols) = block.split_at_mut(3 * (np + 3));
            pose_cols.fill(0.0);
            chain_corners(pose_cols, &grad, |k, j| &posed.row(slots[k], j)[nb..]);
            if self.soft_tissue {
                beta_cols.fill(0.0);
                chain_corners(beta_cols, &grad, |k, j| &posed.row(slots[k], j)[..nb]);
            }
            for c in 0..3 {
                let pose_row = &pose_cols[c * (np + 3)..(c + 1) * (np + 3)];
                let beta_row: &[f64] = if self.soft_tissue {
                    &beta_cols[c * nb..(c + 1) * nb]
                } else {
                    &[]
                };
                let row = pose_row.iter().chain(beta_row);
                for (col, &v) in row.enumerate().filter(|(_, &v)| v != 0.0) {
                    indices.push(col);
                    values.push(s * v);
                }
                indptr.push(indices.len());
            }
        }
        let jac = jacobian.then_some(Csr {
            nrows: r.len(),
            ncols: n,
            indptr,
            indices,
            values,
        });
        Ok((r, jac))
    }

    /// The weights of the terms after E_D: √λ_θ, √λ_u (0 without history), √λ_Δ (0 without
    /// soft tissue).
    fn regulariser_scales(&self) -> (f64, f64, f64) {
        let w = self.weights;
        let velocity = match self.history {
            Some(_) if w.velocity > 0.0 => w.velocity.sqrt(),
            _ => 0.0,
        };
        let soft = if self.soft_tissue {
            w.soft_tissue.sqrt()
        } else {
            0.0
        };
        (w.pose.sqrt(), velocity, soft)
    }

    /// Residuals of E_θ (Eq 3.7), E_u (Eq 3.8: θ_t − 2θ_{t−1} + θ_{t−2}) and E_Δ (Eq 3.10),
    /// appended to `r` in that order (the last two only when active).
    fn regularisers(&self, x: &[f64], r: &mut Vec<f64>) {
        let np = self.body.num_pose();
        let (st, su, sdelta) = self.regulariser_scales();
        self.prior.residuals(&x[..np], st, r);
        if let (Some([p1, p2]), true) = (self.history, su > 0.0) {
            r.extend((0..np).map(|k| su * (x[k] - 2.0 * p1[k] + p2[k])));
        }
        if sdelta > 0.0 {
            r.extend(x[np + 3..].iter().map(|b| sdelta * b));
        }
    }
}

impl LeastSquares for PoseProblem<'_> {
    fn num_params(&self) -> usize {
        let n = self.body.num_pose() + 3;
        if self.soft_tissue {
            n + self.body.num_betas()
        } else {
            n
        }
    }

    fn num_residuals(&self) -> usize {
        let obs = self.observed.iter().filter(|o| o.is_some()).count();
        let (_, su, sdelta) = self.regulariser_scales();
        let mut n = 3 * obs + self.prior.dim();
        if su > 0.0 {
            n += self.body.num_pose();
        }
        if sdelta > 0.0 {
            n += self.body.num_betas();
        }
        n
    }

    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let np = self.body.num_pose();
        let (mut r, data_jac) = self.data(x, jacobian)?;
        let rows = r.len();
        self.regularisers(x, &mut r);
        let Some(dj) = data_jac else {
            return Ok((r, None));
        };
        let (st, su, sdelta) = self.regulariser_scales();
        let mut trip = Vec::with_capacity(dj.nnz() + self.prior_gram.len());
        for i in 0..dj.nrows {
            trip.extend(dj.row(i).map(|(c, v)| (i, c, v)));
        }
        self.prior.jacobian(st, rows, 0, &mut trip);
        let mut row = rows + self.prior.dim();
        if su > 0.0 {
            trip.extend((0..np).map(|k| (row + k, k, su)));
            row += np;
        }
        if sdelta > 0.0 {
            trip.extend(
                (np + 3..x.len())
                    .enumerate()
                    .map(|(b, c)| (row + b, c, sdelta)),
            );
        }
        let jac = Csr::from_triplets(r.len(), self.num_params(), &trip)?;
        Ok((r, Some(jac)))
    }

    /// JᵀJ and Jᵀr of the data rows, plus the regularisers' constant JᵀJ (λ_θ PᵀP on the
    /// body-joint block, λ_u and λ_Δ on diagonals) and their Jᵀr.
    fn normal_equations(&self, x: &[f64]) -> Result<DenseNormal, AutodiffError> {
        let np = self.body.num_pose();
        let n = self.num_params();
        let (r, jac) = self.data(x, true)?;
        let jac = jac.ok_or_else(|| AutodiffError::invalid("mosh stage II", "no jacobian"))?;
        let mut ne = DenseNormal::from_jacobian(&r, &jac)?;
        let mut reg = Vec::with_capacity(self.num_residuals() - r.len());
        self.regularisers(x, &mut reg);
        ne.cost += 0.5 * reg.iter().map(|v| v * v).sum::<f64>();
        let (st, su, sdelta) = self.regulariser_scales();
        let d = self.prior.dim();
        let (r_prior, rest) = reg.split_at(d);
        for (a, gram_row) in self.prior_gram.chunks_exact(d).enumerate() {
            let row = &mut ne.jtj[(3 + a) * n + 3..][..d];
            row.iter_mut()
                .zip(gram_row)
                .for_each(|(o, g)| *o += st * st * g);
        }
        for (o, v) in ne.jtr[3..3 + d]
            .iter_mut()
            .zip(self.prior.transpose_mul(r_prior))
        {
            *o += st * v;
        }
        let (r_velocity, r_soft) = rest.split_at(if su > 0.0 { np } else { 0 });
        let diagonal = (0..np)
            .zip(r_velocity)
            .map(|(k, rv)| (k, su, rv))
            .chain((np + 3..n).zip(r_soft).map(|(k, rs)| (k, sdelta, rs)));
        for (k, s, rk) in diagonal {
            ne.jtj[k * n + k] += s * s;
            ne.jtr[k] += s * rk;
        }
        Ok(ne)
    }
}
