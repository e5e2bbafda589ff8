//! Ground-truth test of pose training (thesis Sec 5.4.1): registrations generated from a known model
//! with sparse pose blend shapes and 1 mm noise; training starts from the diffused-segmentation weights
//! 𝒲_I, zero 𝒫 and the ring regressor 𝒥_I. The learned model is fitted (β, θ, t) to new poses of new
//! subjects and compared with the noise-free truth; weights, pose blend shapes and the joint regressor
//! are compared with the truth model's. The thesis' target is ~1 mm; see the asserts for what is met.
//!
//! `POSE_TRAINING_FULL=2000,20,30 cargo test -p bodykit-train --test pose_training -- --nocapture
//! --ignored` runs the full-size set (vertices, subjects, poses per subject; optionally the
//! number of rounds as a fourth value) and prints it.

use bodykit_smpl::influences::Influences;
use bodykit_smpl::kinematics::{mean_distance, rodrigues};
use bodykit_smpl::{Betas, BodyParams, Model};
use bodykit_train::fit;
use bodykit_train::ground_truth::{generate, truth_model, DataSettings, TruthData, TruthSettings};
use bodykit_train::pose_training::pose_fit::{initialise, Rest};
use bodykit_train::pose_training::posing::Skin;
use bodykit_train::pose_training::{gauge, initial, train, Options, Stage, Trained};
use bodykit_train::TrainError;
use faer::Mat;
use glam::DVec3;
use std::time::Instant;

fn truth(vertices: usize) -> Model {
    let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
    let settings = TruthSettings {
        vertices: Some(vertices),
        ..TruthSettings::default()
    };
    truth_model(&base, &settings).unwrap()
}

/// Mean vertex distance (m) between `model` fitted to each noisy held-out registration and the clean
/// mesh; poses start from the edge objective on the model's mean shape.
fn held_out_error(model: &Model, held: &TruthData) -> f64 {
    let k = model.num_joints();
    let influences = Influences::from_dense(&model.weights, k);
    let skin = Skin {
        layout: model,
        influences: &influences,
        posedirs: &model.posedirs,
    };
    let joints = model.regress_joints(&model.v_template);
    let edges = initial::edges(model);
    let mut total = 0.0;
    for (target, clean) in held.registrations.vertices.iter().zip(&held.clean) {
        let rest = Rest {
            template: &model.v_template,
            joints: &joints,
        };
        let init = initialise(&skin, rest, target, &edges, 20).unwrap();
        let start = BodyParams::new(
            Betas::zeros(model.num_betas),
            init[..3 * k].to_vec(),
            DVec3::from_slice(&init[3 * k..]),
        );
        let opts = fit::FitOptions {
            max_iter: 30,
            relative_decrease: 1e-12,
        };
        let fitted = fit::fit_vertices(model, model.num_betas, target, &start, &opts).unwrap();
        total += mean_distance(&fit::posed(model, &fitted).unwrap(), clean);
    }
    total / held.clean.len() as f64
}

/// Mean over vertices of Σ_k |W_vk − W*_vk|.
fn weight_error(w: &[f64], truth: &[f64], k: usize) -> f64 {
    w.chunks_exact(k)
        .zip(truth.chunks_exact(k))
        .map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>())
        .sum::<f64>()
        / (w.len() / k) as f64
}

/// Mean distance (m) of `regressor` applied to the held-out subjects' true rest meshes from their true joints.
fn regressor_error(truth: &Model, regressor: &[Vec<(u32, f64)>], held: &TruthData) -> f64 {
    let learned = Model {
        j_regressor: regressor.to_vec(),
        ..truth.clone()
    };
    let mut total = 0.0;
    for body in &held.bodies {
        let rest = truth
            .forward(
                &BodyParams::shaped(truth, body.betas.clone()),
                Default::default(),
            )
            .unwrap();
        total += mean_distance(&learned.regress_joints(&rest.rest_vertices), &rest.joints);
    }
    total / held.bodies.len() as f64
}

/// Mean vertex and joint distances (m) of the trained subjects' rest templates T̂_i and joints Ĵ_i from
/// their true rest bodies, each truth body first moved rigidly onto T̂_i (the gauge of [`gauge`]).
fn subject_errors(truth: &Model, trained: &Trained, data: &TruthData) -> [f64; 2] {
    let zero = vec![0.0; 3 * truth.num_joints()];
    let mut sum = [0.0; 2];
    for (i, id) in trained.subjects.iter().enumerate() {
        let r = data
            .registrations
            .subject
            .iter()
            .position(|s| s == id)
            .unwrap();
        let rest = truth
            .forward(
                &BodyParams::new(data.bodies[r].betas.clone(), zero.to_vec(), DVec3::ZERO),
                Default::default(),
            )
            .unwrap();
        let (mut t, mut j) = (rest.rest_vertices, rest.joints);
        gauge::align(&trained.templates[i], &mut t, &mut j, &mut []);
        sum[0] += mean_distance(&trained.templates[i], &t);
        sum[1] += mean_distance(&trained.joints[i], &j);
    }
    sum.map(|x| x / trained.subjects.len() as f64)
}

struct Report {
    held_out_mm: [f64; 3],
    subjects_mm: [f64; 2],
    weights: [f64; 2],
    posedirs_rel: f64,
    regressor_mm: [f64; 2],
    seconds: f64,
}

/// The held-out set: 6 new subjects × 2 new poses.
fn held_out(truth: &Model) -> TruthData {
    let settings = DataSettings {
        first_subject: 1000,
        ..DataSettings::multi_pose(6, 2, 99)
    };
    generate(truth, &settings).unwrap()
}

/// Comma-separated sizes from the environment variable `var`, or `default`.
fn sizes(var: &str, default: &str) -> Vec<usize> {
    std::env::var(var)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|x| x.trim().parse().expect("comma-separated sizes"))
        .collect()
}

/// Trains on `subjects` × `poses` registrations of a `vertices`-vertex truth model and measures the result
/// against the truth on 6 new subjects × 2 new poses.
fn run(vertices: usize, subjects: usize, poses: usize, options: &Options) -> (Report, Trained) {
    let truth = truth(vertices);
    let k = truth.num_joints();
    let data = generate(&truth, &DataSettings::multi_pose(subjects, poses, 11)).unwrap();
    let held = held_out(&truth);
    let start = Instant::now();
    let mut last = None;
    let mut progress = |stage: Stage, done: usize, total: usize| {
        if last != Some(stage) && done == 0 {
            eprintln!(
                "  {:6.1} s {} ({total})",
                start.elapsed().as_secs_f64(),
                stage.name()
            );
            last = Some(stage);
        }
        true
    };
    let trained = train(&truth, &data.registrations, options, &mut progress).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    for (i, e) in trained.energies.iter().enumerate() {
        eprintln!("  round {i}: {e:?}");
    }
    let learned = trained.model(&truth).unwrap();
    let initial = Model {
        weights: trained.initial_weights.clone(),
        posedirs: vec![0.0; truth.posedirs.len()],
        j_regressor: trained.initial_regressor.clone(),
        ..truth.clone()
    };
    let p_err: f64 = learned
        .posedirs
        .iter()
        .zip(&truth.posedirs)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt()
        / truth.posedirs.iter().map(|b| b * b).sum::<f64>().sqrt();
    let report = Report {
        held_out_mm: [
            1e3 * held_out_error(&learned, &held),
            1e3 * held_out_error(&initial, &held),
            1e3 * held_out_error(&truth, &held),
        ],
        subjects_mm: subject_errors(&truth, &trained, &data).map(|x| 1e3 * x),
        weights: [
            weight_error(&learned.weights, &truth.weights, k),
            weight_error(&initial.weights, &truth.weights, k),
        ],
        posedirs_rel: p_err,
        regressor_mm: [
            1e3 * regressor_error(&truth, &learned.j_regressor, &held),
            1e3 * regressor_error(&truth, &initial.j_regressor, &held),
        ],
        seconds,
    };
    eprintln!(
        "{vertices} vertices, {subjects} subjects x {poses} poses, sparse {}: trained in {:.1} s\n  \
         held-out mean vertex error: learned {:.3} mm, initial (W_I, P = 0, J_I) {:.3} mm, truth model {:.3} mm\n  \
         training subjects vs truth (rigidly aligned): rest templates {:.1} mm, joints {:.1} mm\n  \
         blend weights mean Σ_k|ΔW|: learned {:.4}, initial {:.4}\n  \
         pose blend shapes ‖P − P*‖/‖P*‖: {:.3}\n  \
         joint regressor on held-out subjects: learned {:.2} mm, initial {:.2} mm",
        options.sparse,
        report.seconds,
        report.held_out_mm[0],
        report.held_out_mm[1],
        report.held_out_mm[2],
        report.subjects_mm[0],
        report.subjects_mm[1],
        report.weights[0],
        report.weights[1],
        report.posedirs_rel,
        report.regressor_mm[0],
        report.regressor_mm[1],
    );
    (report, trained)
}

/// The regularisation used on the test sets: Eq 5.14's weights are the thesis' for its 1786
/// registrations of 6890 vertices; with ~100× less data they would dominate (they do not grow with the
/// data term), so λ_Y, λ_J, λ_P and λ_W are scaled down here. (Scaling all of them by the data size,
/// R·N/(1786·6890), was measured worse: 7.2 mm held out, ‖𝒫 − 𝒫*‖/‖𝒫*‖ 3.4, λ_P too small.)
fn test_options() -> Options {
    Options {
        sparse: true,
        rounds: 6,
        pose_iterations: 20,
        weight_iterations: 3,
        lambda_y: 0.1,
        lambda_j: 0.1,
        lambda_p: 1.0,
        lambda_w: 1e-5,
        ..Options::default()
    }
}

#[test]
fn pose_training_recovers_the_ground_truth() {
    let (r, trained) = run(600, 6, 10, &test_options());
    for pair in trained.energies.windows(2) {
        assert!(pair[1].total < pair[0].total, "energy rose: {pair:?}");
    }
    // Measured (2026-12-13, load ~2): learned 2.52 mm vs initial 7.63 mm (truth model 0.34 mm); weights
    // 0.068 vs 0.18; ‖𝒫 − 𝒫*‖/‖𝒫*‖ 0.92; regressor 20.8 vs 37.3 mm; rest templates 11.7 mm and joints
    // 23.4 mm from the truth. Before the coupled 𝒲, T̂, Ĵ step, and with 𝒲_I diffused over 10 edge
    // rounds whatever the resolution (44 mm edges here), it was 5.1 mm. BENCHMARKS.md has the larger sets.
    assert!(
        r.held_out_mm[0] < 0.45 * r.held_out_mm[1],
        "learned model fits new bodies better"
    );
    assert!(
        r.weights[0] < 0.6 * r.weights[1],
        "weights move towards the truth"
    );
    assert!(
        r.regressor_mm[0] < 0.7 * r.regressor_mm[1],
        "the regressor moves towards the truth"
    );
}

#[test]
#[ignore = "full-size run (minutes): POSE_TRAINING_FULL=vertices,subjects,poses[,rounds] ... --ignored"]
fn full_size_ground_truth() {
    let dims = sizes("POSE_TRAINING_FULL", "2000,20,30");
    let options = Options {
        rounds: dims.get(3).copied().unwrap_or(test_options().rounds),
        ..test_options()
    };
    run(dims[0], dims[1], dims[2], &options);
}

/// Geodesic angle (rad) between the rotations of two axis-angle vectors.
fn angle_between(a: &[f64], b: &[f64]) -> f64 {
    let r = rodrigues(DVec3::from_slice(a)).transpose() * rodrigues(DVec3::from_slice(b));
    ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
}

/// Mean joint-rotation error and worst root error (degrees) of the edge-objective initialisation on
/// `data`, posing either the model's mean template or each registration's true rest shape.
fn edge_init_errors(truth: &Model, data: &TruthData, own_shape: bool) -> (f64, f64) {
    let k = truth.num_joints();
    let influences = Influences::from_dense(&truth.weights, k);
    let skin = Skin {
        layout: truth,
        influences: &influences,
        posedirs: &truth.posedirs,
    };
    let edges = initial::edges(truth);
    let (mut sum, mut worst_root, mut count) = (0.0, 0.0f64, 0.0);
    for (target, body) in data.registrations.vertices.iter().zip(&data.bodies) {
        let pose = &body.pose;
        let betas = if own_shape {
            body.betas.clone()
        } else {
            Betas::default()
        };
        let shaped = truth
            .forward(&BodyParams::shaped(truth, betas), Default::default())
            .unwrap();
        let rest = Rest {
            template: &shaped.rest_vertices,
            joints: &shaped.joints,
        };
        let x = initialise(&skin, rest, target, &edges, 30).unwrap();
        worst_root = worst_root.max(angle_between(&x[..3], &pose[..3]));
        for j in 0..k {
            sum += angle_between(&x[3 * j..], &pose[3 * j..]);
            count += 1.0;
        }
    }
    ((sum / count).to_degrees(), worst_root.to_degrees())
}

#[test]
fn edge_objective_recovers_known_poses() {
    let truth = truth(800);
    let data = generate(&truth, &DataSettings::multi_pose(4, 3, 5)).unwrap();
    let own = edge_init_errors(&truth, &data, true);
    let mean = edge_init_errors(&truth, &data, false);
    eprintln!("edge objective, mean joint / worst root angle error: own shape {own:.2?}°, mean template {mean:.2?}°");
    // With the subject's own rest shape only the 1 mm noise and weakly observed joints (hands, feet on
    // 800 vertices) remain; the average template adds the shape mismatch of Eq 5.15.
    assert!(own.0 < 1.5 && own.1 < 1.0, "own shape: {own:?}°");
    assert!(mean.0 < 7.0 && mean.1 < 12.0, "mean template: {mean:?}°");
}

#[test]
fn training_stops_once_a_round_gains_less_than_the_tolerance() {
    let truth = truth(300);
    let data = generate(&truth, &DataSettings::multi_pose(2, 4, 3)).unwrap();
    let rounds_with = |tolerance: f64| {
        let options = Options {
            rounds: 3,
            tolerance,
            pose_iterations: 5,
            ..test_options()
        };
        train(&truth, &data.registrations, &options, &mut |_, _, _| true)
            .unwrap()
            .energies
            .len()
    };
    // Every round lowers the energy by less than 100 %, and by more than nothing.
    assert_eq!(rounds_with(1.0), 2);
    assert_eq!(rounds_with(0.0), 3);
}

#[test]
fn training_stops_when_progress_says_so_in_the_coupled_step() {
    let truth = truth(300);
    let data = generate(&truth, &DataSettings::multi_pose(2, 3, 4)).unwrap();
    let mut seen = Vec::new();
    let mut progress = |stage: Stage, done: usize, _: usize| {
        seen.push((stage, done));
        stage != Stage::Coupled || done < 2
    };
    let result = train(&truth, &data.registrations, &test_options(), &mut progress);
    assert!(matches!(result, Err(TrainError::Interrupted)), "{result:?}");
    assert_eq!(seen.last(), Some(&(Stage::Coupled, 2)));
}

/// Fraction of the truth shape space's variance (β ~ N(0, I), each direction's centroid shift
/// removed, as training centres the rest shapes) that lies in the span of `learned`'s directions.
fn captured_shape_variance(truth: &Model, learned: &Model) -> f64 {
    let n = truth.num_vertices();
    let centred = |m: &Model| {
        let k = m.num_betas;
        let mean = |c: usize, b: usize| {
            (0..n)
                .map(|v| m.shapedirs[(3 * v + c) * k + b])
                .sum::<f64>()
                / n as f64
        };
        let means: Vec<DVec3> = (0..k)
            .map(|b| DVec3::new(mean(0, b), mean(1, b), mean(2, b)))
            .collect();
        Mat::from_fn(3 * n, k, |i, b| m.shapedirs[i * k + b] - means[b][i % 3])
    };
    let (t, l) = (centred(truth), centred(learned));
    let svd = l.thin_svd().unwrap();
    let projected = svd.U().transpose() * &t;
    projected.squared_norm_l2() / t.squared_norm_l2()
}

/// The whole pipeline of `bodykit train smpl`: pose training on multi-pose data, then shape training
/// (pose normalisation with the learned 𝒲, 𝒫, 𝒥 on the mean subject template, two refinements, PCA)
/// on multi-shape data; the trained model is fitted to two held-out sets and compared with the
/// noise-free truth. Measured (2026-12-13): 2000 vertices, 20 × 30, 500 shape subjects, 44 rounds
/// (the tolerance stop): 0.992 and 0.929 mm (truth model 0.184 and 0.185 mm).
#[test]
#[ignore = "full pipeline (20 minutes): WHOLE_PIPELINE=vertices,subjects,poses,rounds,shape_subjects ... --ignored"]
fn whole_pipeline_ground_truth() {
    use bodykit_train::shape_training::{self, ShapeOptions};
    let dims = sizes("WHOLE_PIPELINE", "2000,20,30,60,500");
    let options = Options {
        rounds: dims[3],
        ..test_options()
    };
    let (_, posed) = run(dims[0], dims[1], dims[2], &options);
    let truth = truth(dims[0]);
    let pose_model = posed.mean_subject_model(&truth).unwrap();
    let shapes = generate(&truth, &DataSettings::multi_shape(dims[4], 2)).unwrap();
    let opts = ShapeOptions {
        components: truth.num_betas,
        ..ShapeOptions::default()
    };
    let go = |_: &str, _: usize, _: usize| std::ops::ControlFlow::Continue(());
    let trained = shape_training::train(&pose_model, &shapes.registrations, &opts, &go).unwrap();
    let template = mean_distance(&trained.model.v_template, &truth.v_template);
    eprintln!(
        "whole pipeline ({} shape subjects, {} components): T̄ {:.2} mm from the truth's, {:.1} % of the truth's shape variance in the learned span",
        dims[4],
        trained.model.num_betas,
        1e3 * template,
        100.0 * captured_shape_variance(&truth, &trained.model),
    );
    let second = DataSettings {
        first_subject: 2000,
        ..DataSettings::multi_pose(12, 2, 98)
    };
    for (name, held) in [
        ("held-out 6 × 2", held_out(&truth)),
        ("held-out 12 × 2", generate(&truth, &second).unwrap()),
    ] {
        let (learned, best) = (
            held_out_error(&trained.model, &held),
            held_out_error(&truth, &held),
        );
        eprintln!(
            "  {name}: v2v {:.3} mm, truth model {:.3} mm",
            1e3 * learned,
            1e3 * best
        );
        assert!(learned <= 1e-3, "{name}: {learned} m");
    }
}
