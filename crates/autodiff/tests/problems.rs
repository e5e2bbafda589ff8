//! The built-in benchmark problems: both ways of writing the alignment agree.

use bodykit_autodiff::problems::{AlignmentData, BundleAdjustment};
use bodykit_autodiff::solve::Callback;
use bodykit_autodiff::{
    compare, cost, dogleg, fd_jacobian, DenseNormal, DoglegOptions, LeastSquares, LinearSolver,
    Termination,
};
use std::sync::{Arc, Mutex};

/// JᵀJ, Jᵀr and ½‖r‖² the textbook way, from a dense row-major Jacobian.
fn naive_normal(r: &[f64], j: &[f64], n: usize) -> DenseNormal {
    let mut jtj = vec![0.0; n * n];
    let mut jtr = vec![0.0; n];
    for (ri, row) in r.iter().zip(j.chunks(n)) {
        for a in 0..n {
            jtr[a] += row[a] * ri;
            for b in 0..n {
                jtj[a * n + b] += row[a] * row[b];
            }
        }
    }
    DenseNormal {
        n,
        jtj,
        jtr,
        cost: cost(r),
    }
}

fn assert_close(got: &DenseNormal, want: &DenseNormal, what: &str) {
    assert_eq!(got.n, want.n, "{what}");
    let n = got.n;
    for a in 0..n {
        for b in 0..n {
            assert_eq!(
                got.jtj[a * n + b],
                got.jtj[b * n + a],
                "{what}: JᵀJ symmetric"
            );
        }
    }
    assert!(compare(&got.jtj, &want.jtj).max_rel < 1e-11, "{what}: JᵀJ");
    assert!(compare(&got.jtr, &want.jtr).max_rel < 1e-11, "{what}: Jᵀr");
    assert!(
        (got.cost - want.cost).abs() <= 1e-12 * want.cost,
        "{what}: cost"
    );
}

/// 9,000 residuals: the Jet and Array forms' dense normal equations (summed from
/// residual blocks in parallel, J never stored) equal those of their CSR Jacobians,
/// and Jᵀr is the finite-difference gradient of the cost.
#[test]
fn dense_normal_equations_match_the_csr_jacobian_and_finite_differences() {
    let data = AlignmentData::synthetic(5, 3000);
    let x = [0.2, -0.1, 0.3, 0.05, 0.1, -0.2, 1.1];
    let scalar = data.problem_scalar();
    let array = data.problem().unwrap();
    let (r, j) = scalar.evaluate(&x, true).unwrap();
    let j = j.unwrap();
    let want = naive_normal(&r, &j.to_dense(), 7);
    assert_close(&DenseNormal::from_jacobian(&r, &j).unwrap(), &want, "CSR");
    assert_close(
        &scalar.normal_equations(&x).unwrap(),
        &want,
        "Jet<7> blocks",
    );
    assert_close(&array.normal_equations(&x).unwrap(), &want, "Array");
    let fd = fd_jacobian(
        |x| vec![cost(&scalar.evaluate(x, false).unwrap().0)],
        &x,
        1e-6,
    );
    let d = compare(&want.jtr, &fd);
    assert!(d.max_rel < 1e-6, "Jᵀr vs finite-difference gradient {d:?}");
}

/// The default `normal_equations` (from the CSR Jacobian) on a sparse problem.
#[test]
fn default_normal_equations_of_a_sparse_problem() {
    let inst = BundleAdjustment::synthetic(2, 4, 20, 3);
    let (r, j) = inst.problem.evaluate(&inst.x0, true).unwrap();
    let n = inst.problem.num_params();
    let want = naive_normal(&r, &j.unwrap().to_dense(), n);
    assert_close(
        &inst.problem.normal_equations(&inst.x0).unwrap(),
        &want,
        "bundle adjustment",
    );
}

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

/// chumpy stops on e_3 without relinearising: the report's cost is the cost at its x,
/// and the last progress call says the gradient was not recomputed (NaN). The dense
/// normal-equation path and the CSR (sparse Cholesky) path take the same steps.
#[test]
fn cost_tolerance_stop_skips_the_final_linearisation() {
    let data = AlignmentData::synthetic(3, 3000);
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&seen);
    let opts = DoglegOptions {
        max_iter: 50,
        e_3: 1e-10,
        progress: Callback::new(move |p| {
            log.lock().unwrap().push(p.gradient_norm);
            true
        }),
        ..Default::default()
    };
    let problem = data.problem_scalar();
    let rep = dogleg(&problem, &AlignmentData::x0(), &opts).unwrap();
    assert_eq!(rep.termination, Termination::CostTolerance);
    let at_x = cost(&problem.evaluate(&rep.x, false).unwrap().0);
    assert!((rep.final_cost - at_x).abs() <= 1e-12 * at_x);
    let seen = seen.lock().unwrap();
    assert_eq!(seen.len(), rep.iterations + 1);
    assert!(seen[..rep.iterations].iter().all(|g| g.is_finite()));
    assert!(seen[rep.iterations].is_nan());
    let sparse = DoglegOptions {
        max_iter: 50,
        e_3: 1e-10,
        linear_solver: LinearSolver::SparseCholesky,
        ..Default::default()
    };
    let via_csr = dogleg(&problem, &AlignmentData::x0(), &sparse).unwrap();
    assert_eq!(
        (via_csr.iterations, via_csr.evaluations, via_csr.termination),
        (rep.iterations, rep.evaluations, rep.termination)
    );
    for (a, b) in rep.x.iter().zip(&via_csr.x) {
        assert!((a - b).abs() < 1e-9, "dense {a} vs CSR {b}");
    }
}
