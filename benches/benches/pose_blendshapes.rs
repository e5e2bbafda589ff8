//! The P-step of pose training (`bodykit_train::pose_blendshapes::solve`) on the embedded default
//! model (13,380 vertices, ≤ 4 influences): 2 shapes × 20 random poses posed by DQBS, Sparse-SMPL
//! support, as `bodykit train default-model` runs it for the pose correctives (10 × 60 there).

use bodykit_autodiff::random::SplitMix64;
use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use bodykit_train::pose_blendshapes::{solve, PoseSample, Settings};
use bodykit_train::pose_sampling::PoseSampler;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let model = Model::load("default").unwrap();
    let mut rng = SplitMix64::new(3);
    let sampler = PoseSampler::default();
    let mut subjects = Vec::new();
    let mut bodies = Vec::new();
    for s in 0..2 {
        let betas: Betas = (0..model.num_betas).map(|_| rng.uniform() - 0.5).collect();
        let rest = model
            .forward(&BodyParams::shaped(&model, betas.clone()), Skinning::Lbs)
            .unwrap();
        subjects.push((rest.rest_vertices, model.rest_joints(&betas)));
        for pose in sampler.sample_many(20, &mut rng) {
            let target = model
                .forward(
                    &BodyParams::new(betas.to_vec(), pose.to_vec(), glam::DVec3::ZERO),
                    Skinning::Dqbs,
                )
                .unwrap();
            bodies.push((s, pose, target.vertices));
        }
    }
    let samples: Vec<PoseSample> = bodies
        .iter()
        .map(|(s, pose, target)| PoseSample {
            template: &subjects[*s].0,
            joints: &subjects[*s].1,
            pose,
            trans: glam::DVec3::ZERO,
            target,
        })
        .collect();
    let mut group = c.benchmark_group("pose_blendshapes");
    group.sample_size(10);
    group.throughput(Throughput::Elements(samples.len() as u64));
    group.bench_function("solve_sparse_default_40_samples", |b| {
        b.iter(|| solve(&model, &samples, &Settings::default()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
