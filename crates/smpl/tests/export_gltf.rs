//! glTF/GLB export read back with the `gltf` crate and evaluated by an independent
//! implementation of glTF's skinning semantics (node TRS hierarchy, joint matrix =
//! global(joint) · inverseBind, morph targets before skinning), compared with `Model::forward`.

mod export_support;

use std::fs;

use bodykit_smpl::export::{self, skin::Skin, ExportError, GltfDocument, GltfOptions, Motion};
use bodykit_smpl::{Model, Skinning};
use glam::{DMat4, DQuat, DVec3};
use gltf::animation::util::ReadOutputs;

const FPS: f64 = 30.0;
const FRAMES: usize = 8;

/// A fresh empty directory for one test's files, removed when dropped.
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("bodykit-export-gltf-{name}-"))
        .tempdir()
        .unwrap()
}

/// Everything glTF skinning needs, read from a parsed asset.
struct Skinned {
    parents: Vec<Option<usize>>,
    rest: Vec<(DVec3, DQuat, DVec3)>,
    mesh_node: usize,
    joints: Vec<usize>,
    inverse_bind: Vec<DMat4>,
    positions: Vec<DVec3>,
    skin_joints: Vec<[u16; 4]>,
    skin_weights: Vec<[f32; 4]>,
    targets: Vec<Vec<DVec3>>,
    times: Vec<f32>,
    rotations: Vec<(usize, Vec<DQuat>)>,
    translations: Vec<(usize, Vec<DVec3>)>,
    morph_weights: Vec<f32>,
}

fn vec3(v: [f32; 3]) -> DVec3 {
    DVec3::new(v[0].into(), v[1].into(), v[2].into())
}

impl Skinned {
    fn read(document: &gltf::Document, buffers: &[Vec<u8>]) -> Skinned {
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.as_slice());
        let mut parents = vec![None; document.nodes().len()];
        for node in document.nodes() {
            for child in node.children() {
                parents[child.index()] = Some(node.index());
            }
        }
        let rest = document
            .nodes()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                (
                    vec3(t),
                    DQuat::from_xyzw(r[0].into(), r[1].into(), r[2].into(), r[3].into()),
                    vec3(s),
                )
            })
            .collect();
        let mesh_node = document
            .nodes()
            .find(|n| n.skin().is_some())
            .expect("a skinned node");
        let skin = mesh_node.skin().unwrap();
        let inverse_bind = skin
            .reader(get)
            .read_inverse_bind_matrices()
            .unwrap()
            .map(|m| DMat4::from_cols_array_2d(&m.map(|c| c.map(f64::from))))
            .collect();
        let primitive = mesh_node.mesh().unwrap().primitives().next().unwrap();
        let reader = primitive.reader(get);
        let targets = reader
            .read_morph_targets()
            .map(|(p, _, _)| p.unwrap().map(vec3).collect())
            .collect();
        let animation = document.animations().next().unwrap();
        let mut times = Vec::new();
        let (mut rotations, mut translations, mut morph_weights) =
            (Vec::new(), Vec::new(), Vec::new());
        for channel in animation.channels() {
            let node = channel.target().node().index();
            let reader = channel.reader(get);
            times = reader.read_inputs().unwrap().collect();
            match reader.read_outputs().unwrap() {
                ReadOutputs::Rotations(r) => rotations.push((
                    node,
                    r.into_f32()
                        .map(|q| {
                            DQuat::from_xyzw(q[0].into(), q[1].into(), q[2].into(), q[3].into())
                        })
                        .collect(),
                )),
                ReadOutputs::Translations(t) => translations.push((node, t.map(vec3).collect())),
                ReadOutputs::MorphTargetWeights(w) => morph_weights = w.into_f32().collect(),
                ReadOutputs::Scales(_) => panic!("no scale animation expected"),
            }
        }
        Skinned {
            parents,
            rest,
            mesh_node: mesh_node.index(),
            joints: skin.joints().map(|j| j.index()).collect(),
            inverse_bind,
            positions: reader.read_positions().unwrap().map(vec3).collect(),
            skin_joints: reader.read_joints(0).unwrap().into_u16().collect(),
            skin_weights: reader.read_weights(0).unwrap().into_f32().collect(),
            targets,
            times,
            rotations,
            translations,
            morph_weights,
        }
    }

    /// World-space vertices at keyframe `frame`, by the glTF 2.0 spec's skinning equations.
    fn evaluate(&self, frame: usize) -> Vec<DVec3> {
        let mut trs = self.rest.clone();
        for (node, keys) in &self.rotations {
            trs[*node].1 = keys[frame];
        }
        for (node, keys) in &self.translations {
            trs[*node].0 = keys[frame];
        }
        let local: Vec<DMat4> = trs
            .iter()
            .map(|&(t, r, s)| DMat4::from_scale_rotation_translation(s, r, t))
            .collect();
        let mut global = vec![None; local.len()];
        fn world(
            i: usize,
            parents: &[Option<usize>],
            local: &[DMat4],
            global: &mut [Option<DMat4>],
        ) -> DMat4 {
            if let Some(m) = global[i] {
                return m;
            }
            let m = match parents[i] {
                Some(p) => world(p, parents, local, global) * local[i],
                None => local[i],
            };
            global[i] = Some(m);
            m
        }
        let joint_matrices: Vec<DMat4> = self
            .joints
            .iter()
            .zip(&self.inverse_bind)
            .map(|(&j, ibm)| world(j, &self.parents, &local, &mut global) * *ibm)
            .collect();
        let m = self.targets.len();
        let weights = &self.morph_weights[frame * m..(frame + 1) * m];
        (0..self.positions.len())
            .map(|v| {
                let mut p = self.positions[v];
                for (target, &w) in self.targets.iter().zip(weights) {
                    p += f64::from(w) * target[v];
                }
                let mut skinning = DMat4::ZERO;
                for (&j, &w) in self.skin_joints[v].iter().zip(&self.skin_weights[v]) {
                    skinning += joint_matrices[j as usize] * f64::from(w);
                }
                (skinning * p.extend(1.0)).truncate()
            })
            .collect()
    }
}

/// Largest per-coordinate distance between two vertex lists.
fn max_deviation(a: &[DVec3], b: &[DVec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f64::max)
}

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
        let expected = reference
            .forward(
                &betas,
                &poses[72 * t..72 * (t + 1)],
                trans[t],
                Skinning::Lbs,
            )
            .unwrap();
        let deviation = max_deviation(&skinned.evaluate(t), &expected.vertices);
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
fn model_without_pose_correctives_writes_no_morph_targets() {
    let model = export_support::model(4, 0.0);
    let skinned = check_round_trip(&model, &model);
    assert!(skinned.targets.is_empty() && skinned.morph_weights.is_empty());
}

#[test]
fn more_than_four_influences_are_cut_to_the_strongest_four_and_renormalised() {
    let model = export_support::model(6, 0.01);
    let skin = Skin::new(&model, &[]).unwrap();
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
fn morph_weights_stay_in_unit_interval_and_rebuild_pose_blend_shapes_at_extreme_poses() {
    let model = export_support::model(4, 0.01);
    let targets = export::pose_targets::PoseTargets::new(&model);
    let rest = model
        .forward(&[], &[0.0; 72], DVec3::ZERO, Skinning::Lbs)
        .unwrap()
        .rest_vertices;
    let mut rng = bodykit_autodiff::random::SplitMix64::new(3);
    let displacements: Vec<_> = targets
        .targets
        .iter()
        .map(|t| targets.displacements(&model, t))
        .collect();
    for angle in [
        0.0,
        0.5,
        1.5,
        std::f64::consts::PI - 1e-9,
        std::f64::consts::PI,
    ] {
        let pose: Vec<f64> = (0..24)
            .flat_map(|_| {
                let axis = DVec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                )
                .normalize();
                (axis * angle).to_array()
            })
            .collect();
        let out = model
            .forward(&[], &pose, DVec3::ZERO, Skinning::Lbs)
            .unwrap();
        // Pose features recomputed here from the matrices of the axis-angle vectors.
        let features: Vec<f64> = (1..24)
            .flat_map(|j| {
                let r = glam::DMat3::from_quat(DQuat::from_scaled_axis(DVec3::from_slice(
                    &pose[3 * j..],
                )));
                (0..9).map(move |e| r.col(e % 3)[e / 3] - if e / 3 == e % 3 { 1.0 } else { 0.0 })
            })
            .collect();
        let weights: Vec<f32> = targets.weights(&features).collect();
        assert!(
            weights.iter().all(|w| (0.0..=1.0).contains(w)),
            "angle {angle}"
        );
        for v in 0..model.num_vertices() {
            for c in 0..3 {
                let morphed: f64 = weights
                    .iter()
                    .zip(&displacements)
                    .map(|(&w, d)| f64::from(w) * f64::from(d[v][c]))
                    .sum();
                let expected = out.rest_vertices[v][c] - rest[v][c];
                assert!(
                    (morphed - expected).abs() < 1e-6,
                    "angle {angle} vertex {v}: {morphed} vs {expected}"
                );
            }
        }
    }
}

#[test]
fn every_position_accessor_has_exact_bounds() {
    let model = export_support::model(4, 0.01);
    let (doc, _) = export_support::animated(&model, 2, FPS);
    check_exact_bounds(&doc.to_glb().unwrap());
}

/// Checks that the min/max of the POSITION accessor and of every morph target (dense or
/// sparse) in `glb` are those of the values read back.
fn check_exact_bounds(glb: &[u8]) {
    let gltf = gltf::Gltf::from_slice(glb).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let primitive = gltf.meshes().next().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|_| Some(&blob));
    let mut accessors = vec![(
        primitive.get(&gltf::Semantic::Positions).unwrap(),
        reader.read_positions().unwrap().collect::<Vec<_>>(),
    )];
    for (target, (positions, _, _)) in primitive.morph_targets().zip(reader.read_morph_targets()) {
        accessors.push((target.positions().unwrap(), positions.unwrap().collect()));
    }
    assert_eq!(accessors.len(), 1 + 23 * 15);
    for (accessor, values) in accessors {
        let bound = |v: Option<gltf::json::Value>| -> Vec<f32> {
            serde_json::from_value(v.expect("min/max present")).unwrap()
        };
        let (min, max) = (bound(accessor.min()), bound(accessor.max()));
        for c in 0..3 {
            assert_eq!(
                min[c],
                values.iter().map(|p| p[c]).fold(f32::INFINITY, f32::min)
            );
            assert_eq!(
                max[c],
                values
                    .iter()
                    .map(|p| p[c])
                    .fold(f32::NEG_INFINITY, f32::max)
            );
        }
    }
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
    let expected = model
        .forward(&betas, &poses[72 * 3..], trans[3], Skinning::Lbs)
        .unwrap();
    assert_eq!(split.evaluate(3), packed.evaluate(3));
    assert!(max_deviation(&split.evaluate(3), &expected.vertices) < 1e-5);
    assert_eq!(split.times[1], (1.0f64 / 24.0) as f32);
}

#[test]
fn static_mesh_holds_the_posed_frame_only() {
    let model = export_support::model(4, 0.01);
    let (betas, poses, trans) = export_support::motion(1);
    let out = model
        .forward(&betas, &poses, trans[0], Skinning::Lbs)
        .unwrap();
    let tmp = scratch("static");
    let dir = tmp.path();
    export::write_mesh(&dir.join("frame.glb"), &out.vertices, &model.faces).unwrap();
    let gltf = gltf::Gltf::open(dir.join("frame.glb")).unwrap();
    let blob = gltf.blob.clone().unwrap();
    assert_eq!(
        (
            gltf.skins().len(),
            gltf.animations().len(),
            gltf.nodes().len()
        ),
        (0, 0, 1)
    );
    let primitive = gltf.meshes().next().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|_| Some(&blob));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let expected: Vec<[f32; 3]> = out.vertices.iter().map(|v| v.as_vec3().into()).collect();
    assert_eq!(positions, expected);
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(
        indices,
        model.faces.iter().flatten().copied().collect::<Vec<_>>()
    );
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

#[test]
fn bad_motions_are_errors() {
    let model = export_support::model(4, 0.0);
    let (betas, poses, trans) = export_support::motion(2);
    let good = Motion {
        betas: &betas,
        poses: &poses,
        trans: &trans,
        fps: FPS,
    };
    let nan_pose = {
        let mut p = poses.clone();
        p[100] = f64::NAN;
        p
    };
    let too_many_betas = vec![0.0; 11];
    let cases: Vec<(Motion, &str)> = vec![
        (
            Motion {
                poses: &poses[..143],
                ..good
            },
            "poses",
        ),
        (
            Motion {
                trans: &[],
                poses: &[],
                ..good
            },
            "no frames",
        ),
        (Motion { fps: 0.0, ..good }, "fps"),
        (
            Motion {
                fps: f64::NAN,
                ..good
            },
            "fps",
        ),
        (
            Motion {
                poses: &nan_pose,
                ..good
            },
            "value 100",
        ),
        (
            Motion {
                betas: &too_many_betas,
                ..good
            },
            "betas",
        ),
    ];
    for (motion, needle) in cases {
        let err = GltfDocument::animated(&model, &motion, &GltfOptions::default()).unwrap_err();
        assert!(
            err.to_string().contains(needle),
            "expected `{needle}` in: {err}"
        );
    }
    let err = GltfDocument::animated(&model, &good, &GltfOptions::default())
        .unwrap()
        .write(&scratch("bad").path().join("x.fbx"))
        .unwrap_err();
    assert!(matches!(err, ExportError::UnknownFormat(_)));
}

#[test]
fn z_up_motion_is_written_standing_along_gltf_y() {
    let model = export_support::model(4, 0.01);
    let (betas, poses, trans) = export_support::z_up_motion(FRAMES);
    let motion = Motion {
        betas: &betas,
        poses: &poses,
        trans: &trans,
        fps: FPS,
    };
    assert_eq!(
        export::Axis::of_body(&model, &motion).unwrap(),
        export::Axis::Z
    );
    assert!(export::up::body_up(&model, &motion).unwrap().z > 0.5);
    let options = GltfOptions {
        up: export::Axis::Z,
        ..GltfOptions::default()
    };
    let doc = GltfDocument::animated(&model, &motion, &options).unwrap();
    let gltf = gltf::Gltf::from_slice(&doc.to_glb().unwrap()).unwrap();
    let skinned = Skinned::read(&gltf.document, &[gltf.blob.clone().unwrap()]);
    // The skinned mesh node stays an untransformed scene root; the skeleton hangs under y_up.
    let scene: Vec<usize> = gltf
        .scenes()
        .next()
        .unwrap()
        .nodes()
        .map(|n| n.index())
        .collect();
    assert_eq!(scene.len(), 2);
    assert!(scene.contains(&skinned.mesh_node));
    assert_eq!(skinned.parents[skinned.mesh_node], None);
    let y_up = gltf.nodes().find(|n| n.name() == Some("y_up")).unwrap();
    assert!(scene.contains(&y_up.index()));
    assert_eq!(skinned.parents[skinned.joints[0]], Some(y_up.index()));
    let (head, foot) = (export_support::HEAD_VERTEX, export_support::FOOT_VERTEX);
    for t in 0..FRAMES {
        let capture = model
            .forward(
                &betas,
                &poses[72 * t..72 * (t + 1)],
                trans[t],
                Skinning::Lbs,
            )
            .unwrap()
            .vertices;
        // Z-up to Y-up by the closed form (x, y, z) -> (x, z, -y).
        let expected: Vec<DVec3> = capture.iter().map(|v| DVec3::new(v.x, v.z, -v.y)).collect();
        let got = skinned.evaluate(t);
        let deviation = max_deviation(&got, &expected);
        assert!(deviation < 1e-5, "frame {t}: {deviation} m from R·forward");
        assert!(
            got[head][1] - got[foot][1] > 1.0,
            "frame {t}: the body stands along +y"
        );
    }
}

#[test]
fn every_axis_turns_to_y_and_parses_back() {
    for text in ["x", "y", "z", "-x", "-y", "-z"] {
        let axis: export::Axis = text.parse().unwrap();
        assert_eq!(axis.to_string().trim_start_matches('+'), text);
        assert_eq!(export::Axis::nearest(axis.vector()), Some(axis));
        let turned = axis.to_y_up() * axis.vector();
        assert!(turned.abs_diff_eq(DVec3::Y, 1e-15), "{text}: {turned}");
    }
    assert_eq!("+Z".parse::<export::Axis>().unwrap(), export::Axis::Z);
    assert!("up".parse::<export::Axis>().unwrap_err().contains("\"up\""));
    // A capture's POINT:Y_SCREEN gives the axis, the body the sign: Qualisys writes -Z for a
    // Z-up world.
    let qualisys: export::Axis = "-Z".parse().unwrap();
    let standing = DVec3::new(0.1, -0.2, 0.9);
    assert_eq!(qualisys.signed_along(standing), export::Axis::Z);
    assert_eq!(export::Axis::Z.signed_along(-standing).to_string(), "-z");
    assert_eq!(qualisys.signed_along(DVec3::X), qualisys);
    // +Z is turned the way Blender's glTF importer turns back: (x, y, z) -> (x, z, -y).
    let q = export::Axis::Z.to_y_up();
    assert!((q * DVec3::new(1.0, 2.0, 3.0)).abs_diff_eq(DVec3::new(1.0, 3.0, -2.0), 1e-15));
}

#[test]
fn morph_targets_are_sparse_accessors_decoding_to_the_dense_displacements() {
    let model = export_support::localised_model();
    let targets = export::pose_targets::PoseTargets::new(&model);
    let (doc, _) = export_support::animated(&model, 2, FPS);
    let glb = doc.to_glb().unwrap();
    let gltf = gltf::Gltf::from_slice(&glb).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let json: serde_json::Value = serde_json::to_value(doc.json()).unwrap();
    let primitive = gltf.meshes().next().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|_| Some(&blob));
    assert_eq!(primitive.morph_targets().len(), targets.len());
    let mut stored = 0;
    for ((target, (positions, _, _)), t) in primitive
        .morph_targets()
        .zip(reader.read_morph_targets())
        .zip(&targets.targets)
    {
        let dense = targets.displacements(&model, t);
        let accessor = target.positions().unwrap();
        assert!(
            accessor.view().is_none(),
            "no base buffer view: implicit zeros"
        );
        // Decoded by the gltf crate...
        assert_eq!(positions.unwrap().collect::<Vec<_>>(), dense);
        // ...and by hand from the JSON and the buffer.
        let sparse = &json["accessors"][accessor.index()]["sparse"];
        let count = sparse["count"].as_u64().unwrap() as usize;
        let view = |v: &serde_json::Value| {
            let view = &json["bufferViews"][v["bufferView"].as_u64().unwrap() as usize];
            let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
                + v["byteOffset"].as_u64().unwrap_or(0) as usize;
            &blob[start..start + view["byteLength"].as_u64().unwrap() as usize]
        };
        assert_eq!(sparse["indices"]["componentType"], 5123, "u16 indices");
        let indices: Vec<usize> = view(&sparse["indices"])
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize)
            .collect();
        let values: Vec<f32> = view(&sparse["values"])
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        assert_eq!((indices.len(), values.len()), (count, 3 * count));
        assert!(indices.windows(2).all(|w| w[0] < w[1]));
        let mut decoded = vec![[0f32; 3]; model.num_vertices()];
        for (&i, v) in indices.iter().zip(values.chunks_exact(3)) {
            decoded[i] = [v[0], v[1], v[2]];
        }
        assert_eq!(decoded, dense);
        // Exactly the vertices with a non-zero component are stored.
        assert_eq!(
            count,
            dense.iter().filter(|d| d.iter().any(|&c| c != 0.0)).count()
        );
        stored += count;
    }
    assert!(
        3 * stored < targets.len() * model.num_vertices(),
        "mostly zeros"
    );
    check_exact_bounds(&glb);
}

#[test]
fn sparse_morph_targets_reproduce_the_forward_pass() {
    let model = export_support::localised_model();
    check_round_trip(&model, &model);
}
