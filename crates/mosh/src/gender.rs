//! Gender from body shape (Sec 3.8.3): a linear classifier on the shape coefficients β of the
//! gender-neutral model, trained on bodies sampled from the female and male shape spaces and
//! expressed in the neutral model's space by least squares.
//!
//! The thesis trains a linear SVM on CAESAR fits; here the training bodies are samples
//! `β_g ~ N(0, I)` of each gendered model, and the classifier is linear discriminant analysis
//! (pooled covariance), which for these Gaussian classes is the Bayes-optimal linear rule.

use bodykit_smpl::{Gender, Model};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use crate::MoshError;

/// Every how many vertices the neutral projection samples (the shape spaces are smooth).
const VERTEX_STRIDE: usize = 7;

/// `score(β) = w·β + b`; positive means male.
#[derive(Clone, Debug, PartialEq)]
pub struct GenderClassifier {
    /// Weights over the neutral β.
    pub w: Vec<f64>,
    /// Bias.
    pub b: f64,
}

/// Projects rest meshes of another model with the same topology onto the neutral shape space.
struct NeutralProjection<'a> {
    neutral: &'a Model,
    rows: Vec<usize>,
    /// `(SᵀS)⁻¹Sᵀ` over the sampled rows, `nb × rows`.
    pinv: Mat<f64>,
}

impl<'a> NeutralProjection<'a> {
    fn new(neutral: &'a Model) -> Result<Self, MoshError> {
        let nb = neutral.num_betas;
        let rows: Vec<usize> = (0..neutral.num_vertices())
            .step_by(VERTEX_STRIDE)
            .flat_map(|v| [3 * v, 3 * v + 1, 3 * v + 2])
            .collect();
        let s = Mat::<f64>::from_fn(rows.len(), nb, |r, b| neutral.shapedirs[rows[r] * nb + b]);
        let sts = s.transpose() * &s;
        let llt = sts.llt(Side::Lower).map_err(|_| {
            MoshError::Input(format!(
                "{}: shape directions are degenerate",
                neutral.source
            ))
        })?;
        let pinv = llt.solve(s.transpose());
        Ok(NeutralProjection {
            neutral,
            rows,
            pinv,
        })
    }

    /// Neutral β best reproducing `other`'s rest mesh at `betas`.
    fn project(&self, other: &Model, betas: &[f64]) -> Vec<f64> {
        let nb_o = other.num_betas;
        let resid: Vec<f64> = self
            .rows
            .iter()
            .map(|&r| {
                let t = other.v_template[r / 3][r % 3];
                let s: f64 = other.shapedirs[r * nb_o..(r + 1) * nb_o]
                    .iter()
                    .zip(betas)
                    .map(|(a, b)| a * b)
                    .sum();
                t + s - self.neutral.v_template[r / 3][r % 3]
            })
            .collect();
        (0..self.pinv.nrows())
            .map(|b| (0..resid.len()).map(|k| self.pinv[(b, k)] * resid[k]).sum())
            .collect()
    }
}

impl GenderClassifier {
    /// Trains on `samples` bodies of each of `female` and `male`, all models sharing topology.
    pub fn train(
        neutral: &Model,
        female: &Model,
        male: &Model,
        samples: usize,
        seed: u64,
    ) -> Result<Self, MoshError> {
        for m in [female, male] {
            if m.num_vertices() != neutral.num_vertices() {
                return Err(MoshError::Input(format!(
                    "gender classifier: {} has {} vertices but the neutral model {} has {}",
                    m.source,
                    m.num_vertices(),
                    neutral.source,
                    neutral.num_vertices()
                )));
            }
        }
        let proj = NeutralProjection::new(neutral)?;
        let mut rng = StdRng::seed_from_u64(seed);
        let mut sample = |m: &Model| -> Vec<Vec<f64>> {
            (0..samples.max(2))
                .map(|_| {
                    let b: Vec<f64> = (0..m.num_betas)
                        .map(|_| StandardNormal.sample(&mut rng))
                        .collect();
                    proj.project(m, &b)
                })
                .collect()
        };
        let f = sample(female);
        let m = sample(male);
        Ok(Self::lda(&f, &m))
    }

    /// Linear discriminant between two sample sets (`b` positive class).
    fn lda(a: &[Vec<f64>], b: &[Vec<f64>]) -> Self {
        let n = a[0].len();
        let mean = |s: &[Vec<f64>]| -> Vec<f64> {
            (0..n)
                .map(|k| s.iter().map(|x| x[k]).sum::<f64>() / s.len() as f64)
                .collect()
        };
        let (ma, mb) = (mean(a), mean(b));
        let mut cov = Mat::<f64>::zeros(n, n);
        for (s, m) in [(a, &ma), (b, &mb)] {
            for x in s {
                for i in 0..n {
                    for j in 0..n {
                        cov[(i, j)] += (x[i] - m[i]) * (x[j] - m[j]);
                    }
                }
            }
        }
        let count = (a.len() + b.len() - 2) as f64;
        for i in 0..n {
            for j in 0..n {
                cov[(i, j)] /= count;
            }
            cov[(i, i)] += 1e-9;
        }
        let diff = Mat::<f64>::from_fn(n, 1, |i, _| mb[i] - ma[i]);
        let w = match cov.llt(Side::Lower) {
            Ok(llt) => llt.solve(&diff),
            Err(_) => diff,
        };
        let w: Vec<f64> = (0..n).map(|i| w[(i, 0)]).collect();
        let b = -(0..n).map(|i| w[i] * 0.5 * (ma[i] + mb[i])).sum::<f64>();
        GenderClassifier { w, b }
    }

    /// Decision score of neutral shape `betas` (positive: male).
    pub fn score(&self, betas: &[f64]) -> f64 {
        self.w.iter().zip(betas).map(|(w, b)| w * b).sum::<f64>() + self.b
    }

    /// Predicted gender of neutral shape `betas`.
    pub fn predict(&self, betas: &[f64]) -> Gender {
        if self.score(betas) > 0.0 {
            Gender::Male
        } else {
            Gender::Female
        }
    }

    /// Fraction of `betas` (per gendered model) classified correctly, after projection: the
    /// training-free check used by tests.
    pub fn accuracy(
        &self,
        neutral: &Model,
        model: &Model,
        truth: Gender,
        samples: usize,
        seed: u64,
    ) -> Result<f64, MoshError> {
        let proj = NeutralProjection::new(neutral)?;
        let mut rng = StdRng::seed_from_u64(seed);
        let correct = (0..samples)
            .filter(|_| {
                let b: Vec<f64> = (0..model.num_betas)
                    .map(|_| StandardNormal.sample(&mut rng))
                    .collect();
                self.predict(&proj.project(model, &b)) == truth
            })
            .count();
        Ok(correct as f64 / samples.max(1) as f64)
    }
}
