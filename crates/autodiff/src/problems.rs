//! Synthetic benchmark problems shared by tests, benches and the chumpy comparison:
//! sparse bundle adjustment and rigid+scale point-set alignment. Data are generated
//! deterministically from a seed ([`SplitMix64`]), so every consumer sees the same numbers.

use crate::random::SplitMix64;
use crate::rotation::{mat3_vec, rodrigues};
use crate::{
    Array, ArrayProblem, AutodiffError, Csr, FixedAutoDiff, Jet, LeastSquares, ResidualFn, Scalar,
};
use std::ops::Range;

/// Bundle adjustment: cameras `[ω (axis-angle), t]` and 3D points, pinhole
/// projections u = f·(Rω X + t)ₓᵧ / z. The first `fixed_cameras` cameras are held
/// constant, removing the similarity gauge so JᵀJ is positive definite.
#[derive(Clone, Debug)]
pub struct BundleAdjustment {
    /// Focal length in pixels.
    pub focal: f64,
    /// All camera parameters, 6 per camera.
    pub cameras: Vec<[f64; 6]>,
    /// Number of leading cameras held fixed.
    pub fixed_cameras: usize,
    /// Number of 3D points.
    pub num_points: usize,
    /// Observations `(camera, point, [u, v])`.
    pub observations: Vec<(usize, usize, [f64; 2])>,
}

/// A bundle-adjustment instance with its true and perturbed parameter vectors.
pub struct BundleAdjustmentInstance {
    /// The problem (observations are exact projections of the truth).
    pub problem: BundleAdjustment,
    /// True free parameters (cost 0).
    pub truth: Vec<f64>,
    /// Perturbed starting point.
    pub x0: Vec<f64>,
}

impl BundleAdjustment {
    /// `ncams` cameras on a circle of radius 10 looking at `npoints` points in a ball of
    /// radius 2; each point is seen by `views` consecutive cameras.
    pub fn synthetic(
        seed: u64,
        ncams: usize,
        npoints: usize,
        views: usize,
    ) -> BundleAdjustmentInstance {
        let mut rng = SplitMix64::new(seed);
        let cameras: Vec<[f64; 6]> = (0..ncams)
            .map(|i| {
                let phi = 2.0 * std::f64::consts::PI * i as f64 / ncams as f64;
                [
                    0.0,
                    phi,
                    0.0,
                    rng.range(-0.1, 0.1),
                    rng.range(-0.1, 0.1),
                    10.0,
                ]
            })
            .collect();
        let points: Vec<[f64; 3]> = (0..npoints)
            .map(|_| std::array::from_fn(|_| rng.range(-1.2, 1.2)))
            .collect();
        let mut problem = BundleAdjustment {
            focal: 500.0,
            cameras: cameras.clone(),
            fixed_cameras: 2.min(ncams),
            num_points: npoints,
            observations: Vec::new(),
        };
        for (p, x) in points.iter().enumerate() {
            let first = p % ncams.max(1);
            for v in 0..views.min(ncams) {
                let c = (first + v) % ncams;
                let uv = problem.project(&cameras[c], x);
                problem.observations.push((c, p, uv));
            }
        }
        let truth: Vec<f64> = cameras[problem.fixed_cameras..]
            .iter()
            .flatten()
            .copied()
            .chain(points.iter().flatten().copied())
            .collect();
        let ncam_params = 6 * (ncams - problem.fixed_cameras);
        let x0 = truth
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let s = if k < ncam_params { 0.01 } else { 0.05 };
                v + rng.range(-s, s)
            })
            .collect();
        BundleAdjustmentInstance { problem, truth, x0 }
    }

    fn project<S: crate::Scalar>(&self, cam: &[S; 6], x: &[S; 3]) -> [S; 2] {
        let r = rodrigues(&[cam[0], cam[1], cam[2]]);
        let p = mat3_vec(&r, x);
        let (px, py, pz) = (p[0] + cam[3], p[1] + cam[4], p[2] + cam[5]);
        [px / pz * self.focal, py / pz * self.focal]
    }

    fn num_free_cameras(&self) -> usize {
        self.cameras.len() - self.fixed_cameras
    }
}

impl LeastSquares for BundleAdjustment {
    fn num_params(&self) -> usize {
        6 * self.num_free_cameras() + 3 * self.num_points
    }
    fn num_residuals(&self) -> usize {
        2 * self.observations.len()
    }
    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        crate::error::check_len("BundleAdjustment x", self.num_params(), x.len())?;
        let point_base = 6 * self.num_free_cameras();
        let mut r = Vec::with_capacity(self.num_residuals());
        let mut triplets = Vec::with_capacity(if jacobian {
            18 * self.observations.len()
        } else {
            0
        });
        for (row, &(c, p, uv)) in self.observations.iter().enumerate() {
            let free = c >= self.fixed_cameras;
            let cam_base = 6 * c.saturating_sub(self.fixed_cameras);
            let cam: [f64; 6] = if free {
                std::array::from_fn(|k| x[cam_base + k])
            } else {
                self.cameras[c]
            };
            let pt: [f64; 3] = std::array::from_fn(|k| x[point_base + 3 * p + k]);
            // Jet over [camera (6) | point (3)].
            let vars = Jet::<9>::vars(std::array::from_fn(
                |k| if k < 6 { cam[k] } else { pt[k - 6] },
            ));
            let proj = self.project(
                &std::array::from_fn(|k| vars[k]),
                &[vars[6], vars[7], vars[8]],
            );
            for (k, j) in proj.iter().enumerate() {
                r.push(j.v - uv[k]);
                if jacobian {
                    let rr = 2 * row + k;
                    if free {
                        triplets.extend((0..6).map(|q| (rr, cam_base + q, j.d[q])));
                    }
                    triplets.extend((0..3).map(|q| (rr, point_base + 3 * p + q, j.d[6 + q])));
                }
            }
        }
        let j = if jacobian {
            Some(Csr::from_triplets(
                self.num_residuals(),
                self.num_params(),
                &triplets,
            )?)
        } else {
            None
        };
        Ok((r, j))
    }
}

/// Rigid+scale point-set alignment data: target = s·R(ω)·source + t + noise.
#[derive(Clone, Debug)]
pub struct AlignmentData {
    /// Source points.
    pub source: Vec<[f64; 3]>,
    /// Target points.
    pub target: Vec<[f64; 3]>,
    /// The generating parameters `[ω (3), t (3), s]`.
    pub truth: [f64; 7],
}

impl AlignmentData {
    /// `n` points uniform in a 1 m cube, a rotation of about 0.9 rad, translation
    /// ~0.5 m, scale 1.2, and uniform noise of ±1 mm.
    pub fn synthetic(seed: u64, n: usize) -> AlignmentData {
        let mut rng = SplitMix64::new(seed);
        let truth = [0.3, -0.8, 0.25, 0.4, -0.2, 0.5, 1.2];
        let rot = rodrigues(&[truth[0], truth[1], truth[2]]);
        let source: Vec<[f64; 3]> = (0..n)
            .map(|_| std::array::from_fn(|_| rng.range(-0.5, 0.5)))
            .collect();
        let target = source
            .iter()
            .map(|p| {
                let q = mat3_vec(&rot, p);
                std::array::from_fn(|k| truth[6] * q[k] + truth[3 + k] + rng.range(-1e-3, 1e-3))
            })
            .collect();
        AlignmentData {
            source,
            target,
            truth,
        }
    }

    /// The starting point used by the benches and the chumpy comparison: a near-identity
    /// rotation (chumpy's expression of Rodrigues divides by θ, so not exactly 0), zero
    /// translation, unit scale.
    pub fn x0() -> [f64; 7] {
        [0.01, 0.01, 0.01, 0.0, 0.0, 0.0, 1.0]
    }

    /// The residuals `s·P·R(ω)ᵀ + t − Q` written with [`Array`]s exactly as in chumpy,
    /// with free variables ω (3), t (3), s (scalar).
    pub fn problem(&self) -> Result<impl LeastSquares + '_, AutodiffError> {
        let (p, q) = (Array::points(&self.source), Array::points(&self.target));
        ArrayProblem::new(
            vec![vec![3], vec![3], vec![]],
            move |v: &[Array]| {
                let rot = v[0].rodrigues()?;
                p.matmul(&rot.transpose()?)?.mul(&v[2])?.add(&v[1])?.sub(&q)
            },
            &Self::x0(),
        )
    }
}

/// The alignment residuals written once over [`Scalar`] (Ceres style) instead of as an
/// [`Array`] expression: the Jacobian comes from one pass of `Jet<7>`s.
pub struct AlignmentResiduals<'a>(pub &'a AlignmentData);

impl ResidualFn for AlignmentResiduals<'_> {
    fn num_params(&self) -> usize {
        7
    }
    fn num_residuals(&self) -> usize {
        3 * self.0.source.len()
    }
    fn residuals<S: Scalar>(&self, x: &[S]) -> Vec<S> {
        let mut r = Vec::with_capacity(self.num_residuals());
        self.block_residuals(x, 0..self.num_blocks(), &mut r);
        r
    }
    /// One block (3 residuals) per point.
    fn num_blocks(&self) -> usize {
        self.0.source.len()
    }
    fn block_residuals<S: Scalar>(&self, x: &[S], points: Range<usize>, out: &mut Vec<S>) {
        let rot = rodrigues(&[x[0], x[1], x[2]]);
        let (src, dst) = (&self.0.source[points.clone()], &self.0.target[points]);
        for (p, q) in src.iter().zip(dst) {
            for k in 0..3 {
                let rp = rot[3 * k] * p[0] + rot[3 * k + 1] * p[1] + rot[3 * k + 2] * p[2];
                out.push(rp * x[6] + x[3 + k] - q[k]);
            }
        }
    }
}

impl AlignmentData {
    /// The same problem as [`AlignmentData::problem`], with [`AlignmentResiduals`].
    pub fn problem_scalar(&self) -> FixedAutoDiff<7, AlignmentResiduals<'_>> {
        FixedAutoDiff(AlignmentResiduals(self))
    }
}
