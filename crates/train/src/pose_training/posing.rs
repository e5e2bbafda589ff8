//! LBS posing of an explicit rest mesh and explicit rest joints (the per-subject T̂_i, Ĵ_i of Sec 5.4.1,
//! which no joint regressor produces), with the analytic Jacobian of the posed vertices w.r.t. [θ | t].
//! bodykit-smpl poses only J = 𝒥T, so this is the training-side counterpart of its `forward` and
//! `jacobian` modules.
//!
//! With G'_k = [R_k | a_k] and rest vertex p = t + 𝒫_v f(θ): y = Σ_k w_k (R_k p + a_k) + t. A change of
//! θ_jc rotates the transforms of joint j's subtree by ω_jc = R_parent(j) J_l(θ_j) e_c about the posed
//! joint g_j and moves p through the pose feature f, hence
//! ∂y/∂θ_jc = ω_jc × (Σ_{k∈sub(j)} w_k y_k − (Σ_{k∈sub(j)} w_k) g_j) + M 𝒫_v ∂f/∂θ_jc, M = Σ_k w_k R_k.

use bodykit_smpl::influences::Influences;
use bodykit_smpl::kinematics::{left_jacobian, row_major, skew, Rig};
use bodykit_smpl::Model;
use glam::{DMat3, DVec3};

/// The quantities shared by all bodies: the kinematic tree (of `layout`), 𝒲 and 𝒫.
pub struct Skin<'a> {
    /// Model whose `parents` define the tree.
    pub layout: &'a Model,
    /// 𝒲 as sparse rows.
    pub influences: &'a Influences<f64>,
    /// 𝒫, (3N, 9(K−1)) row-major.
    pub posedirs: &'a [f64],
}

/// One posed body: its skeleton and the pose-corrected rest vertices t + 𝒫f(θ).
pub struct Posed {
    /// The posed skeleton: G'_k of every joint and the pose feature f(θ).
    pub rig: Rig,
    /// The pose-corrected rest vertices p_v = t_v + 𝒫_v f(θ), N.
    pub rest: Vec<DVec3>,
    /// The posed vertices y_v = Σ_k w_vk G'_k p_v + t, N.
    pub vertices: Vec<DVec3>,
}

impl Skin<'_> {
    /// s_vm = Σ_{k ∈ subtree(m)} w_vk for each vertex, as (m, s) pairs over its ancestor joints:
    /// how much of vertex v moves with joint m.
    pub fn subtree_weights(&self) -> Vec<Vec<(usize, f64)>> {
        (0..self.layout.num_vertices())
            .map(|v| {
                let mut s: Vec<(usize, f64)> = Vec::new();
                for &(kk, w) in self.influences.of(v) {
                    let mut a = Some(kk as usize);
                    while let Some(m) = a {
                        match s.iter_mut().find(|e| e.0 == m) {
                            Some(e) => e.1 += w,
                            None => s.push((m, w)),
                        }
                        a = self.layout.parents[m];
                    }
                }
                s
            })
            .collect()
    }

    /// Number of pose features 9(K−1).
    pub fn num_pose_features(&self) -> usize {
        self.layout.num_pose_features()
    }

    /// Vertex `v`'s pose corrective 𝒫_v f.
    pub fn corrective(&self, v: usize, feats: &[f64]) -> DVec3 {
        let npf = feats.len();
        let offset = |c: usize| {
            let row = &self.posedirs[(3 * v + c) * npf..][..npf];
            row.iter().zip(feats).map(|(a, b)| a * b).sum::<f64>()
        };
        DVec3::new(offset(0), offset(1), offset(2))
    }

    /// Rest vertex `v` of `template` plus its pose corrective 𝒫_v f.
    pub fn corrected(&self, template: &[DVec3], v: usize, feats: &[f64]) -> DVec3 {
        template[v] + self.corrective(v, feats)
    }

    /// Poses `template` with rest joints `joints` at pose θ and translation t.
    pub fn pose(&self, template: &[DVec3], joints: &[DVec3], pose: &[f64], trans: DVec3) -> Posed {
        let rig = Rig::new(self.layout, joints.to_vec(), pose);
        let feats = rig.pose_feature();
        let rest: Vec<DVec3> = (0..template.len())
            .map(|v| self.corrected(template, v, &feats))
            .collect();
        let vertices = rest
            .iter()
            .enumerate()
            .map(|(v, &p)| {
                self.influences
                    .of(v)
                    .iter()
                    .fold(trans, |y, &(k, w)| y + w * transform(&rig, k as usize, p))
            })
            .collect();
        Posed {
            rig,
            rest,
            vertices,
        }
    }

    /// Posed vertices and, into `jac`, their Jacobian: 3N rows of 3K + 3 columns `[θ | t]`, row-major.
    pub fn pose_jacobian(
        &self,
        template: &[DVec3],
        joints: &[DVec3],
        pose: &[f64],
        trans: DVec3,
        jac: &mut Vec<f64>,
    ) -> Vec<DVec3> {
        let posed = self.pose(template, joints, pose, trans);
        let rig = &posed.rig;
        let k = self.layout.num_joints();
        let npf = self.num_pose_features();
        let ncols = 3 * k + 3;
        // ω_jc and ∂R_j/∂θ_jc = [u_c]× R_j (u_c = column c of J_l(θ_j)).
        let mut omega = vec![[DVec3::ZERO; 3]; k];
        let mut d_rot = vec![[[0.0; 9]; 3]; k];
        for j in 0..k {
            let jl = left_jacobian(DVec3::from_slice(&pose[3 * j..]));
            for c in 0..3 {
                let u = jl.col(c);
                omega[j][c] = match self.layout.parents[j] {
                    Some(p) => rig.world_rot[p] * u,
                    None => u,
                };
                d_rot[j][c] = row_major(&(skew(u) * rig.local[j]));
            }
        }
        jac.clear();
        jac.resize(3 * template.len() * ncols, 0.0);
        let mut sub_w = vec![0.0; k];
        let mut sub_y = vec![DVec3::ZERO; k];
        for (v, (rows, &p)) in jac.chunks_exact_mut(3 * ncols).zip(&posed.rest).enumerate() {
            sub_w.fill(0.0);
            sub_y.fill(DVec3::ZERO);
            let mut m = DMat3::ZERO;
            for &(kk, w) in self.influences.of(v) {
                let kk = kk as usize;
                let y = transform(rig, kk, p);
                m += w * rig.world_rot[kk];
                let mut a = Some(kk);
                while let Some(j) = a {
                    sub_w[j] += w;
                    sub_y[j] += w * y;
                    a = self.layout.parents[j];
                }
            }
            for j in 0..k {
                let lever = sub_y[j] - sub_w[j] * rig.world_trans[j];
                for c in 0..3 {
                    let mut d = if sub_w[j] != 0.0 {
                        omega[j][c].cross(lever)
                    } else {
                        DVec3::ZERO
                    };
                    if j > 0 {
                        let dr = &d_rot[j][c];
                        let dp = |i: usize| -> f64 {
                            let row = &self.posedirs[(3 * v + i) * npf + 9 * (j - 1)..][..9];
                            row.iter().zip(dr).map(|(a, b)| a * b).sum()
                        };
                        d += m * DVec3::new(dp(0), dp(1), dp(2));
                    }
                    for i in 0..3 {
                        rows[i * ncols + 3 * j + c] = d[i];
                    }
                }
            }
            for i in 0..3 {
                rows[i * ncols + 3 * k + i] = 1.0;
            }
        }
        posed.vertices
    }
}

/// D_m = R_parent(m) − R_m for every joint (R_parent(root) = I): how the translation of G'_k
/// moves with the rest joint j_m, a_k = Σ_{m ∈ ancestors(k) ∪ {k}} D_m j_m.
pub fn joint_differences(layout: &Model, rig: &Rig) -> Vec<DMat3> {
    (0..layout.num_joints())
        .map(|m| {
            let parent = layout.parents[m].map_or(DMat3::IDENTITY, |p| rig.world_rot[p]);
            parent - rig.world_rot[m]
        })
        .collect()
}

/// G'_k p = R_k p + a_k.
pub fn transform(rig: &Rig, k: usize, p: DVec3) -> DVec3 {
    rig.world_rot[k] * p + rig.rel_trans[k]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground_truth::{truth_model, TruthSettings};
    use bodykit_smpl::points::flat;
    use bodykit_smpl::BodyParams;
    use bodykit_smpl::Skinning;

    fn truth() -> Model {
        let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let settings = TruthSettings {
            vertices: Some(300),
            ..TruthSettings::default()
        };
        truth_model(&base, &settings).unwrap()
    }

    fn pose_of(k: usize) -> Vec<f64> {
        (0..3 * k).map(|i| 0.3 * ((i as f64 * 1.7).sin())).collect()
    }

    #[test]
    fn pose_matches_smpl_forward_with_regressed_joints() {
        let m = truth();
        let inf = Influences::from_dense(&m.weights, m.num_joints());
        let skin = Skin {
            layout: &m,
            influences: &inf,
            posedirs: &m.posedirs,
        };
        let pose = pose_of(m.num_joints());
        let joints = m.regress_joints(&m.v_template);
        let t = DVec3::new(0.1, 0.2, 0.3);
        let ours = skin.pose(&m.v_template, &joints, &pose, t);
        let smpl = m
            .forward(&BodyParams::new([], pose.to_vec(), t), Skinning::Lbs)
            .unwrap();
        for (a, b) in ours.vertices.iter().zip(&smpl.vertices) {
            (0..3).for_each(|c| assert!((a[c] - b[c]).abs() < 1e-12));
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let m = truth();
        let inf = Influences::from_dense(&m.weights, m.num_joints());
        let skin = Skin {
            layout: &m,
            influences: &inf,
            posedirs: &m.posedirs,
        };
        let joints = m.regress_joints(&m.v_template);
        let k = m.num_joints();
        let mut x = pose_of(k);
        x.extend([0.1, -0.2, 0.05]);
        let f = |x: &[f64]| {
            let t = DVec3::from_slice(&x[3 * k..]);
            flat(&skin.pose(&m.v_template, &joints, &x[..3 * k], t).vertices).to_vec()
        };
        let mut jac = Vec::new();
        let t = DVec3::from_slice(&x[3 * k..]);
        skin.pose_jacobian(&m.v_template, &joints, &x[..3 * k], t, &mut jac);
        let fd = bodykit_autodiff::fd_jacobian(f, &x, 1e-6);
        let diff = bodykit_autodiff::compare(&jac, &fd);
        assert!(diff.max_abs < 1e-6, "{diff:?}");
    }
}
