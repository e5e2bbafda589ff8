//! The joint regressor 𝒥 (thesis Sec 5.4.1, "Joint regressor"): per joint, non-negative vertex weights
//! with a sum-to-one term, fitted by NNLS so that 𝒥 x_s ≈ j_s over the training bodies. Non-negative
//! weights summing to one keep every regressed joint inside the convex hull of surface points.

use crate::error::{Result, TrainError};
use crate::nnls;
use crate::shape_family::ShapeFamily;
use bodykit_smpl::joints::{NAMES, NUM_JOINTS, PARENTS};
use faer::Mat;
use glam::DVec3;
use rayon::prelude::*;

/// How candidate vertices are chosen and how strongly the weights are pulled to sum to one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegressorSettings {
    /// At most this many candidate vertices per joint (evenly thinned by distance).
    pub max_candidates: usize,
    /// Candidate ball radius around the joint of the mean body (m). It must reach the surface on all
    /// sides of the joint: a ball that only touches the nearest skin (the back, for the spine joints)
    /// has no convex combination that follows the joint when bodies change shape.
    pub radius: f64,
    /// Smallest skin weight a candidate gives the joint and its parent and children together, so that
    /// candidates belong to the limb segments meeting at the joint (no thigh vertices for a wrist).
    pub min_segment_weight: f64,
    /// Weight of the sum-to-one term relative to one data row with a 1 m lever.
    pub sum_to_one_weight: f64,
}

impl Default for RegressorSettings {
    fn default() -> Self {
        RegressorSettings {
            max_candidates: 600,
            radius: 0.2,
            min_segment_weight: 0.5,
            sum_to_one_weight: 1.0,
        }
    }
}

/// Fits one sparse regressor row per joint from the bodies with target weights `w` (S × T); candidate
/// vertices are picked around each joint of the mean body among those that `skin` ((N, 24) row-major
/// weights) binds to the joint's segments.
pub fn fit(
    family: &ShapeFamily,
    w: &Mat<f64>,
    skin: &[f64],
    settings: &RegressorSettings,
) -> Result<Vec<Vec<(u32, f64)>>> {
    let s = w.nrows();
    let mean_w = Mat::from_fn(1, w.ncols(), |_, t| {
        (0..s).map(|i| w[(i, t)]).sum::<f64>() / s as f64
    });
    let mean_body = family.vertices(&mean_w);
    let mean_joints = family.joints(&mean_w);
    let joints = family.joints(w);
    (0..NUM_JOINTS)
        .into_par_iter()
        .map(|j| {
            let centre = DVec3::new(
                mean_joints[(0, 3 * j)],
                mean_joints[(0, 3 * j + 1)],
                mean_joints[(0, 3 * j + 2)],
            );
            let cand = candidates(&mean_body, skin, j, centre, settings);
            if cand.is_empty() {
                return Err(TrainError::Numerical {
                    stage: "joint regressor",
                    what: format!(
                        "no candidate vertex for joint {} within {} m",
                        NAMES[j], settings.radius
                    ),
                });
            }
            fit_joint(family, w, &joints, j, &cand, settings.sum_to_one_weight)
        })
        .collect()
}

/// The joint itself, its parent and its children: the segments that meet at joint `j`.
fn segments(j: usize) -> impl Iterator<Item = usize> {
    let children = (0..NUM_JOINTS).filter(move |&k| PARENTS[k] == Some(j));
    std::iter::once(j).chain(PARENTS[j]).chain(children)
}

/// Vertices within `settings.radius` of `centre` bound to joint `j`'s segments, evenly thinned by
/// distance to at most `max_candidates`, sorted by index.
fn candidates(
    body: &Mat<f64>,
    skin: &[f64],
    j: usize,
    centre: DVec3,
    settings: &RegressorSettings,
) -> Vec<u32> {
    let n = body.ncols() / 3;
    let dist = |v: usize| {
        (0..3)
            .map(|c| (body[(0, 3 * v + c)] - centre[c]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let bound = |v: usize| segments(j).map(|k| skin[v * NUM_JOINTS + k]).sum::<f64>();
    let mut inside: Vec<(f64, u32)> = (0..n)
        .map(|v| (dist(v), v))
        .filter(|&(d, v)| d <= settings.radius && bound(v) >= settings.min_segment_weight)
        .map(|(d, v)| (d, v as u32))
        .collect();
    inside.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let step = inside.len().div_ceil(settings.max_candidates.max(1)).max(1);
    let mut cand: Vec<u32> = inside.iter().step_by(step).map(|&(_, v)| v).collect();
    cand.sort_unstable();
    cand
}

/// NNLS for one joint: rows (sample, axis) of candidate positions minus their per-sample centroid
/// against the joint minus that centroid, plus one row √λ (Σw − 1). Centring makes the columns
/// describe local geometry (well conditioned) and is exact whenever Σw = 1.
fn fit_joint(
    family: &ShapeFamily,
    w: &Mat<f64>,
    joints: &Mat<f64>,
    j: usize,
    cand: &[u32],
    sum_to_one_weight: f64,
) -> Result<Vec<(u32, f64)>> {
    let (s, m) = (w.nrows(), cand.len());
    let cols: Vec<usize> = cand
        .iter()
        .flat_map(|&v| (0..3).map(move |c| 3 * v as usize + c))
        .collect();
    let sub = Mat::from_fn(family.num_targets(), cols.len(), |t, k| {
        family.targets[(t, cols[k])]
    });
    let mut pos = w * &sub; // S × 3m
    for (k, &col) in cols.iter().enumerate() {
        pos.col_mut(k)
            .iter_mut()
            .for_each(|p| *p += family.base[col]);
    }
    let rows = 3 * s;
    let lambda = (sum_to_one_weight * rows as f64).sqrt();
    let mut a = Mat::zeros(rows + 1, m);
    let mut b = vec![0.0; rows + 1];
    for i in 0..s {
        for c in 0..3 {
            let centroid = (0..m).map(|v| pos[(i, 3 * v + c)]).sum::<f64>() / m as f64;
            for v in 0..m {
                a[(3 * i + c, v)] = pos[(i, 3 * v + c)] - centroid;
            }
            b[3 * i + c] = joints[(i, 3 * j + c)] - centroid;
        }
    }
    a.row_mut(rows).iter_mut().for_each(|x| *x = lambda);
    b[rows] = lambda;
    let bm = Mat::from_fn(rows + 1, 1, |r, _| b[r]);
    let g = a.transpose() * &a;
    let h: Vec<f64> = (a.transpose() * &bm).col(0).iter().copied().collect();
    let x = nnls::solve(&g, &h)?;
    // Normalise to exactly one so regressed joints are convex combinations of surface points.
    let sum: f64 = x.iter().sum();
    Ok(cand
        .iter()
        .zip(&x)
        .filter(|(_, &xi)| xi > 0.0)
        .map(|(&v, &xi)| (v, xi / sum))
        .collect())
}

/// Regresses the joints of each row of `bodies` (S × 3N) with `regressor`, S × 72.
pub fn apply(regressor: &[Vec<(u32, f64)>], bodies: &Mat<f64>) -> Mat<f64> {
    Mat::from_fn(bodies.nrows(), 3 * regressor.len(), |i, k| {
        regressor[k / 3]
            .iter()
            .map(|&(v, x)| x * bodies[(i, 3 * v as usize + k % 3)])
            .sum()
    })
}
