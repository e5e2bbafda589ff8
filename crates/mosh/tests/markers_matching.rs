//! Label matching on real C3D files: CMU (subject prefix), OpenSim/Vicon Plug-in Gait
//! (aliases, virtual joint centres), a Vicon file listing model outputs, duplicate labels.

use bodykit_c3d::{C3d, PointKind};
use bodykit_mosh::markers::{match_labels, match_points, IgnoreReason, LabelMatch, MarkerLayout};
use bodykit_testdata::test_data;

fn read(name: &str) -> C3d {
    C3d::read(test_data(&format!("mocap/{name}"))).unwrap()
}

fn cmu41() -> MarkerLayout {
    MarkerLayout::load("cmu41-smpl").unwrap()
}

fn target(m: &LabelMatch, c3d_label: &str, labels: &[String]) -> Option<String> {
    let i = labels.iter().position(|l| l == c3d_label).unwrap();
    m.matched
        .iter()
        .find(|(j, _)| *j == i)
        .map(|(_, t)| t.clone())
}

fn reason(m: &LabelMatch, c3d_label: &str) -> IgnoreReason {
    m.ignored
        .iter()
        .find(|i| i.label == c3d_label)
        .unwrap()
        .reason
        .clone()
}

/// Every point is matched or ignored exactly once, and every layout label is matched or missing.
fn assert_partition(m: &LabelMatch, n_points: usize, layout: &MarkerLayout) {
    let mut seen: Vec<usize> = m
        .matched
        .iter()
        .map(|(i, _)| *i)
        .chain(m.ignored.iter().map(|i| i.index))
        .collect();
    seen.sort();
    assert_eq!(seen, (0..n_points).collect::<Vec<_>>());
    let mut targets: Vec<String> = m
        .matched
        .iter()
        .map(|(_, t)| t.clone())
        .chain(m.missing.clone())
        .collect();
    targets.sort();
    let all: Vec<String> = layout.markers().into_iter().map(|m| m.label).collect();
    assert_eq!(targets, all);
}

#[test]
fn cmu_file_matches_the_cmu41_layout_completely() {
    let c3d = read("cmu_85_02.c3d");
    let layout = cmu41();
    let m = match_points(&layout, &c3d.points);
    assert_partition(&m, c3d.points.n_points(), &layout);
    assert_eq!(m.matched.len(), 41);
    assert!(m.ignored.is_empty() && m.missing.is_empty(), "{m:?}");
    for (i, t) in &m.matched {
        assert_eq!(c3d.points.labels[*i], format!("Male:{t}"));
    }
}

#[test]
fn plug_in_gait_names_map_through_aliases_and_joint_centres_are_ignored() {
    let c3d = read("opensim_walking2.c3d");
    let layout = cmu41();
    let labels = &c3d.points.labels;
    let m = match_points(&layout, &c3d.points);
    assert_partition(&m, labels.len(), &layout);
    for (pig, cmu) in [
        ("LASI", "LFWT"),
        ("RASI", "RFWT"),
        ("LPSI", "LBWT"),
        ("RPSI", "RBWT"),
        ("LFHD", "LFHD"),
        ("C7", "C7"),
    ] {
        assert_eq!(target(&m, pig, labels).as_deref(), Some(cmu), "{pig}");
    }
    for jc in ["LHJC", "RKJC", "LAJC"] {
        assert_eq!(reason(&m, jc), IgnoreReason::Computed("joint centre"));
    }
    assert_eq!(reason(&m, "RTH1"), IgnoreReason::NotInLayout);
    assert!(m.missing.contains(&"LELB".to_string()));
}

#[test]
fn model_outputs_listed_in_the_file_and_segment_axes_are_ignored() {
    let c3d = read("c3dorg_Sample04_sub_labels.c3d");
    let layout = cmu41();
    let labels = &c3d.points.labels;
    let m = match_points(&layout, &c3d.points);
    assert_partition(&m, labels.len(), &layout);
    assert_eq!(
        reason(&m, "Matt:LHipAngles"),
        IgnoreReason::ModelOutput(PointKind::Angle)
    );
    assert_eq!(
        reason(&m, "Matt:RHipPower"),
        IgnoreReason::ModelOutput(PointKind::Power)
    );
    assert_eq!(
        reason(&m, "Matt:PELO"),
        IgnoreReason::Computed("segment axis point")
    );
    assert_eq!(reason(&m, "Matt:RKAX"), IgnoreReason::NotInLayout);
    // Plug-in Gait's tibia marker is CMU's shin marker.
    assert_eq!(target(&m, "Matt:RTIB", labels).as_deref(), Some("RSHN"));
    assert_eq!(target(&m, "Matt:LKNE", labels).as_deref(), Some("LKNE"));
    assert_eq!(target(&m, "Matt:C7", labels).as_deref(), Some("C7"));
    // By name alone the same angles are still recognised as computed.
    let by_name = match_labels(&layout, labels);
    assert_eq!(
        reason(&by_name, "Matt:LHipAngles"),
        IgnoreReason::Computed("angle")
    );
}

#[test]
fn duplicate_labels_keep_the_first_point() {
    let c3d = read("c3dorg_Sample28_dynamic.C3D");
    let layout = MarkerLayout::from_json_str(
        r#"{"markersets": [{"distance_from_skin": 0.01, "marker_radius": 0.007,
            "indices": {"R SHOULD": 10, "C7": 20, "HEAD": 30}}]}"#,
        "test",
    )
    .unwrap();
    let m = match_points(&layout, &c3d.points);
    assert_partition(&m, c3d.points.n_points(), &layout);
    let first = c3d
        .points
        .labels
        .iter()
        .position(|l| l == "r should")
        .unwrap();
    let second = c3d
        .points
        .labels
        .iter()
        .rposition(|l| l == "r should")
        .unwrap();
    assert!(first < second);
    assert!(m.matched.contains(&(first, "R SHOULD".to_string())));
    let dup = m.ignored.iter().find(|i| i.index == second).unwrap();
    assert_eq!(dup.reason, IgnoreReason::Duplicate { first });
    assert_eq!(m.missing, vec!["HEAD".to_string()]);
}

#[test]
fn unlabelled_points_case_and_reverse_aliases() {
    let layout = MarkerLayout::from_json_str(
        r#"{"markersets": [{"distance_from_skin": 0.01, "marker_radius": 0.007,
            "indices": {"RBAK": 1, "LFRA": 2, "LFHD": 3}}]}"#,
        "test",
    )
    .unwrap();
    let labels = [
        "*12",
        "",
        "Unlabeled 3",
        "meinard:RBAC",
        "LFRM",
        "subj:lfhd",
        "CentreOfMass",
    ];
    let m = match_labels(&layout, &labels);
    assert_partition(&m, labels.len(), &layout);
    assert_eq!(
        m.matched,
        vec![(3, "RBAK".into()), (4, "LFRA".into()), (5, "LFHD".into())]
    );
    for i in 0..3 {
        assert_eq!(
            m.ignored[i].reason,
            IgnoreReason::Unlabelled,
            "{}",
            m.ignored[i].label
        );
    }
    assert_eq!(
        m.ignored[3].reason,
        IgnoreReason::Computed("centre of mass")
    );
    assert!(m.missing.is_empty());
}
