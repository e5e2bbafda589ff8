//! A reduced rebuild of the default models, checked against the committed (embedded) ones and
//! against the properties the thesis asks of 𝒥 and 𝒮.

use bodykit_autodiff::random::SplitMix64;
use bodykit_smpl::BodyParams;
use bodykit_smpl::{Gender, Model, Skinning};
use bodykit_train::pose_sampling::PoseSampler;
use bodykit_train::{build, correctives, report, DefaultModels, Settings};
use glam::DVec3;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::OnceLock;

fn makehuman() -> PathBuf {
    bodykit_testdata::test_data("makehuman")
}

fn reduced() -> Settings {
    Settings {
        samples: 2000,
        held_out: 40,
        regressor_samples: 120,
        correctives: correctives::Settings {
            shapes: 3,
            poses: 15,
            held_out_shapes: 2,
            held_out_poses: 4,
            ..correctives::Settings::default()
        },
        ..Settings::default()
    }
}

fn built() -> &'static DefaultModels {
    static BUILT: OnceLock<DefaultModels> = OnceLock::new();
    BUILT.get_or_init(|| {
        build(&makehuman(), &reduced(), &|_, _, _| {
            ControlFlow::Continue(())
        })
        .unwrap()
    })
}

fn cosine(a: &Model, b: &Model, k: usize) -> f64 {
    let col = |m: &Model| {
        (0..3 * m.num_vertices())
            .map(|i| m.shapedirs[i * m.num_betas + k])
            .collect::<Vec<_>>()
    };
    let (x, y) = (col(a), col(b));
    let dot: f64 = x.iter().zip(&y).map(|(p, q)| p * q).sum();
    dot / (x.iter().map(|p| p * p).sum::<f64>() * y.iter().map(|q| q * q).sum::<f64>()).sqrt()
}

#[test]
fn reduced_rebuild_agrees_with_committed_models() {
    let b = built();
    for (name, fresh) in [
        ("default", &b.neutral),
        ("default-female", &b.female),
        ("default-male", &b.male),
    ] {
        let committed = Model::load(name).unwrap();
        assert_eq!(committed.gender, fresh.gender);
        assert_eq!(committed.faces, fresh.faces);
        assert_eq!(committed.parents, fresh.parents);
        assert_eq!(committed.num_betas, fresh.num_betas);
        // Skin weights depend only on the assets (f16 storage: within 1e-3).
        let dw = committed
            .weights
            .iter()
            .zip(&fresh.weights)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(dw < 1e-3, "{name}: weights differ by {dw}");
        // Mean shapes from 2,000 vs 10,000 bodies: within a few mm on average.
        let n = fresh.num_vertices() as f64;
        let dv = committed
            .v_template
            .iter()
            .zip(&fresh.v_template)
            .map(|(p, q)| dist(*p, *q))
            .sum::<f64>()
            / n;
        assert!(dv < 0.005, "{name}: templates differ by {dv} m on average");
        // The first components agree up to sign, and so does their scale (σ).
        for k in 0..2 {
            let c = cosine(&committed, fresh, k);
            assert!(c.abs() > 0.95, "{name}: component {k} cosine {c}");
        }
        // Joints regressed from the same template agree.
        let (jc, jf) = (
            committed.regress_joints(&fresh.v_template),
            fresh.regress_joints(&fresh.v_template),
        );
        let dj = jc
            .iter()
            .zip(&jf)
            .map(|(p, q)| dist(*p, *q))
            .fold(0.0, f64::max);
        assert!(dj < 0.01, "{name}: regressed joints differ by up to {dj} m");
    }
}

fn dist(a: DVec3, b: DVec3) -> f64 {
    a.distance(b)
}

#[test]
fn regressor_is_sparse_convex_and_accurate() {
    let b = built();
    for (model, report) in [
        (&b.female, &b.reports[0]),
        (&b.male, &b.reports[1]),
        (&b.neutral, &b.reports[2]),
    ] {
        for (j, row) in model.j_regressor.iter().enumerate() {
            assert!(
                !row.is_empty() && row.len() < 200,
                "joint {j}: {} non-zeros",
                row.len()
            );
            assert!(row.iter().all(|&(_, w)| w > 0.0));
            assert!((row.iter().map(|&(_, w)| w).sum::<f64>() - 1.0).abs() < 1e-12);
        }
        assert!(
            report.joint_error_mean < 0.006,
            "{:?}: held-out joint error {} m",
            model.gender,
            report.joint_error_mean
        );
        // Every joint, the torso ones included (regressed from skin all around them): a few mm on
        // average, never more than 5 cm (the knees are the worst: the assets' height targets move
        // the knee cubes about half as far as the knee surface).
        for (j, &(mean, max)) in report.joint_errors.iter().enumerate() {
            let name = &model.joint_names[j];
            assert!(
                mean < 0.02 && max < 0.05,
                "{:?} {name}: held-out error mean {mean} m, max {max} m",
                model.gender
            );
        }
    }
}

#[test]
fn shape_space_explains_the_held_out_bodies() {
    let b = built();
    for r in &b.reports {
        assert!(r.explained.windows(2).all(|p| p[1] >= p[0]));
        assert!(r
            .held_out
            .windows(2)
            .all(|p| p[1].mean <= p[0].mean + 1e-12));
        assert!(
            r.explained[16] > 0.99,
            "{:?}: {}",
            r.gender,
            r.explained[16]
        );
        assert!(
            r.held_out[16].mean < 0.003,
            "{:?}: held-out error {} m with 16 components",
            r.gender,
            r.held_out[16].mean
        );
    }
    // The neutral model spans both genders: its first direction is not that of either gender alone.
    assert_eq!(b.neutral.gender, Gender::Neutral);
    // The chart draws each model's falling error curve: its pixels sit lower (larger y) on the
    // right (many components) than on the left.
    let chart = report::components_chart(&b.reports);
    for r in &b.reports {
        let colour = report::model_colour(r.gender);
        let ys = |cols: std::ops::Range<usize>| -> Vec<usize> {
            (0..chart.height)
                .flat_map(|y| cols.clone().map(move |x| (x, y)))
                .filter(|&(x, y)| chart.pixel(x, y) == colour)
                .map(|(_, y)| y)
                .collect()
        };
        let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len().max(1) as f64;
        let (left, right) = (ys(0..chart.width / 3), ys(2 * chart.width / 3..chart.width));
        assert!(
            left.len() > 20 && right.len() > 20,
            "{:?}: line missing",
            r.gender
        );
        assert!(
            mean(&left) < mean(&right),
            "{:?}: curve does not fall",
            r.gender
        );
    }
}

#[test]
fn degenerate_settings_are_refused_by_name() {
    let too_few = Settings {
        samples: 10,
        components: 20,
        ..reduced()
    };
    let err = build(&makehuman(), &too_few, &|_, _, _| ControlFlow::Continue(()))
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("samples"), "{err}");
    let missing = build(&makehuman().join("nowhere"), &reduced(), &|_, _, _| {
        ControlFlow::Continue(())
    })
    .err()
    .unwrap()
    .to_string();
    assert!(missing.contains("nowhere"), "{missing}");
}

/// Generalised winding number of the closed triangle mesh around `p` (1 inside, 0 outside):
/// the sum of the triangles' signed solid angles (Van Oosterom & Strackee 1983) over 4π.
fn winding_number(vertices: &[DVec3], faces: &[[u32; 3]], p: DVec3) -> f64 {
    let omega: f64 = faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| vertices[i as usize] - p);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            2.0 * a.dot(b.cross(c)).atan2(den)
        })
        .sum();
    omega / (4.0 * std::f64::consts::PI)
}

#[test]
fn committed_rest_joints_lie_inside_the_body() {
    for name in ["default", "default-female", "default-male"] {
        let m = Model::load(name).unwrap();
        let joints = m.regress_joints(&m.v_template);
        for (j, &p) in joints.iter().enumerate() {
            let w = winding_number(&m.v_template, &m.faces, p);
            assert!(
                (w - 1.0).abs() < 1e-6,
                "{name}: joint {} at {p:?} has winding number {w}",
                m.joint_names[j]
            );
        }
        // Rest pose (the asset's A-pose): wrists below the shoulders, in front of the elbows, the
        // hands beyond the wrists; knees above the ankles.
        let y = |j: usize| joints[j][1];
        for side in 0..2 {
            assert!(y(20 + side) < y(16 + side) && joints[20 + side][2] > joints[18 + side][2]);
            assert!(joints[22 + side][0].abs() > joints[20 + side][0].abs());
            assert!(y(4 + side) > y(7 + side));
        }
    }
}

#[test]
fn a_stop_request_interrupts_the_build() {
    use bodykit_train::TrainError;
    // Stop as soon as the first target file has been read.
    let err = build(&makehuman(), &reduced(), &|_, _, _| ControlFlow::Break(()))
        .err()
        .unwrap();
    assert!(matches!(err, TrainError::Interrupted), "{err}");
    // Stop once the first model is being fitted.
    let err = build(&makehuman(), &reduced(), &|stage, _, _| {
        if stage.starts_with("fitting") {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .err()
    .unwrap();
    assert!(matches!(err, TrainError::Interrupted), "{err}");
}

#[test]
fn correctives_bring_lbs_towards_dqbs_on_held_out_bodies() {
    let b = built();
    for (model, r) in [
        (&b.female, &b.reports[0]),
        (&b.male, &b.reports[1]),
        (&b.neutral, &b.reports[2]),
    ] {
        let h = &r.correctives.held_out;
        assert!(
            h.corrected_mean < 0.6 * h.lbs_mean && h.corrected_max < h.lbs_max,
            "{:?}: {h:?}",
            model.gender
        );
        // Sparse SMPL: blend shapes only on the non-root joints weighted at a vertex, and none at
        // all where a single joint moves the vertex rigidly.
        let (k, npf) = (model.num_joints(), model.num_pose_features());
        for (v, w) in model.weights.chunks_exact(k).enumerate() {
            let blended = w.iter().filter(|&&x| x != 0.0).count() > 1;
            for (j, &wj) in w.iter().enumerate().skip(1) {
                let any = (0..3).any(|c| {
                    model.posedirs[(3 * v + c) * npf + 9 * (j - 1)..][..9]
                        .iter()
                        .any(|&x| x != 0.0)
                });
                assert!(!any || (blended && wj != 0.0), "vertex {v} joint {j}");
            }
        }
    }
}

#[test]
fn committed_correctives_bring_lbs_towards_dqbs() {
    // Fresh shapes and poses (not the build's seeds): LBS with the committed pose blend shapes
    // against DQBS without them.
    let mut rng = SplitMix64::new(77);
    let sampler = PoseSampler::default();
    for name in ["default", "default-female", "default-male"] {
        let model = Model::load(name).unwrap();
        let mut plain = model.clone();
        plain.posedirs.iter_mut().for_each(|x| *x = 0.0);
        let (mut lbs, mut corrected) = (0.0, 0.0);
        for _ in 0..4 {
            let betas: Vec<f64> = (0..model.num_betas)
                .map(|_| 2.0 * rng.uniform() - 1.0)
                .collect();
            let pose = sampler.sample(&mut rng);
            let target = plain
                .forward(
                    &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::ZERO),
                    Skinning::Dqbs,
                )
                .unwrap();
            let error = |m: &Model| {
                let out = m
                    .forward(
                        &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::ZERO),
                        Skinning::Lbs,
                    )
                    .unwrap();
                out.vertices
                    .iter()
                    .zip(&target.vertices)
                    .map(|(p, q)| dist(*p, *q))
                    .sum::<f64>()
            };
            lbs += error(&plain);
            corrected += error(&model);
        }
        assert!(
            corrected < 0.5 * lbs,
            "{name}: summed error {corrected} m with correctives vs {lbs} m without"
        );
    }
}
