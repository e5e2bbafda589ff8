//! MoSh recovers a known body: shape, poses and markers of a synthetic sequence on the toy
//! model (markers 9.5 mm off the skin, ±1 cm placement error, 1 mm noise, 2 % missing).

mod common;

use bodykit_mosh::pipeline::{self, MoshOptions};
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::synth::{self, SynthOptions};

#[test]
fn synthetic_sequence_is_recovered() {
    let model = common::toy_model();
    let (labels, placements) = common::toy_markers(&model);
    let prior = PosePrior::generic(model.num_joints());
    let opts = SynthOptions {
        num_frames: 60,
        amplitude: 0.5,
        ..SynthOptions::default()
    };
    let seq = synth::generate(&model, &labels, &placements, &prior, &opts).unwrap();
    let result = pipeline::run(&model, &seq.data, None, &prior, &MoshOptions::default()).unwrap();

    eprintln!(
        "stage I {:.2} s, stage II {:.3} s for {} frames",
        result.stage1_s,
        result.stage2_s,
        result.fits.len()
    );
    let shape = bodykit_smpl::metrics::shape_v2v(&model, &result.shape.betas, &seq.betas);
    let zero = bodykit_smpl::metrics::shape_v2v(
        &model,
        &bodykit_smpl::Betas::zeros(model.num_betas),
        &seq.betas,
    );
    assert!(
        shape < 0.3 * zero,
        "shape v2v {shape} m (mean shape: {zero} m)"
    );
    eprintln!("shape v2v {shape} m (mean shape {zero} m)");

    let mut v2v = 0.0;
    for (t, fit) in result.fits.iter().enumerate() {
        let fit = fit.as_ref().expect("no frame is all-missing");
        v2v += bodykit_smpl::metrics::posed_v2v(&model, &result.frame_body(fit), &seq.body(t))
            .unwrap();
    }
    v2v /= result.fits.len() as f64;
    eprintln!("per-frame v2v {v2v} m");
    assert!(v2v < 0.02, "per-frame v2v {v2v} m");

    let sim: Vec<_> = result
        .fits
        .iter()
        .map(|f| f.as_ref().unwrap().simulated.clone())
        .collect();
    let (_, observed) = pipeline::marker_errors(&sim, &seq.data.frames);
    let observed = observed.unwrap();
    eprintln!("observed marker error {observed} m");
    assert!(observed < 0.01, "observed marker error {observed} m");
}
