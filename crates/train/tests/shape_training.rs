//! Shape training against ground truth (thesis Sec 5.4.2): the rest-shape solve inverts LBS
//! exactly, and pose normalisation + PCA of noisy multi-shape registrations of a truth model
//! recover its template and shape space.

use bodykit_smpl::kinematics::mean_distance;
use bodykit_smpl::rigid::centroid;
use bodykit_smpl::{BodyParams, Model, Skinning};
use bodykit_train::evaluation::{self, EvalOptions};
use bodykit_train::ground_truth::{self, DataSettings, TruthSettings};
use bodykit_train::shape_training::{self, rest_shape, ShapeOptions};
use faer::Mat;
use glam::DVec3;
use std::ops::ControlFlow;

fn truth(vertices: usize) -> Model {
    let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
    let settings = TruthSettings {
        vertices: Some(vertices),
        ..TruthSettings::default()
    };
    ground_truth::truth_model(&base, &settings).unwrap()
}

fn go(_: &str, _: usize, _: usize) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// `mesh` moved so its centroid is `reference`'s (shape training removes global translation).
fn centred(mesh: &[DVec3], reference: &[DVec3]) -> Vec<DVec3> {
    let (c, c0) = (centroid(mesh), centroid(reference));
    mesh.iter().map(|&p| p - c + c0).collect()
}

#[test]
fn rest_shape_inverts_lbs_exactly() {
    let model = truth(2000);
    let data = ground_truth::generate(&model, &DataSettings::multi_pose(2, 1, 3)).unwrap();
    for r in 0..2 {
        let rest = rest_shape(&model, &data.bodies[r].pose, &data.clean[r]).unwrap();
        // A translation of the rest shape is a translation of the posed mesh: T̂ = T̄ + Sβ + t.
        let zero = vec![0.0; data.bodies[r].pose.len()];
        let truth = model
            .forward(
                &BodyParams::new(
                    data.bodies[r].betas.clone(),
                    zero.to_vec(),
                    data.bodies[r].trans,
                ),
                Skinning::Lbs,
            )
            .unwrap();
        let err = mean_distance(&rest, &truth.vertices);
        assert!(err < 1e-7, "rest shape error {err} m");
    }
    // Two subjects cannot give 2 components; a progress break interrupts.
    let opts = |components| ShapeOptions {
        components,
        ..ShapeOptions::default()
    };
    let regs = &data.registrations;
    let err = shape_training::train(&model, regs, &opts(2), &go)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("ground truth (seed 3)") && err.contains("2 subjects cannot give 2"),
        "{err}"
    );
    let stop = |_: &str, _: usize, _: usize| ControlFlow::Break(());
    let err = shape_training::train(&model, regs, &opts(1), &stop)
        .err()
        .unwrap();
    assert!(
        matches!(err, bodykit_train::TrainError::Interrupted),
        "{err}"
    );
}

#[test]
fn shape_training_recovers_the_truth_shape_space() {
    let subjects: usize = std::env::var("BODYKIT_GT_SUBJECTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(80);
    let model = truth(1500);
    let k = model.num_betas;
    let train = ground_truth::generate(&model, &DataSettings::multi_shape(subjects, 7)).unwrap();
    let start = std::time::Instant::now();
    let trained = shape_training::train(
        &model,
        &train.registrations,
        &ShapeOptions {
            components: k,
            ..ShapeOptions::default()
        },
        &go,
    )
    .unwrap();
    eprintln!(
        "{subjects} subjects trained in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    let learned = &trained.model;
    let n = model.num_vertices();
    let zero = vec![0.0; 3 * model.num_joints()];
    // Pose-normalisation error of the training subjects.
    let pn: f64 = (0..subjects)
        .map(|s| {
            let rest = model
                .forward(
                    &BodyParams::new(train.bodies[s].betas.clone(), zero.to_vec(), DVec3::ZERO),
                    Skinning::Lbs,
                )
                .unwrap()
                .vertices;
            mean_distance(&centred(&rest, &model.v_template), &trained.rest_shapes[s])
        })
        .sum::<f64>()
        / subjects as f64;
    let template = mean_distance(
        &learned.v_template,
        &centred(&model.v_template, &model.v_template),
    );
    // Held-out truth rest shapes projected onto the learned space (least squares in β).
    let held_out = ground_truth::generate(&model, &DataSettings::multi_shape(20, 99)).unwrap();
    let s_mat = Mat::from_fn(3 * n, k, |i, b| learned.shapedirs[i * k + b]);
    let mut recon = 0.0;
    for body in &held_out.bodies {
        let rest = model
            .forward(
                &BodyParams::shaped(&model, body.betas.clone()),
                Skinning::Lbs,
            )
            .unwrap()
            .vertices;
        let rest = centred(&rest, &model.v_template);
        let d = Mat::from_fn(3 * n, 1, |i, _| {
            rest[i / 3][i % 3] - learned.v_template[i / 3][i % 3]
        });
        let beta = s_mat.thin_svd().unwrap().pseudoinverse() * &d;
        let fit = &s_mat * &beta;
        let rec: Vec<DVec3> = (0..n)
            .map(|v| {
                let f = |c: usize| fit[(3 * v + c, 0)];
                learned.v_template[v] + DVec3::new(f(0), f(1), f(2))
            })
            .collect();
        recon += mean_distance(&rec, &rest) / held_out.bodies.len() as f64;
    }
    // Model generalisation on held-out clean registrations.
    let clean = bodykit_train::Registrations::new(
        held_out.clean.clone(),
        held_out.registrations.subject.clone(),
        n,
        "held-out clean",
    )
    .unwrap();
    let eval = evaluation::evaluate(
        learned,
        &clean,
        &EvalOptions {
            components: Some(vec![0, k / 2, k]),
            ..EvalOptions::default()
        },
        &go,
    )
    .unwrap();
    let mg = &eval.model_generalisation_mm;
    eprintln!(
        "pose-normalisation {:.3} mm, template {:.3} mm, held-out reconstruction {:.3} mm, held-out v2v {mg:?} mm at k = {:?}",
        pn * 1e3,
        template * 1e3,
        recon * 1e3,
        eval.components
    );
    // Measured (80 subjects, 1500 vertices): 12.0 mm, 2.0 mm, 3.9 mm, v2v [19.2, 1.47, 0.91] mm.
    // The pose-normalisation error is Eq 5.15's pose bias from fitting the mean template to other
    // shapes; the shape space absorbs it well enough to fit held-out bodies within 1 mm.
    assert!(template < 3e-3, "template error {template} m");
    assert!(recon < 6e-3, "held-out reconstruction {recon} m");
    assert!(mg[0] > mg[1] && mg[1] > mg[2], "{mg:?}");
    // Without the refinements (the thesis' procedure) the held-out error is higher: 0.98 mm.
    let plain = shape_training::train(
        &model,
        &train.registrations,
        &ShapeOptions {
            components: k,
            refinements: 0,
            ..ShapeOptions::default()
        },
        &go,
    )
    .unwrap();
    let plain_eval = evaluation::evaluate(
        &plain.model,
        &clean,
        &EvalOptions {
            components: Some(vec![k]),
            ..EvalOptions::default()
        },
        &go,
    )
    .unwrap();
    let plain_mg = plain_eval.model_generalisation_mm[0];
    assert!(mg[2] < plain_mg, "refined {mg:?} mm, plain {plain_mg} mm");
    assert!(mg[2] < 1.0, "held-out v2v {mg:?} mm");
}
