//! Dogleg on a sparse bundle-adjustment problem and on rigid+scale alignment of 10,000
//! points (the problem `bench/peers/chumpy_align.py` also runs in chumpy), written both
//! as an `Array` expression and once over `Scalar` for `Jet<7>`s. `*_jacobian` time the
//! CSR Jacobian, `*_normal_equations` the JᵀJ/Jᵀr summed without storing J (what the
//! dense dogleg path uses).

use bodykit_autodiff::problems::{AlignmentData, BundleAdjustment};
use bodykit_autodiff::{dogleg, levenberg_marquardt, DoglegOptions, LeastSquares, LmOptions};
use criterion::{criterion_group, criterion_main, Criterion};

fn bundle_adjustment(c: &mut Criterion) {
    let inst = BundleAdjustment::synthetic(7, 12, 400, 6);
    let mut g = c.benchmark_group("autodiff_bundle_adjustment_4800_residuals");
    g.sample_size(10);
    g.bench_function("jacobian", |b| {
        b.iter(|| inst.problem.evaluate(&inst.x0, true).unwrap())
    });
    g.bench_function("dogleg", |b| {
        b.iter(|| dogleg(&inst.problem, &inst.x0, &DoglegOptions::default()).unwrap())
    });
    g.bench_function("levenberg_marquardt", |b| {
        b.iter(|| levenberg_marquardt(&inst.problem, &inst.x0, &LmOptions::default()).unwrap())
    });
    g.finish();
}

fn alignment(c: &mut Criterion) {
    let data = AlignmentData::synthetic(1, 10_000);
    let opts = DoglegOptions {
        max_iter: 50,
        e_3: 1e-10,
        ..Default::default()
    };
    let mut g = c.benchmark_group("autodiff_alignment_10k_points");
    g.sample_size(20);
    g.bench_function("array_jacobian", |b| {
        let p = data.problem().unwrap();
        b.iter(|| p.evaluate(&AlignmentData::x0(), true).unwrap())
    });
    g.bench_function("array_normal_equations", |b| {
        let p = data.problem().unwrap();
        b.iter(|| p.normal_equations(&AlignmentData::x0()).unwrap())
    });
    g.bench_function("dogleg", |b| {
        b.iter(|| {
            let p = data.problem().unwrap();
            dogleg(&p, &AlignmentData::x0(), &opts).unwrap()
        })
    });
    let scalar = data.problem_scalar();
    g.bench_function("jet_jacobian", |b| {
        b.iter(|| scalar.evaluate(&AlignmentData::x0(), true).unwrap())
    });
    g.bench_function("jet_normal_equations", |b| {
        b.iter(|| scalar.normal_equations(&AlignmentData::x0()).unwrap())
    });
    g.bench_function("dogleg_jet", |b| {
        b.iter(|| dogleg(&scalar, &AlignmentData::x0(), &opts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bundle_adjustment, alignment);
criterion_main!(benches);
