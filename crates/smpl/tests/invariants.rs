//! Properties of the forward pass: rest-pose behaviour, skinning invariants, batch = single,
//! analytic Jacobian = central finite differences.

mod common;

use bodykit_autodiff::{compare, fd_jacobian};
use bodykit_smpl::points::{flat, from_flat};
use bodykit_smpl::BodyParams;
use bodykit_smpl::{BatchModel, JacobianModel, Model, Skinning};
use common::{max_dist, noise, synth};
use glam::{DAffine3, DVec3};

fn params(model: &Model, seed: u64) -> (Vec<f64>, Vec<f64>, DVec3) {
    (
        noise(model.num_betas, seed, 1.5),
        noise(3 * model.num_joints(), seed + 1, 0.6),
        DVec3::from_slice(&noise(3, seed + 2, 0.5)),
    )
}

#[test]
fn pose_blend_shapes_vanish_at_rest() {
    let model = synth();
    let (betas, _, _) = params(&model, 1);
    let rest = vec![0.0; 72];
    let out = model
        .forward(
            &BodyParams::new(betas.to_vec(), rest.to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap();
    // T̄ + B_S(β) computed independently, straight from eq 5.8.
    let nb = model.num_betas;
    let shaped: Vec<DVec3> = (0..model.num_vertices())
        .map(|v| {
            let offset = |c: usize| {
                (0..nb)
                    .map(|b| model.shapedirs[(3 * v + c) * nb + b] * betas[b])
                    .sum::<f64>()
            };
            model.v_template[v] + DVec3::new(offset(0), offset(1), offset(2))
        })
        .collect();
    assert!(max_dist(&out.rest_vertices, &shaped) < 1e-12);
    assert!(
        max_dist(&out.vertices, &shaped) < 1e-12,
        "rest pose must not move vertices"
    );
    assert!(max_dist(&out.joints, &model.regress_joints(&shaped)) < 1e-12);
    for g in &out.transforms {
        assert!(g.abs_diff_eq(DAffine3::IDENTITY, 1e-12), "{g:?}");
    }
}

#[test]
fn pose_blend_shapes_are_active_off_rest() {
    let model = synth();
    let (betas, pose, t) = params(&model, 2);
    let posed = model
        .forward(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), t),
            Skinning::Lbs,
        )
        .unwrap();
    let rest = model
        .forward(
            &BodyParams::new(betas.to_vec(), vec![0.0; 72], t),
            Skinning::Lbs,
        )
        .unwrap();
    assert!(max_dist(&posed.rest_vertices, &rest.rest_vertices) > 1e-4);
}

/// Zero pose blend shapes and each vertex's two heaviest influences only (renormalised), so
/// skinning alone is tested and the forearm has vertices moved by its subtree alone.
fn skinning_only(mut m: Model) -> Model {
    m.posedirs.iter_mut().for_each(|x| *x = 0.0);
    let k = m.num_joints();
    for row in m.weights.chunks_exact_mut(k) {
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| row[b].total_cmp(&row[a]));
        let keep = row[order[0]] + row[order[1]];
        for (rank, &j) in order.iter().enumerate() {
            row[j] = if rank < 2 { row[j] / keep } else { 0.0 };
        }
    }
    m
}

#[test]
fn rigidly_rotated_limb_keeps_edge_lengths() {
    let model = skinning_only(synth());
    let elbow = 18; // left_elbow: subtree 18, 20, 22
    let subtree = [18usize, 20, 22];
    let k = model.num_joints();
    let rigid: Vec<bool> = (0..model.num_vertices())
        .map(|v| (0..k).all(|j| model.weights[v * k + j] == 0.0 || subtree.contains(&j)))
        .collect();
    let mut pose = vec![0.0; 72];
    pose[3 * elbow..3 * elbow + 3].copy_from_slice(&[0.3, 1.2, -0.4]);
    let rest = model
        .forward(
            &BodyParams::new([], vec![0.0; 72], DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap();
    let mut edges = 0;
    for skinning in [Skinning::Lbs, Skinning::Dqbs] {
        let out = model
            .forward(&BodyParams::new([], pose.to_vec(), DVec3::ZERO), skinning)
            .unwrap();
        for f in &model.faces {
            for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                let (a, b) = (a as usize, b as usize);
                if rigid[a] && rigid[b] {
                    let d0 = max_dist(&[rest.vertices[a]], &[rest.vertices[b]]);
                    let d1 = max_dist(&[out.vertices[a]], &[out.vertices[b]]);
                    assert!(
                        (d0 - d1).abs() < 1e-12,
                        "{skinning:?} edge {a}-{b}: {d0} -> {d1}"
                    );
                    edges += 1;
                }
            }
        }
    }
    assert!(
        edges > 10,
        "the fixture must have a rigid forearm ({edges} edges)"
    );
}

#[test]
fn dqbs_blends_stay_rigid_where_lbs_collapses() {
    // Only the elbow rotates (by 150°), so every transform fixes the elbow centre: a rigid blend
    // keeps each vertex's distance to it, LBS pulls mixed-weight vertices inwards.
    let model = skinning_only(synth());
    let elbow = 18;
    let mut pose = vec![0.0; 72];
    pose[3 * elbow + 1] = 150f64.to_radians();
    let rest = model
        .forward(
            &BodyParams::new([], vec![0.0; 72], DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap();
    let centre = rest.joints[elbow];
    let k = model.num_joints();
    let moved: Vec<usize> = (0..model.num_vertices())
        .filter(|&v| {
            (0..k).all(|j| model.weights[v * k + j] == 0.0 || [16, 18, 20, 22].contains(&j))
        })
        .filter(|&v| model.weights[v * k + 16] > 1e-3 && model.weights[v * k + 18] > 1e-3)
        .collect();
    assert!(
        !moved.is_empty(),
        "fixture needs vertices blended across the elbow"
    );
    let dist = |p: DVec3| p.distance(centre);
    let lbs = model
        .forward(
            &BodyParams::new([], pose.to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap();
    let dqbs = model
        .forward(
            &BodyParams::new([], pose.to_vec(), DVec3::ZERO),
            Skinning::Dqbs,
        )
        .unwrap();
    let mut worst_lbs: f64 = 0.0;
    for &v in &moved {
        let d0 = dist(rest.vertices[v]);
        assert!(
            (dist(dqbs.vertices[v]) - d0).abs() < 1e-12,
            "DQBS moved vertex {v} radially"
        );
        worst_lbs = worst_lbs.max(d0 - dist(lbs.vertices[v]));
    }
    assert!(
        worst_lbs > 1e-4,
        "LBS should collapse blended vertices (worst {worst_lbs})"
    );
}

#[test]
fn lbs_equals_dqbs_with_one_influence_per_vertex() {
    let mut model = synth();
    let k = model.num_joints();
    for row in model.weights.chunks_exact_mut(k) {
        let best = (0..k).max_by(|&a, &b| row[a].total_cmp(&row[b])).unwrap();
        row.iter_mut()
            .enumerate()
            .for_each(|(j, w)| *w = if j == best { 1.0 } else { 0.0 });
    }
    let (betas, pose, t) = params(&model, 3);
    let lbs = model
        .forward(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), t),
            Skinning::Lbs,
        )
        .unwrap();
    let dqbs = model
        .forward(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), t),
            Skinning::Dqbs,
        )
        .unwrap();
    assert!(max_dist(&lbs.vertices, &dqbs.vertices) < 1e-12);
    let plain = synth()
        .forward(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), t),
            Skinning::Lbs,
        )
        .unwrap();
    assert!(
        max_dist(&plain.vertices, &dqbs.vertices) > 1e-4,
        "the weights change must matter"
    );
}

#[test]
fn batch_equals_single_body_for_both_skinnings() {
    let model = synth();
    // 131 bodies: two blocks of the batch GEMM (128 bodies each), and in each whole 8-body
    // SIMD groups of the LBS kernel plus leftover bodies.
    let b = 131;
    let betas = noise(b * 10, 7, 1.5);
    let poses = noise(b * 72, 8, 0.6);
    let trans = noise(b * 3, 9, 0.5);
    let batch = BatchModel::<f64>::new(&model);
    for skinning in [Skinning::Lbs, Skinning::Dqbs] {
        let out = batch.forward(&betas, 10, &poses, &trans, skinning).unwrap();
        for i in 0..b {
            let t = DVec3::from_slice(&trans[3 * i..]);
            let one = model
                .forward(
                    &BodyParams::new(
                        betas[10 * i..10 * i + 10].to_vec(),
                        poses[72 * i..72 * i + 72].to_vec(),
                        t,
                    ),
                    skinning,
                )
                .unwrap();
            let n = model.num_vertices();
            let got = from_flat(&out.vertices[i * 3 * n..(i + 1) * 3 * n]);
            assert!(
                max_dist(&got, &one.vertices) < 1e-12,
                "{skinning:?} body {i}: {}",
                max_dist(&got, &one.vertices)
            );
        }
    }
}

fn flat_vertices(model: &Model, x: &[f64], sel: Option<&[u32]>) -> Vec<f64> {
    let nb = model.num_betas;
    let k = model.num_joints();
    let t = DVec3::from_slice(&x[nb + 3 * k..]);
    let out = model
        .forward(
            &BodyParams::new(x[..nb].to_vec(), x[nb..nb + 3 * k].to_vec(), t),
            Skinning::Lbs,
        )
        .unwrap();
    match sel {
        None => flat(&out.vertices).to_vec(),
        Some(s) => s
            .iter()
            .flat_map(|&v| out.vertices[v as usize].to_array())
            .collect(),
    }
}

#[test]
fn jacobian_matches_central_differences() {
    let model = synth();
    for seed in [11, 12] {
        let (betas, pose, t) = params(&model, seed);
        let x = [betas.clone(), pose.clone(), t.to_array().to_vec()].concat();
        let (out, jac) = model
            .forward_jacobian(&BodyParams::new(betas.to_vec(), pose.to_vec(), t), None)
            .unwrap();
        let full = model
            .forward(
                &BodyParams::new(betas.to_vec(), pose.to_vec(), t),
                Skinning::Lbs,
            )
            .unwrap();
        assert!(max_dist(&out.vertices, &full.vertices) < 1e-12);
        let fd = fd_jacobian(|x| flat_vertices(&model, x, None), &x, 1e-6);
        let d = compare(&jac, &fd);
        assert!(d.max_rel < 1e-6, "seed {seed}: {d:?}");
    }
}

#[test]
fn prepared_jacobian_model_reused_across_calls_matches_the_one_shot_call() {
    let model = synth();
    let prepared = JacobianModel::new(&model);
    let mut jac = Vec::new();
    for seed in [14, 15] {
        let (betas, pose, t) = params(&model, seed);
        let out = prepared
            .forward_jacobian_into(
                &BodyParams::new(betas[..7].to_vec(), pose.to_vec(), t),
                None,
                &mut jac,
            )
            .unwrap();
        let (one_out, one) = model
            .forward_jacobian(
                &BodyParams::new(betas[..7].to_vec(), pose.to_vec(), t),
                None,
            )
            .unwrap();
        assert_eq!(out, one_out, "seed {seed}");
        assert_eq!(jac, one, "seed {seed}");
    }
}

#[test]
fn jacobian_of_a_vertex_subset_is_the_matching_rows() {
    let model = synth();
    let (betas, pose, t) = params(&model, 13);
    let sel = [5u32, 77, 130, 131, 250, 5];
    let (out, jac) = model
        .forward_jacobian(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), t),
            Some(&sel),
        )
        .unwrap();
    let (full_out, full) = model
        .forward_jacobian(&BodyParams::new(betas.to_vec(), pose.to_vec(), t), None)
        .unwrap();
    let cols = 10 + 72 + 3;
    for (i, &v) in sel.iter().enumerate() {
        assert_eq!(out.vertices[i], full_out.vertices[v as usize]);
        assert_eq!(
            jac[3 * i * cols..3 * (i + 1) * cols],
            full[3 * v as usize * cols..3 * (v as usize + 1) * cols]
        );
    }
    let x = [betas.clone(), pose.clone(), t.to_array().to_vec()].concat();
    let fd = fd_jacobian(|x| flat_vertices(&model, x, Some(&sel)), &x, 1e-6);
    assert!(compare(&jac, &fd).max_rel < 1e-6);
}

#[test]
fn bad_parameters_are_errors_naming_the_field() {
    let model = synth();
    let err = model
        .forward(
            &BodyParams::new(([0.0; 10]).to_vec(), ([0.0; 69]).to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`pose`") && err.contains("(72,)") && err.contains("(69,)"),
        "{err}"
    );
    let err = model
        .forward(
            &BodyParams::new(([0.0; 11]).to_vec(), ([0.0; 72]).to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("`betas`"), "{err}");
    let mut pose = [0.0; 72];
    pose[40] = f64::NAN;
    let err = model
        .forward(
            &BodyParams::new(([0.0; 10]).to_vec(), pose.to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("`pose`") && err.contains("NaN"), "{err}");
    let err = model
        .forward_jacobian(
            &BodyParams::new([], ([0.0; 72]).to_vec(), DVec3::ZERO),
            Some(&[100_000]),
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("out of range"), "{err}");
    let err = BatchModel::<f32>::new(&model)
        .forward(
            &[0.0; 20],
            10,
            &[0.0; 144],
            &[f64::INFINITY; 6],
            Skinning::Lbs,
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("`trans`"), "{err}");
}
