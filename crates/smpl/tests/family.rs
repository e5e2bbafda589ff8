//! SMPL+H and SMPL-X in each official layout against smplx (torch, f64): fixtures from
//! crates/smpl/scripts/family_fixtures.py, every keyword combination it ran.

mod common;

use std::collections::HashMap;

use bodykit_io::array::{Array, Field};
use bodykit_io::npz::read_npz;
use bodykit_smpl::family::HAND_DIM;
use bodykit_smpl::family_params::keyword_jacobian;
use bodykit_smpl::layout::model_from_fields;
use bodykit_smpl::points::flat;
use bodykit_smpl::{BatchModel, FamilyParams, HandOptions, Model, ModelType, Skinning, SmplError};
use glam::DVec3;

/// Each model file and the reference its cases are in (the pkl and npz of a layout hold the
/// same model).
const FILES: [(&str, &str); 5] = [
    ("smplh.pkl", "smplh_ref.npz"),
    ("smplh_amass.npz", "smplh_amass_ref.npz"),
    ("smplx_v1.npz", "smplx_v1_ref.npz"),
    ("smplx_v1.pkl", "smplx_v1_ref.npz"),
    ("smplx_2020.npz", "smplx_2020_ref.npz"),
];

fn model(name: &str) -> Model {
    let path = common::fixture(&format!("family/{name}"));
    Model::load(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// One smplx call: its constructor options, the bodies' keywords and smplx's outputs.
struct Case {
    hands: HandOptions,
    bodies: Vec<FamilyParams>,
    vertices: Vec<f64>,
    joints: Vec<f64>,
    landmarks: Option<Vec<f64>>,
}

fn cases(reference: &str) -> Vec<Case> {
    let fields = read_npz(&common::fixture(&format!("family/{reference}"))).unwrap();
    let get = |key: &str| match fields.get(key) {
        Some(Field::Array(a)) => Some(a.clone()),
        _ => None,
    };
    (0..)
        .map_while(|i| {
            let options = get(&format!("{i}_options"))?.data;
            let key = |name: &str| get(&format!("{i}_{name}"));
            let rows = |name: &str, b: usize| -> Vec<f64> {
                key(name).map_or_else(Vec::new, |a: Array| {
                    let w = a.data.len() / a.shape[0];
                    a.data[b * w..(b + 1) * w].to_vec()
                })
            };
            let bodies = (0..key("transl").unwrap().shape[0])
                .map(|b| FamilyParams {
                    betas: rows("betas", b),
                    global_orient: rows("global_orient", b),
                    body_pose: rows("body_pose", b),
                    left_hand_pose: rows("left_hand_pose", b),
                    right_hand_pose: rows("right_hand_pose", b),
                    jaw_pose: rows("jaw_pose", b),
                    leye_pose: rows("leye_pose", b),
                    reye_pose: rows("reye_pose", b),
                    expression: rows("expression", b),
                    transl: DVec3::from_slice(&rows("transl", b)),
                })
                .collect();
            Some(Case {
                hands: HandOptions {
                    use_pca: options[0] != 0.0,
                    num_pca_comps: options[1] as usize,
                    flat_hand_mean: options[2] != 0.0,
                },
                bodies,
                vertices: key("vertices").unwrap().data,
                joints: key("joints").unwrap().data,
                landmarks: key("landmarks").map(|a| a.data),
            })
        })
        .collect()
}

fn max_abs(a: impl Iterator<Item = f64>, b: &[f64]) -> f64 {
    a.zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn every_layout_loads_as_its_type_with_its_family_data() {
    let h = model("smplh.pkl");
    assert_eq!(h.model_type(), ModelType::SmplH);
    assert_eq!(
        (h.num_joints(), h.num_betas, h.num_shape_betas()),
        (52, 16, 16)
    );
    let hands = h.family.hands.as_ref().expect("MANO's file has hand PCA");
    assert_eq!(hands[0].num_components(), 45);
    let amass = model("smplh_amass.npz");
    assert_eq!(amass.model_type(), ModelType::SmplH);
    assert!(amass.family.hands.is_none());
    common::same_data(&h, &amass, "the AMASS npz of the same model");
    for (name, columns, expression) in [
        ("smplx_v1.npz", 20, 10),
        ("smplx_v1.pkl", 20, 10),
        ("smplx_2020.npz", 400, 100),
    ] {
        let x = model(name);
        assert_eq!(x.model_type(), ModelType::SmplX, "{name}");
        assert_eq!(x.num_joints(), 55, "{name}");
        assert_eq!(
            (x.num_betas, x.family.num_expression),
            (columns, expression),
            "{name}"
        );
        let lmk = x.family.landmarks.as_ref().expect("landmarks");
        assert_eq!(
            (lmk.faces_idx.len(), lmk.dynamic_shape),
            (8, (4, 3)),
            "{name}"
        );
        let tc = x.family.tex_coords.as_ref().expect("vt/ft");
        assert_eq!(tc.ft.len(), x.faces.len(), "{name}");
    }
    assert_eq!(
        model("smplx_v1.npz").family,
        model("smplx_v1.pkl").family,
        "pkl and npz of one model"
    );
}

#[test]
fn npz_and_pkl_round_trips_keep_the_family_data() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["smplh.pkl", "smplx_2020.npz", "smplx_v1.pkl"] {
        let m = model(name);
        for out in ["m.npz", "m.pkl"] {
            let path = dir.path().join(out);
            m.save(&path).unwrap();
            let back = Model::load_file(&path).unwrap();
            common::same_data(&m, &back, &format!("{name} as {out}"));
            assert_eq!(m.family, back.family, "{name} as {out}");
        }
    }
    let err = model("smplh.pkl")
        .save(&dir.path().join("m.bkm"))
        .unwrap_err();
    assert!(err.to_string().contains("`family`"), "{err}");
}

#[test]
fn forward_matches_smplx_for_every_layout_and_keyword() {
    for (file, reference) in FILES {
        let m = model(file);
        let (n, k) = (m.num_vertices(), m.num_joints());
        for (c, case) in cases(reference).iter().enumerate() {
            for (b, body) in case.bodies.iter().enumerate() {
                let params = body.body_params(&m, &case.hands).unwrap();
                let out = m.forward(&params, Skinning::Lbs).unwrap();
                let ev = max_abs(
                    flat(&out.vertices).iter().copied(),
                    &case.vertices[b * 3 * n..(b + 1) * 3 * n],
                );
                let ej = max_abs(
                    flat(&out.joints).iter().copied(),
                    &case.joints[b * 3 * k..(b + 1) * 3 * k],
                );
                assert!(
                    ev < 1e-6 && ej < 1e-6,
                    "{file} case {c} body {b} ({:?}): vertex error {ev}, joint error {ej}",
                    case.hands
                );
                if let Some(expected) = &case.landmarks {
                    let lmk = m.family.landmarks.as_ref().unwrap();
                    let l = lmk.faces_idx.len();
                    let points = lmk.points(&m.faces, &out.vertices);
                    let el = max_abs(
                        flat(&points).iter().copied(),
                        &expected[b * 3 * l..(b + 1) * 3 * l],
                    );
                    assert!(el < 1e-6, "{file} case {c} body {b}: landmark error {el}");
                }
            }
        }
    }
}

/// The bodies of a case as the batched evaluator's (B, …) arrays.
fn stacked(m: &Model, case: &Case) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut betas, mut poses, mut trans) = (Vec::new(), Vec::new(), Vec::new());
    for body in &case.bodies {
        let p = body.body_params(m, &case.hands).unwrap();
        betas.extend_from_slice(&p.betas);
        poses.extend_from_slice(&p.pose);
        trans.extend_from_slice(&p.trans.to_array());
    }
    (betas, poses, trans)
}

#[test]
fn batched_forward_matches_smplx_in_f64_and_f32() {
    for (file, reference) in FILES {
        let m = model(file);
        for (c, case) in cases(reference).iter().enumerate() {
            let (betas, poses, trans) = stacked(&m, case);
            let f64_out = BatchModel::<f64>::new(&m)
                .forward(&betas, m.num_betas, &poses, &trans, Skinning::Lbs)
                .unwrap();
            let e = max_abs(f64_out.vertices.iter().copied(), &case.vertices)
                .max(max_abs(f64_out.joints.iter().copied(), &case.joints));
            assert!(e < 1e-6, "{file} case {c}: f64 batch error {e}");
            let f32_out = BatchModel::<f32>::new(&m)
                .forward(&betas, m.num_betas, &poses, &trans, Skinning::Lbs)
                .unwrap();
            let e = max_abs(f32_out.vertices.iter().map(|&x| x as f64), &case.vertices);
            assert!(e < 1e-4, "{file} case {c}: f32 batch error {e}");
        }
    }
}

#[test]
fn dqbs_forward_equals_batched_dqbs_for_each_type() {
    for (file, reference) in [FILES[0], FILES[4]] {
        let m = model(file);
        let case = &cases(reference)[0];
        let (betas, poses, trans) = stacked(&m, case);
        let batch = BatchModel::<f64>::new(&m)
            .forward(&betas, m.num_betas, &poses, &trans, Skinning::Dqbs)
            .unwrap();
        let n = m.num_vertices();
        for (b, body) in case.bodies.iter().enumerate() {
            let p = body.body_params(&m, &case.hands).unwrap();
            let dq = m.forward(&p, Skinning::Dqbs).unwrap();
            let lbs = m.forward(&p, Skinning::Lbs).unwrap();
            let e = max_abs(
                flat(&dq.vertices).iter().copied(),
                &batch.vertices[b * 3 * n..(b + 1) * 3 * n],
            );
            assert!(e < 1e-9, "{file} body {b}: DQBS single vs batch {e}");
            assert_eq!(
                dq.joints, lbs.joints,
                "{file}: skinning does not move joints"
            );
            assert_ne!(dq.vertices, lbs.vertices, "{file}: DQBS is not LBS");
        }
    }
}

/// The keyword vector [betas+expression | non-hand pose | left | right | transl] back into
/// keywords (the column order of [`keyword_jacobian`]).
fn keywords_from_vector(m: &Model, hands: &HandOptions, x: &[f64]) -> FamilyParams {
    let shape = m.num_shape_betas();
    let first = m.model_type().first_hand_joint().unwrap();
    let nb = m.num_betas;
    let dim = hands.hand_dim();
    let pose = &x[nb..nb + 3 * first];
    let hand = &x[nb + 3 * first..];
    let face = |j: usize| match m.model_type() {
        ModelType::SmplX => pose[3 * j..3 * j + 3].to_vec(),
        _ => Vec::new(),
    };
    FamilyParams {
        betas: x[..shape].to_vec(),
        expression: x[shape..nb].to_vec(),
        global_orient: pose[..3].to_vec(),
        body_pose: pose[3..66].to_vec(),
        jaw_pose: face(22),
        leye_pose: face(23),
        reye_pose: face(24),
        left_hand_pose: hand[..dim].to_vec(),
        right_hand_pose: hand[dim..2 * dim].to_vec(),
        transl: DVec3::from_slice(&hand[2 * dim..]),
    }
}

#[test]
fn keyword_jacobian_matches_finite_differences() {
    for (file, reference, c) in [
        ("smplx_v1.npz", "smplx_v1_ref.npz", 0),
        ("smplx_v1.npz", "smplx_v1_ref.npz", 1),
        ("smplh.pkl", "smplh_ref.npz", 0),
    ] {
        let m = model(file);
        let case = &cases(reference)[c];
        let hands = case.hands;
        let body = &case.bodies[0];
        let params = body.body_params(&m, &hands).unwrap();
        let (_, jac) = m.forward_jacobian(&params, None).unwrap();
        let rows = 3 * m.num_vertices();
        let kj = keyword_jacobian(&m, &hands, &jac, rows).unwrap();
        // the keyword vector of `body`
        let first = m.model_type().first_hand_joint().unwrap();
        let mut x = params.betas.to_vec();
        x.extend_from_slice(&params.pose[..3 * first]);
        let pad = |v: &[f64]| {
            let mut v = v.to_vec();
            v.resize(hands.hand_dim(), 0.0);
            v
        };
        x.extend(pad(&body.left_hand_pose));
        x.extend(pad(&body.right_hand_pose));
        x.extend_from_slice(&body.transl.to_array());
        let cols = x.len();
        assert_eq!(kj.len(), rows * cols, "{file}");
        let verts = |x: &[f64]| {
            let p = keywords_from_vector(&m, &hands, x)
                .body_params(&m, &hands)
                .unwrap();
            flat(&m.forward(&p, Skinning::Lbs).unwrap().vertices).to_vec()
        };
        assert!(
            max_abs(
                verts(&x).into_iter(),
                flat(&m.forward(&params, Skinning::Lbs).unwrap().vertices)
            ) < 1e-12
        );
        let h = 1e-6;
        let mut worst = 0.0f64;
        for col in 0..cols {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[col] += h;
            xm[col] -= h;
            let (vp, vm) = (verts(&xp), verts(&xm));
            for r in 0..rows {
                let fd = (vp[r] - vm[r]) / (2.0 * h);
                worst = worst.max((fd - kj[r * cols + col]).abs());
            }
        }
        assert!(
            worst < 1e-6,
            "{file} case {c}: Jacobian vs finite differences {worst}"
        );
    }
}

fn fields(name: &str) -> HashMap<String, Field> {
    read_npz(&common::fixture(&format!("family/{name}"))).unwrap()
}

fn names_key(err: SmplError, key: &str) {
    let text = err.to_string();
    assert!(
        text.contains(&format!("`{key}`")),
        "error names `{key}`: {text}"
    );
}

#[test]
fn bad_hand_options_and_keywords_are_errors_naming_them() {
    let h = model("smplh.pkl");
    let pca = |n| HandOptions {
        use_pca: true,
        num_pca_comps: n,
        flat_hand_mean: false,
    };
    let body = FamilyParams::default();
    names_key(body.body_params(&h, &pca(46)).unwrap_err(), "num_pca_comps");
    let amass = model("smplh_amass.npz");
    names_key(
        body.body_params(&amass, &pca(6)).unwrap_err(),
        "hands_componentsl",
    );
    names_key(
        body.body_params(&amass, &HandOptions::axis_angle(false))
            .unwrap_err(),
        "hands_meanl",
    );
    assert!(body
        .body_params(&amass, &HandOptions::axis_angle(true))
        .is_ok());
    let short = FamilyParams {
        left_hand_pose: vec![0.1; 5],
        ..FamilyParams::default()
    };
    names_key(
        short.body_params(&h, &pca(6)).unwrap_err(),
        "left_hand_pose",
    );
    let jaw = FamilyParams {
        jaw_pose: vec![0.1; 3],
        ..FamilyParams::default()
    };
    names_key(jaw.body_params(&h, &pca(6)).unwrap_err(), "jaw_pose");
    let x = model("smplx_v1.npz");
    let expr = FamilyParams {
        expression: vec![0.1; 11],
        ..FamilyParams::default()
    };
    names_key(expr.body_params(&x, &pca(6)).unwrap_err(), "expression");
    let body_pose = FamilyParams {
        body_pose: vec![0.0; 69],
        ..FamilyParams::default()
    };
    names_key(body_pose.body_params(&x, &pca(6)).unwrap_err(), "body_pose");
    assert_eq!(HAND_DIM, 45);
}

#[test]
fn files_whose_arrays_disagree_are_errors_naming_the_array() {
    // 52-joint weights with a 24-joint tree
    let mut f = fields("smplh_amass.npz");
    let Some(Field::Array(kt)) = f.get("kintree_table").cloned() else {
        panic!()
    };
    let k = kt.shape[1];
    let cut: Vec<f64> = kt.data[..24]
        .iter()
        .chain(&kt.data[k..k + 24])
        .copied()
        .collect();
    f.insert(
        "kintree_table".into(),
        Field::Array(Array {
            shape: vec![2, 24],
            data: cut,
        }),
    );
    let n = match f.get("v_template") {
        Some(Field::Array(a)) => a.shape[0],
        _ => panic!(),
    };
    f.insert(
        "posedirs".into(),
        Field::Array(Array {
            shape: vec![n, 3, 207],
            data: vec![0.0; n * 3 * 207],
        }),
    );
    names_key(model_from_fields(&f, "cut.npz").unwrap_err(), "weights");
    // a MANO hand model
    let mut f = fields("smplh_amass.npz");
    f.insert(
        "hands_components".into(),
        Field::Array(Array {
            shape: vec![45, 45],
            data: vec![0.0; 45 * 45],
        }),
    );
    names_key(
        model_from_fields(&f, "mano.npz").unwrap_err(),
        "hands_components",
    );
    // SMPL-X shapedirs that are neither v1.0 nor 2020
    let mut f = fields("smplx_v1.npz");
    let Some(Field::Array(sd)) = f.get("shapedirs").cloned() else {
        panic!()
    };
    let n = sd.shape[0];
    f.insert(
        "shapedirs".into(),
        Field::Array(Array {
            shape: vec![n, 3, 30],
            data: vec![0.0; n * 90],
        }),
    );
    names_key(model_from_fields(&f, "x.npz").unwrap_err(), "shapedirs");
    // one hand's mean missing
    let mut f = fields("smplx_v1.npz");
    f.remove("hands_meanr");
    let err = model_from_fields(&f, "x.npz").unwrap_err().to_string();
    assert!(err.contains("hands_meanr"), "{err}");
    // landmarks on faces the mesh lacks
    let mut f = fields("smplx_v1.npz");
    f.insert(
        "lmk_faces_idx".into(),
        Field::Array(Array {
            shape: vec![1],
            data: vec![1e6],
        }),
    );
    f.insert(
        "lmk_bary_coords".into(),
        Field::Array(Array {
            shape: vec![1, 3],
            data: vec![1.0, 0.0, 0.0],
        }),
    );
    names_key(model_from_fields(&f, "x.npz").unwrap_err(), "lmk_faces_idx");
    // hand PCA on a 24-joint tree (an SMPL file with SMPL+H's arrays)
    let mut f = fields("smplh_amass.npz");
    for key in ["hands_componentsl", "hands_meanl"] {
        f.insert(
            key.into(),
            Field::Array(Array {
                shape: vec![45],
                data: vec![0.0; 45],
            }),
        );
    }
    let mut s = read_npz(&common::fixture("synth_smplx.npz")).unwrap();
    s.extend(f.into_iter().filter(|(k, _)| k.starts_with("hands_")));
    names_key(
        model_from_fields(&s, "smpl.npz").unwrap_err(),
        "hands_componentsl",
    );
}

#[test]
fn amass_betas_never_spill_into_smplx_expression_columns() {
    let x = model("smplx_v1.npz");
    let fields = HashMap::from([
        (
            "poses".to_string(),
            Field::Array(Array {
                shape: vec![1, 165],
                data: vec![0.0; 165],
            }),
        ),
        (
            "betas".to_string(),
            Field::Array(Array {
                shape: vec![16],
                data: vec![1.0; 16],
            }),
        ),
    ]);
    let params = bodykit_smpl::Params::from_fields(&fields, "amass.npz").unwrap();
    assert_eq!(params.body(0, &x).unwrap().betas.len(), x.num_shape_betas());
}
