//! The per-subject step (b) of pose training: rest template T̂_i and rest joints Ĵ_i minimising
//! E_D + λ_Y E_Y + λ_J E_J (thesis Sec 5.4.1) with poses, 𝒲 and 𝒫 fixed.
//!
//! With the poses fixed the posed vertex is linear in (T̂, Ĵ): y_v = M_v (t_v + 𝒫_v f) +
//! Σ_m s_vm D_m j_m + t, where M_v = Σ_k w_vk R_k, D_m = R_parent(m) − R_m (R_parent(root) = I) and
//! s_vm = Σ_{k ∈ subtree(m)} w_vk, because G'_k's translation is a_k = Σ_{m ∈ ancestors(k) ∪ {k}} D_m j_m.
//! So the step is one sparse linear least-squares solve (normal equations, sparse Cholesky).

use bodykit_autodiff::{solve_spd, Csr};
use bodykit_smpl::kinematics::{mat_mul, mat_vec, transpose, Mat3, Rig};

use super::posing::{joint_differences, Skin};
use crate::error::{Result, TrainError};

/// One registration of the subject with its current pose.
pub struct Observation<'a> {
    pub target: &'a [[f64; 3]],
    pub pose: &'a [f64],
    pub trans: [f64; 3],
}

/// The regularisers of the step.
pub struct Priors<'a> {
    /// Vertex and joint mirror maps U.
    pub vertex_mirror: &'a [u32],
    pub joint_mirror: &'a [u32],
    /// 𝒥_I, K sparse rows.
    pub initial_regressor: &'a [Vec<(u32, f64)>],
    pub lambda_y: f64,
    pub lambda_u: f64,
    pub lambda_j: f64,
}

/// A rest body: template T̂ (N) and joints Ĵ (K).
pub type RestBody = (Vec<[f64; 3]>, Vec<[f64; 3]>);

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
    let mut att = vec![[[0.0; 3]; 3]; n];
    let mut atj: Vec<Vec<Mat3>> = subtree
        .iter()
        .map(|s| vec![[[0.0; 3]; 3]; s.len()])
        .collect();
    let mut ajj = vec![0.0; 9 * k * k];
    let mut b = vec![0.0; dim];
    for obs in observations {
        // Rotations and pose features do not depend on the rest joints.
        let rig = Rig::new(layout, vec![[0.0; 3]; k], obs.pose);
        let feats = rig.pose_feature();
        let d = joint_differences(layout, &rig);
        for m in 0..k {
            for m2 in 0..k {
                let g = s_gram[m * k + m2];
                if g == 0.0 {
                    continue;
                }
                let dd = mat_mul(&transpose(&d[m]), &d[m2]);
                for r in 0..3 {
                    for c in 0..3 {
                        ajj[(3 * m + r) * 3 * k + 3 * m2 + c] += g * dd[r][c];
                    }
                }
            }
        }
        for v in 0..n {
            let mut mv: Mat3 = [[0.0; 3]; 3];
            for &(kk, w) in skin.influences.of(v) {
                let r = &rig.world_rot[kk as usize];
                (0..3).for_each(|i| (0..3).for_each(|j| mv[i][j] += w * r[i][j]));
            }
            let mt = transpose(&mv);
            let corr = mat_vec(&mv, sub_template(skin, v, &feats));
            let e: [f64; 3] = core::array::from_fn(|c| obs.target[v][c] - obs.trans[c] - corr[c]);
            add3(&mut att[v], &mat_mul(&mt, &mv), 1.0);
            let mte = mat_vec(&mt, e);
            (0..3).for_each(|c| b[3 * v + c] += mte[c]);
            for (blk, &(m, s)) in atj[v].iter_mut().zip(&subtree[v]) {
                add3(blk, &mat_mul(&mt, &d[m]), s);
                let de = mat_vec(&transpose(&d[m]), e);
                (0..3).for_each(|c| b[3 * n + 3 * m + c] += s * de[c]);
            }
        }
    }
    let mut trip: Vec<(usize, usize, f64)> = Vec::with_capacity(9 * n * 8 + 9 * k * k);
    let block = |trip: &mut Vec<(usize, usize, f64)>, r0: usize, c0: usize, m: &Mat3, s: f64| {
        for (r, row) in m.iter().enumerate() {
            for (c, &x) in row.iter().enumerate() {
                if x != 0.0 {
                    trip.push((r0 + r, c0 + c, s * x));
                }
            }
        }
    };
    for v in 0..n {
        block(&mut trip, 3 * v, 3 * v, &att[v], 1.0);
        for (blk, &(m, _)) in atj[v].iter().zip(&subtree[v]) {
            block(&mut trip, 3 * v, 3 * n + 3 * m, blk, 1.0);
            block(&mut trip, 3 * n + 3 * m, 3 * v, &transpose(blk), 1.0);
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
    let template = x[..3 * n]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let joints = x[3 * n..]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok((template, joints))
}

/// The reflection S = diag(−1, 1, 1) of the mirror map.
const MIRROR: [f64; 3] = [-1.0, 1.0, 1.0];

/// 𝒫_v f: vertex v's pose corrective alone (the template part is the unknown).
fn sub_template(skin: &Skin, v: usize, feats: &[f64]) -> [f64; 3] {
    let npf = feats.len();
    core::array::from_fn(|c| {
        let row = &skin.posedirs[(3 * v + c) * npf..][..npf];
        row.iter().zip(feats).map(|(a, b)| a * b).sum::<f64>()
    })
}

fn add3(acc: &mut Mat3, m: &Mat3, s: f64) {
    (0..3).for_each(|r| (0..3).for_each(|c| acc[r][c] += s * m[r][c]));
}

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
                pose: &data.poses[r],
                trans: data.trans[r],
            })
            .collect();
        let t_true = truth.v_template.clone(); // shape β applied below
        let shaped = truth.forward(&data.betas[0], &vec![0.0; 72], [0.0; 3], Default::default());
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
