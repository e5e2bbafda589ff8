//! Dogleg and LM on problems with known minima, robust losses, plus bad input.

use bodykit_autodiff::problems::BundleAdjustment;
use bodykit_autodiff::solve::Callback;
use bodykit_autodiff::{
    dogleg, levenberg_marquardt, AutoDiff, AutodiffError, Csr, DoglegOptions, LeastSquares,
    LinearSolver, LmOptions, ResidualFn, RobustLoss, Scalar, Termination,
};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

struct Rosenbrock;
impl ResidualFn for Rosenbrock {
    fn num_params(&self) -> usize {
        2
    }
    fn num_residuals(&self) -> usize {
        2
    }
    fn residuals<S: Scalar>(&self, x: &[S]) -> Vec<S> {
        vec![(x[1] - x[0] * x[0]) * 10.0, S::one() - x[0]]
    }
}

/// Powell's singular function: minimum 0 at the origin, where JᵀJ is singular.
struct PowellSingular;
impl ResidualFn for PowellSingular {
    fn num_params(&self) -> usize {
        4
    }
    fn num_residuals(&self) -> usize {
        4
    }
    fn residuals<S: Scalar>(&self, x: &[S]) -> Vec<S> {
        vec![
            x[0] + x[1] * 10.0,
            (x[2] - x[3]) * 5f64.sqrt(),
            (x[1] - x[2] * 2.0).sq(),
            (x[0] - x[3]).sq() * 10f64.sqrt(),
        ]
    }
}

/// y = a·exp(−b t) + c sampled without noise at 40 points.
struct CurveFit {
    t: Vec<f64>,
    y: Vec<f64>,
}
const CURVE_TRUTH: [f64; 3] = [2.5, 1.3, 0.5];
impl CurveFit {
    fn new() -> Self {
        let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.1).collect();
        let [a, b, c] = CURVE_TRUTH;
        let y = t.iter().map(|t| a * (-b * t).exp() + c).collect();
        CurveFit { t, y }
    }
}
impl ResidualFn for CurveFit {
    fn num_params(&self) -> usize {
        3
    }
    fn num_residuals(&self) -> usize {
        self.t.len()
    }
    fn residuals<S: Scalar>(&self, x: &[S]) -> Vec<S> {
        self.t
            .iter()
            .zip(&self.y)
            .map(|(&t, &y)| x[0] * (-(x[1] * t)).exp() + x[2] - y)
            .collect()
    }
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn rosenbrock_reaches_the_minimum() {
    let p = AutoDiff(Rosenbrock);
    let d = dogleg(&p, &[-1.2, 1.0], &DoglegOptions::default()).unwrap();
    assert!(d.termination.converged(), "{d:?}");
    assert!(dist(&d.x, &[1.0, 1.0]) < 1e-8, "{d:?}");
    assert!(d.final_cost < 1e-20 && d.initial_cost > 1.0);
    let l = levenberg_marquardt(&p, &[-1.2, 1.0], &LmOptions::default()).unwrap();
    assert!(l.termination.converged(), "{l:?}");
    assert!(dist(&l.x, &[1.0, 1.0]) < 1e-8, "{l:?}");
}

#[test]
fn powell_singular_reaches_the_origin() {
    let p = AutoDiff(PowellSingular);
    let x0 = [3.0, -1.0, 0.0, 1.0];
    let d = dogleg(&p, &x0, &DoglegOptions::default()).unwrap();
    assert!(d.final_cost < 1e-20, "{d:?}");
    assert!(d.x.iter().all(|v| v.abs() < 1e-4), "{d:?}");
    let l = levenberg_marquardt(&p, &x0, &LmOptions::default()).unwrap();
    assert!(l.final_cost < 1e-20, "{l:?}");
    assert!(l.x.iter().all(|v| v.abs() < 1e-4), "{l:?}");
}

#[test]
fn curve_fit_recovers_parameters() {
    let p = AutoDiff(CurveFit::new());
    let x0 = [1.0, 0.5, 0.0];
    for report in [
        dogleg(&p, &x0, &DoglegOptions::default()).unwrap(),
        levenberg_marquardt(&p, &x0, &LmOptions::default()).unwrap(),
    ] {
        assert!(dist(&report.x, &CURVE_TRUTH) < 1e-8, "{report:?}");
    }
}

#[test]
fn bundle_adjustment_converges_with_every_linear_solver() {
    let inst = BundleAdjustment::synthetic(7, 12, 400, 6);
    let p = &inst.problem;
    assert!(p.num_residuals() >= 4000, "{}", p.num_residuals());
    let j = p.evaluate(&inst.x0, true).unwrap().1.unwrap();
    // The Jacobian is sparse: 9 non-zeros per free observation row at most.
    assert!(j.nnz() <= 9 * p.num_residuals());
    let cg = LinearSolver::ConjugateGradient {
        max_iter: 2000,
        rel_tol: 1e-12,
    };
    for solver in [LinearSolver::SparseCholesky, cg] {
        let opts = DoglegOptions {
            linear_solver: solver,
            ..Default::default()
        };
        let d = dogleg(p, &inst.x0, &opts).unwrap();
        assert!(d.final_cost < 1e-12 * d.initial_cost, "{solver:?}: {d:?}");
        assert!(dist(&d.x, &inst.truth) < 1e-6, "{solver:?}");
    }
    let l = levenberg_marquardt(p, &inst.x0, &LmOptions::default()).unwrap();
    assert!(l.final_cost < 1e-12 * l.initial_cost, "{l:?}");
    assert!(dist(&l.x, &inst.truth) < 1e-6);
}

#[test]
fn dense_and_sparse_paths_agree() {
    let p = AutoDiff(CurveFit::new());
    let x0 = [1.0, 0.5, 0.0];
    let run = |s| {
        let o = DoglegOptions {
            linear_solver: s,
            max_iter: 3,
            ..Default::default()
        };
        dogleg(&p, &x0, &o).unwrap().x
    };
    let dense = run(LinearSolver::DenseCholesky);
    let sparse = run(LinearSolver::SparseCholesky);
    assert!(dist(&dense, &sparse) < 1e-10);
}

#[test]
fn progress_callback_sees_decreasing_costs_and_can_stop() {
    let p = AutoDiff(Rosenbrock);
    let costs = Arc::new(std::sync::Mutex::new(Vec::new()));
    let c2 = costs.clone();
    let opts = DoglegOptions {
        progress: Callback::new(move |pr| {
            c2.lock().unwrap().push(pr.cost);
            true
        }),
        ..Default::default()
    };
    let r = dogleg(&p, &[-1.2, 1.0], &opts).unwrap();
    let costs = costs.lock().unwrap();
    assert_eq!(costs.len(), r.iterations + 1);
    assert!(costs.windows(2).all(|w| w[1] < w[0]));
    let calls = Arc::new(AtomicUsize::new(0));
    let c3 = calls.clone();
    let stop = LmOptions {
        progress: Callback::new(move |_| c3.fetch_add(1, Ordering::SeqCst) < 2),
        ..Default::default()
    };
    let r = levenberg_marquardt(&p, &[-1.2, 1.0], &stop).unwrap();
    assert_eq!(r.termination, Termination::Interrupted);
    assert_eq!(calls.load(Ordering::SeqCst), 3);
}

#[test]
fn max_iterations_is_a_termination_reason() {
    let p = AutoDiff(Rosenbrock);
    let opts = DoglegOptions {
        max_iter: 2,
        ..Default::default()
    };
    let r = dogleg(&p, &[-1.2, 1.0], &opts).unwrap();
    assert_eq!(r.termination, Termination::MaxIterations);
    assert_eq!(r.iterations, 2);
    assert!(r.final_cost < r.initial_cost);
}

#[test]
fn chumpy_e3_stops_on_small_relative_improvement() {
    let p = AutoDiff(CurveFit::new());
    let opts = DoglegOptions {
        e_3: 0.5,
        ..Default::default()
    };
    let r = dogleg(&p, &[1.0, 0.5, 0.0], &opts).unwrap();
    assert_eq!(r.termination, Termination::CostTolerance);
}

#[test]
fn robust_loss_weights_are_derivatives() {
    for loss in [
        RobustLoss::Huber { delta: 0.7 },
        RobustLoss::GemanMcClure { sigma: 0.5 },
        RobustLoss::Cauchy { scale: 0.4 },
        RobustLoss::L1 { eps: 0.1 },
    ] {
        for s in [0.01, 0.3, 2.0, 9.0] {
            let h = 1e-6;
            let fd = (loss.rho(s + h) - loss.rho(s - h)) / (2.0 * h);
            assert!((fd - loss.weight(s)).abs() < 1e-6, "{loss:?} at {s}");
            let e = s.sqrt();
            assert!(
                (loss.scale(e) - loss.weight(s).sqrt()).abs() < 1e-15,
                "{loss:?} at {s}"
            );
        }
        assert!(
            (loss.rho(1e-8) / 1e-8 - 1.0).abs() < 1e-3,
            "ρ(s) ≈ s near 0"
        );
    }
    assert!(RobustLoss::Huber { delta: -1.0 }.validate().is_err());
}

/// A problem whose residuals or Jacobian are broken in configurable ways.
struct Broken {
    residual: f64,
    jac_rows: usize,
}
impl LeastSquares for Broken {
    fn num_params(&self) -> usize {
        1
    }
    fn num_residuals(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64], j: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let jac = Csr::from_dense(self.jac_rows, 1, &vec![1.0; self.jac_rows])?;
        Ok((vec![x[0] - self.residual], j.then_some(jac)))
    }
}

#[test]
fn bad_input_gives_typed_errors() {
    let p = AutoDiff(Rosenbrock);
    let o = DoglegOptions::default();
    assert!(matches!(
        dogleg(&p, &[1.0], &o),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        dogleg(&p, &[f64::NAN, 1.0], &o),
        Err(AutodiffError::NonFinite { .. })
    ));
    let nan = Broken {
        residual: f64::NAN,
        jac_rows: 1,
    };
    assert!(matches!(
        dogleg(&nan, &[0.0], &o),
        Err(AutodiffError::NonFinite { .. })
    ));
    let bad_j = Broken {
        residual: 1.0,
        jac_rows: 2,
    };
    assert!(matches!(
        levenberg_marquardt(&bad_j, &[0.0], &LmOptions::default()),
        Err(AutodiffError::ShapeMismatch { .. })
    ));
    let neg = DoglegOptions {
        delta_0: Some(-1.0),
        ..Default::default()
    };
    assert!(matches!(
        dogleg(&p, &[0.0, 0.0], &neg),
        Err(AutodiffError::Invalid { .. })
    ));
}

#[test]
fn singular_and_indefinite_systems_are_typed_errors() {
    use bodykit_autodiff::solve_spd;
    let singular = Csr::from_dense(2, 2, &[1.0, 1.0, 1.0, 1.0]).unwrap();
    assert!(matches!(
        solve_spd(&singular, &[1.0, 2.0]),
        Err(AutodiffError::LinearSolve { .. })
    ));
    let indefinite = Csr::from_dense(2, 2, &[1.0, 0.0, 0.0, -1.0]).unwrap();
    assert!(matches!(
        solve_spd(&indefinite, &[1.0, 2.0]),
        Err(AutodiffError::LinearSolve { .. })
    ));
    let spd = Csr::from_dense(2, 2, &[4.0, 1.0, 1.0, 3.0]).unwrap();
    let x = solve_spd(&spd, &[1.0, 2.0]).unwrap();
    let back = spd.mul_vec(&x).unwrap();
    assert!((back[0] - 1.0).abs() < 1e-12 && (back[1] - 2.0).abs() < 1e-12);
    // A rank-deficient Jacobian (a parameter with no effect) still solves: the
    // dogleg regularises and the free parameter stays put.
    struct Degenerate;
    impl ResidualFn for Degenerate {
        fn num_params(&self) -> usize {
            2
        }
        fn num_residuals(&self) -> usize {
            1
        }
        fn residuals<S: Scalar>(&self, x: &[S]) -> Vec<S> {
            vec![x[0] - 3.0 + x[1] * 0.0]
        }
    }
    let r = dogleg(
        &AutoDiff(Degenerate),
        &[0.0, 5.0],
        &DoglegOptions::default(),
    )
    .unwrap();
    assert!((r.x[0] - 3.0).abs() < 1e-9 && r.x[1] == 5.0, "{r:?}");
}
