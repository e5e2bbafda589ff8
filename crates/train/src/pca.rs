//! PCA of bodies (thesis Sec 5.4.2). [`Pca`]: the sampled MakeHuman bodies, done in the span of the targets: with Dᵀ = QR and
//! centred target weights W_c, the centred bodies are W_c Rᵀ Qᵀ, so the covariance's eigenvectors are
//! Q times those of the T × T matrix R (W_cᵀW_c / (S−1)) Rᵀ — no S × 3N matrix is ever formed.
//! [`SamplePca`]: explicit samples (pose-normalised registrations).

use crate::error::{Result, TrainError};
use crate::shape_family::ShapeFamily;
use faer::{Mat, Side};

/// Orthonormal basis of the span of the targets: Dᵀ = QR (shared by every PCA over one family).
pub struct TargetSpan {
    /// 3N × T, orthonormal columns.
    q: Mat<f64>,
    /// T × T, upper triangular.
    r: Mat<f64>,
}

impl TargetSpan {
    /// Q and R of the family's target matrix Dᵀ (3N × T), by a thin QR.
    pub fn new(family: &ShapeFamily) -> TargetSpan {
        let qr = family.targets.transpose().qr();
        TargetSpan {
            q: qr.compute_thin_Q(),
            r: qr.thin_R().to_owned(),
        }
    }
}

/// Mean shape and principal directions of a set of bodies from a [`ShapeFamily`].
pub struct Pca<'a> {
    /// Mean body T̄, 3N.
    pub mean: Vec<f64>,
    /// Unit principal directions, 3N × K, by decreasing variance.
    pub components: Mat<f64>,
    /// Variance along every direction of the target span (descending, length T); the first K belong to `components`.
    pub variances: Vec<f64>,
    /// Mean target weights of the training set (T).
    mean_weights: Vec<f64>,
    span: &'a TargetSpan,
    /// Eigenvectors of the covariance in Q coordinates (T × K).
    v: Mat<f64>,
}

/// Held-out reconstruction error with the first `components` directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldOutError {
    /// Directions used, k.
    pub components: usize,
    /// Mean per-vertex Euclidean error over all held-out bodies and vertices (m).
    pub mean: f64,
    /// Largest per-vertex error over all held-out bodies (m).
    pub max: f64,
    /// Fraction of the held-out variance the directions explain.
    pub explained: f64,
}

impl<'a> Pca<'a> {
    /// Fits mean and the first `num_components` directions to the bodies of target weights `w` (S × T).
    pub fn fit(
        family: &ShapeFamily,
        span: &'a TargetSpan,
        w: &Mat<f64>,
        num_components: usize,
    ) -> Result<Pca<'a>> {
        let (s, t) = (w.nrows(), w.ncols());
        if num_components == 0 {
            return Err(TrainError::setting("components", "must be at least 1"));
        }
        if s <= num_components {
            return Err(TrainError::setting(
                "samples",
                format!("{s} training samples cannot give {num_components} components (need more samples than components)"),
            ));
        }
        if num_components > t {
            return Err(TrainError::setting(
                "components",
                format!("{num_components} exceeds the {t} targets spanning the shapes"),
            ));
        }
        let mean_weights: Vec<f64> = (0..t)
            .map(|j| (0..s).map(|i| w[(i, j)]).sum::<f64>() / s as f64)
            .collect();
        let wc = Mat::from_fn(s, t, |i, j| w[(i, j)] - mean_weights[j]);
        let cov_w = wc.transpose() * &wc * faer::Scale(1.0 / (s - 1) as f64);

        let cov = &span.r * &cov_w * span.r.transpose();
        let eig = cov
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| TrainError::Numerical {
                stage: "PCA",
                what: format!("{e:?}"),
            })?;
        let order: Vec<usize> = (0..t).rev().collect();
        let variances: Vec<f64> = order
            .iter()
            .map(|&i| eig.S().column_vector()[i].max(0.0))
            .collect();
        let mut v = Mat::from_fn(t, num_components, |i, k| eig.U()[(i, order[k])]);

        let mean_w = Mat::from_fn(1, t, |_, j| mean_weights[j]);
        let mean: Vec<f64> = family.vertices(&mean_w).row(0).iter().copied().collect();
        let mut components = &span.q * &v;
        for k in inward_directions(&mean, &components) {
            components.col_mut(k).iter_mut().for_each(|x| *x = -*x);
            v.col_mut(k).iter_mut().for_each(|x| *x = -*x);
        }
        Ok(Pca {
            mean,
            components,
            variances,
            mean_weights,
            span,
            v,
        })
    }

    /// Number of stored directions K.
    pub fn num_components(&self) -> usize {
        self.components.ncols()
    }

    /// Fraction of the training variance explained by the first `k` directions.
    pub fn explained_variance(&self, k: usize) -> f64 {
        let total: f64 = self.variances.iter().sum();
        self.variances.iter().take(k).sum::<f64>() / total
    }

    /// Shape blend shapes S (3N × K, row-major `[i·K + k]`): directions scaled by their standard
    /// deviation, so β ~ N(0, I) over the training population.
    pub fn shapedirs(&self) -> Vec<f64> {
        scaled_directions(&self.components, &self.variances)
    }

    /// Reconstruction errors of held-out bodies (target weights `w`, H × T) with 0..=K directions.
    /// Residuals are updated one rank-1 step per direction, so the cost is one 3N × T × H product.
    pub fn held_out_errors(&self, w: &Mat<f64>) -> Vec<HeldOutError> {
        let (h, t) = (w.nrows(), w.ncols());
        let wc = Mat::from_fn(h, t, |i, j| w[(i, j)] - self.mean_weights[j]);
        let coords = &self.span.r * wc.transpose(); // T × H, Q coordinates of the centred bodies
        let mut resid = &self.span.q * &coords; // 3N × H
        let total: f64 = resid.squared_norm_l2();
        let mut rows = Vec::with_capacity(self.num_components() + 1);
        for k in 0..=self.num_components() {
            if k > 0 {
                let a = self.v.col(k - 1).transpose() * &coords; // 1 × H
                for j in 0..h {
                    let ak = a[j];
                    for (r, u) in resid
                        .col_mut(j)
                        .iter_mut()
                        .zip(self.components.col(k - 1).iter())
                    {
                        *r -= ak * u;
                    }
                }
            }
            let (mut sum, mut max) = (0.0, 0.0f64);
            for j in 0..h {
                let col = resid.col(j);
                for v in 0..col.nrows() / 3 {
                    let e = (col[3 * v].powi(2) + col[3 * v + 1].powi(2) + col[3 * v + 2].powi(2))
                        .sqrt();
                    sum += e;
                    max = max.max(e);
                }
            }
            let explained = if total > 0.0 {
                1.0 - resid.squared_norm_l2() / total
            } else {
                1.0
            };
            rows.push(HeldOutError {
                components: k,
                mean: sum / (h * resid.nrows() / 3) as f64,
                max,
                explained,
            });
        }
        rows
    }
}

/// The sign convention of every PCA here: each direction points outwards on average (positive dot
/// with T̄ − centroid). Returns the columns of `components` that point inwards (to be negated).
fn inward_directions(mean: &[f64], components: &Mat<f64>) -> Vec<usize> {
    let centroid = bodykit_smpl::rigid::centroid(&bodykit_smpl::points::from_flat(mean));
    (0..components.ncols())
        .filter(|&k| {
            let dot: f64 = (0..mean.len())
                .map(|i| components[(i, k)] * (mean[i] - centroid[i % 3]))
                .sum();
            dot < 0.0
        })
        .collect()
}

/// Shape blend shapes 𝒮 (3N × K row-major `[i·K + k]`) from unit directions scaled by their
/// standard deviations, so β ~ N(0, I) over the training population.
fn scaled_directions(components: &Mat<f64>, variances: &[f64]) -> Vec<f64> {
    let k = components.ncols();
    let mut s = vec![0.0; components.nrows() * k];
    for b in 0..k {
        let sd = variances[b].sqrt();
        for i in 0..components.nrows() {
            s[i * k + b] = components[(i, b)] * sd;
        }
    }
    s
}

/// PCA of explicit samples (thesis Sec 5.4.2: the pose-normalised registrations), through the
/// S × S Gram matrix of the centred samples X_c: its eigenvectors u give the covariance's
/// directions X_cᵀu / ‖X_cᵀu‖, so the cost is S²·3N and no 3N × 3N matrix is formed.
pub struct SamplePca {
    /// Mean sample T̄ (3N).
    pub mean: Vec<f64>,
    /// Unit principal directions, 3N × K, by decreasing variance.
    pub components: Mat<f64>,
    /// Variance along each of the S − 1 directions the samples span, descending.
    pub variances: Vec<f64>,
}

impl SamplePca {
    /// Mean and the first `num_components` directions of the rows of `samples` (S × 3N).
    pub fn fit(samples: &Mat<f64>, num_components: usize) -> Result<SamplePca> {
        let (s, d) = (samples.nrows(), samples.ncols());
        if num_components == 0 {
            return Err(TrainError::setting("components", "must be at least 1"));
        }
        if s <= num_components {
            return Err(TrainError::setting(
                "components",
                format!("{s} samples cannot give {num_components} components (need more samples than components)"),
            ));
        }
        let mean: Vec<f64> = (0..d)
            .map(|j| samples.col(j).iter().sum::<f64>() / s as f64)
            .collect();
        let xc = Mat::from_fn(s, d, |i, j| samples[(i, j)] - mean[j]);
        let gram = &xc * xc.transpose();
        let eig = gram
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| TrainError::Numerical {
                stage: "PCA",
                what: format!("{e:?}"),
            })?;
        // Eigenvalues ascend; the centred samples span at most S − 1 directions.
        let order: Vec<usize> = (0..s).rev().take(s - 1).collect();
        let variances: Vec<f64> = order
            .iter()
            .map(|&i| eig.S().column_vector()[i].max(0.0) / (s - 1) as f64)
            .collect();
        let u = Mat::from_fn(s, num_components, |i, k| eig.U()[(i, order[k])]);
        let mut components = xc.transpose() * &u;
        for k in 0..num_components {
            let norm = components.col(k).norm_l2();
            if norm.is_nan() || norm <= 0.0 {
                return Err(TrainError::Numerical {
                    stage: "PCA",
                    what: format!(
                        "direction {k} has no variance (the samples span fewer directions)"
                    ),
                });
            }
            components.col_mut(k).iter_mut().for_each(|x| *x /= norm);
        }
        for k in inward_directions(&mean, &components) {
            components.col_mut(k).iter_mut().for_each(|x| *x = -*x);
        }
        Ok(SamplePca {
            mean,
            components,
            variances,
        })
    }

    /// Fraction of the training variance explained by the first `k` directions.
    pub fn explained_variance(&self, k: usize) -> f64 {
        let total: f64 = self.variances.iter().sum();
        self.variances.iter().take(k).sum::<f64>() / total
    }

    /// Shape blend shapes 𝒮 (3N × K row-major), β ~ N(0, I) over the samples.
    pub fn shapedirs(&self) -> Vec<f64> {
        scaled_directions(&self.components, &self.variances)
    }
}
