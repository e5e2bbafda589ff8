//! Exaggeration and retargeting (thesis Sec 3.9) against closed forms.

use bodykit_mosh::retarget::{frame_betas, recentred};
use bodykit_smpl::{BodyParams, Model, Skinning};
use glam::DVec3;

#[test]
fn frame_betas_scale_only_the_soft_tissue() {
    let b = [0.5, -1.0, 2.0];
    let bt = [0.1, 0.2, -0.3];
    assert_eq!(*frame_betas(&b, Some(&bt), 1.5), [0.65, -0.7, 1.55]);
    assert_eq!(*frame_betas(&b, None, 1.5), b);
    assert_eq!(*frame_betas(&b, Some(&bt), 0.0), b);
}

/// Recentring on the actor's own shaped template and applying β_t reproduces the actor posed
/// with β + β_t (shape blend shapes and the joint regressor are linear).
#[test]
fn recentring_on_the_actors_shape_reproduces_the_actor() {
    let model = Model::load("default").unwrap();
    let nb = model.num_betas;
    let betas: Vec<f64> = (0..nb).map(|i| ((i * 7 % 5) as f64 - 2.0) * 0.4).collect();
    let betas_t: Vec<f64> = (0..nb).map(|i| ((i * 3 % 4) as f64 - 1.5) * 0.1).collect();
    let k = model.num_joints();
    let pose: Vec<f64> = (0..3 * k)
        .map(|i| ((i * 11 % 7) as f64 - 3.0) * 0.08)
        .collect();
    let trans = DVec3::new(0.1, -0.2, 0.3);
    let zero_pose = vec![0.0; 3 * k];
    let actor = model
        .forward(
            &BodyParams::new(betas.to_vec(), zero_pose.to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap();
    let character = recentred(&model, &actor.vertices, "actor.obj").unwrap();
    let total = frame_betas(&betas, Some(&betas_t), 1.0);
    let want = model
        .forward(
            &BodyParams::new(total.to_vec(), pose.to_vec(), trans),
            Skinning::Lbs,
        )
        .unwrap();
    let got = character
        .forward(
            &BodyParams::new(
                (frame_betas(&vec![0.0; nb], Some(&betas_t), 1.0)).to_vec(),
                pose.to_vec(),
                trans,
            ),
            Skinning::Lbs,
        )
        .unwrap();
    let err = want
        .vertices
        .iter()
        .zip(&got.vertices)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0, f64::max);
    assert!(err < 1e-9, "max vertex difference {err} m");
}

#[test]
fn recentring_rejects_another_topology() {
    let model = Model::load("default").unwrap();
    let err = recentred(&model, &[DVec3::ZERO; 10], "cube.obj")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("cube.obj") && err.contains("10 vertices"),
        "{err}"
    );
    let mut bad = model.v_template.clone();
    bad[3][1] = f64::NAN;
    let err = recentred(&model, &bad, "nan.obj").unwrap_err().to_string();
    assert!(err.contains("nan.obj") && err.contains("vertex 3"), "{err}");
}
