//! Per-body skeleton state (eqs 5.1, 5.3, 5.4, 5.10): joints J(β), local rotations,
//! world transforms G_k and rest-relative transforms G'_k = G_k G_k(θ*)⁻¹.

use bodykit_autodiff::rotation;
use glam::{DAffine3, DMat3, DVec3};

use crate::model::Model;

/// Skeleton of one body at (β, θ), all in f64.
#[derive(Debug, Clone)]
pub struct Rig {
    /// Rest joints J(β) = 𝒥(T̄ + B_S(β)), K.
    pub joints: Vec<DVec3>,
    /// Local rotations exp(ω_k), K.
    pub local: Vec<DMat3>,
    /// World rotations of G_k (= rotation of G'_k), K.
    pub world_rot: Vec<DMat3>,
    /// World translations of G_k: posed joint positions (without the global translation), K.
    pub world_trans: Vec<DVec3>,
    /// Translations of G'_k: world_trans_k − world_rot_k · joints_k, K.
    pub rel_trans: Vec<DVec3>,
}

impl Rig {
    /// Builds the skeleton from already-regressed rest joints and a 3K pose vector.
    pub fn new(model: &Model, joints: Vec<DVec3>, pose: &[f64]) -> Rig {
        let k = model.num_joints();
        let local: Vec<DMat3> = (0..k)
            .map(|j| rodrigues(DVec3::from_slice(&pose[3 * j..])))
            .collect();
        let mut world_rot = Vec::with_capacity(k);
        let mut world_trans = Vec::with_capacity(k);
        for j in 0..k {
            match model.parents[j] {
                None => {
                    world_rot.push(local[j]);
                    world_trans.push(joints[j]);
                }
                Some(p) => {
                    let bone = joints[j] - joints[p];
                    world_rot.push(world_rot[p] * local[j]);
                    world_trans.push(world_rot[p] * bone + world_trans[p]);
                }
            }
        }
        let rel_trans = (0..k)
            .map(|j| world_trans[j] - world_rot[j] * joints[j])
            .collect();
        Rig {
            joints,
            local,
            world_rot,
            world_trans,
            rel_trans,
        }
    }

    /// Pose feature R(θ) − R(θ*) over the non-root joints, 9(K−1) values (eq 5.9).
    pub fn pose_feature(&self) -> Vec<f64> {
        let mut f = Vec::with_capacity(9 * self.local.len().saturating_sub(1));
        for r in &self.local[1..] {
            f.extend(row_major(&(*r - DMat3::IDENTITY)));
        }
        f
    }

    /// G'_k = [R_k | a_k].
    pub fn rel_transform(&self, j: usize) -> DAffine3 {
        DAffine3 {
            matrix3: self.world_rot[j],
            translation: self.rel_trans[j],
        }
    }
}

/// The joint regressor pre-applied to the template and the shape blend shapes, so that
/// J(β) = 𝒥T̄ + (𝒥𝒮)β (eq 5.10) costs O(K·|β|) per body.
#[derive(Debug, Clone)]
pub struct JointRegressor {
    /// 𝒥T̄, K.
    pub template: Vec<DVec3>,
    /// ∂J/∂β = 𝒥𝒮, (3K, nb) row-major: `[(3k + c) * nb + b]`.
    pub shapedirs: Vec<f64>,
    num_betas: usize,
}

impl JointRegressor {
    /// Applies the model's sparse regressor to T̄ and to every shape direction.
    pub fn new(model: &Model) -> Self {
        let nb = model.num_betas;
        let k = model.num_joints();
        let mut template = vec![DVec3::ZERO; k];
        let mut shapedirs = vec![0.0; 3 * k * nb];
        for (j, row) in model.j_regressor.iter().enumerate() {
            for &(v, w) in row {
                let v = v as usize;
                for c in 0..3 {
                    template[j][c] += w * model.v_template[v][c];
                    let src = &model.shapedirs[(3 * v + c) * nb..][..nb];
                    let dst = &mut shapedirs[(3 * j + c) * nb..][..nb];
                    for (d, &s) in dst.iter_mut().zip(src) {
                        *d += w * s;
                    }
                }
            }
        }
        JointRegressor {
            template,
            shapedirs,
            num_betas: nb,
        }
    }

    /// Rest joints J(β) for `betas` (≤ num_betas values, missing ones are 0).
    pub fn joints(&self, betas: &[f64]) -> Vec<DVec3> {
        let nb = self.num_betas;
        self.template
            .iter()
            .enumerate()
            .map(|(j, t)| {
                let coord = |c: usize| {
                    let s = &self.shapedirs[(3 * j + c) * nb..][..betas.len()];
                    t[c] + s.iter().zip(betas).map(|(a, b)| a * b).sum::<f64>()
                };
                DVec3::new(coord(0), coord(1), coord(2))
            })
            .collect()
    }
}

/// Rodrigues' formula (eq 5.1): rotation matrix of an axis-angle vector (autodiff's
/// [`rotation::rodrigues`]).
pub fn rodrigues(w: DVec3) -> DMat3 {
    from_row_major(&rotation::rodrigues(w.as_ref()))
}

/// Axis-angle vector of a rotation matrix, the log map inverting [`rodrigues`] (autodiff's
/// [`rotation::axis_angle_from_matrix`]).
pub fn axis_angle(r: &DMat3) -> DVec3 {
    DVec3::from(rotation::axis_angle_from_matrix(&row_major(r)))
}

/// The nine entries of `r`, row by row (autodiff's rotation layout).
pub fn row_major(r: &DMat3) -> [f64; 9] {
    r.transpose().to_cols_array()
}

/// The matrix of nine entries given row by row (autodiff's rotation layout).
pub fn from_row_major(m: &[f64; 9]) -> DMat3 {
    DMat3::from_cols_array(m).transpose()
}

/// Left Jacobian of SO(3): column c is u with `∂exp(w)/∂w_c = [u]× exp(w)`.
pub fn left_jacobian(w: DVec3) -> DMat3 {
    let theta2 = w.dot(w);
    let k = skew(w);
    // (1 − cos θ)/θ² and (θ − sin θ)/θ³.
    let (a, b) = if theta2 < 1e-12 {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        let theta = theta2.sqrt();
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    k * a + (k * k) * b + DMat3::IDENTITY
}

/// Skew-symmetric cross-product matrix `[w]×` (glam has none): `skew(w) * v == w.cross(v)`.
pub fn skew(w: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, w.z, -w.y),
        DVec3::new(-w.z, 0.0, w.x),
        DVec3::new(w.y, -w.x, 0.0),
    )
}

/// Mean Euclidean distance between corresponding points (the v2v error of two meshes).
pub fn mean_distance(a: &[DVec3], b: &[DVec3]) -> f64 {
    let d = a.iter().zip(b).map(|(p, q)| p.distance(*q));
    d.sum::<f64>() / a.len().max(1) as f64
}
