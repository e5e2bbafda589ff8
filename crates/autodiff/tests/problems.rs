//! The built-in benchmark problems: both ways of writing the alignment agree.

use bodykit_autodiff::problems::AlignmentData;
use bodykit_autodiff::{dogleg, fd_jacobian, DoglegOptions, LeastSquares, LinearSolver};

#[test]
fn alignment_scalar_and_array_forms_agree_and_match_finite_differences() {
    // 15,000 residuals × 7: long enough that the dense forward chains run in parallel.
    let data = AlignmentData::synthetic(7, 5000);
    let x = [0.2, -0.1, 0.3, 0.05, 0.1, -0.2, 1.1];
    let array = data.problem().unwrap();
    let scalar = data.problem_scalar();
    let (ra, ja) = array.evaluate(&x, true).unwrap();
    let (rs, js) = scalar.evaluate(&x, true).unwrap();
    assert_eq!(ra.len(), rs.len());
    assert!(ra.iter().zip(&rs).all(|(a, b)| (a - b).abs() < 1e-12));
    let (ja, js) = (ja.unwrap().to_dense(), js.unwrap().to_dense());
    let fd = fd_jacobian(|x| scalar.evaluate(x, false).unwrap().0, &x, 1e-6);
    for ((a, s), f) in ja.iter().zip(&js).zip(&fd) {
        assert!((a - s).abs() < 1e-10, "array {a} vs scalar {s}");
        assert!((s - f).abs() < 1e-6, "scalar {s} vs finite differences {f}");
    }
}

/// 9,000 residuals: enough rows that the row-parallel Jacobian, gradient and JᵀJ
/// paths split into several blocks; every linear solver must land on the same point.
#[test]
fn alignment_scalar_form_recovers_the_generating_transform_with_every_linear_solver() {
    let data = AlignmentData::synthetic(3, 3000);
    let solve = |linear_solver| {
        let opts = DoglegOptions {
            linear_solver,
            ..Default::default()
        };
        dogleg(&data.problem_scalar(), &AlignmentData::x0(), &opts).unwrap()
    };
    let dense = solve(LinearSolver::DenseCholesky);
    assert!(dense.termination.converged(), "{:?}", dense.termination);
    for (x, t) in dense.x.iter().zip(&data.truth) {
        assert!((x - t).abs() < 1e-3, "recovered {x}, truth {t}");
    }
    let cg = LinearSolver::ConjugateGradient {
        max_iter: 100,
        rel_tol: 1e-14,
    };
    for other in [solve(LinearSolver::SparseCholesky), solve(cg)] {
        for (a, b) in dense.x.iter().zip(&other.x) {
            assert!((a - b).abs() < 1e-8, "dense {a} vs {b}");
        }
    }
}
