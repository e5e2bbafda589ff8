//! The real-chumpy SMPL pickles (fixtures/chumpy, Python 3 and Python 2 forms) load, and the
//! f64 LBS forward pass reproduces the published formula's outputs chumpy computed for them.

mod common;

use bodykit_io::array::{Array, Field};
use bodykit_io::npz::read_npz;
use bodykit_smpl::points::flat;
use bodykit_smpl::BodyParams;
use bodykit_smpl::{Model, Skinning};
use common::fixture;
use glam::DVec3;

fn expected() -> impl Fn(&str) -> Array {
    let fields = read_npz(&fixture("chumpy/smpl_tiny_expected.npz")).unwrap();
    move |k| match fields.get(k) {
        Some(Field::Array(a)) => a.clone(),
        _ => panic!("smpl_tiny_expected.npz lacks {k}"),
    }
}

fn max_abs(a: impl Iterator<Item = f64>, b: &[f64]) -> f64 {
    a.zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn forward_matches_chumpy(name: &str) {
    let model = Model::load(fixture(name).to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        (model.num_vertices(), model.num_joints(), model.num_betas),
        (600, 24, 10)
    );
    let get = expected();
    let (betas, poses, trans) = (get("betas"), get("poses"), get("trans"));
    let (vertices, joints) = (get("vertices"), get("joints"));
    assert_eq!(betas.shape, [6, 10]);
    let (n, k) = (600, 24);
    let mut worst = 0.0f64;
    for b in 0..6 {
        let out = model
            .forward(
                &BodyParams::new(
                    betas.data[10 * b..10 * b + 10].to_vec(),
                    poses.data[72 * b..72 * b + 72].to_vec(),
                    DVec3::from_slice(&trans.data[3 * b..]),
                ),
                Skinning::Lbs,
            )
            .unwrap();
        let ev = max_abs(
            flat(&out.vertices).iter().copied(),
            &vertices.data[b * 3 * n..(b + 1) * 3 * n],
        );
        let ej = max_abs(
            flat(&out.joints).iter().copied(),
            &joints.data[b * 3 * k..(b + 1) * 3 * k],
        );
        assert!(ev < 1e-9 && ej < 1e-9, "{name} body {b}: {ev:e} / {ej:e} m");
        worst = worst.max(ev).max(ej);
    }
    println!("{name}: max |bodykit - chumpy| {worst:e} m over 6 bodies");
}

#[test]
fn python3_chumpy_pickle_forward_matches_chumpy_to_1e9() {
    forward_matches_chumpy("chumpy/smpl_tiny_py3.pkl");
}

#[test]
fn python2_chumpy_pickle_forward_matches_chumpy_to_1e9() {
    forward_matches_chumpy("chumpy/smpl_tiny_py2.pkl");
}

#[test]
fn both_forms_hold_the_same_model() {
    let load = |n: &str| bodykit_smpl::pickle::read_pickle(&fixture(n)).unwrap();
    let (py2, py3) = (
        load("chumpy/smpl_tiny_py2.pkl"),
        load("chumpy/smpl_tiny_py3.pkl"),
    );
    assert_eq!(py2, py3);
    for key in [
        "v_template",
        "shapedirs",
        "posedirs",
        "weights",
        "J",
        "J_regressor",
    ] {
        assert!(py3.contains_key(key), "{key}");
    }
    assert_eq!(py3["bs_style"], Field::Text(vec!["lbs".into()]));
}
