//! Per-body skeleton state (eqs 5.1, 5.3, 5.4, 5.10): joints J(β), local rotations,
//! world transforms G_k and rest-relative transforms G'_k = G_k G_k(θ*)⁻¹.

use crate::model::Model;
use bodykit_autodiff::rotation;

/// 3×3 matrix, row-major rows.
pub type Mat3 = [[f64; 3]; 3];

/// Skeleton of one body at (β, θ), all in f64.
#[derive(Debug, Clone)]
pub struct Rig {
    /// Rest joints J(β) = 𝒥(T̄ + B_S(β)), K.
    pub joints: Vec<[f64; 3]>,
    /// Local rotations exp(ω_k), K.
    pub local: Vec<Mat3>,
    /// World rotations of G_k (= rotation of G'_k), K.
    pub world_rot: Vec<Mat3>,
    /// World translations of G_k: posed joint positions (without the global translation), K.
    pub world_trans: Vec<[f64; 3]>,
    /// Translations of G'_k: world_trans_k − world_rot_k · joints_k, K.
    pub rel_trans: Vec<[f64; 3]>,
}

impl Rig {
    /// Builds the skeleton from already-regressed rest joints and a 3K pose vector.
    pub fn new(model: &Model, joints: Vec<[f64; 3]>, pose: &[f64]) -> Rig {
        let k = model.num_joints();
        let local: Vec<Mat3> = (0..k)
            .map(|j| rodrigues([pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]]))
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
                    let bone = sub(joints[j], joints[p]);
                    world_rot.push(mat_mul(&world_rot[p], &local[j]));
                    world_trans.push(add(mat_vec(&world_rot[p], bone), world_trans[p]));
                }
            }
        }
        let rel_trans = (0..k)
            .map(|j| sub(world_trans[j], mat_vec(&world_rot[j], joints[j])))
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
            for (a, row) in r.iter().enumerate() {
                for (b, &x) in row.iter().enumerate() {
                    f.push(x - if a == b { 1.0 } else { 0.0 });
                }
            }
        }
        f
    }

    /// G'_k as a 4×4 matrix.
    pub fn rel_transform(&self, j: usize) -> [[f64; 4]; 4] {
        let r = &self.world_rot[j];
        let t = self.rel_trans[j];
        [
            [r[0][0], r[0][1], r[0][2], t[0]],
            [r[1][0], r[1][1], r[1][2], t[1]],
            [r[2][0], r[2][1], r[2][2], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }
}

/// The joint regressor pre-applied to the template and the shape blend shapes, so that
/// J(β) = 𝒥T̄ + (𝒥𝒮)β (eq 5.10) costs O(K·|β|) per body.
#[derive(Debug, Clone)]
pub struct JointRegressor {
    /// 𝒥T̄, K.
    pub template: Vec<[f64; 3]>,
    /// ∂J/∂β = 𝒥𝒮, (3K, nb) row-major: `[(3k + c) * nb + b]`.
    pub shapedirs: Vec<f64>,
    num_betas: usize,
}

impl JointRegressor {
    /// Applies the model's sparse regressor to T̄ and to every shape direction.
    pub fn new(model: &Model) -> Self {
        let nb = model.num_betas;
        let k = model.num_joints();
        let mut template = vec![[0.0; 3]; k];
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
    pub fn joints(&self, betas: &[f64]) -> Vec<[f64; 3]> {
        let nb = self.num_betas;
        self.template
            .iter()
            .enumerate()
            .map(|(j, t)| {
                core::array::from_fn(|c| {
                    let s = &self.shapedirs[(3 * j + c) * nb..][..betas.len()];
                    t[c] + s.iter().zip(betas).map(|(a, b)| a * b).sum::<f64>()
                })
            })
            .collect()
    }
}

/// Rodrigues' formula (eq 5.1): rotation matrix of an axis-angle vector (autodiff's
/// [`rotation::rodrigues`] as a [`Mat3`]).
pub fn rodrigues(w: [f64; 3]) -> Mat3 {
    let m = rotation::rodrigues(&w);
    [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]
}

/// Axis-angle vector of a rotation matrix, the log map inverting [`rodrigues`] (autodiff's
/// [`rotation::axis_angle_from_matrix`] on a [`Mat3`]).
pub fn axis_angle(r: &Mat3) -> [f64; 3] {
    rotation::axis_angle_from_matrix(&row_major(r))
}

/// The nine entries of `r`, row by row (autodiff's rotation layout).
pub fn row_major(r: &Mat3) -> [f64; 9] {
    std::array::from_fn(|k| r[k / 3][k % 3])
}

/// Left Jacobian of SO(3): column c is u with `∂exp(w)/∂w_c = [u]× exp(w)`.
pub fn left_jacobian(w: [f64; 3]) -> Mat3 {
    let theta2 = dot(w, w);
    let k = skew(w);
    let k2 = mat_mul(&k, &k);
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
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a * k[i][j] + b * k2[i][j] + if i == j { 1.0 } else { 0.0 };
        }
    }
    m
}

/// Skew-symmetric cross-product matrix `[w]×`.
pub fn skew(w: [f64; 3]) -> Mat3 {
    [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]]
}

pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

pub fn mat_vec(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [dot(a[0], v), dot(a[1], v), dot(a[2], v)]
}

pub fn transpose(a: &Mat3) -> Mat3 {
    [
        [a[0][0], a[1][0], a[2][0]],
        [a[0][1], a[1][1], a[2][1]],
        [a[0][2], a[1][2], a[2][2]],
    ]
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Mean Euclidean distance between corresponding points (the v2v error of two meshes).
pub fn mean_distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .map(|(&p, &q)| dot(sub(p, q), sub(p, q)).sqrt());
    d.sum::<f64>() / a.len().max(1) as f64
}
