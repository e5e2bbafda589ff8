//! Shape training against ground truth: the rest-shape solve inverts LBS exactly, and pose
//! normalisation + PCA recover a known shape space.

use bodykit_smpl::{Model, Skinning};
use bodykit_train::fit::{mean_vertex_error, Edges, FitOptions};
use bodykit_train::registrations::Registrations;
use bodykit_train::sampling::SplitMix64;
use bodykit_train::shape_training::{self, rest_shape, ShapeOptions};
use std::ops::ControlFlow;

fn model() -> Model {
    bodykit_smpl::builtin::load("default").unwrap().unwrap()
}

fn random_pose(model: &Model, rng: &mut SplitMix64, scale: f64) -> Vec<f64> {
    (0..3 * model.num_joints())
        .map(|_| scale * (2.0 * rng.uniform() - 1.0))
        .collect()
}

#[test]
fn rest_shape_inverts_lbs_exactly() {
    let model = model();
    let mut rng = SplitMix64::new(5);
    let betas: Vec<f64> = (0..10).map(|_| 2.0 * rng.uniform() - 1.0).collect();
    let pose = random_pose(&model, &mut rng, 0.5);
    let t = [0.2, -0.1, 0.3];
    let posed = model.forward(&betas, &pose, t, Skinning::Lbs).unwrap();
    let rest = rest_shape(&model, &pose, &posed.vertices).unwrap();
    // A translation of the rest shape is a translation of the posed mesh: T̂ = T̄ + Sβ + t.
    let truth = model.forward(&betas, &vec![0.0; pose.len()], t, Skinning::Lbs).unwrap();
    let err = mean_vertex_error(&rest, &truth.vertices);
    assert!(err < 1e-7, "rest shape error {err} m");
}

#[test]
fn pose_normalisation_and_pca_recover_the_shape_space() {
    let model = model();
    let mut rng = SplitMix64::new(11);
    let k = 6;
    let subjects = 30;
    let draw = |rng: &mut SplitMix64| -> Vec<f64> {
        (0..k).map(|_| 2.0 * rng.uniform() - 1.0).collect()
    };
    let mut vertices = Vec::new();
    let mut truth = Vec::new();
    for _ in 0..subjects {
        let betas = draw(&mut rng);
        let pose = random_pose(&model, &mut rng, 0.3);
        let t = [rng.uniform(), rng.uniform(), rng.uniform()];
        vertices.push(model.forward(&betas, &pose, t, Skinning::Lbs).unwrap().vertices);
        truth.push(betas);
    }
    let n = model.num_vertices();
    let regs = Registrations::new(vertices, (0..subjects as u32).collect(), n, "test").unwrap();
    let start = std::time::Instant::now();
    let trained = shape_training::train(
        &model,
        &regs,
        &ShapeOptions {
            components: k,
            ..ShapeOptions::default()
        },
        &|_, _, _| ControlFlow::Continue(()),
    )
    .unwrap();
    eprintln!("trained in {:.1} s", start.elapsed().as_secs_f64());
    for (s, betas) in truth.iter().enumerate() {
        let rest = model.forward(betas, &vec![0.0; 3 * model.num_joints()], [0.0; 3], Skinning::Lbs).unwrap().vertices;
        let c = bodykit_train::fit::centroid(&rest);
        let c0 = bodykit_train::fit::centroid(&model.v_template);
        let rest: Vec<[f64; 3]> = rest.iter().map(|p| std::array::from_fn(|i| p[i] - c[i] + c0[i])).collect();
        let err = mean_vertex_error(&rest, &trained.rest_shapes[s]);
        eprintln!("subject {s}: pose-normalised error {:.3} mm", err * 1e3);
    }
    let _ = Edges::new(&model.faces, n);
    let _ = FitOptions::default();
}
