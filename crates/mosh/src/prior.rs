//! Gaussian pose prior of Eq 3.7: `(θ - μ)ᵀ Σ⁻¹ (θ - μ)` over the body joints (the root
//! orientation is free), stored as the whitening matrix `P = L⁻¹` with `Σ = L Lᵀ`, so that the
//! residual is simply `P (θ - μ)`.

use faer::{Mat, Side};
use serde::{Deserialize, Serialize};

use crate::MoshError;

/// Gaussian prior over the `3(K-1)` non-root pose parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct PosePrior {
    /// Mean μ_θ, `3(K-1)` values.
    pub mean: Vec<f64>,
    /// Whitening matrix `L⁻¹`, lower triangular, row-major `n × n`.
    pub whitening: Vec<f64>,
}

/// File form of a prior: mean and covariance plus a note on where they came from.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PosePriorFile {
    /// How the statistics were obtained.
    pub description: String,
    /// Number of joints `K` of the model the prior belongs to.
    pub num_joints: usize,
    /// Mean, `3(K-1)` values.
    pub mean: Vec<f64>,
    /// Covariance, row-major `3(K-1) × 3(K-1)`.
    pub covariance: Vec<f64>,
}

/// Standard deviation (radians) of each axis of the generic diagonal prior.
const GENERIC_STD: f64 = 0.6;

/// The prior shipped with the default model (see `data/pose_prior_default.json` for how its
/// statistics were obtained).
const DEFAULT_PRIOR_JSON: &str = include_str!("../data/pose_prior_default.json");

/// Hand-set ranges-of-motion prior that `bodykit pose-prior` fits real mocap under.
const HANDSET_PRIOR_JSON: &str = include_str!("../data/pose_prior_handset.json");

impl PosePrior {
    /// Number of prior dimensions `3(K-1)`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Zero-mean isotropic prior with standard deviation `GENERIC_STD` for a `K`-joint model:
    /// the fallback for user models without their own statistics.
    pub fn generic(num_joints: usize) -> Self {
        let n = 3 * num_joints.saturating_sub(1);
        let mut whitening = vec![0.0; n * n];
        for i in 0..n {
            whitening[i * n + i] = 1.0 / GENERIC_STD;
        }
        PosePrior {
            mean: vec![0.0; n],
            whitening,
        }
    }

    /// The prior shipped with the default model, if it fits a `num_joints` model; else
    /// [`PosePrior::generic`].
    pub fn for_joints(num_joints: usize) -> Self {
        Self::from_json(DEFAULT_PRIOR_JSON)
            .ok()
            .filter(|p| p.dim() == 3 * num_joints.saturating_sub(1))
            .unwrap_or_else(|| Self::generic(num_joints))
    }

    /// The hand-set diagonal prior (zero mean, ranges of motion) for the SMPL-24 tree, with
    /// every standard deviation multiplied by `widen`: the prior real mocap is fitted under to
    /// estimate the default one.
    pub fn handset(widen: f64) -> Self {
        let mut prior = Self::from_json(HANDSET_PRIOR_JSON).expect("the embedded prior is valid");
        prior.whitening.iter_mut().for_each(|w| *w /= widen);
        prior
    }

    /// Parses a [`PosePriorFile`] JSON document.
    pub fn from_json(text: &str) -> Result<Self, MoshError> {
        let file: PosePriorFile = serde_json::from_str(text)
            .map_err(|e| MoshError::Input(format!("pose prior JSON: {e}")))?;
        Self::from_covariance(file.mean, &file.covariance)
    }

    /// Prior from mean and (symmetric positive definite) covariance, row-major.
    pub fn from_covariance(mean: Vec<f64>, covariance: &[f64]) -> Result<Self, MoshError> {
        let n = mean.len();
        if covariance.len() != n * n {
            return Err(MoshError::Input(format!(
                "pose prior: covariance has {} values, expected {n}x{n} = {}",
                covariance.len(),
                n * n
            )));
        }
        let cov = Mat::<f64>::from_fn(n, n, |i, j| covariance[i * n + j]);
        let llt = cov.llt(Side::Lower).map_err(|_| {
            MoshError::Input("pose prior: covariance is not positive definite".into())
        })?;
        let mut inv = Mat::<f64>::identity(n, n);
        llt.L().solve_lower_triangular_in_place(inv.as_mut());
        let whitening = (0..n * n).map(|k| inv[(k / n, k % n)]).collect();
        Ok(PosePrior { mean, whitening })
    }

    /// Mean and covariance of sample poses (each `3K` long; root ignored), with `floor_var`
    /// added to the diagonal so that directions the samples never explore stay regularised.
    pub fn estimate(poses: &[Vec<f64>], floor_var: f64) -> Result<(Vec<f64>, Vec<f64>), MoshError> {
        let Some(first) = poses.first() else {
            return Err(MoshError::Input("pose prior: no sample poses".into()));
        };
        let n = first.len().saturating_sub(3);
        let count = poses.len() as f64;
        let mut mean = vec![0.0; n];
        for p in poses {
            for (m, x) in mean.iter_mut().zip(&p[3..]) {
                *m += x / count;
            }
        }
        let mut cov = vec![0.0; n * n];
        for p in poses {
            let d: Vec<f64> = p[3..].iter().zip(&mean).map(|(x, m)| x - m).collect();
            for i in 0..n {
                for j in 0..n {
                    cov[i * n + j] += d[i] * d[j] / count;
                }
            }
        }
        for i in 0..n {
            cov[i * n + i] += floor_var;
        }
        Ok((mean, cov))
    }

    /// The pose `μ + L z` for whitened coordinates `z` (`dim()` values; `Σ = L Lᵀ`), by forward
    /// substitution in `P y = z`: independent unit `z` give poses distributed as the prior.
    pub fn colour(&self, z: &[f64]) -> Vec<f64> {
        let n = self.dim();
        let p = &self.whitening;
        let mut y = vec![0.0; n];
        for i in 0..n {
            let s: f64 = (0..i).map(|j| p[i * n + j] * y[j]).sum();
            y[i] = (z[i] - s) / p[i * n + i];
        }
        y.iter().zip(&self.mean).map(|(d, m)| m + d).collect()
    }

    /// Marginal standard deviations `√diag(Σ)`, with `Σ = (PᵀP)⁻¹`.
    pub fn marginal_std(&self) -> Vec<f64> {
        let n = self.dim();
        // Σ = L Lᵀ with L = P⁻¹; diag(Σ)_i = Σ_j L_ij².
        let p = Mat::<f64>::from_fn(n, n, |i, j| self.whitening[i * n + j]);
        let mut l = Mat::<f64>::identity(n, n);
        p.as_ref().solve_lower_triangular_in_place(l.as_mut());
        (0..n)
            .map(|i| (0..n).map(|j| l[(i, j)].powi(2)).sum::<f64>().sqrt())
            .collect()
    }

    /// Residual `P (θ_body - μ)` scaled by `scale`, where `pose` is the full `3K` vector.
    pub fn residuals(&self, pose: &[f64], scale: f64, out: &mut Vec<f64>) {
        let n = self.dim();
        let d: Vec<f64> = pose[3..3 + n]
            .iter()
            .zip(&self.mean)
            .map(|(x, m)| x - m)
            .collect();
        for i in 0..n {
            let row = &self.whitening[i * n..i * n + i + 1];
            out.push(scale * row.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>());
        }
    }

    /// `PᵀP = Σ⁻¹` (row-major `dim × dim`): the Gauss–Newton matrix of
    /// [`PosePrior::residuals`] at unit scale, the same at every pose.
    pub fn gram(&self) -> Vec<f64> {
        let n = self.dim();
        let p = &self.whitening;
        let mut g = vec![0.0; n * n];
        for (i, row) in p.chunks_exact(n).enumerate() {
            for a in 0..=i {
                for b in 0..=i {
                    g[a * n + b] += row[a] * row[b];
                }
            }
        }
        g
    }

    /// `Pᵀ r` for residuals `r` of [`PosePrior::residuals`] (at unit scale).
    pub fn transpose_mul(&self, r: &[f64]) -> Vec<f64> {
        let n = self.dim();
        let mut out = vec![0.0; n];
        for (row, &ri) in self.whitening.chunks_exact(n).zip(r) {
            out.iter_mut().zip(row).for_each(|(o, p)| *o += p * ri);
        }
        out
    }

    /// Jacobian triplets of [`PosePrior::residuals`]: residual rows from `row0`, pose columns
    /// from `col0` (column `col0 + 3` is the first body-joint parameter).
    pub fn jacobian(
        &self,
        scale: f64,
        row0: usize,
        col0: usize,
        out: &mut Vec<(usize, usize, f64)>,
    ) {
        let n = self.dim();
        for i in 0..n {
            for j in 0..=i {
                let v = self.whitening[i * n + j];
                if v != 0.0 {
                    out.push((row0 + i, col0 + 3 + j, scale * v));
                }
            }
        }
    }
}
