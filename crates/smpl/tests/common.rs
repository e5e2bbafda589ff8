//! Shared helpers of the integration tests: fixture paths and loading.
#![allow(dead_code)]

use bodykit_autodiff::random::SplitMix64;
use glam::DVec3;
use std::path::PathBuf;

pub fn fixture(name: &str) -> PathBuf {
    bodykit_testdata::test_data(&format!("smpl/{name}"))
}

pub fn synth() -> bodykit_smpl::Model {
    bodykit_smpl::Model::load(fixture("synth_py2.pkl").to_str().unwrap()).expect("fixture loads")
}

/// Asserts that two models hold the same data (template, faces, blend shapes, skin, tree,
/// regressor); `what` names `b` in a failure.
pub fn same_data(a: &bodykit_smpl::Model, b: &bodykit_smpl::Model, what: &str) {
    assert_eq!(a.v_template, b.v_template, "{what}");
    assert_eq!(a.faces, b.faces, "{what}");
    assert_eq!(a.shapedirs, b.shapedirs, "{what}");
    assert_eq!(a.posedirs, b.posedirs, "{what}");
    assert_eq!(a.weights, b.weights, "{what}");
    assert_eq!(a.parents, b.parents, "{what}");
    assert_eq!(a.num_betas, b.num_betas, "{what}");
    assert_eq!(a.j_regressor, b.j_regressor, "{what}");
}

/// A deterministic pseudo-random vector in [-scale, scale).
pub fn noise(len: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed);
    (0..len).map(|_| rng.range(-scale, scale)).collect()
}

pub fn max_dist(a: &[DVec3], b: &[DVec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max)
}
