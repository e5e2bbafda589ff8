//! The W-step of pose training: blend weights 𝒲 minimising E_D + λ_W ‖𝒲 − 𝒲_I‖²_F (thesis Sec 5.4.1)
//! with poses, templates, joints and 𝒫 fixed. A posed vertex Σ_k w_vk G'_k p_v + t is linear in its
//! own weight row, so each vertex is one small non-negative least-squares solve over its candidate
//! joints, with a sum-to-one row and at most `max_influences` non-zero weights.

use bodykit_smpl::kinematics::Rig;
use faer::Mat;
use glam::DVec3;
use rayon::prelude::*;

use super::posing::{transform, Skin};
use crate::error::Result;
use crate::nnls;

/// One registration with its subject's rest template and its skeleton at the current pose.
pub struct Sample<'a> {
    /// The registration V_j, N vertices.
    pub target: &'a [DVec3],
    /// Its subject's rest template T̂_i, N vertices.
    pub template: &'a [DVec3],
    /// The skeleton at θ_j: G'_k and the pose feature.
    pub rig: &'a Rig,
    /// Translation t_j (m).
    pub trans: DVec3,
}

/// What the step regularises towards and may use.
pub struct Setup<'a> {
    /// 𝒲_I, dense (N, K).
    pub initial: &'a [f64],
    /// Joints each vertex may be bound to.
    pub candidates: &'a [Vec<usize>],
    /// λ_W of ‖𝒲 − 𝒲_I‖²_F.
    pub lambda_w: f64,
    /// Most non-zero weights per vertex.
    pub max_influences: usize,
}

/// Weight of the sum-to-one row relative to the data rows.
const SUM_TO_ONE: f64 = 1e4;

/// New dense (N, K) weights; `skin` supplies 𝒫 and the tree (its own weights are not used).
pub fn solve(skin: &Skin, samples: &[Sample], setup: &Setup) -> Result<Vec<f64>> {
    let k = skin.layout.num_joints();
    let feats: Vec<Vec<f64>> = samples.iter().map(|s| s.rig.pose_feature()).collect();
    let mut out = vec![0.0; setup.initial.len()];
    out.par_chunks_mut(k)
        .enumerate()
        .try_for_each(|(v, row)| -> Result<()> {
            let cand = &setup.candidates[v];
            let m = cand.len();
            // Centred columns: q_rk − q̄_r, exact under Σ w = 1 and well conditioned.
            let mut g = Mat::<f64>::zeros(m, m);
            let mut h = vec![0.0; m];
            let mut q = vec![DVec3::ZERO; m];
            for (s, f) in samples.iter().zip(&feats) {
                let p = skin.corrected(s.template, v, f);
                for (qa, &j) in q.iter_mut().zip(cand) {
                    *qa = transform(s.rig, j, p);
                }
                let mean = q.iter().sum::<DVec3>() / m as f64;
                let e = s.target[v] - s.trans - mean;
                for a in 0..m {
                    let da = q[a] - mean;
                    h[a] += da.dot(e);
                    for b in a..m {
                        g[(a, b)] += da.dot(q[b] - mean);
                    }
                }
            }
            let scale = (0..m).map(|a| g[(a, a)]).sum::<f64>() / m as f64 + setup.lambda_w;
            let one = SUM_TO_ONE * scale;
            for a in 0..m {
                for b in a..m {
                    let reg = if a == b { setup.lambda_w } else { 0.0 };
                    g[(a, b)] += reg + one;
                    g[(b, a)] = g[(a, b)];
                }
                h[a] += setup.lambda_w * setup.initial[v * k + cand[a]] + one;
            }
            let mut w = nnls::solve(&g, &h)?;
            let mut order: Vec<usize> = (0..m).filter(|&a| w[a] > 0.0).collect();
            if order.len() > setup.max_influences {
                order.sort_by(|&a, &b| w[b].total_cmp(&w[a]));
                order.truncate(setup.max_influences);
                order.sort_unstable();
                let sub = Mat::from_fn(order.len(), order.len(), |a, b| g[(order[a], order[b])]);
                let hs: Vec<f64> = order.iter().map(|&a| h[a]).collect();
                let ws = nnls::solve(&sub, &hs)?;
                w.iter_mut().for_each(|x| *x = 0.0);
                order.iter().zip(&ws).for_each(|(&a, &x)| w[a] = x);
            }
            let sum: f64 = w.iter().sum();
            for (a, &j) in cand.iter().enumerate() {
                row[j] = if sum > 0.0 {
                    w[a] / sum
                } else {
                    setup.initial[v * k + j]
                };
            }
            Ok(())
        })?;
    Ok(out)
}
