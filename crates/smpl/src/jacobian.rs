//! Analytic LBS Jacobian of posed vertices w.r.t. [β | θ | t].
//!
//! With G'_k = [R_k | a_k] and rest vertex p_i(β, θ): v_i = Σ_k w_ik (R_k p_i + a_k) + t.
//! A change of joint j's axis-angle θ_jc rotates every descendant transform by the world-frame
//! rate ω_jc = R_parent(j) J_l(θ_j) e_c, so ∂v_i/∂θ_jc = ω_jc × (Σ_{k ∈ sub(j)} w_ik G'_k p_i −
//! (Σ_{k ∈ sub(j)} w_ik) g_j) + M_i 𝒫_i ∂R_j/∂θ_jc, with g_j the posed joint and M_i = Σ w_ik R_k.
//! Shape moves both p_i (by 𝒮_i) and the joints (by 𝒥𝒮), hence the a_k.
//!
//! Per vertex, the pose blend shapes' part is M_i (𝒫_i D) with D = ∂vec(R − I)/∂θ block-diagonal
//! (one 9×3 block per joint): 𝒫_i D is formed in the column order of the output row, and the
//! rotation by M_i and the shape columns are then full-width multiply-adds along the row, so
//! each 85-wide output row is written once, straight from registers and L1.

use faer::traits::pulp::{Arch, Simd, WithSimd};
use rayon::prelude::*;

use glam::{DAffine3, DMat3, DVec3};

use crate::body_params::BodyParams;
use crate::error::SmplError;
use crate::forward::{rel_affines, Output};
use crate::kinematics::{left_jacobian, row_major, skew, JointRegressor, Rig};
use crate::model::Model;

/// Vertices per rayon task.
const CHUNK: usize = 64;

/// Per-body quantities shared by all vertex rows of the Jacobian.
struct JointRates {
    /// ω_jc world-frame rotation rates, K×3.
    omega: Vec<[DVec3; 3]>,
    /// ∂vec(R_j)/∂θ_j of the non-root joints, (K−1): row e holds element e of ∂R_j/∂θ_jc for
    /// c = 0, 1, 2 and, in the fourth lane, the pose feature f_{9(j−1)+e}, so one 4-wide
    /// multiply-add per pose blend shape of a vertex gives both its 3 pose columns (𝒫_v D) and
    /// its pose-corrective offset (𝒫_v f).
    d_pose: Vec<[[f64; 4]; 9]>,
    /// ∂a_k/∂β_b as (K, 3, nb) row-major: `[(3k + r)·nb + b]`, so a vertex's shape columns are
    /// nb-wide multiply-adds.
    d_trans_beta: Vec<f64>,
}

/// Everything a vertex's rows read.
struct Body<'a> {
    model: &'a Model,
    betas: &'a [f64],
    trans: DVec3,
    rig: &'a Rig,
    g: &'a [DAffine3],
    rates: &'a JointRates,
}

impl Model {
    /// Posed vertices and their dense row-major Jacobian (3·nsel rows, nb + 3K + 3 columns:
    /// `[betas (betas.len()) | pose (3K) | trans (3)]`) under LBS.
    ///
    /// With `vertices = Some(sel)` only the rows of `sel` are computed, and `Output::vertices`
    /// / `Output::rest_vertices` hold just those vertices, in `sel` order; this costs
    /// O(|sel|) and is what fitting to a few markers needs. Repeated calls are cheaper through
    /// a [`JacobianModel`], which prepares the joint regressor once.
    pub fn forward_jacobian(
        &self,
        body: &BodyParams,
        vertices: Option<&[u32]>,
    ) -> Result<(Output, Vec<f64>), SmplError> {
        JacobianModel::new(self).forward_jacobian(body, vertices)
    }

    /// [`forward_jacobian`](Self::forward_jacobian) into `jac`, which is resized and every
    /// entry overwritten: a caller that keeps it between calls pays no allocation or page
    /// faults for the (3N × 85 f64 = 14 MB for SMPL) matrix.
    pub fn forward_jacobian_into(
        &self,
        body: &BodyParams,
        vertices: Option<&[u32]>,
        jac: &mut Vec<f64>,
    ) -> Result<Output, SmplError> {
        JacobianModel::new(self).forward_jacobian_into(body, vertices, jac)
    }
}

/// A model prepared for repeated Jacobians: the joint regressor pre-applied to T̄ and 𝒮 once
/// (J(β) and ∂J/∂β then cost O(K·|β|) per call, not O(nnz(𝒥)·|β|)).
#[derive(Debug, Clone)]
pub struct JacobianModel<'a> {
    model: &'a Model,
    regressor: JointRegressor,
}

impl<'a> JacobianModel<'a> {
    /// Prepares `model`: regresses the rest joints 𝒥T̄ and their shape directions 𝒥𝒮 once.
    pub fn new(model: &'a Model) -> Self {
        JacobianModel {
            model,
            regressor: JointRegressor::new(model),
        }
    }

    /// The underlying model.
    pub fn model(&self) -> &'a Model {
        self.model
    }

    /// As [`Model::posed_vertices`], without rebuilding the joint regressor.
    pub fn posed_vertices(&self, body: &BodyParams, sel: &[u32]) -> Result<Vec<DVec3>, SmplError> {
        self.model.posed_vertices_with(&self.regressor, body, sel)
    }

    /// As [`Model::forward_jacobian`].
    pub fn forward_jacobian(
        &self,
        body: &BodyParams,
        vertices: Option<&[u32]>,
    ) -> Result<(Output, Vec<f64>), SmplError> {
        let mut jac = Vec::new();
        let out = self.forward_jacobian_into(body, vertices, &mut jac)?;
        Ok((out, jac))
    }

    /// As [`Model::forward_jacobian_into`].
    pub fn forward_jacobian_into(
        &self,
        body: &BodyParams,
        vertices: Option<&[u32]>,
        jac: &mut Vec<f64>,
    ) -> Result<Output, SmplError> {
        let model = self.model;
        model.check_params(body)?;
        let BodyParams { betas, pose, trans } = body;
        let trans = *trans;
        let n = model.num_vertices();
        if let Some(&bad) = vertices.and_then(|s| s.iter().find(|&&v| v as usize >= n)) {
            return Err(SmplError::value(
                "parameters",
                "vertices",
                format!("vertex index {bad} out of range for a {n}-vertex model"),
            ));
        }
        let all: Vec<u32>;
        let sel = match vertices {
            Some(s) => s,
            None => {
                all = (0..n as u32).collect();
                &all
            }
        };
        let k = model.num_joints();
        let ncols = betas.len() + 3 * k + 3;
        let rig = Rig::new(model, self.regressor.joints(betas), pose);
        let feats = rig.pose_feature();
        let g = rel_affines(&rig);
        let rates = self.joint_rates(&rig, betas, pose, &feats);
        let body = Body {
            model,
            betas,
            trans,
            rig: &rig,
            g: &g,
            rates: &rates,
        };
        jac.resize(3 * sel.len() * ncols, 0.0);
        let mut rest = vec![DVec3::ZERO; sel.len()];
        let mut posed = vec![DVec3::ZERO; sel.len()];
        jac.par_chunks_mut(3 * ncols * CHUNK)
            .zip(rest.par_chunks_mut(CHUNK))
            .zip(posed.par_chunks_mut(CHUNK))
            .zip(sel.par_chunks(CHUNK))
            .for_each_init(
                || Scratch {
                    influences: Vec::with_capacity(k),
                    sub_p: vec![DVec3::ZERO; k],
                    sub_w: vec![0.0; k],
                    pose_rows: vec![0.0; 3 * (3 * k + 1)],
                },
                |scratch, (((rows, rest), posed), sel)| {
                    Arch::new().dispatch(Rows {
                        body: &body,
                        sel,
                        rows,
                        rest,
                        posed,
                        scratch,
                    })
                },
            );
        Ok(model.output(&rig, trans, posed, rest))
    }

    /// ω, ∂R/∂θ (with the pose features `feats`) and ∂a/∂β of every joint.
    fn joint_rates(&self, rig: &Rig, betas: &[f64], pose: &[f64], feats: &[f64]) -> JointRates {
        let model = self.model;
        let k = model.num_joints();
        let nb = betas.len();
        let mut omega = Vec::with_capacity(k);
        let mut d_pose = Vec::with_capacity(k.saturating_sub(1));
        for j in 0..k {
            let jl = left_jacobian(DVec3::from_slice(&pose[3 * j..]));
            let parent_rot = model.parents[j].map_or(DMat3::IDENTITY, |p| rig.world_rot[p]);
            let mut om = [DVec3::ZERO; 3];
            let mut dp = [[0.0; 4]; 9];
            for c in 0..3 {
                let u = jl.col(c);
                om[c] = parent_rot * u;
                let d = row_major(&(skew(u) * rig.local[j]));
                for (row, de) in dp.iter_mut().zip(d) {
                    row[c] = de;
                }
            }
            omega.push(om);
            if j > 0 {
                for (row, &f) in dp.iter_mut().zip(&feats[9 * (j - 1)..]) {
                    row[3] = f;
                }
                d_pose.push(dp);
            }
        }
        // ∂J_k/∂β_b = (𝒥𝒮)_kb, then chained through the tree like the joints themselves.
        let d_joint = |j: usize, b: usize| {
            let coord = |c: usize| self.regressor.shapedirs[(3 * j + c) * model.num_betas + b];
            DVec3::new(coord(0), coord(1), coord(2))
        };
        let mut d_world: Vec<Vec<DVec3>> = Vec::with_capacity(k);
        for j in 0..k {
            let dw = (0..nb)
                .map(|b| match model.parents[j] {
                    None => d_joint(j, b),
                    Some(p) => rig.world_rot[p] * (d_joint(j, b) - d_joint(p, b)) + d_world[p][b],
                })
                .collect();
            d_world.push(dw);
        }
        let mut d_trans_beta = vec![0.0; 3 * k * nb];
        for j in 0..k {
            for b in 0..nb {
                let d = d_world[j][b] - rig.world_rot[j] * d_joint(j, b);
                for r in 0..3 {
                    d_trans_beta[(3 * j + r) * nb + b] = d[r];
                }
            }
        }
        JointRates {
            omega,
            d_pose,
            d_trans_beta,
        }
    }
}

/// Per-task buffers, reused across its vertices.
struct Scratch {
    /// The nonzero (joint, weight) pairs of the current vertex.
    influences: Vec<(usize, f64)>,
    /// Subtree sums Σ_{k ∈ sub(j)} w_k G'_k p and Σ_{k ∈ sub(j)} w_k, K.
    sub_p: Vec<DVec3>,
    sub_w: Vec<f64>,
    /// 𝒫_i D of the current vertex: 3 rows of 3K + 1 (pose column order, root columns 0, one
    /// pad so each joint's 3 columns are one 4-wide store).
    pose_rows: Vec<f64>,
}

/// The Jacobian rows, rest and posed positions of a run of selected vertices (compiled for the
/// CPU's SIMD level, so the multiply-adds over the pose blend shapes vectorise).
struct Rows<'a, 'b> {
    body: &'a Body<'a>,
    sel: &'b [u32],
    rows: &'b mut [f64],
    rest: &'b mut [DVec3],
    posed: &'b mut [DVec3],
    scratch: &'b mut Scratch,
}

impl WithSimd for Rows<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        let ncols = self.rows.len() / (3 * self.sel.len());
        for (((rows, rest), posed), &v) in self
            .rows
            .chunks_exact_mut(3 * ncols)
            .zip(self.rest.iter_mut())
            .zip(self.posed.iter_mut())
            .zip(self.sel)
        {
            (*rest, *posed) = self.body.vertex_rows(v as usize, self.scratch, rows);
        }
    }
}

impl Body<'_> {
    /// Fills the 3 Jacobian rows of vertex `v` and returns its rest position T̄_v + 𝒮_v β + 𝒫_v f
    /// and its posed position.
    #[inline(always)]
    fn vertex_rows(&self, v: usize, scratch: &mut Scratch, rows: &mut [f64]) -> (DVec3, DVec3) {
        let m = self.model;
        let k = m.num_joints();
        let nb = self.betas.len();
        let ncols = nb + 3 * k + 3;
        let npf = m.num_pose_features();
        let (g, rates) = (self.g, self.rates);
        let Scratch {
            influences,
            sub_p,
            sub_w,
            pose_rows,
        } = scratch;
        // Rest position, and 𝒫_v D in the pose column order: one pass over the pose blend shapes.
        let width = 3 * k + 1;
        let mut p = m.v_template[v];
        for (r, (pr, q)) in p
            .as_mut()
            .iter_mut()
            .zip(pose_rows.chunks_exact_mut(width))
            .enumerate()
        {
            let row = 3 * v + r;
            *pr += crate::blend::dot(&m.shapedirs[row * m.num_betas..][..nb], self.betas);
            if npf > 0 {
                let mut offset = [0.0; 4];
                let pd = &m.posedirs[row * npf..][..npf];
                for (j, (pj, d)) in pd.chunks_exact(9).zip(&rates.d_pose).enumerate() {
                    let mut acc = [0.0; 4];
                    for (&x, de) in pj.iter().zip(d) {
                        for c in 0..4 {
                            acc[c] = x.mul_add(de[c], acc[c]);
                        }
                    }
                    q[3 * (j + 1)..][..4].copy_from_slice(&acc);
                    for c in 0..4 {
                        offset[c] += acc[c];
                    }
                }
                *pr += offset[3];
            }
        }
        influences.clear();
        influences.extend(
            m.weights[v * k..(v + 1) * k]
                .iter()
                .enumerate()
                .filter(|(_, &w)| w != 0.0)
                .map(|(j, &w)| (j, w)),
        );
        // Blended [R | t] and subtree sums of w_k G'_k p and w_k along each influence's chain.
        sub_p.fill(DVec3::ZERO);
        sub_w.fill(0.0);
        let mut blended = DAffine3::ZERO;
        for &(j, w) in influences.iter() {
            blended.matrix3 += g[j].matrix3 * w;
            blended.translation += g[j].translation * w;
            let h = g[j].transform_point3(p) * w;
            let mut a = Some(j);
            while let Some(i) = a {
                sub_w[i] += w;
                sub_p[i] += h;
                a = m.parents[i];
            }
        }
        let posed = blended.transform_point3(p);
        let rot = row_major(&blended.matrix3);
        let (r0, r12) = rows.split_at_mut(ncols);
        let (r1, r2) = r12.split_at_mut(ncols);
        let mut out = [r0, r1, r2];
        // Shape columns: M_v 𝒮_v + Σ_k w_k ∂a_k/∂β.
        for (r, row) in out.iter_mut().enumerate() {
            let dst = &mut row[..nb];
            dst.fill(0.0);
            for (c, &mrc) in rot[3 * r..][..3].iter().enumerate() {
                let s = &m.shapedirs[(3 * v + c) * m.num_betas..][..nb];
                for (d, &x) in dst.iter_mut().zip(s) {
                    *d = mrc.mul_add(x, *d);
                }
            }
            for &(j, w) in influences.iter() {
                let s = &rates.d_trans_beta[(3 * j + r) * nb..][..nb];
                for (d, &x) in dst.iter_mut().zip(s) {
                    *d = w.mul_add(x, *d);
                }
            }
        }
        // Pose columns, part 1: M_v (𝒫_v D) (zero for the root and without pose blend shapes).
        let (q0, q12) = pose_rows.split_at(width);
        let (q1, q2) = q12.split_at(width);
        for (r, row) in out.iter_mut().enumerate() {
            let (a, b, c) = (rot[3 * r], rot[3 * r + 1], rot[3 * r + 2]);
            for (((d, &x), &y), &z) in row[nb..nb + 3 * k].iter_mut().zip(q0).zip(q1).zip(q2) {
                *d = a.mul_add(x, b.mul_add(y, c * z));
            }
        }
        // Pose columns, part 2: rotation of the subtree about joint j, for the joints whose
        // subtree influences the vertex.
        for j in (0..k).filter(|&j| sub_w[j] != 0.0) {
            let arm = sub_p[j] - self.rig.world_trans[j] * sub_w[j];
            for c in 0..3 {
                let d = rates.omega[j][c].cross(arm);
                for (r, row) in out.iter_mut().enumerate() {
                    row[nb + 3 * j + c] += d[r];
                }
            }
        }
        // Translation columns.
        for (r, row) in out.iter_mut().enumerate() {
            for c in 0..3 {
                row[nb + 3 * k + c] = if r == c { 1.0 } else { 0.0 };
            }
        }
        (p, posed + self.trans)
    }
}
