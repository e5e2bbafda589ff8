//! moshpp JSON marker layouts: the built-in `cmu41-smpl` equals the shared file, layouts
//! survive save/load with unknown fields kept, and invalid layouts are refused with a reason.

use std::path::PathBuf;

use bodykit_mosh::markers::{LayoutError, MarkerLayout};
use bodykit_testdata::test_data;
use serde_json::Value;

fn shared_layout_path() -> PathBuf {
    test_data("markersets/cmu41_smpl.json")
}

#[test]
fn builtin_cmu41_equals_the_shared_file() {
    let layout = MarkerLayout::load("cmu41-smpl").unwrap();
    // Independent reading of the shared file with plain serde_json.
    let raw: Value =
        serde_json::from_str(&std::fs::read_to_string(shared_layout_path()).unwrap()).unwrap();
    let set = &raw["markersets"][0];
    let indices = set["indices"].as_object().unwrap();
    assert_eq!(layout.len(), indices.len());
    assert_eq!(layout.len(), 41);
    for (label, vertex) in indices {
        let m = layout.marker(label).unwrap();
        assert_eq!(m.vertex as u64, vertex.as_u64().unwrap(), "{label}");
        assert_eq!(
            m.distance_from_skin,
            set["distance_from_skin"].as_f64().unwrap()
        );
        assert_eq!(m.marker_radius, set["marker_radius"].as_f64().unwrap());
    }
    // Loading the file by path gives the same layout.
    assert_eq!(
        MarkerLayout::load(shared_layout_path().to_str().unwrap()).unwrap(),
        layout
    );
    assert!(layout.check_vertices(6890).is_ok());
    assert!(matches!(
        layout.check_vertices(6000),
        Err(LayoutError::VertexOutOfRange {
            num_vertices: 6000,
            ..
        })
    ));
}

#[test]
fn save_and_load_round_trip_keeps_unknown_fields() {
    let text = r#"{"markersets": [
        {"distance_from_skin": 0.0095, "marker_radius": 0.0095, "type": "ball",
         "indices": {"A": 1, "B": 2}},
        {"distance_from_skin": 0.002, "marker_radius": 0.005, "type": "patch",
         "indices": {"C": 30}}],
        "gender": "female"}"#;
    let layout = MarkerLayout::from_json_str(text, "inline").unwrap();
    assert_eq!(layout.len(), 3);
    let markers = layout.markers();
    let labels: Vec<&str> = markers.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, ["A", "B", "C"]);
    assert_eq!((markers[2].set, markers[2].distance_from_skin), (1, 0.002));
    let path = std::env::temp_dir().join(format!("bodykit-layout-{}.json", std::process::id()));
    layout.save(&path).unwrap();
    let back = MarkerLayout::load(path.to_str().unwrap()).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(back, layout);
    assert_eq!(back.extra["gender"], "female");
    assert_eq!(back.markersets[1].extra["type"], "patch");
}

#[test]
fn a_utf8_byte_order_mark_is_accepted() {
    let text = r#"{"markersets": [{"distance_from_skin": 0.0095, "marker_radius": 0.0095, "indices": {"A": 1}}]}"#;
    let with_bom = format!("\u{feff}{text}");
    assert_eq!(
        MarkerLayout::from_json_str(&with_bom, "bom.json").unwrap(),
        MarkerLayout::from_json_str(text, "plain.json").unwrap()
    );
}

#[test]
fn invalid_layouts_are_refused_with_the_reason() {
    let bad = |text: &str| MarkerLayout::from_json_str(text, "bad.json").unwrap_err();
    let e = bad(
        r#"{"markersets": [{"distance_from_skin": -1, "marker_radius": 0.01, "indices": {"A": 1}}]}"#,
    );
    assert!(
        matches!(
            e,
            LayoutError::BadLength {
                field: "distance_from_skin",
                ..
            }
        ),
        "{e}"
    );
    // 10^6 m (a campaign once got MoSh to report 54,114,968 cm with it), and millimetres.
    for offset in ["1e6", "9.5"] {
        let e = bad(&format!(
            r#"{{"markersets": [{{"distance_from_skin": {offset}, "marker_radius": 0.01, "indices": {{"A": 1}}}}]}}"#
        ));
        assert!(e.to_string().contains("0..=0.1 m"), "{e}");
    }
    let e = bad(r#"{"markersets": [
        {"distance_from_skin": 0.01, "marker_radius": 0.01, "indices": {"A": 1}},
        {"distance_from_skin": 0.01, "marker_radius": 0.01, "indices": {"A": 2}}]}"#);
    assert!(
        matches!(
            e,
            LayoutError::DuplicateLabel {
                first: 0,
                second: 1,
                ..
            }
        ),
        "{e}"
    );
    let e = bad(r#"{"markersets": []}"#);
    assert!(matches!(e, LayoutError::Empty { .. }), "{e}");
    let e = bad(r#"{"markers": {}}"#);
    assert!(matches!(e, LayoutError::Json { .. }), "{e}");
    assert!(e.to_string().contains("bad.json"), "{e}");
    let e = bad(
        r#"{"markersets": [{"distance_from_skin": 0.01, "marker_radius": 0.01, "indices": {"A": -4}}]}"#,
    );
    assert!(matches!(e, LayoutError::Json { .. }), "{e}");
    let e = MarkerLayout::load("no-such-layout").unwrap_err();
    assert!(e.to_string().contains("cmu41-smpl"), "{e}");
}
