//! Bad input: unknown layouts, too few matched markers, bad frame ranges and hold-outs,
//! NaN samples and all-missing frames give clear errors or reported skips, never panics.

mod common;

use bodykit_c3d::{PointKind, Points};
use bodykit_mosh::input::{self, MIN_MATCHED};
use bodykit_mosh::markers::MarkerLayout;
use bodykit_mosh::output;
use bodykit_mosh::pipeline::{self, MarkerData, MoshOptions};
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::synth::{self, SynthOptions};
use bodykit_mosh::MoshError;

fn points(labels: &[&str], frames: usize) -> Points {
    let m = labels.len();
    Points {
        labels: labels.iter().map(|s| s.to_string()).collect(),
        descriptions: vec![],
        kinds: vec![PointKind::Marker; m],
        rate: 120.0,
        first_frame: 0,
        n_frames: frames,
        declared_frames: frames,
        units: "mm".into(),
        positions: vec![[f64::NAN; 3]; frames * m],
    }
}

#[test]
fn too_few_matched_markers_names_the_count_and_the_labels_seen() {
    let layout = MarkerLayout::load("cmu41-smpl").unwrap();
    let p = points(&["Male:LFHD", "Male:RFHD", "*3", "Wand1"], 3);
    let err = input::from_points(&p, &layout, "cmu41-smpl", &[], 0..3).unwrap_err();
    match &err {
        MoshError::TooFewMarkers {
            matched,
            needed,
            seen,
            ..
        } => {
            assert_eq!((*matched, *needed), (2, MIN_MATCHED));
            assert!(
                seen.contains("Male:LFHD") && seen.contains("Wand1"),
                "{seen}"
            );
        }
        e => panic!("unexpected error {e}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("only 2 of the 41 markers"), "{msg}");
}

#[test]
fn unknown_layout_and_bad_ranges_and_holdouts_are_errors() {
    assert!(MarkerLayout::load("no-such-layout").is_err());
    for bad in ["5", "7:3", "0:11", "a:b"] {
        assert!(input::parse_frames(bad, 10).is_err(), "{bad}");
    }
    assert_eq!(input::parse_frames(":4", 10).unwrap(), 0..4);
    assert_eq!(input::parse_frames("6:", 10).unwrap(), 6..10);
    let layout = MarkerLayout::load("cmu41-smpl").unwrap();
    let labels = ["LFHD", "RFHD", "LBHD", "RBHD", "C7", "CLAV", "STRN"];
    let p = points(&labels, 4);
    let err = input::from_points(&p, &layout, "cmu41-smpl", &["LKNE".into()], 0..4).unwrap_err();
    assert!(err.to_string().contains("LKNE"), "{err}");
    let inp = input::from_points(&p, &layout, "cmu41-smpl", &["C7".into()], 1..3).unwrap();
    assert_eq!(inp.fit.labels.len(), 6);
    assert_eq!(inp.heldout.as_ref().unwrap().labels, vec!["C7".to_string()]);
    assert_eq!(inp.fit.num_frames(), 2);
    // NaN coordinates are missing samples, not numbers.
    assert!(inp.fit.frames.iter().flatten().all(|o| o.is_none()));
    // A capture without frames says so, not that a range lies outside it.
    let empty = points(&labels, 0);
    let err = input::from_points(&empty, &layout, "cmu41-smpl", &[], 0..0).unwrap_err();
    assert!(err.to_string().contains("no frames"), "{err}");
}

#[test]
fn all_missing_frames_are_skipped_and_reported() {
    let model = common::toy_model();
    let (labels, placements) = common::toy_markers(&model);
    let prior = PosePrior::generic(model.num_joints());
    let opts = SynthOptions {
        num_frames: 24,
        amplitude: 0.3,
        ..SynthOptions::default()
    };
    let mut seq = synth::generate(&model, &labels, &placements, &prior, &opts).unwrap();
    for t in [0, 9, 10] {
        seq.data.frames[t].iter_mut().for_each(|o| *o = None);
    }
    let mut mosh = MoshOptions::default();
    mosh.stage1.num_frames = 4;
    mosh.stage1.iterations = 5;
    let result = pipeline::run(&model, &seq.data, None, &prior, &mosh).unwrap();
    assert_eq!(result.skipped_frames(), vec![0, 9, 10]);
    assert!(!result.shape.frames.iter().any(|t| [0, 9, 10].contains(t)));
    let report = output::report(&result, &seq.data, None, vec![], "neutral".into());
    assert_eq!(report.skipped_frames, vec![0, 9, 10]);
    assert!(report.per_frame_rms_cm[9].is_none() && report.per_frame_rms_cm[11].is_some());
    // The output still has a pose for every frame.
    let arrays = output::amass_arrays(&result, &seq.data, "neutral", 60.0);
    let bytes = output::npz_bytes(&arrays).unwrap();
    assert!(bytes.len() > 1000);

    // Every frame missing: an error, not a panic.
    let empty = MarkerData {
        frames: vec![vec![None; labels.len()]; 5],
        ..seq.data.clone()
    };
    let err = pipeline::run(&model, &empty, None, &prior, &mosh).unwrap_err();
    assert!(matches!(err, MoshError::NoUsableFrames { .. }), "{err}");
}
