//! MoSh on the embedded default model: the cmu41 placement and a synthetic CMU-41 sequence.

use bodykit_mosh::energy::Placement;
use bodykit_mosh::markerset_default;
use bodykit_mosh::pipeline::{self, MoshOptions};
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_smpl::Model;

#[test]
fn default_model_synthetic_cmu41_is_recovered() {
    let model = Model::load("default").unwrap();
    let layout = markerset_default::place(&model).unwrap();
    assert_eq!(layout.len(), 41);
    let markers = layout.markers();
    let (labels, placements) = Placement::from_layout(&layout);
    // Left markers on the body's left (+x), right ones on the right.
    for m in &markers {
        let x = model.v_template[m.vertex as usize][0];
        if m.label.starts_with('L') {
            assert!(x > 0.0, "{} at x = {x}", m.label);
        }
        if m.label.starts_with('R') && m.label != "RBAC" {
            assert!(x < 0.0, "{} at x = {x}", m.label);
        }
    }
    let prior = PosePrior::for_joints(model.num_joints());
    let opts = SynthOptions {
        num_frames: 60,
        amplitude: 0.5,
        ..SynthOptions::default()
    };
    let seq = synth::generate(&model, &labels, &placements, &prior, &opts).unwrap();
    let result = pipeline::run(&model, &seq.data, None, &prior, &MoshOptions::default()).unwrap();
    let shape = synth::shape_v2v(&model, &result.shape.betas, &seq.betas);
    let zero = synth::shape_v2v(&model, &vec![0.0; model.num_betas], &seq.betas);
    let sim: Vec<_> = result
        .fits
        .iter()
        .map(|f| f.as_ref().unwrap().simulated.clone())
        .collect();
    let observed = pipeline::marker_errors(&sim, &seq.data.frames).1.unwrap();
    eprintln!("default model: shape v2v {shape} m (mean shape {zero} m), observed {observed} m, stage I {:.2} s, stage II {:.2} s / {} frames", result.stage1_s, result.stage2_s, result.fits.len());
    assert!(
        shape < 0.5 * zero,
        "shape v2v {shape} m (mean shape {zero} m)"
    );
}
