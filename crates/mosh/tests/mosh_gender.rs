//! `--gender auto` (Sec 3.8.3): the classifier on neutral-model β separates the default
//! female and male shape spaces, and names the gender of bodies MoSh'd with the neutral model.

use bodykit_mosh::energy::Placement;
use bodykit_mosh::gender::GenderClassifier;
use bodykit_mosh::markerset_default;
use bodykit_mosh::pipeline::{self, MoshOptions};
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_smpl::{Gender, Model};

fn models() -> (Model, Model, Model) {
    let load = |name| Model::load(name).unwrap();
    (
        load("default"),
        load("default-female"),
        load("default-male"),
    )
}

#[test]
fn classifier_separates_held_out_samples_of_each_shape_space() {
    let (neutral, female, male) = models();
    let c = GenderClassifier::train(&neutral, &female, &male, 2000, 0).unwrap();
    for (model, truth) in [(&female, Gender::Female), (&male, Gender::Male)] {
        let acc = c.accuracy(&neutral, model, truth, 400, 99).unwrap();
        eprintln!("{truth:?}: held-out accuracy {acc:.3}");
        assert!(acc >= 0.9, "{truth:?}: accuracy {acc}");
    }
}

/// Markers simulated on a gendered body, fitted with the neutral model: the fitted β
/// classify as the body's gender.
#[test]
fn bodies_moshed_with_the_neutral_model_are_classified_by_gender() {
    let (neutral, female, male) = models();
    let c = GenderClassifier::train(&neutral, &female, &male, 2000, 0).unwrap();
    let prior = PosePrior::for_joints(neutral.num_joints());
    for (model, truth, seed) in [(&female, Gender::Female, 5), (&male, Gender::Male, 6)] {
        let (labels, placements) =
            Placement::from_layout(&markerset_default::place(model).unwrap());
        let opts = SynthOptions {
            num_frames: 24,
            amplitude: 0.5,
            seed,
            ..SynthOptions::default()
        };
        let seq = synth::generate(model, &labels, &placements, &prior, &opts).unwrap();
        let fit =
            pipeline::run(&neutral, &seq.data, None, &prior, &MoshOptions::default()).unwrap();
        let score = c.score(&fit.shape.betas);
        eprintln!("{truth:?} body (seed {seed}): neutral-fit score {score:.2} (positive: male)");
        assert_eq!(c.predict(&fit.shape.betas), truth, "score {score}");
    }
}
