//! Every MoSh residual's analytic Jacobian against central finite differences, on the toy
//! body (stage I: data, surface, initial placement, shape and pose priors; stage II: data,
//! pose prior, velocity, soft tissue), and stage II's dense normal equations against the full Jacobian's.

mod common;

use bodykit_autodiff::{compare, fd_jacobian, DenseNormal, LeastSquares};
use bodykit_mosh::body::Body;
use bodykit_mosh::energy::{nearest_faces, Frame, MarkerTriangles, ShapeProblem, Weights};
use bodykit_mosh::pose_energy::PoseProblem;
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::stage1;
use bodykit_smpl::Betas;
use glam::DVec3;
use rand::{Rng, SeedableRng};

fn check(problem: &dyn LeastSquares, x: &[f64], tol: f64) {
    let (r, j) = problem.evaluate(x, true).unwrap();
    assert_eq!(r.len(), problem.num_residuals());
    let j = j.unwrap();
    assert_eq!(
        (j.nrows, j.ncols),
        (problem.num_residuals(), problem.num_params())
    );
    let fd = fd_jacobian(|x| problem.evaluate(x, false).unwrap().0, x, 1e-6);
    let diff = compare(&j.to_dense(), &fd);
    assert!(diff.max_rel < tol, "{diff:?}");
}

/// A prior with correlations, so its whitening matrix is a full triangle.
fn correlated_prior(k: usize) -> PosePrior {
    let n = 3 * (k - 1);
    let mut cov = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            cov[i * n + j] = if i == j {
                0.3
            } else {
                0.05 * (-((i as f64 - j as f64).abs())).exp()
            };
        }
    }
    PosePrior::from_covariance((0..n).map(|i| 0.01 * i as f64).collect(), &cov).unwrap()
}

#[test]
fn stage1_residual_jacobian_matches_finite_differences() {
    let model = common::toy_model();
    let body = Body::new(&model);
    let (_, placements) = common::toy_markers(&model);
    let m = placements.len();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let betas: Betas = (0..model.num_betas)
        .map(|_| rng.gen_range(-1.0..1.0))
        .collect();
    let latent: Vec<DVec3> = stage1::initial_markers(&body, &betas, &placements)
        .into_iter()
        .map(|p| {
            p + DVec3::new(
                rng.gen_range(-0.005..0.005),
                rng.gen_range(-0.005..0.005),
                0.002,
            )
        })
        .collect();
    let faces = nearest_faces(&body, &betas, &latent);
    let np = body.num_pose();
    let frames: Vec<Frame> = (0..2)
        .map(|f| {
            (0..m)
                .map(|i| {
                    (i % 5 != f)
                        .then(|| DVec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(0.0..2.0), 0.1))
                })
                .collect()
        })
        .collect();
    let prior = correlated_prior(model.num_joints());
    let w = vec![1.0; m];
    let problem = ShapeProblem::new(
        &body,
        &placements,
        &frames,
        &w,
        &prior,
        Weights::STAGE1.regularised(2.0),
        faces,
    );
    let mut x = betas.to_vec();
    x.extend(latent.iter().flat_map(|p| p.to_array()));
    for _ in 0..2 {
        x.extend((0..np).map(|_| rng.gen_range(-0.4..0.4)));
        x.extend([0.1, -0.2, 0.3]);
    }
    assert_eq!(x.len(), problem.num_params());
    check(&problem, &x, 1e-4);
}

#[test]
fn stage2_jacobian_matches_finite_differences_and_its_normal_equations_the_full_ones() {
    let model = common::toy_model();
    let body = Body::new(&model);
    let (_, placements) = common::toy_markers(&model);
    let m = placements.len();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let betas: Betas = (0..model.num_betas)
        .map(|_| rng.gen_range(-1.0..1.0))
        .collect();
    let latent = stage1::initial_markers(&body, &betas, &placements);
    let attachments = stage1::attach(&body, &betas, &latent);
    let faces: Vec<usize> = attachments.iter().map(|a| a.face).collect();
    let triangles = MarkerTriangles::new(&body, &faces);
    let np = body.num_pose();
    let observed: Frame = (0..m)
        .map(|i| {
            (i % 4 != 0).then(|| DVec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(0.0..2.0), 0.0))
        })
        .collect();
    let prior = correlated_prior(model.num_joints());
    let weights: Vec<f64> = (0..m).map(|i| if i == 3 { 0.2 } else { 1.0 }).collect();
    let p1: Vec<f64> = (0..np).map(|_| rng.gen_range(-0.3..0.3)).collect();
    let p2: Vec<f64> = (0..np).map(|_| rng.gen_range(-0.3..0.3)).collect();
    let prior_gram = prior.gram();
    for (soft, history) in [(false, true), (true, true), (true, false)] {
        let problem = PoseProblem {
            body: &body,
            attachments: &attachments,
            triangles: &triangles,
            betas: &betas,
            observed: &observed,
            marker_weights: &weights,
            prior: &prior,
            prior_gram: &prior_gram,
            weights: Weights::STAGE2,
            history: history.then_some([p1.as_slice(), p2.as_slice()]),
            soft_tissue: soft,
        };
        let mut x: Vec<f64> = (0..np).map(|_| rng.gen_range(-0.4..0.4)).collect();
        x.extend([0.2, 0.1, -0.3]);
        if soft {
            x.extend((0..model.num_betas).map(|_| rng.gen_range(-0.5..0.5)));
        }
        check(&problem, &x, 1e-4);

        // The dense normal equations (constant regulariser JᵀJ added to the data rows' sum)
        // equal those of the full residual Jacobian.
        let (r, j) = problem.evaluate(&x, true).unwrap();
        let full = DenseNormal::from_jacobian(&r, &j.unwrap()).unwrap();
        let dense = problem.normal_equations(&x).unwrap();
        let close = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            a.iter().zip(b).all(|(p, q)| (p - q).abs() <= 1e-12 * scale)
        };
        assert!(close(&dense.jtj, &full.jtj), "JᵀJ, soft {soft}");
        assert!(close(&dense.jtr, &full.jtr), "Jᵀr, soft {soft}");
        assert!((dense.cost - full.cost).abs() <= 1e-12 * full.cost);
    }
}

/// `colour` inverts the whitening: `P (colour(z) - μ) = z`, and unit vectors map to columns
/// of `L` with `L Lᵀ = Σ`, so the marginal standard deviations come back.
#[test]
fn prior_colouring_inverts_the_whitening() {
    let prior = correlated_prior(5);
    let n = prior.dim();
    let z: Vec<f64> = (0..n).map(|i| ((i * 7 % 5) as f64 - 2.0) * 0.3).collect();
    let d: Vec<f64> = prior
        .colour(&z)
        .iter()
        .zip(&prior.mean)
        .map(|(p, m)| p - m)
        .collect();
    for (i, zi) in z.iter().enumerate() {
        let back: f64 = (0..n).map(|j| prior.whitening[i * n + j] * d[j]).sum();
        assert!((back - zi).abs() < 1e-12, "row {i}: {back} vs {zi}");
    }
    let cols: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let e: Vec<f64> = (0..n).map(|i| f64::from(i == j)).collect();
            prior
                .colour(&e)
                .iter()
                .zip(&prior.mean)
                .map(|(p, m)| p - m)
                .collect()
        })
        .collect();
    for (i, std) in prior.marginal_std().iter().enumerate() {
        let var: f64 = cols.iter().map(|c| c[i] * c[i]).sum();
        assert!(
            (var.sqrt() - std).abs() < 1e-12,
            "axis {i}: {} vs {std}",
            var.sqrt()
        );
    }
}
