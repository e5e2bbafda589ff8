//! The model function M(β, θ, t) of eqs 5.5–5.13 for one body in f64.

use glam::{DAffine3, DVec3};

use crate::blend::BlendData;
use crate::body_params::{Betas, BodyParams};
use crate::dqbs::{self, DualQuat};
use crate::error::SmplError;
use crate::influences::Influences;
use crate::kinematics::{JointRegressor, Rig};
use crate::lbs;
use crate::model::{check_finite, Model};
use crate::points::flat_mut;

/// Blend skinning function W(·).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Skinning {
    /// Linear blend skinning (matrices blended).
    #[default]
    Lbs,
    /// Dual-quaternion blend skinning (Kavan; rigid blends).
    Dqbs,
}

/// Result of a forward pass.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Posed vertices M(β, θ) + t (N, or the selected vertices for a restricted Jacobian).
    pub vertices: Vec<DVec3>,
    /// Posed joint centres G_k(θ, J)·0 + t, K.
    pub joints: Vec<DVec3>,
    /// Rest-relative joint transforms G'_k = G_k(θ) G_k(θ*)⁻¹ (without t), K.
    pub transforms: Vec<DAffine3>,
    /// Shaped and pose-corrected rest mesh T̄ + B_S(β) + B_P(θ) (same vertices as `vertices`).
    pub rest_vertices: Vec<DVec3>,
}

impl Model {
    /// Evaluates the model at `body`: every vertex and joint, LBS or DQBS.
    pub fn forward(&self, body: &BodyParams, skinning: Skinning) -> Result<Output, SmplError> {
        self.check_params(body)?;
        let BodyParams { betas, pose, trans } = body;
        let trans = *trans;
        let rig = self.rig(betas, pose);
        let feats = rig.pose_feature();
        let n = self.num_vertices();
        let mut rest = vec![DVec3::ZERO; n];
        self.blend_data().rest_gemm(
            betas,
            betas.len(),
            &feats,
            flat_mut(&mut rest),
            faer::Par::Seq,
        );
        let influences = Influences::<f64>::from_dense(&self.weights, self.num_joints());
        let vertices = match skinning {
            Skinning::Lbs => {
                let g = rel_affines(&rig);
                (0..n)
                    .map(|v| lbs::skin_vertex(influences.of(v), &g, rest[v]) + trans)
                    .collect()
            }
            Skinning::Dqbs => {
                let dq = rel_dual_quats(&rig);
                (0..n)
                    .map(|v| {
                        DVec3::from(dqbs::skin_vertex(influences.of(v), &dq, rest[v].into()))
                            + trans
                    })
                    .collect()
            }
        };
        Ok(self.output(&rig, trans, vertices, rest))
    }

    /// LBS-posed positions of just the vertices `sel` (cost O(|sel|), for fitting a few points).
    pub fn posed_vertices(&self, body: &BodyParams, sel: &[u32]) -> Result<Vec<DVec3>, SmplError> {
        self.posed_vertices_with(&JointRegressor::new(self), body, sel)
    }

    /// [`posed_vertices`](Self::posed_vertices) with the joint regressor prepared by the caller.
    pub(crate) fn posed_vertices_with(
        &self,
        regressor: &JointRegressor,
        body: &BodyParams,
        sel: &[u32],
    ) -> Result<Vec<DVec3>, SmplError> {
        self.check_params(body)?;
        let BodyParams { betas, pose, trans } = body;
        let n = self.num_vertices();
        if let Some(&bad) = sel.iter().find(|&&v| v as usize >= n) {
            return Err(SmplError::value(
                "parameters",
                "vertices",
                format!("vertex index {bad} out of range for a {n}-vertex model"),
            ));
        }
        let rig = Rig::new(self, regressor.joints(betas), pose);
        let feats = rig.pose_feature();
        let g = rel_affines(&rig);
        let data = self.blend_data();
        let k = self.num_joints();
        Ok(sel
            .iter()
            .map(|&v| {
                let v = v as usize;
                let influences: Vec<(u32, f64)> = self.weights[v * k..(v + 1) * k]
                    .iter()
                    .enumerate()
                    .filter(|(_, &w)| w != 0.0)
                    .map(|(j, &w)| (j as u32, w))
                    .collect();
                lbs::skin_vertex(&influences, &g, data.rest_vertex(v, betas, &feats)) + *trans
            })
            .collect())
    }

    /// Checks parameter lengths (|β| ≤ num_betas, |θ| = 3K) and finiteness.
    pub fn check_params(&self, body: &BodyParams) -> Result<(), SmplError> {
        let BodyParams { betas, pose, trans } = body;
        if betas.len() > self.num_betas {
            return Err(SmplError::shape(
                "parameters",
                "betas",
                format!("at most ({},)", self.num_betas),
                format!("({},)", betas.len()),
            ));
        }
        if pose.len() != 3 * self.num_joints() {
            return Err(SmplError::shape(
                "parameters",
                "pose",
                format!(
                    "({},) = 3 x {} joints",
                    3 * self.num_joints(),
                    self.num_joints()
                ),
                format!("({},)", pose.len()),
            ));
        }
        check_finite("parameters", "betas", betas.iter())?;
        check_finite("parameters", "pose", pose.iter())?;
        check_finite("parameters", "trans", trans.as_ref().iter())
    }

    /// Vertex `v` of the shaped rest mesh T̄ + 𝒮β in the zero pose (`betas` beyond
    /// `num_betas` are ignored, missing ones are 0).
    pub fn shaped_vertex(&self, betas: &Betas, v: usize) -> DVec3 {
        let nb = self.num_betas;
        let offset = |c: usize| {
            let row = &self.shapedirs[(3 * v + c) * nb..][..nb];
            row.iter()
                .zip(betas.iter())
                .map(|(s, b)| s * b)
                .sum::<f64>()
        };
        self.v_template[v] + DVec3::new(offset(0), offset(1), offset(2))
    }

    /// Rest joints J(β) = 𝒥(T̄ + 𝒮β) (eq 5.10).
    pub fn rest_joints(&self, betas: &Betas) -> Vec<DVec3> {
        JointRegressor::new(self).joints(betas)
    }

    /// Skeleton state at (β, θ); parameters must already be checked.
    pub(crate) fn rig(&self, betas: &[f64], pose: &[f64]) -> Rig {
        Rig::new(self, JointRegressor::new(self).joints(betas), pose)
    }

    /// The model matrices as f64 slices, borrowed.
    pub(crate) fn blend_data(&self) -> BlendData<'_, f64> {
        BlendData {
            template: crate::points::flat(&self.v_template),
            shapedirs: &self.shapedirs,
            posedirs: &self.posedirs,
            num_betas: self.num_betas,
            num_pose_features: self.num_pose_features(),
        }
    }

    /// Assembles an [`Output`] from the rig and the skinned vertices.
    pub(crate) fn output(
        &self,
        rig: &Rig,
        trans: DVec3,
        vertices: Vec<DVec3>,
        rest_vertices: Vec<DVec3>,
    ) -> Output {
        Output {
            vertices,
            joints: rig.world_trans.iter().map(|&j| j + trans).collect(),
            transforms: rel_affines(rig),
            rest_vertices,
        }
    }
}

/// G'_k of every joint.
pub(crate) fn rel_affines(rig: &Rig) -> Vec<DAffine3> {
    (0..rig.world_rot.len())
        .map(|k| rig.rel_transform(k))
        .collect()
}

/// G'_k of every joint as unit dual quaternions.
pub(crate) fn rel_dual_quats(rig: &Rig) -> Vec<DualQuat<f64>> {
    rig.world_rot
        .iter()
        .zip(&rig.rel_trans)
        .map(|(r, &t)| dqbs::from_rigid(r, t))
        .collect()
}
