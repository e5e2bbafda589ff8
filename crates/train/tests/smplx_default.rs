//! The embedded default models against smplx (torch, f64): `scripts/check_smplx.py --write-fixture`
//! converted each with `bodykit model convert`, loaded it into smplx.SMPL and posed it at fixed random
//! betas, poses and translations; bodykit's f64 forward pass must give the same joints and vertices.

use bodykit_io::array::Field;
use bodykit_io::npz::read_npz;
use bodykit_smpl::BodyParams;
use bodykit_smpl::{Model, Skinning};
use std::collections::HashMap;

fn fixture() -> HashMap<String, Field> {
    read_npz(&bodykit_testdata::test_data("train/smplx_default.npz")).unwrap()
}

fn get(fields: &HashMap<String, Field>, key: &str) -> (Vec<usize>, Vec<f64>) {
    match fields.get(key) {
        Some(Field::Array(a)) => (a.shape.clone(), a.data.clone()),
        _ => panic!("smplx_default.npz lacks {key}"),
    }
}

#[test]
fn default_models_match_smplx_to_1e6_m() {
    let fields = fixture();
    let step = get(&fields, "vertex_step").1[0] as usize;
    for name in ["default", "default-female", "default-male"] {
        let model = Model::load(name).unwrap();
        let key = name.replace('-', "_");
        let (shape, betas) = get(&fields, &format!("{key}_betas"));
        let (bodies, nb) = (shape[0], shape[1]);
        assert_eq!(
            nb, model.num_betas,
            "{name}: fixture is stale, rerun check_smplx.py"
        );
        let poses = get(&fields, &format!("{key}_poses")).1;
        let trans = get(&fields, &format!("{key}_trans")).1;
        let joints = get(&fields, &format!("{key}_joints")).1;
        let (vshape, verts) = get(&fields, &format!("{key}_vertices"));
        let (n, k) = (vshape[1], model.num_joints());
        assert_eq!(n, model.num_vertices().div_ceil(step));
        let (mut dv, mut dj) = (0.0f64, 0.0f64);
        for b in 0..bodies {
            let out = model
                .forward(
                    &BodyParams::new(
                        (betas[b * nb..(b + 1) * nb]).to_vec(),
                        (poses[b * 3 * k..(b + 1) * 3 * k]).to_vec(),
                        glam::DVec3::from_slice(&trans[3 * b..]),
                    ),
                    Skinning::Lbs,
                )
                .unwrap();
            for (i, v) in out.vertices.iter().step_by(step).enumerate() {
                for c in 0..3 {
                    dv = dv.max((v[c] - verts[(b * n + i) * 3 + c]).abs());
                }
            }
            for (j, p) in out.joints.iter().enumerate() {
                for c in 0..3 {
                    dj = dj.max((p[c] - joints[(b * k + j) * 3 + c]).abs());
                }
            }
        }
        eprintln!("{name}: bodykit f64 vs smplx f64: max |dv| {dv:.2e} m, |dj| {dj:.2e} m");
        assert!(
            dv < 1e-6 && dj < 1e-6,
            "{name}: max |dv| {dv:e} m, |dj| {dj:e} m"
        );
    }
}
