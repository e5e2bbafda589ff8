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
    let shape = bodykit_smpl::metrics::shape_v2v(&model, &result.shape.betas, &seq.betas);
    let zero = bodykit_smpl::metrics::shape_v2v(
        &model,
        &bodykit_smpl::Betas::zeros(model.num_betas),
        &seq.betas,
    );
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

/// The generator's true markers keep their skin distance after the placement error: each lies
/// `distance` from the nearest point of the true rest surface, and moved from its Eq 3.1
/// placement by up to the error along each tangent axis (the default model: a closed skin).
#[test]
fn synthetic_markers_sit_at_their_skin_distance() {
    let model = Model::load("default").unwrap();
    let (labels, placements) = Placement::from_layout(&markerset_default::place(&model).unwrap());
    let prior = PosePrior::for_joints(model.num_joints());
    let opts = SynthOptions {
        num_frames: 2,
        ..SynthOptions::default()
    };
    let seq = synth::generate(&model, &labels, &placements, &prior, &opts).unwrap();
    let body = bodykit_mosh::body::Body::new(&model);
    let rest = |v: u32| body.rest_vertex(&seq.betas, v);
    let initial = bodykit_mosh::stage1::initial_markers(&body, &seq.betas, &placements);
    let mut moved = 0.0f64;
    for ((m, p), m0) in seq.latent.iter().zip(&placements).zip(&initial) {
        let skin = model
            .faces
            .iter()
            .map(|f| bodykit_mosh::surface::closest_point(*m, f.map(rest)).distance)
            .fold(f64::INFINITY, f64::min);
        assert!(
            (skin - p.distance).abs() < 1e-4,
            "marker {m:?}: {skin} m from the skin, placed at {} m",
            p.distance
        );
        moved = moved.max(m.distance(*m0));
    }
    assert!(
        moved > 0.3 * opts.placement_error && moved < 2.0 * opts.placement_error,
        "largest placement error {moved} m"
    );
}
