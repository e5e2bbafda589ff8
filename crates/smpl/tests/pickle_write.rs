//! The SMPL `.pkl` writer: what it writes loads back into the same model, for the built-in model
//! and a model pickled by the real chumpy, and poses like the published formula's outputs.
//! smplx itself loading these files is checked by `smplx_check/run.sh`.

mod common;

use bodykit_io::array::Field;
use bodykit_io::npz::read_npz;
use bodykit_smpl::points::from_flat;
use bodykit_smpl::BodyParams;
use bodykit_smpl::{Model, Skinning};
use common::fixture;
use glam::DVec3;

/// Writes `model` as a `.pkl` into a fresh directory and loads it back.
fn round_trip(model: &Model) -> (tempfile::TempDir, Model) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.pkl");
    model.save_pkl(&path).unwrap();
    let back = Model::load(path.to_str().unwrap()).unwrap();
    (dir, back)
}

/// Every field equal; only `source` (the file path) differs.
fn assert_same_model(a: &Model, b: &Model) {
    let b = Model {
        source: a.source.clone(),
        ..b.clone()
    };
    assert!(*a == b, "the model read back differs from the one written");
}

#[test]
fn builtin_model_round_trips() {
    let model = Model::load("default").unwrap();
    let (_dir, back) = round_trip(&model);
    assert_same_model(&model, &back);
}

#[test]
fn real_chumpy_model_round_trips_and_poses_like_the_published_formula() {
    let path = fixture("chumpy/smpl_tiny_py3.pkl");
    let model = Model::load(path.to_str().unwrap()).unwrap();
    let (_dir, back) = round_trip(&model);
    assert_same_model(&model, &back);

    let expected = read_npz(&fixture("chumpy/smpl_tiny_expected.npz")).unwrap();
    let array = |key: &str| match &expected[key] {
        Field::Array(a) => a.clone(),
        other => panic!("{key}: {}", other.describe()),
    };
    let (betas, poses, trans, vertices) = (
        array("betas"),
        array("poses"),
        array("trans"),
        array("vertices"),
    );
    let bodies = betas.shape[0];
    let n = back.num_vertices();
    let mut worst: f64 = 0.0;
    for i in 0..bodies {
        let out = back
            .forward(
                &BodyParams::new(
                    (betas.data[10 * i..10 * (i + 1)]).to_vec(),
                    (poses.data[72 * i..72 * (i + 1)]).to_vec(),
                    DVec3::from_slice(&trans.data[3 * i..]),
                ),
                Skinning::Lbs,
            )
            .unwrap();
        let truth = from_flat(&vertices.data[3 * n * i..3 * n * (i + 1)]);
        worst = worst.max(common::max_dist(&out.vertices, &truth));
    }
    assert!(worst < 1e-9, "max vertex error {worst} m");
}

#[test]
fn written_file_keeps_the_official_keys() {
    let model = Model::load(fixture("chumpy/smpl_tiny_py3.pkl").to_str().unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.pkl");
    model.save_pkl(&path).unwrap();
    let fields = bodykit_smpl::pickle::read_pickle(&path).unwrap();
    for key in [
        "v_template",
        "shapedirs",
        "posedirs",
        "weights",
        "kintree_table",
        "f",
    ] {
        assert!(
            matches!(fields.get(key), Some(Field::Array(_))),
            "{key} missing"
        );
    }
    assert!(matches!(fields.get("J_regressor"), Some(Field::Sparse(_))));
    assert_eq!(fields["bs_style"], Field::Text(vec!["lbs".into()]));
    assert_eq!(fields["bs_type"], Field::Text(vec!["lrotmin".into()]));
    let Some(Field::Array(joints)) = fields.get("J") else {
        panic!("J missing");
    };
    let regressed = model.regress_joints(&model.v_template);
    assert_eq!(joints.shape, vec![24, 3]);
    assert_eq!(joints.data, bodykit_smpl::points::flat(&regressed));
}

#[test]
fn inconsistent_model_is_an_error_and_writes_nothing() {
    let mut model = Model::load(fixture("chumpy/smpl_tiny_py3.pkl").to_str().unwrap()).unwrap();
    model.shapedirs.pop();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.pkl");
    let err = model.save_pkl(&path).unwrap_err().to_string();
    assert!(err.contains("shapedirs"), "{err}");
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
}
