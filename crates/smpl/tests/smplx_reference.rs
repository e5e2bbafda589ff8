//! bodykit against smplx (torch, f64) on the synthetic model: fixture from make_fixtures.py.

mod common;

use bodykit_io::array::Field;
use bodykit_io::npz::read_npz;
use bodykit_smpl::points::flat;
use bodykit_smpl::BodyParams;
use bodykit_smpl::{BatchModel, Skinning};
use glam::DVec3;

struct Reference {
    betas: Vec<f64>,
    poses: Vec<f64>,
    trans: Vec<f64>,
    vertices: Vec<f64>,
    joints: Vec<f64>,
    bodies: usize,
}

fn reference() -> Reference {
    let fields = read_npz(&common::fixture("smplx_ref.npz")).unwrap();
    let get = |k: &str| match fields.get(k) {
        Some(Field::Array(a)) => a.clone(),
        _ => panic!("smplx_ref.npz lacks {k}"),
    };
    let trans = get("trans");
    Reference {
        bodies: trans.shape[0],
        betas: get("betas").data,
        poses: get("poses").data,
        trans: trans.data,
        vertices: get("vertices").data,
        joints: get("joints").data,
    }
}

fn max_abs(a: impl Iterator<Item = f64>, b: &[f64]) -> f64 {
    a.zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn forward_f64_matches_smplx_to_1e6() {
    let model = common::synth();
    let r = reference();
    let (n, k) = (model.num_vertices(), model.num_joints());
    for b in 0..r.bodies {
        let t = DVec3::from_slice(&r.trans[3 * b..]);
        let out = model
            .forward(
                &BodyParams::new(
                    r.betas[10 * b..10 * b + 10].to_vec(),
                    r.poses[72 * b..72 * b + 72].to_vec(),
                    t,
                ),
                Skinning::Lbs,
            )
            .unwrap();
        let ev = max_abs(
            flat(&out.vertices).iter().copied(),
            &r.vertices[b * 3 * n..(b + 1) * 3 * n],
        );
        let ej = max_abs(
            flat(&out.joints).iter().copied(),
            &r.joints[b * 3 * k..(b + 1) * 3 * k],
        );
        assert!(
            ev < 1e-6 && ej < 1e-6,
            "body {b}: vertex error {ev}, joint error {ej}"
        );
    }
}

#[test]
fn batched_f64_and_f32_match_smplx() {
    let model = common::synth();
    let r = reference();
    let f64_out = BatchModel::<f64>::new(&model)
        .forward(&r.betas, 10, &r.poses, &r.trans, Skinning::Lbs)
        .unwrap();
    let e = max_abs(f64_out.vertices.iter().copied(), &r.vertices);
    assert!(e < 1e-6, "f64 batch vertex error {e}");
    assert!(max_abs(f64_out.joints.iter().copied(), &r.joints) < 1e-6);
    let f32_out = BatchModel::<f32>::new(&model)
        .forward(&r.betas, 10, &r.poses, &r.trans, Skinning::Lbs)
        .unwrap();
    let e = max_abs(f32_out.vertices.iter().map(|&x| x as f64), &r.vertices);
    assert!(e < 1e-4, "f32 batch vertex error {e}");
    assert!(max_abs(f32_out.joints.iter().map(|&x| x as f64), &r.joints) < 1e-4);
}
