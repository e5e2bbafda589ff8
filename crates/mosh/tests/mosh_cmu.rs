//! MoSh on real CMU mocap (`testdata/mocap/cmu_85_02.c3d`) with 5 held-out markers.

use bodykit_c3d::C3d;
use bodykit_mosh::input;
use bodykit_mosh::markerset_default;
use bodykit_mosh::output;
use bodykit_mosh::pipeline::{self, MoshOptions};
use bodykit_mosh::prior::PosePrior;
use bodykit_smpl::Model;
use bodykit_testdata::test_data;

#[test]
fn cmu_85_02_with_held_out_markers() {
    let c3d = C3d::read(test_data("mocap/cmu_85_02.c3d")).unwrap();
    let model = Model::load("default").unwrap();
    let layout = markerset_default::place(&model).unwrap();
    let holdout: Vec<String> = ["LUPA", "RUPA", "LTHI", "RTHI", "T10"]
        .map(String::from)
        .to_vec();
    let n = c3d.points.n_frames;
    let inp = input::from_points(&c3d.points, &layout, "cmu41", &holdout, 0..n).unwrap();
    assert_eq!(inp.fit.labels.len(), 36);
    let prior = PosePrior::for_joints(model.num_joints());
    let result = pipeline::run(
        &model,
        &inp.fit,
        inp.heldout.as_ref(),
        &prior,
        &MoshOptions::default(),
    )
    .unwrap();
    let report = output::report(
        &result,
        &inp.fit,
        inp.heldout.as_ref(),
        inp.ignored.clone(),
        "neutral".into(),
    );
    eprintln!(
        "cmu_85_02: observed {:.2} cm, held-out {:?} cm, suspects {:?}, stage I {:.2} s, stage II {:.2} s ({:.0} frames/s)",
        report.observed_error_cm, report.heldout_error_cm, report.suspect_labels, report.timings_s.stage1, report.timings_s.stage2, report.frames_per_s
    );
    // Measured 0.67 cm (thesis: 0.79 cm); 1.27 cm before the trunk and head-band placement fix.
    assert!(
        report.observed_error_cm < 1.0,
        "{}",
        report.observed_error_cm
    );
    // No marker is flagged once the placement matches CMU's (STRN and RBAC were, 7-9 cm off).
    assert!(
        report.suspect_labels.is_empty(),
        "{:?}",
        report.suspect_labels
    );
    // Measured 6.5 cm (thesis: 3.4 cm with 67 markers): held-out placement is not optimised,
    // and CMU places the upper-arm and thigh markers asymmetrically on purpose.
    assert!(report.heldout_error_cm.unwrap() < 8.0);
}
