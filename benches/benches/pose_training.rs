//! The coupled 𝒲, T̂, Ĵ step of pose training (`pose_training::coupled`): one Levenberg–Marquardt
//! iteration on a 2000-vertex ground-truth model with 10 subjects × 10 poses, on one thread and on
//! all of them (its vertex eliminations run in parallel chunks).

use bodykit_smpl::BodyParams;
use bodykit_train::ground_truth::{generate, truth_model, DataSettings, TruthSettings};
use bodykit_train::pose_training::coupled::{self, Setup, Unknowns};
use bodykit_train::pose_training::energy::Observed;
use bodykit_train::pose_training::initial;
use bodykit_train::pose_training::mirror::mirror_map;
use bodykit_train::pose_training::subject::Priors;
use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;

fn bench(c: &mut Criterion) {
    let base = bodykit_smpl::Model::load("default").expect("built-in model");
    let settings = TruthSettings {
        vertices: Some(2000),
        ..TruthSettings::default()
    };
    let truth = truth_model(&base, &settings).expect("truth model");
    let (subjects, poses) = (10, 10);
    let data = generate(&truth, &DataSettings::multi_pose(subjects, poses, 1)).expect("data");
    let k = truth.num_joints();
    let edges = initial::edges(&truth);
    let parts = initial::segmentation(&truth);
    let diffused = initial::diffused_weights(&parts, k, &edges, 1);
    let weights = initial::truncate(&diffused, k, 4);
    let regressor = initial::ring_regressor(&truth, &parts, &edges);
    let rest: Vec<_> = (0..subjects)
        .map(|i| {
            truth
                .forward(
                    &BodyParams::shaped(&truth, data.bodies[i * poses].betas.clone()),
                    Default::default(),
                )
                .expect("rest body")
        })
        .collect();
    let templates: Vec<Vec<DVec3>> = rest.iter().map(|b| b.rest_vertices.clone()).collect();
    let joints: Vec<Vec<DVec3>> = rest.iter().map(|b| b.joints.clone()).collect();
    let params: Vec<Vec<f64>> = (data.bodies.iter())
        .map(|b| [b.pose.as_slice(), b.trans.as_ref()].concat())
        .collect();
    let observed: Vec<Observed> = (0..params.len())
        .map(|r| Observed {
            target: &data.registrations.vertices[r],
            subject: r / poses,
            params: &params[r],
        })
        .collect();
    let (vertex_mirror, joint_mirror) = (mirror_map(&truth.v_template), mirror_map(&joints[0]));
    let priors = Priors {
        vertex_mirror: &vertex_mirror,
        joint_mirror: &joint_mirror,
        initial_regressor: &regressor,
        lambda_y: 0.1,
        lambda_u: 100.0,
        lambda_j: 0.1,
    };
    let setup = Setup {
        layout: &truth,
        posedirs: &truth.posedirs,
        initial_weights: &weights,
        priors: &priors,
        lambda_p: 1.0,
        lambda_w: 1e-5,
    };
    let iteration = || {
        let (mut w, mut t, mut j) = (weights.clone(), templates.clone(), joints.clone());
        let mut x = Unknowns {
            weights: &mut w,
            templates: &mut t,
            joints: &mut j,
        };
        coupled::solve(&setup, &observed, &mut x, 1, &mut |_, _| true).expect("coupled step")
    };
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut group = c.benchmark_group("pose_training");
    group.sample_size(10);
    group.bench_function("coupled step, 1 LM iteration, 1 thread", |b| {
        b.iter(|| one_thread.install(iteration))
    });
    group.bench_function("coupled step, 1 LM iteration, all threads", |b| {
        b.iter(iteration)
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
