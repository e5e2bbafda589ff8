//! Pose correctives as glTF morph targets: weights in [0, 1] that rebuild the pose blend
//! shapes even at extreme poses, sparse accessors that decode to the dense displacements, and
//! exact min/max bounds on every position accessor.

mod export_support;

use bodykit_smpl::export;
use bodykit_smpl::BodyParams;
use bodykit_smpl::Skinning;
use glam::{DQuat, DVec3};

use export_support::FPS;

#[test]
fn morph_weights_stay_in_unit_interval_and_rebuild_pose_blend_shapes_at_extreme_poses() {
    let model = export_support::model(4, 0.01);
    let targets = export::pose_targets::PoseTargets::new(&model);
    let rest = model
        .forward(
            &BodyParams::new([], ([0.0; 72]).to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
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
            .forward(
                &BodyParams::new([], pose.to_vec(), DVec3::ZERO),
                Skinning::Lbs,
            )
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
