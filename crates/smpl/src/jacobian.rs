//! Analytic LBS Jacobian of posed vertices w.r.t. [β | θ | t].
//!
//! With G'_k = [R_k | a_k] and rest vertex p_i(β, θ): v_i = Σ_k w_ik (R_k p_i + a_k) + t.
//! A change of joint j's axis-angle θ_jc rotates every descendant transform by the world-frame
//! rate ω_jc = R_parent(j) J_l(θ_j) e_c, so ∂v_i/∂θ_jc = ω_jc × (Σ_{k ∈ sub(j)} w_ik G'_k p_i −
//! (Σ_{k ∈ sub(j)} w_ik) g_j) + M_i 𝒫_i ∂R_j/∂θ_jc, with g_j the posed joint and M_i = Σ w_ik R_k.
//! Shape moves both p_i (by 𝒮_i) and the joints (by 𝒥𝒮), hence the a_k.

use rayon::prelude::*;

use crate::error::SmplError;
use crate::forward::{rel_affines, Output};
use crate::kinematics::{cross, left_jacobian, mat_mul, mat_vec, skew, sub, Mat3};
use crate::lbs::{self, Affine};
use crate::model::Model;

/// Per-body quantities shared by all vertex rows of the Jacobian.
struct JointRates {
    /// ω_jc world-frame rotation rates, K×3.
    omega: Vec<[[f64; 3]; 3]>,
    /// ∂R_j/∂θ_jc flattened row-major, K×3 (index 0 unused: the root has no pose blend shapes).
    d_local: Vec<[[f64; 9]; 3]>,
    /// ∂a_k/∂β_b, K×nb.
    d_trans_beta: Vec<Vec<[f64; 3]>>,
}

impl Model {
    /// Posed vertices and their dense row-major Jacobian (3·nsel rows, nb + 3K + 3 columns:
    /// `[betas (betas.len()) | pose (3K) | trans (3)]`) under LBS.
    ///
    /// With `vertices = Some(sel)` only the rows of `sel` are computed, and `Output::vertices`
    /// / `Output::rest_vertices` hold just those vertices, in `sel` order; this costs
    /// O(|sel|) and is what fitting to a few markers needs.
    pub fn forward_jacobian(
        &self,
        betas: &[f64],
        pose: &[f64],
        trans: [f64; 3],
        vertices: Option<&[u32]>,
    ) -> Result<(Output, Vec<f64>), SmplError> {
        self.check_params(betas, pose, &trans)?;
        let n = self.num_vertices();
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
        let k = self.num_joints();
        let ncols = betas.len() + 3 * k + 3;
        let rig = self.rig(betas, pose);
        let feats = rig.pose_feature();
        let g = rel_affines(&rig);
        let rates = self.joint_rates(&rig, betas, pose);
        let data = self.blend_data();

        let mut jac = vec![0.0; 3 * sel.len() * ncols];
        let mut rest = vec![[0.0; 3]; sel.len()];
        let mut posed = vec![[0.0; 3]; sel.len()];
        jac.par_chunks_mut(3 * ncols)
            .zip(rest.par_iter_mut())
            .zip(posed.par_iter_mut())
            .zip(sel.par_iter())
            .with_min_len(64)
            .for_each_init(
                || (vec![[0.0; 3]; k], vec![0.0; k]),
                |(sub_p, sub_w), (((rows, rest), posed), &v)| {
                    let v = v as usize;
                    *rest = data.rest_vertex(v, betas, &feats);
                    *posed = self.vertex_rows(
                        v,
                        *rest,
                        betas,
                        trans,
                        &rig.world_trans,
                        &g,
                        &rates,
                        sub_p,
                        sub_w,
                        rows,
                    );
                },
            );
        Ok((self.output(&rig, trans, posed, rest), jac))
    }

    /// ω, ∂R/∂θ and ∂a/∂β of every joint.
    fn joint_rates(&self, rig: &crate::kinematics::Rig, betas: &[f64], pose: &[f64]) -> JointRates {
        let k = self.num_joints();
        let nb = betas.len();
        let mut omega = Vec::with_capacity(k);
        let mut d_local = Vec::with_capacity(k);
        for j in 0..k {
            let jl = left_jacobian([pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]]);
            let parent_rot: Mat3 = match self.parents[j] {
                Some(p) => rig.world_rot[p],
                None => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            };
            let mut om = [[0.0; 3]; 3];
            let mut dl = [[0.0; 9]; 3];
            for c in 0..3 {
                let u = [jl[0][c], jl[1][c], jl[2][c]];
                om[c] = mat_vec(&parent_rot, u);
                let d = mat_mul(&skew(u), &rig.local[j]);
                dl[c] = [
                    d[0][0], d[0][1], d[0][2], d[1][0], d[1][1], d[1][2], d[2][0], d[2][1], d[2][2],
                ];
            }
            omega.push(om);
            d_local.push(dl);
        }
        // ∂J_k/∂β_b = Σ_v 𝒥_kv 𝒮_v,b, then chain through the tree like the joints themselves.
        let d_joint: Vec<Vec<[f64; 3]>> = self
            .j_regressor
            .iter()
            .map(|row| {
                (0..nb)
                    .map(|b| {
                        let mut d = [0.0; 3];
                        for &(v, w) in row {
                            for (c, dc) in d.iter_mut().enumerate() {
                                *dc +=
                                    w * self.shapedirs[(3 * v as usize + c) * self.num_betas + b];
                            }
                        }
                        d
                    })
                    .collect()
            })
            .collect();
        let mut d_world: Vec<Vec<[f64; 3]>> = Vec::with_capacity(k);
        for j in 0..k {
            let dw = match self.parents[j] {
                None => d_joint[j].clone(),
                Some(p) => (0..nb)
                    .map(|b| {
                        let r = mat_vec(&rig.world_rot[p], sub(d_joint[j][b], d_joint[p][b]));
                        crate::kinematics::add(r, d_world[p][b])
                    })
                    .collect(),
            };
            d_world.push(dw);
        }
        let d_trans_beta = (0..k)
            .map(|j| {
                (0..nb)
                    .map(|b| sub(d_world[j][b], mat_vec(&rig.world_rot[j], d_joint[j][b])))
                    .collect()
            })
            .collect();
        JointRates {
            omega,
            d_local,
            d_trans_beta,
        }
    }

    /// Fills the 3 Jacobian rows of vertex `v` (rest position `p`) and returns its posed position.
    #[allow(clippy::too_many_arguments)]
    fn vertex_rows(
        &self,
        v: usize,
        p: [f64; 3],
        betas: &[f64],
        trans: [f64; 3],
        posed_joints: &[[f64; 3]],
        g: &[Affine<f64>],
        rates: &JointRates,
        sub_p: &mut [[f64; 3]],
        sub_w: &mut [f64],
        rows: &mut [f64],
    ) -> [f64; 3] {
        let k = self.num_joints();
        let nb = betas.len();
        let ncols = nb + 3 * k + 3;
        let npf = self.num_pose_features();
        let wrow = &self.weights[v * k..(v + 1) * k];
        // Subtree sums of w_ik G'_k p and w_ik, leaves to root.
        for j in 0..k {
            sub_w[j] = wrow[j];
            sub_p[j] = if wrow[j] != 0.0 {
                lbs::apply(&g[j], p).map(|x| x * wrow[j])
            } else {
                [0.0; 3]
            };
        }
        let mut blended: Affine<f64> = [0.0; 12];
        for j in 0..k {
            if wrow[j] != 0.0 {
                for (m, &gj) in blended.iter_mut().zip(&g[j]) {
                    *m += wrow[j] * gj;
                }
            }
        }
        let posed = lbs::apply(&blended, p);
        for j in (1..k).rev() {
            if let Some(par) = self.parents[j] {
                sub_w[par] += sub_w[j];
                let child = sub_p[j];
                for (a, b) in sub_p[par].iter_mut().zip(child) {
                    *a += b;
                }
            }
        }
        let m = |x: [f64; 3]| {
            [
                blended[0] * x[0] + blended[1] * x[1] + blended[2] * x[2],
                blended[4] * x[0] + blended[5] * x[1] + blended[6] * x[2],
                blended[8] * x[0] + blended[9] * x[1] + blended[10] * x[2],
            ]
        };
        // Shape columns.
        for b in 0..nb {
            let s = core::array::from_fn(|c| self.shapedirs[(3 * v + c) * self.num_betas + b]);
            let mut d = m(s);
            for (j, &w) in wrow.iter().enumerate() {
                if w != 0.0 {
                    for (dc, r) in d.iter_mut().zip(&rates.d_trans_beta[j][b]) {
                        *dc += w * r;
                    }
                }
            }
            for c in 0..3 {
                rows[c * ncols + b] = d[c];
            }
        }
        // Pose columns.
        for j in 0..k {
            let arm = sub(sub_p[j], posed_joints[j].map(|x| x * sub_w[j]));
            let mut q = [[0.0; 3]; 3]; // q[c] = 𝒫_i ∂R_j/∂θ_jc (rest offset rate)
            if j > 0 && npf > 0 {
                for r in 0..3 {
                    let pd = &self.posedirs[(3 * v + r) * npf + 9 * (j - 1)..][..9];
                    for (c, qc) in q.iter_mut().enumerate() {
                        qc[r] = pd
                            .iter()
                            .zip(&rates.d_local[j][c])
                            .map(|(a, b)| a * b)
                            .sum();
                    }
                }
            }
            for c in 0..3 {
                let rot = cross(rates.omega[j][c], arm);
                let corr = m(q[c]);
                for r in 0..3 {
                    rows[r * ncols + nb + 3 * j + c] = rot[r] + corr[r];
                }
            }
        }
        // Translation columns.
        for c in 0..3 {
            rows[c * ncols + nb + 3 * k + c] = 1.0;
        }
        [
            posed[0] + trans[0],
            posed[1] + trans[1],
            posed[2] + trans[2],
        ]
    }
}
