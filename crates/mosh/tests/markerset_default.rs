//! The marker sets placed on the default model: sizes, sides, and the anatomical relations
//! between neighbouring markers that the placement descriptions imply.

use std::collections::HashMap;

use bodykit_mosh::markerset_default::{self, NAME, NAME_67};
use bodykit_smpl::Model;
use glam::DVec3;

/// Rest-pose position of every marker's vertex, by label.
fn positions(model: &Model, name: &str) -> HashMap<String, DVec3> {
    let layout = markerset_default::place_named(model, name)
        .unwrap()
        .unwrap();
    layout
        .markers()
        .into_iter()
        .map(|m| (m.label, model.v_template[m.vertex as usize]))
        .collect()
}

#[test]
fn ext67_extends_cmu41_with_26_mirrored_markers() {
    let model = Model::load("default").unwrap();
    let cmu = positions(&model, NAME);
    let ext = positions(&model, NAME_67);
    assert_eq!((cmu.len(), ext.len()), (41, 67));
    for (label, p) in &cmu {
        assert_eq!(ext.get(label), Some(p), "{label} moved between the sets");
    }
    for (label, p) in ext.iter().filter(|(l, _)| !cmu.contains_key(*l)) {
        let twin = ext[&format!(
            "{}{}",
            if label.starts_with('L') { 'R' } else { 'L' },
            &label[1..]
        )];
        // Mirror images: opposite sides, within 3 cm of mirror symmetry.
        let d =
            ((p[0] + twin[0]).powi(2) + (p[1] - twin[1]).powi(2) + (p[2] - twin[2]).powi(2)).sqrt();
        assert!(d < 0.03, "{label} is {d} m from its twin's mirror image");
        assert_eq!(
            p[0] > 0.0,
            label.starts_with('L'),
            "{label} on the wrong side: {p:?}"
        );
    }
    assert!(markerset_default::place_named(&model, "nope").is_none());
}

#[test]
fn ext67_markers_sit_where_their_names_say() {
    let model = Model::load("default").unwrap();
    let m = positions(&model, NAME_67);
    let x = |l: &str| m[l][0];
    let z = |l: &str| m[l][2];
    // Medial sites are nearer the midline than their lateral partners.
    for (medial, lateral) in [("LKNM", "LKNE"), ("LANM", "LANK"), ("LMT1", "LMT5")] {
        assert!(
            x(medial) < x(lateral),
            "{medial} {} vs {lateral} {}",
            x(medial),
            x(lateral)
        );
        assert!(x(&medial.replace('L', "R")) > x(&lateral.replace('L', "R")));
    }
    // Front sites in front of back sites.
    for (front, back) in [
        ("LTHF", "LTHB"),
        ("LCHE", "LSCA"),
        ("LABD", "T10"),
        ("LSHN", "LSHB"),
    ] {
        assert!(
            z(front) > z(back),
            "{front} {} vs {back} {}",
            z(front),
            z(back)
        );
    }
    // The greater trochanter is the widest point of the hip.
    assert!(x("LGTR") > x("LFWT") && x("LGTR") > x("LBWT"));
}

/// The layouts committed for users (`data/*_default.json`, written by `bodykit markers show
/// NAME --json`) are what the placement computes today.
#[test]
fn committed_layouts_match_the_placement() {
    let model = Model::load("default").unwrap();
    for name in [NAME, NAME_67] {
        let path = format!("{}/data/{name}_default.json", env!("CARGO_MANIFEST_DIR"));
        let committed = bodykit_mosh::markers::MarkerLayout::load(&path).unwrap();
        let placed = markerset_default::place_named(&model, name)
            .unwrap()
            .unwrap();
        assert_eq!(committed.markers(), placed.markers(), "{path} is stale");
    }
}

#[test]
fn synthetic_subjects_wear_the_fitted_set_and_the_held_out_markers() {
    use bodykit_mosh::synth::{worn_markers, HELD_OUT};
    let model = Model::load("default").unwrap();
    let ext = positions(&model, NAME_67);
    let holdout: Vec<String> = HELD_OUT.split(',').map(String::from).collect();
    // The five are ext67 sites outside cmu41: worn in addition to cmu41, taken out of ext67.
    for (set, worn, fitted_expected) in [(NAME, 46, 41), (NAME_67, 67, 62)] {
        let (labels, placements) = worn_markers(&model, set, &holdout).unwrap();
        let fitted = labels.iter().filter(|l| !holdout.contains(l)).count();
        assert_eq!((labels.len(), fitted), (worn, fitted_expected), "{set}");
        for (l, p) in labels.iter().zip(&placements) {
            assert_eq!(model.v_template[p.vertex as usize], ext[l], "{set}: {l}");
        }
    }
    let err = worn_markers(&model, NAME, &["XYZ".to_string()]).unwrap_err();
    assert!(err.to_string().contains("XYZ"), "{err}");
    assert!(worn_markers(&model, "cmu99", &holdout).is_err());
}
