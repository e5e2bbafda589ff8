//! The joint regressor 𝒥 learned from the subjects' rest templates T̂_i and joints Ĵ_i (thesis
//! Sec 5.4.1, "Joint regressor"): per joint, non-negative vertex weights with a sum-to-one term by
//! NNLS, over candidate vertices near the mean joint that the blend weights bind to the segments
//! meeting there, so regressed joints stay inside the convex hull of nearby surface points.

use rayon::prelude::*;

use crate::error::{Result, TrainError};
use crate::nnls;
use faer::Mat;
use glam::DVec3;

/// Candidate selection and the strength of the sum-to-one row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegressorSettings {
    /// Candidate ball radius around the subjects' mean joint (m).
    pub radius: f64,
    /// At most this many candidates per joint (evenly thinned by distance).
    pub max_candidates: usize,
    /// Smallest blend weight a candidate gives the joint, its parent and its children together.
    pub min_segment_weight: f64,
    /// Weight of Σw = 1 relative to one data row.
    pub sum_to_one_weight: f64,
}

impl Default for RegressorSettings {
    fn default() -> Self {
        RegressorSettings {
            radius: 0.2,
            max_candidates: 400,
            min_segment_weight: 0.5,
            sum_to_one_weight: 1.0,
        }
    }
}

/// Fits 𝒥 so that 𝒥 T̂_i ≈ Ĵ_i; `weights` (N, K) and `parents` pick the candidates.
pub fn fit(
    templates: &[Vec<DVec3>],
    joints: &[Vec<DVec3>],
    weights: &[f64],
    parents: &[Option<usize>],
    settings: &RegressorSettings,
) -> Result<Vec<Vec<(u32, f64)>>> {
    let k = parents.len();
    let s = templates.len();
    let n = templates.first().map_or(0, |t| t.len());
    (0..k)
        .into_par_iter()
        .map(|j| {
            let centre = joints.iter().map(|x| x[j]).sum::<DVec3>() / s as f64;
            let mean_dist =
                |v: usize| templates.iter().map(|t| t[v].distance(centre)).sum::<f64>() / s as f64;
            let bound = |v: usize| {
                (0..k)
                    .filter(|&m| m == j || parents[m] == Some(j) || parents[j] == Some(m))
                    .map(|m| weights[v * k + m])
                    .sum::<f64>()
            };
            let mut near: Vec<(f64, usize)> = (0..n)
                .map(|v| (mean_dist(v), v))
                .filter(|&(d, v)| d <= settings.radius && bound(v) >= settings.min_segment_weight)
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let step = near.len().div_ceil(settings.max_candidates.max(1)).max(1);
            let mut cand: Vec<usize> = near.iter().step_by(step).map(|&(_, v)| v).collect();
            cand.sort_unstable();
            if cand.is_empty() {
                return Err(TrainError::Numerical {
                    stage: "joint regressor",
                    what: format!(
                        "no candidate vertex for joint {j} within {} m",
                        settings.radius
                    ),
                });
            }
            fit_joint(templates, joints, j, &cand, settings.sum_to_one_weight)
        })
        .collect()
}

/// NNLS rows (subject, axis): candidate positions minus their centroid against the joint minus the
/// centroid (exact whenever Σw = 1), plus √λ (Σw − 1).
fn fit_joint(
    templates: &[Vec<DVec3>],
    joints: &[Vec<DVec3>],
    j: usize,
    cand: &[usize],
    sum_to_one_weight: f64,
) -> Result<Vec<(u32, f64)>> {
    let m = cand.len();
    let rows = 3 * templates.len();
    let lambda = (sum_to_one_weight * rows as f64).sqrt();
    let mut a = Mat::zeros(rows + 1, m);
    let mut b = Mat::zeros(rows + 1, 1);
    for (i, (t, jt)) in templates.iter().zip(joints).enumerate() {
        for c in 0..3 {
            let centroid = cand.iter().map(|&v| t[v][c]).sum::<f64>() / m as f64;
            for (col, &v) in cand.iter().enumerate() {
                a[(3 * i + c, col)] = t[v][c] - centroid;
            }
            b[(3 * i + c, 0)] = jt[j][c] - centroid;
        }
    }
    a.row_mut(rows).iter_mut().for_each(|x| *x = lambda);
    b[(rows, 0)] = lambda;
    let g = a.transpose() * &a;
    let h: Vec<f64> = (a.transpose() * &b).col(0).iter().copied().collect();
    let x = nnls::solve(&g, &h)?;
    let sum: f64 = x.iter().sum();
    if sum <= 0.0 {
        return Err(TrainError::Numerical {
            stage: "joint regressor",
            what: format!("joint {j}: all weights are zero"),
        });
    }
    Ok(cand
        .iter()
        .zip(&x)
        .filter(|(_, &xi)| xi > 0.0)
        .map(|(&v, &xi)| (v as u32, xi / sum))
        .collect())
}
