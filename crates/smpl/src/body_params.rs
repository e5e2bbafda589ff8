//! Typed parameters of one body: shape β, pose θ and translation t, as M(β, θ, t) takes them.
//!
//! The evaluators ([`Model::forward`], [`Model::posed_vertices`], [`Model::forward_jacobian`])
//! take a [`BodyParams`]; shape-only functions take [`Betas`]. Both deref to the plain values,
//! and [`BodyParams::to_vector`] / [`BodyParams::from_vector`] give the Jacobian's column order
//! `[β | θ | t]` that solvers work in.

use std::ops::{Deref, DerefMut};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::model::Model;

/// Shape coefficients β, in standard deviations of the model's shape space (eq 5.8). Fewer
/// than the model's `num_betas` are allowed: the missing ones are 0.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Betas(Vec<f64>);

impl Betas {
    /// `n` zero coefficients: the mean shape.
    pub fn zeros(n: usize) -> Betas {
        Betas(vec![0.0; n])
    }

    /// The coefficients as a vector.
    pub fn into_vec(self) -> Vec<f64> {
        self.0
    }
}

impl Deref for Betas {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.0
    }
}

impl DerefMut for Betas {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.0
    }
}

impl From<Vec<f64>> for Betas {
    fn from(values: Vec<f64>) -> Betas {
        Betas(values)
    }
}

impl From<&[f64]> for Betas {
    fn from(values: &[f64]) -> Betas {
        Betas(values.to_vec())
    }
}

impl FromIterator<f64> for Betas {
    fn from_iter<I: IntoIterator<Item = f64>>(values: I) -> Betas {
        Betas(values.into_iter().collect())
    }
}

impl<const N: usize> From<[f64; N]> for Betas {
    fn from(values: [f64; N]) -> Betas {
        Betas(values.to_vec())
    }
}

/// One body's parameters: shape β, pose θ (3K axis-angle values, root first, AMASS order) and
/// translation t in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyParams {
    /// Shape β.
    pub betas: Betas,
    /// Pose θ: joint k's axis-angle rotation is `pose[3k..3k + 3]`, relative to its parent.
    pub pose: Vec<f64>,
    /// Translation t added to every vertex and joint.
    pub trans: DVec3,
}

impl BodyParams {
    /// A body from its three parts.
    pub fn new(betas: impl Into<Betas>, pose: Vec<f64>, trans: DVec3) -> BodyParams {
        BodyParams {
            betas: betas.into(),
            pose,
            trans,
        }
    }

    /// The mean shape in the rest pose at the origin, sized for `model`.
    pub fn rest(model: &Model) -> BodyParams {
        BodyParams::new(
            Betas::zeros(model.num_betas),
            vec![0.0; 3 * model.num_joints()],
            DVec3::ZERO,
        )
    }

    /// Shape `betas` in the rest pose at the origin, sized for `model`.
    pub fn shaped(model: &Model, betas: impl Into<Betas>) -> BodyParams {
        BodyParams {
            betas: betas.into(),
            ..BodyParams::rest(model)
        }
    }

    /// Joint `k`'s axis-angle rotation.
    pub fn joint_rotation(&self, k: usize) -> DVec3 {
        DVec3::from_slice(&self.pose[3 * k..3 * k + 3])
    }

    /// Sets joint `k`'s axis-angle rotation.
    pub fn set_joint_rotation(&mut self, k: usize, axis_angle: DVec3) {
        self.pose[3 * k..3 * k + 3].copy_from_slice(&axis_angle.to_array());
    }

    /// The parameters as one vector `[β | θ | t]`, the column order of the Jacobians.
    pub fn to_vector(&self) -> Vec<f64> {
        let mut x = Vec::with_capacity(self.betas.len() + self.pose.len() + 3);
        x.extend_from_slice(&self.betas);
        x.extend_from_slice(&self.pose);
        x.extend_from_slice(&self.trans.to_array());
        x
    }

    /// The inverse of [`to_vector`](Self::to_vector) for `num_betas` shape coefficients; `x`
    /// must hold `num_betas + 3K + 3` values.
    pub fn from_vector(x: &[f64], num_betas: usize) -> BodyParams {
        let (betas, rest) = x.split_at(num_betas);
        let (pose, trans) = rest.split_at(rest.len() - 3);
        BodyParams::new(betas, pose.to_vec(), DVec3::from_slice(trans))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_round_trip_keeps_the_column_order() {
        let body = BodyParams::new([0.5, -1.0], vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6], DVec3::X);
        let x = body.to_vector();
        assert_eq!(x, [0.5, -1.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 1.0, 0.0, 0.0]);
        assert_eq!(BodyParams::from_vector(&x, 2), body);
        assert_eq!(body.joint_rotation(1), DVec3::new(0.4, 0.5, 0.6));
    }
}
