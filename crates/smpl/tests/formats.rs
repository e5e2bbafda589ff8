//! Model file readers/writers on generated fixtures in the official layouts, and bad input.

mod common;

use bodykit_io::array::Field;
use bodykit_io::npz::{read_npz, write_f32_npz};
use bodykit_smpl::points::flat;
use bodykit_smpl::BodyParams;
use bodykit_smpl::{Gender, Model, Skinning, SmplError};
use common::{fixture, same_data};
use glam::DVec3;

fn load(name: &str) -> Model {
    Model::load(fixture(name).to_str().unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn python2_and_python3_pickles_and_smplx_npz_agree() {
    let py2 = load("synth_py2.pkl");
    let py3 = load("synth_py3.pkl");
    let npz = load("synth_smplx.npz");
    same_data(&py2, &py3, "py3");
    same_data(&py2, &npz, "npz");
    assert_eq!(py2.num_joints(), 24);
    assert_eq!(py2.num_betas, 10);
    assert_eq!(py2.num_pose_features(), 207);
    assert_eq!(py2.parents[0], None);
    assert_eq!(py2.parents[23], Some(21));
    assert_eq!(npz.joint_names[18], "left_elbow");
    assert_eq!(py2.joint_names, npz.joint_names);
}

#[test]
fn pickle_values_match_the_npz_arrays_numpy_wrote() {
    let model = load("synth_py2.pkl");
    let fields = read_npz(&fixture("synth_smplx.npz")).unwrap();
    let Some(Field::Array(vt)) = fields.get("v_template") else {
        panic!()
    };
    assert_eq!(vt.shape, vec![model.num_vertices(), 3]);
    assert_eq!(flat(&model.v_template), vt.data.as_slice());
    let Some(Field::Array(jr)) = fields.get("J_regressor") else {
        panic!()
    };
    let n = model.num_vertices();
    for (j, row) in model.j_regressor.iter().enumerate() {
        let dense = &jr.data[j * n..(j + 1) * n];
        assert_eq!(row.len(), dense.iter().filter(|&&x| x != 0.0).count());
        for &(v, w) in row {
            assert_eq!(dense[v as usize], w);
        }
    }
}

#[test]
fn smplh_npz_loads_all_joints_and_body_part() {
    let m = load("synth_smplh.npz");
    assert_eq!(m.num_joints(), 52);
    assert_eq!(m.num_betas, 16);
    assert_eq!(m.num_pose_features(), 459);
    let body = m.body_part(22).unwrap();
    assert_eq!(body.num_joints(), 22);
    assert_eq!(body.num_pose_features(), 189);
    body.validate().unwrap();
    // Fingers at rest: the body part poses exactly like the full model with zero finger angles.
    let pose_body = common::noise(66, 3, 0.4);
    let mut pose_full = pose_body.clone();
    pose_full.resize(156, 0.0);
    let betas = common::noise(16, 4, 1.0);
    let a = m
        .forward(
            &BodyParams::new(betas.to_vec(), pose_full.to_vec(), DVec3::ZERO),
            bodykit_smpl::Skinning::Lbs,
        )
        .unwrap();
    let b = body
        .forward(
            &BodyParams::new(betas.to_vec(), pose_body.to_vec(), DVec3::ZERO),
            bodykit_smpl::Skinning::Lbs,
        )
        .unwrap();
    assert!(common::max_dist(&a.vertices, &b.vertices) < 1e-12);
}

#[test]
fn npz_writer_round_trips() {
    let model = load("synth_py2.pkl");
    let (_dir, out) = tmp("model.npz");
    model.save_npz(&out).unwrap();
    let back = Model::load(out.to_str().unwrap()).unwrap();
    same_data(&model, &back, "back");
    assert_eq!(back.joint_names, model.joint_names);
    assert_eq!(back.gender, model.gender);
}

#[test]
fn gender_comes_from_file_name() {
    assert_eq!(
        bodykit_smpl::layout::gender_from_name("basicModel_f_lbs_10_207_0_v1.0.0.pkl"),
        Gender::Female
    );
    assert_eq!(
        bodykit_smpl::layout::gender_from_name("basicmodel_m_lbs_10_207_0_v1.1.0.pkl"),
        Gender::Male
    );
    assert_eq!(
        bodykit_smpl::layout::gender_from_name("basicmodel_neutral_lbs_10_207_0_v1.1.0.pkl"),
        Gender::Neutral
    );
    assert_eq!(
        bodykit_smpl::layout::gender_from_name("smplh/female/model.npz"),
        Gender::Female
    );
}

/// A path `name` in a fresh directory that is removed when the guard drops.
fn tmp(name: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    (dir, path)
}

#[test]
fn truncated_pickle_is_a_format_error_naming_the_file() {
    let bytes = std::fs::read(fixture("synth_py2.pkl")).unwrap();
    let (_dir, path) = tmp("truncated.pkl");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = Model::load(path.to_str().unwrap()).unwrap_err();
    assert!(matches!(err, SmplError::Format { .. }), "{err}");
    assert!(err.to_string().contains("truncated.pkl"), "{err}");
}

#[test]
fn pickle_with_a_foreign_global_is_refused() {
    // What `pickle.dumps(os.system, 2)`-style payloads look like: a global call.
    let payload = b"\x80\x02cposix\nsystem\nq\x00X\x02\x00\x00\x00lsq\x01\x85q\x02Rq\x03.";
    let (_dir, path) = tmp("evil.pkl");
    std::fs::write(&path, payload).unwrap();
    let err = Model::load(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(err.contains("refusing global `posix.system`"), "{err}");
}

#[test]
fn pickle_array_with_wrong_byte_count_is_rejected() {
    // Drop the last vertex coordinate from the bytes of v_template (a BINSTRING of N·3·8 bytes)
    // and fix its length prefix: a well-formed pickle whose data no longer matches its shape.
    let n = load("synth_py2.pkl").num_vertices() as u32;
    let mut bytes = std::fs::read(fixture("synth_py2.pkl")).unwrap();
    let mut prefix = vec![b'T'];
    prefix.extend_from_slice(&(24 * n).to_le_bytes());
    let pos = bytes
        .windows(5)
        .position(|w| w == prefix.as_slice())
        .expect("v_template bytes");
    bytes[pos + 1..pos + 5].copy_from_slice(&(24 * n - 8).to_le_bytes());
    let data_end = pos + 5 + 24 * n as usize;
    bytes.drain(data_end - 8..data_end);
    let (_dir, path) = tmp("short_array.pkl");
    std::fs::write(&path, &bytes).unwrap();
    let err = Model::load(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(
        err.contains("short_array.pkl") && err.contains("`v_template`"),
        "{err}"
    );
    assert!(
        err.contains(&format!("({n}, 3)"))
            && err.contains(&format!("needs {} bytes, found {}", 24 * n, 24 * n - 8)),
        "{err}"
    );
}

#[test]
fn corrupt_npz_is_a_format_error() {
    let (_dir, path) = tmp("garbage.npz");
    std::fs::write(&path, b"PK\x03\x04 this is not a zip").unwrap();
    let err = Model::load(path.to_str().unwrap()).unwrap_err();
    assert!(
        matches!(err, SmplError::File(bodykit_io::Error::Format { .. })),
        "{err}"
    );
}

#[test]
fn missing_key_and_wrong_shape_name_key_and_shapes() {
    let vt = vec![0f32; 30];
    let (_dir, path) = tmp("missing.npz");
    write_f32_npz(&path, &[("v_template", &[10, 3], &vt)]).unwrap();
    let err = Model::load(path.to_str().unwrap()).unwrap_err();
    assert!(
        matches!(&err, SmplError::File(bodykit_io::Error::MissingKey { key, .. }) if key == "kintree_table"),
        "{err}"
    );

    let kt: Vec<f32> = vec![-1.0, 0.0, 1.0];
    let kt = [kt, vec![0.0, 1.0, 2.0]].concat();
    let (_dir, path) = tmp("wrong_shape.npz");
    write_f32_npz(
        &path,
        &[
            ("v_template", &[10, 3], &vt),
            ("kintree_table", &[2, 3], &kt),
            ("f", &[1, 3], &[0.0, 1.0, 2.0]),
            ("shapedirs", &[10, 3, 2], &vec![0f32; 60]),
            ("posedirs", &[10, 3, 17], &vec![0f32; 510]),
        ],
    )
    .unwrap();
    let err = Model::load(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(
        err.contains("wrong_shape.npz") && err.contains("`posedirs`"),
        "{err}"
    );
    assert!(
        err.contains("(10, 3, 17)") && err.contains("(10, 3, 18)"),
        "{err}"
    );
}

#[test]
fn validate_names_field_and_sizes() {
    let mut m = load("synth_py2.pkl");
    m.weights.pop();
    let err = m.validate().unwrap_err().to_string();
    assert!(err.contains("`weights`"), "{err}");
    let mut m = load("synth_py2.pkl");
    m.weights[0] = f64::NAN;
    assert!(m.validate().unwrap_err().to_string().contains("NaN"));
    let mut m = load("synth_py2.pkl");
    m.parents[5] = Some(7);
    assert!(m
        .validate()
        .unwrap_err()
        .to_string()
        .contains("kintree_table"));
}

/// `Model::save` picks the format by extension: npz and pkl hold the same model, the compact
/// `.bkm` (f16 blend shapes, relative error ≤ 2⁻¹¹) poses the same body to 0.1 mm, and an
/// unknown extension names the path.
#[test]
fn save_picks_the_format_by_extension() {
    let model = load("synth_py2.pkl");
    let dir = tempfile::tempdir().unwrap();
    for ext in ["npz", "pkl"] {
        let path = dir.path().join(format!("m.{ext}"));
        model.save(&path).unwrap();
        same_data(&model, &Model::load_file(&path).unwrap(), ext);
    }
    let path = dir.path().join("m.BKM");
    model.save(&path).unwrap();
    let compact = Model::load_file(&path).unwrap();
    let betas = common::noise(model.num_betas, 3, 2.0);
    let pose = common::noise(3 * model.num_joints(), 4, 0.5);
    let pose_of = |m: &Model| {
        m.forward(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::new(0.1, 0.2, 0.3)),
            Skinning::Lbs,
        )
        .unwrap()
    };
    let gap = common::max_dist(&pose_of(&model).vertices, &pose_of(&compact).vertices);
    assert!(
        gap < 1e-4,
        "bkm poses {gap} m away from the model it stores"
    );

    let err = model
        .save(&dir.path().join("m.obj"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("m.obj") && err.contains(".bkm"), "{err}");
}

/// `first_betas(n)` poses as the full model with the later shape components at zero.
#[test]
fn first_betas_is_the_model_with_later_betas_zero() {
    let model = load("synth_py2.pkl");
    let n = model.num_betas / 2;
    let part = model.first_betas(n).unwrap();
    assert_eq!(part.num_betas, n);
    let betas = common::noise(n, 5, 2.0);
    let full: Vec<f64> = betas
        .iter()
        .copied()
        .chain(vec![0.0; model.num_betas - n])
        .collect();
    let pose = common::noise(3 * model.num_joints(), 6, 0.5);
    let a = model
        .forward(
            &BodyParams::new(full.to_vec(), pose.to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap();
    let b = part
        .forward(
            &BodyParams::new(betas.to_vec(), pose.to_vec(), DVec3::ZERO),
            Skinning::Lbs,
        )
        .unwrap();
    assert!(common::max_dist(&a.vertices, &b.vertices) < 1e-12);
    assert!(model.first_betas(model.num_betas + 1).is_err());
}
