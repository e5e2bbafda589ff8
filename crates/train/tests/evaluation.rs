//! Evaluation (thesis Sec 5.5.1) of a truth model on registrations it generated: fits reach the
//! noise floor with all coefficients, errors fall with more coefficients, and pose blend shapes
//! matter for pose generalisation.

use bodykit_smpl::Model;
use bodykit_train::evaluation::{self, EvalOptions};
use bodykit_train::ground_truth::{self, DataSettings, TruthSettings};
use bodykit_train::Registrations;
use std::ops::ControlFlow;

fn go(_: &str, _: usize, _: usize) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

#[test]
fn truth_model_generalises_to_its_own_registrations() {
    let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
    let settings = TruthSettings {
        vertices: Some(1000),
        corrective_mean: 0.01,
        ..TruthSettings::default()
    };
    let truth = ground_truth::truth_model(&base, &settings).unwrap();
    let data = ground_truth::generate(
        &truth,
        &DataSettings {
            pose_scale: 0.5,
            ..DataSettings::multi_pose(3, 3, 21)
        },
    )
    .unwrap();
    let n = truth.num_vertices();
    let clean = Registrations::new(
        data.clean.clone(),
        data.registrations.subject.clone(),
        n,
        "clean",
    )
    .unwrap();
    let k = truth.num_betas;
    let opts = EvalOptions {
        components: Some(vec![0, 2, k]),
        ..EvalOptions::default()
    };
    let on_clean = evaluation::evaluate(&truth, &clean, &opts, &go).unwrap();
    let on_noisy = evaluation::evaluate(&truth, &data.registrations, &opts, &go).unwrap();
    let lbs = Model {
        posedirs: vec![0.0; truth.posedirs.len()],
        ..truth.clone()
    };
    let lbs_clean = evaluation::evaluate(&lbs, &clean, &opts, &go).unwrap();
    eprintln!(
        "clean {:?}\nnoisy {:?}\nLBS only {:?}",
        on_clean, on_noisy, lbs_clean
    );
    let (mg, pg) = (
        &on_clean.model_generalisation_mm,
        &on_clean.pose_generalisation_mm,
    );
    // All coefficients: the truth is reproduced exactly (clean) or to the noise (1 mm per
    // coordinate, 1.6 mm mean distance).
    assert!(mg[2] < 0.01 && pg[2] < 0.01, "{mg:?} {pg:?}");
    assert!(
        mg[0] > mg[1] && mg[1] > mg[2] && pg[0] > pg[2],
        "{mg:?} {pg:?}"
    );
    let noisy = on_noisy.model_generalisation_mm[2];
    assert!((1.4..1.7).contains(&noisy), "{noisy} mm");
    // Without pose blend shapes the fixed-shape fits are worse.
    assert!(lbs_clean.pose_generalisation_mm[2] > 10.0 * pg[2].max(0.01));
    assert_eq!((on_clean.registrations, on_clean.subjects), (9, 3));
    let json = on_clean.json();
    assert_eq!(json["components"], serde_json::json!([0, 2, k]));
    assert!(on_clean.csv().lines().count() == 4);
}
