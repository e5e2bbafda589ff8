//! Skinned, animated glTF/GLB export read back with the `gltf` crate and evaluated by an
//! independent implementation of glTF's skinning (`skinned_gltf`): every keyframe reproduces
//! `Model::forward` with dense, sparse or no pose correctives and with the skin cut to four
//! influences, `.gltf` + `.bin` holds the same asset as GLB, and the joint nodes carry the
//! model's skeleton.

mod export_support;
mod skinned_gltf;

use std::fs;

use bodykit_smpl::export::skin::Skin;
use bodykit_smpl::Model;
use glam::{DMat4, DQuat, DVec3};

use export_support::{scratch, FPS, FRAMES};
use skinned_gltf::{max_deviation, Skinned};

/// Exports `model` over the test motion and checks every keyframe against `reference`'s
/// forward pass (the same as `model` unless influences were cut).
fn check_round_trip(model: &Model, reference: &Model) -> Skinned {
    let (doc, (betas, poses, trans)) = export_support::animated(model, FRAMES, FPS);
    let gltf = gltf::Gltf::from_slice(&doc.to_glb().unwrap()).expect("valid glTF");
    let skinned = Skinned::read(&gltf.document, &[gltf.blob.clone().unwrap()]);
    assert_eq!(
        skinned.rest[skinned.mesh_node],
        (DVec3::ZERO, DQuat::IDENTITY, DVec3::ONE)
    );
    assert_eq!(skinned.parents[skinned.mesh_node], None);
    for (t, &time) in skinned.times.iter().enumerate() {
        assert_eq!(time, (t as f64 / FPS) as f32);
    }
    assert_eq!(skinned.times.len(), FRAMES);
    for t in 0..FRAMES {
        let expected = export_support::posed(reference, (&betas, &poses, &trans), t);
        let deviation = max_deviation(&skinned.evaluate(t), &expected);
        assert!(
            deviation < 1e-5,
            "frame {t}: glTF deviates {deviation} m from the forward pass"
        );
    }
    skinned
}

#[test]
fn glb_skinning_and_morph_targets_reproduce_the_forward_pass() {
    let model = export_support::model(4, 0.01);
    let skinned = check_round_trip(&model, &model);
    // 23 joints × (3 diagonal targets + 6 off-diagonal pairs).
    assert_eq!(skinned.targets.len(), 23 * (3 + 2 * 6));
    assert!(skinned
        .morph_weights
        .iter()
        .all(|w| (0.0..=1.0).contains(w)));
    assert!(
        skinned.morph_weights.iter().any(|&w| w > 0.1),
        "the test motion bends joints"
    );
}

#[test]
fn sparse_morph_targets_reproduce_the_forward_pass() {
    let model = export_support::localised_model();
    check_round_trip(&model, &model);
}

#[test]
fn model_without_pose_correctives_writes_no_morph_targets() {
    let model = export_support::model(4, 0.0);
    let skinned = check_round_trip(&model, &model);
    assert!(skinned.targets.is_empty() && skinned.morph_weights.is_empty());
}

#[test]
fn more_than_four_influences_are_cut_to_the_strongest_four_and_renormalised() {
    let model = export_support::model(6, 0.01);
    let skin = Skin::new(&model, &bodykit_smpl::Betas::default()).unwrap();
    let k = model.num_joints();
    assert!(skin.max_dropped_weight > 0.0);
    let mut cut = model.clone();
    for (v, row) in model.weights.chunks_exact(k).enumerate() {
        let mut sorted = row.to_vec();
        sorted.sort_by(|a, b| b.total_cmp(a));
        let kept: f64 = sorted[..4].iter().sum();
        assert!((skin.weights[v].iter().sum::<f32>() - 1.0).abs() <= 2.0 * f32::EPSILON);
        for (&j, &w) in skin.joints[v].iter().zip(&skin.weights[v]) {
            assert!(
                row[j as usize] >= sorted[3],
                "vertex {v} kept a weak joint {j}"
            );
            assert!((f64::from(w) - row[j as usize] / kept).abs() < 1e-6);
        }
        assert!(skin.max_dropped_weight >= sorted[4]);
        // The reference: the same model with each row cut to its four largest (ties: lower
        // joint first, as documented), renormalised.
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
        for (j, w) in cut.weights[v * k..(v + 1) * k].iter_mut().enumerate() {
            *w = if order[..4].contains(&j) {
                row[j] / kept
            } else {
                0.0
            };
        }
    }
    check_round_trip(&model, &cut);
}

#[test]
fn gltf_with_bin_file_holds_the_same_asset_as_glb() {
    let model = export_support::model(4, 0.01);
    let (doc, (betas, poses, trans)) = export_support::animated(&model, 4, 24.0);
    let tmp = scratch("split");
    let dir = tmp.path();
    doc.write(&dir.join("body.gltf")).unwrap();
    doc.write(&dir.join("body.glb")).unwrap();
    let mut names: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names, ["body.bin", "body.glb", "body.gltf"]);
    let (document, buffers, _) = gltf::import(dir.join("body.gltf")).unwrap();
    let buffers: Vec<Vec<u8>> = buffers.into_iter().map(|b| b.0).collect();
    let split = Skinned::read(&document, &buffers);
    let glb = gltf::Gltf::open(dir.join("body.glb")).unwrap();
    let packed = Skinned::read(&glb.document, &[glb.blob.clone().unwrap()]);
    let expected = export_support::posed(&model, (&betas, &poses, &trans), 3);
    assert_eq!(split.evaluate(3), packed.evaluate(3));
    assert!(max_deviation(&split.evaluate(3), &expected) < 1e-5);
    assert_eq!(split.times[1], (1.0f64 / 24.0) as f32);
}

#[test]
fn joint_nodes_carry_the_model_joint_names_and_bind_pose() {
    let model = export_support::model(4, 0.0);
    let (doc, (betas, _, _)) = export_support::animated(&model, 1, FPS);
    let gltf = gltf::Gltf::from_slice(&doc.to_glb().unwrap()).unwrap();
    let skinned = Skinned::read(&gltf.document, &[gltf.blob.clone().unwrap()]);
    let rest_joints = model.rest_joints(&betas);
    let skin = gltf.skins().next().unwrap();
    let names: Vec<String> = skin
        .joints()
        .map(|j| j.name().unwrap().to_string())
        .collect();
    assert_eq!(names, model.joint_names);
    assert_eq!(skin.skeleton().unwrap().index(), skinned.joints[0]);
    // At rest every joint's global transform inverts its inverse bind matrix.
    let rest: Vec<DMat4> = skinned
        .rest
        .iter()
        .map(|&(t, r, s)| DMat4::from_scale_rotation_translation(s, r, t))
        .collect();
    for (k, (&node, ibm)) in skinned.joints.iter().zip(&skinned.inverse_bind).enumerate() {
        let mut global = rest[node];
        let mut at = node;
        while let Some(p) = skinned.parents[at] {
            global = rest[p] * global;
            at = p;
        }
        assert!(
            (global * *ibm).abs_diff_eq(DMat4::IDENTITY, 1e-6),
            "joint {k}"
        );
        assert!(
            global.w_axis.truncate().abs_diff_eq(rest_joints[k], 1e-6),
            "joint {k}"
        );
        assert_eq!(
            skinned.parents[node].map(|p| skinned.joints.iter().position(|&j| j == p).unwrap()),
            model.parents[k]
        );
    }
}
