//! Registration fitting and pose normalisation on the default model (13,380 vertices, 24 joints,
//! 20 betas): one Levenberg–Marquardt iteration of the edge pose fit (Eq 5.15, normal equations
//! Jᵀ L J by GEMM) and of the β/θ/t vertex fit, and the closed-form rest-shape solve of shape
//! training.

use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use bodykit_train::fit::{self, Edges, FitOptions};
use bodykit_train::shape_training::rest_shape;
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let model = Model::load("default").expect("built-in model");
    let k3 = 3 * model.num_joints();
    let pose: Vec<f64> = (0..k3).map(|i| 0.3 * (1.7 * i as f64).sin()).collect();
    let betas: Vec<f64> = (0..10).map(|i| (0.9 * i as f64).cos()).collect();
    let target = model
        .forward(
            &BodyParams::new(
                betas.to_vec(),
                pose.to_vec(),
                glam::DVec3::new(0.1, 0.0, 0.2),
            ),
            Skinning::Lbs,
        )
        .expect("forward")
        .vertices;
    let edges = Edges::new(&model.faces, model.num_vertices());
    let one = FitOptions {
        max_iter: 1,
        relative_decrease: 0.0,
    };
    let zero = vec![0.0; k3];
    let mut group = c.benchmark_group("train_fit");
    group.sample_size(10);
    group.bench_function("edge pose fit, 1 LM iteration", |b| {
        b.iter(|| fit::fit_pose_to_edges(&model, &edges, &[], &target, &zero, &one).unwrap())
    });
    let init = BodyParams::shaped(&model, Betas::zeros(10));
    group.bench_function("vertex fit (10 betas), 1 LM iteration", |b| {
        b.iter(|| fit::fit_vertices(&model, 10, &target, &init, &one).unwrap())
    });
    group.bench_function("rest-shape solve", |b| {
        b.iter(|| rest_shape(&model, &pose, &target).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
