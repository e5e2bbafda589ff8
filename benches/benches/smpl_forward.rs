//! SMPL forward pass and pose Jacobian on a full-size model (6890 vertices, 24 joints,
//! 10 betas, 207 pose blend shapes, 4 influences per vertex) with random dense blend shapes.
//! `BODYKIT_BENCH_MODEL=path.npz` benchmarks that model file instead (bench/peers/smplx_forward.py
//! uses it to time bodykit and smplx on the same model).

use bodykit_autodiff::random::SplitMix64;
use bodykit_smpl::joints;
use bodykit_smpl::BodyParams;
use bodykit_smpl::{BatchModel, Gender, JacobianModel, Model, Skinning};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec3;

fn synthetic_model() -> Model {
    let (n, k, nb) = (6890, 24, 10);
    let mut rng = SplitMix64::new(0x5eed);
    let v_template: Vec<DVec3> = (0..n)
        .map(|_| {
            DVec3::new(
                rng.range(-1.0, 1.0) * 0.4,
                rng.range(-1.0, 1.0) * 0.9,
                rng.range(-1.0, 1.0) * 0.2,
            )
        })
        .collect();
    let mut weights = vec![0.0; n * k];
    for v in 0..n {
        let first = (v * k) / n;
        let mut sum = 0.0;
        for i in 0..4 {
            let w = 1.0 + rng.range(-1.0, 1.0);
            weights[v * k + (first + i * 5) % k] += w;
            sum += w;
        }
        weights[v * k..(v + 1) * k]
            .iter_mut()
            .for_each(|w| *w /= sum);
    }
    let model = Model {
        faces: (0..n as u32 - 2)
            .step_by(2)
            .map(|i| [i, i + 1, i + 2])
            .collect(),
        shapedirs: (0..3 * n * nb)
            .map(|_| 0.01 * rng.range(-1.0, 1.0))
            .collect(),
        num_betas: nb,
        posedirs: (0..3 * n * 9 * (k - 1))
            .map(|_| 0.001 * rng.range(-1.0, 1.0))
            .collect(),
        j_regressor: (0..k)
            .map(|j| {
                (0..20)
                    .map(|i| (((j * 283 + i * 37) % n) as u32, 0.05))
                    .collect()
            })
            .collect(),
        weights,
        parents: joints::PARENTS.to_vec(),
        joint_names: joints::NAMES.iter().map(|s| s.to_string()).collect(),
        gender: Gender::Neutral,
        source: "synthetic benchmark model".into(),
        family: Default::default(),
        v_template,
    };
    model.validate().expect("synthetic model is valid");
    model
}

fn bench_model() -> Model {
    match std::env::var("BODYKIT_BENCH_MODEL") {
        Ok(path) => Model::load(&path).expect("BODYKIT_BENCH_MODEL loads"),
        Err(_) => synthetic_model(),
    }
}

fn forward_batches(c: &mut Criterion) {
    let model = bench_model();
    let k3 = 3 * model.num_joints();
    // 10 shape coefficients, as smplx uses by default, and SMPL-X's expressions (they follow).
    let nb = (model.num_shape_betas().min(10) + model.family.num_expression).min(model.num_betas);
    let batch = BatchModel::<f32>::new(&model);
    let mut group = c.benchmark_group("smpl_forward_f32");
    group.sample_size(10);
    // One output buffer reused across iterations, as a caller posing many batches would.
    let mut out = batch.forward(&[], 0, &[], &[], Skinning::Lbs).unwrap();
    for b in [1usize, 16, 256, 1024] {
        let mut rng = SplitMix64::new(b as u64 + 1);
        let betas: Vec<f64> = (0..b * nb).map(|_| 2.0 * rng.range(-1.0, 1.0)).collect();
        let poses: Vec<f64> = (0..b * k3).map(|_| 0.5 * rng.range(-1.0, 1.0)).collect();
        let trans: Vec<f64> = (0..b * 3).map(|_| rng.range(-1.0, 1.0)).collect();
        group.throughput(Throughput::Elements(b as u64));
        group.bench_with_input(BenchmarkId::from_parameter(b), &b, |bench, _| {
            bench.iter(|| {
                batch
                    .forward_into(&betas, nb, &poses, &trans, Skinning::Lbs, &mut out)
                    .unwrap()
            })
        });
    }
    group.finish();
}

fn pose_jacobian(c: &mut Criterion) {
    let model = bench_model();
    let mut rng = SplitMix64::new(99);
    let betas: Vec<f64> = (0..model.num_betas.min(10))
        .map(|_| rng.range(-1.0, 1.0))
        .collect();
    let pose: Vec<f64> = (0..3 * model.num_joints())
        .map(|_| 0.5 * rng.range(-1.0, 1.0))
        .collect();
    let mut group = c.benchmark_group("smpl_jacobian_f64");
    group.sample_size(20);
    // Prepared once and one output buffer reused, as a fitting loop would.
    let prepared = JacobianModel::new(&model);
    let mut jac = Vec::new();
    group.bench_function("all_vertices", |b| {
        b.iter(|| {
            prepared
                .forward_jacobian_into(
                    &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::ZERO),
                    None,
                    &mut jac,
                )
                .unwrap()
        })
    });
    group.bench_function("all_vertices_fresh_buffer", |b| {
        b.iter(|| {
            model
                .forward_jacobian(
                    &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::ZERO),
                    None,
                )
                .unwrap()
        })
    });
    let markers: Vec<u32> = (0..41).map(|i| (i * 167) as u32).collect();
    group.bench_function("41_vertices", |b| {
        b.iter(|| {
            model
                .forward_jacobian(
                    &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::ZERO),
                    Some(&markers),
                )
                .unwrap()
        })
    });
    group.bench_function("forward_single_body", |b| {
        b.iter(|| {
            model
                .forward(
                    &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::ZERO),
                    Skinning::Lbs,
                )
                .unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, forward_batches, pose_jacobian);
criterion_main!(benches);
