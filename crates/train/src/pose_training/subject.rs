//! The per-subject step (b) of pose training: rest template T̂_i and rest joints Ĵ_i minimising
//! E_D + λ_Y E_Y + λ_J E_J (thesis Sec 5.4.1) with poses, 𝒲 and 𝒫 fixed.
//!
//! With the poses fixed the posed vertex is linear in (T̂, Ĵ): y_v = M_v (t_v + 𝒫_v f) +
//! Σ_m s_vm D_m j_m + t, where M_v = Σ_k w_vk R_k, D_m = R_parent(m) − R_m (R_parent(root) = I) and
//! s_vm = Σ_{k ∈ subtree(m)} w_vk, because G'_k's translation is a_k = Σ_{m ∈ ancestors(k) ∪ {k}} D_m j_m.
//! So the step is one sparse linear least-squares solve (normal equations, sparse Cholesky).

use bodykit_autodiff::{solve_spd, Csr};
use bodykit_smpl::kinematics::Rig;
use bodykit_smpl::points::from_flat;
use glam::{DMat3, DVec3};

use super::posing::{joint_differences, Skin};
use crate::error::{Result, TrainError};

/// One registration of the subject with its current pose.
pub struct Observation<'a> {
    /// The registration V_j, N vertices.
    pub target: &'a [DVec3],
    /// Its current θ_j, 3K axis-angle values (fixed in this step).
    pub pose: &'a [f64],
    /// Its current translation t_j (m).
    pub trans: DVec3,
}

/// The regularisers of the step.
pub struct Priors<'a> {
    /// The mirror map U of the vertices: `vertex_mirror[v]` is v's left–right partner, N indices.
    pub vertex_mirror: &'a [u32],
    /// The mirror map U of the joints, K indices.
    pub joint_mirror: &'a [u32],
    /// 𝒥_I, K sparse rows.
    pub initial_regressor: &'a [Vec<(u32, f64)>],
    /// λ_Y of E_Y.
    pub lambda_y: f64,
    /// λ_U, the joint part's weight inside E_Y.
    pub lambda_u: f64,
    /// λ_J of E_J.
    pub lambda_j: f64,
}

/// A rest body: template T̂ (N) and joints Ĵ (K).
pub type RestBody = (Vec<DVec3>, Vec<DVec3>);

/// Solves for (T̂, Ĵ) of one subject.
pub fn solve(skin: &Skin, observations: &[Observation], priors: &Priors) -> Result<RestBody> {
    let layout = skin.layout;
    let (n, k) = (layout.num_vertices(), layout.num_joints());
    let dim = 3 * n + 3 * k;
    let subtree = skin.subtree_weights();
    let mut s_gram = vec![0.0; k * k];
    for s in &subtree {
        for &(m, a) in s {
            for &(m2, b) in s {
                s_gram[m * k + m2] += a * b;
            }
        }
    }
    let mut att = vec![DMat3::ZERO; n];
    let mut atj: Vec<Vec<DMat3>> = subtree.iter().map(|s| vec![DMat3::ZERO; s.len()]).collect();
    let mut ajj = vec![0.0; 9 * k * k];
    let mut b = vec![0.0; dim];
    for obs in observations {
        // Rotations and pose features do not depend on the rest joints.
        let rig = Rig::new(layout, vec![DVec3::ZERO; k], obs.pose);
        let feats = rig.pose_feature();
        let d = joint_differences(layout, &rig);
        for m in 0..k {
            for m2 in 0..k {
                let g = s_gram[m * k + m2];
                if g == 0.0 {
                    continue;
                }
                let dd = d[m].transpose() * d[m2];
                for r in 0..3 {
                    for c in 0..3 {
                        ajj[(3 * m + r) * 3 * k + 3 * m2 + c] += g * dd.col(c)[r];
                    }
                }
            }
        }
        for v in 0..n {
            let mut mv = DMat3::ZERO;
            for &(kk, w) in skin.influences.of(v) {
                mv += w * rig.world_rot[kk as usize];
            }
            let mt = mv.transpose();
            // The pose corrective alone: the template part is the unknown.
            let corr = mv * skin.corrective(v, &feats);
            let e = obs.target[v] - obs.trans - corr;
            att[v] += mt * mv;
            let mte = mt * e;
            (0..3).for_each(|c| b[3 * v + c] += mte[c]);
            for (blk, &(m, s)) in atj[v].iter_mut().zip(&subtree[v]) {
                *blk += s * (mt * d[m]);
                let de = d[m].transpose() * e;
                (0..3).for_each(|c| b[3 * n + 3 * m + c] += s * de[c]);
            }
        }
    }
    let mut trip: Vec<(usize, usize, f64)> = Vec::with_capacity(9 * n * 8 + 9 * k * k);
    let block = |trip: &mut Vec<(usize, usize, f64)>, r0: usize, c0: usize, m: &DMat3| {
        for r in 0..3 {
            for c in 0..3 {
                let x = m.col(c)[r];
                if x != 0.0 {
                    trip.push((r0 + r, c0 + c, x));
                }
            }
        }
    };
    for v in 0..n {
        block(&mut trip, 3 * v, 3 * v, &att[v]);
        for (blk, &(m, _)) in atj[v].iter().zip(&subtree[v]) {
            block(&mut trip, 3 * v, 3 * n + 3 * m, blk);
            block(&mut trip, 3 * n + 3 * m, 3 * v, &blk.transpose());
        }
    }
    for r in 0..3 * k {
        for c in 0..3 * k {
            let a = ajj[r * 3 * k + c];
            if a != 0.0 {
                trip.push((3 * n + r, 3 * n + c, a));
            }
        }
    }
    // λ_Y E_Y: residuals x_v − S x_u(v) for the template, and λ_U-weighted for the joints.
    let mirror = |trip: &mut Vec<(usize, usize, f64)>, offset: usize, map: &[u32], w: f64| {
        for (v, &u) in map.iter().enumerate() {
            let (i, j) = (offset + 3 * v, offset + 3 * u as usize);
            for (c, s) in MIRROR.iter().enumerate() {
                // Row: x_v,c − s x_u,c (s = −1 for the x coordinate).
                if i == j {
                    trip.push((i + c, i + c, w * (1.0 - s) * (1.0 - s)));
                } else {
                    trip.extend([
                        (i + c, i + c, w),
                        (j + c, j + c, w * s * s),
                        (i + c, j + c, -w * s),
                        (j + c, i + c, -w * s),
                    ]);
                }
            }
        }
    };
    mirror(&mut trip, 0, priors.vertex_mirror, priors.lambda_y);
    mirror(
        &mut trip,
        3 * n,
        priors.joint_mirror,
        priors.lambda_y * priors.lambda_u,
    );
    // λ_J E_J: residuals Σ_v 𝒥_I[m, v] t_v − j_m.
    let lj = priors.lambda_j;
    for (m, row) in priors.initial_regressor.iter().enumerate() {
        for c in 0..3 {
            let jm = 3 * n + 3 * m + c;
            trip.push((jm, jm, lj));
            for &(v, a) in row {
                let tv = 3 * v as usize + c;
                trip.extend([(tv, jm, -lj * a), (jm, tv, -lj * a)]);
                for &(v2, a2) in row {
                    trip.push((tv, 3 * v2 as usize + c, lj * a * a2));
                }
            }
        }
    }
    let a = Csr::from_triplets(dim, dim, &trip).map_err(numerical)?;
    let x = solve_spd(&a, &b).map_err(numerical)?;
    Ok((from_flat(&x[..3 * n]), from_flat(&x[3 * n..])))
}

/// The reflection S = diag(−1, 1, 1) of the mirror map.
const MIRROR: [f64; 3] = [-1.0, 1.0, 1.0];

fn numerical(e: bodykit_autodiff::AutodiffError) -> TrainError {
    TrainError::Numerical {
        stage: "subject templates and joints",
        what: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground_truth::{generate, truth_model, DataSettings, TruthSettings};
    use crate::pose_training::mirror::mirror_map;
    use bodykit_smpl::influences::Influences;
    use bodykit_smpl::BodyParams;

    #[test]
    fn noise_free_data_give_back_the_subject_with_weak_priors() {
        let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let truth = truth_model(
            &base,
            &TruthSettings {
                vertices: Some(300),
                ..TruthSettings::default()
            },
        )
        .unwrap();
        let data = generate(
            &truth,
            &DataSettings {
                noise: 0.0,
                ..DataSettings::multi_pose(1, 8, 3)
            },
        )
        .unwrap();
        let inf = Influences::from_dense(&truth.weights, truth.num_joints());
        let skin = Skin {
            layout: &truth,
            influences: &inf,
            posedirs: &truth.posedirs,
        };
        let obs: Vec<Observation> = (0..8)
            .map(|r| Observation {
                target: &data.clean[r],
                pose: &data.bodies[r].pose,
                trans: data.bodies[r].trans,
            })
            .collect();
        let t_true = truth.v_template.clone(); // shape β applied below
        let shaped = truth.forward(
            &BodyParams::new(data.bodies[0].betas.clone(), vec![0.0; 72], DVec3::ZERO),
            Default::default(),
        );
        let shaped = shaped.unwrap();
        let priors = Priors {
            vertex_mirror: &mirror_map(&t_true),
            joint_mirror: &mirror_map(&truth.regress_joints(&t_true)),
            initial_regressor: &truth.j_regressor,
            lambda_y: 1e-9,
            lambda_u: 1.0,
            lambda_j: 1e-9,
        };
        let (t, j) = solve(&skin, &obs, &priors).unwrap();
        let err_t = t
            .iter()
            .zip(&shaped.rest_vertices)
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        let err_j = j
            .iter()
            .zip(&shaped.joints)
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        assert!(
            err_t < 1e-6 && err_j < 1e-5,
            "template {err_t}, joints {err_j}"
        );
    }
}
