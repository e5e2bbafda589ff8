//! `CAM.json` ([`CameraFile`]): both layouts round-trip, a byte-order mark is skipped, and every
//! rejection names the file and the field.

use bodykit_dr::camera::{CameraFile, RgbdCameras, MAX_FOCAL_PX};
use bodykit_dr::Camera;
use glam::DVec3;
use serde_json::Value;

fn cams() -> RgbdCameras {
    let mut depth = Camera::pinhole(100.0, 64, 48);
    depth.rt = DVec3::new(0.1, 0.2, 0.3);
    depth.t = DVec3::new(0.0, 0.5, 3.0);
    depth.dist = [0.01, -0.02, 0.0, 0.0, 0.001];
    let mut color = Camera::pinhole(120.0, 80, 60);
    color.rt = depth.rt;
    color.t = depth.t;
    RgbdCameras {
        depth,
        color,
        color_offset_guess: DVec3::new(0.025, 0.0, 0.0),
    }
}

fn rgbd_json() -> String {
    CameraFile::Rgbd(cams()).to_json()
}

fn single_json() -> String {
    CameraFile::Single(cams().depth).to_json()
}

/// The error of parsing `v` as an RGB-D file, checked to name the file.
fn rgbd_error(v: &Value) -> String {
    let err = RgbdCameras::from_json_str(&v.to_string(), "CAM.json")
        .unwrap_err()
        .to_string();
    assert!(err.contains("CAM.json"), "{err}");
    err
}

/// The error of parsing `v` as a one-camera file, checked to name the file.
fn single_error(text: &str) -> String {
    let err = Camera::from_json_str(text, "CAM.json")
        .unwrap_err()
        .to_string();
    assert!(err.contains("CAM.json"), "{err}");
    err
}

#[test]
fn json_round_trip() {
    let c = cams();
    assert_eq!(
        RgbdCameras::from_json_str(&rgbd_json(), "CAM.json").unwrap(),
        c
    );
    let bom = format!("\u{feff}{}", rgbd_json());
    assert_eq!(RgbdCameras::from_json_str(&bom, "CAM.json").unwrap(), c);
    assert_eq!(
        c.color_at(DVec3::new(0.1, 0.0, 0.0)).t,
        DVec3::new(0.1, 0.5, 3.0)
    );
    assert_eq!(
        Camera::from_json_str(&single_json(), "CAM.json").unwrap(),
        c.depth
    );
    let bom = format!("\u{feff}{}", single_json());
    assert_eq!(Camera::from_json_str(&bom, "CAM.json").unwrap(), c.depth);
}

#[test]
fn missing_and_bad_fields_are_named() {
    let full: Value = serde_json::from_str(&rgbd_json()).unwrap();
    for (path, expect) in [
        (&["depth", "fx"][..], "missing field `depth.fx`"),
        (&["color", "height"][..], "missing field `color.height`"),
        (&["rt"][..], "missing field `rt`"),
        (
            &["color_offset_guess"][..],
            "missing field `color_offset_guess`",
        ),
        (&["color"][..], "missing field `color`"),
    ] {
        let mut v = full.clone();
        let parent = path[..path.len() - 1]
            .iter()
            .fold(&mut v, |v, k| v.get_mut(*k).unwrap());
        parent.as_object_mut().unwrap().remove(path[path.len() - 1]);
        let err = rgbd_error(&v);
        assert!(err.contains(expect), "{err}");
    }
    let mut v = full.clone();
    v["t"] = serde_json::json!([1.0, 2.0]);
    let err = rgbd_error(&v);
    assert!(err.contains("`t` must be an array of 3"), "{err}");
    let mut v = full;
    v["depth"]["width"] = serde_json::json!(12.5);
    let err = rgbd_error(&v);
    assert!(
        err.contains("`depth.width` must be a positive integer"),
        "{err}"
    );
    let mut single: Value = serde_json::from_str(&single_json()).unwrap();
    single.as_object_mut().unwrap().remove("k3");
    let err = single_error(&single.to_string());
    assert!(err.contains("missing field `k3`"), "{err}");
}

#[test]
fn focal_lengths_outside_the_limits_are_refused() {
    let full: Value = serde_json::from_str(&single_json()).unwrap();
    for (key, value) in [("fx", 0.0), ("fy", -600.0), ("fx", 2.0 * MAX_FOCAL_PX)] {
        let mut v = full.clone();
        v[key] = value.into();
        let err = single_error(&v.to_string());
        assert!(
            err.contains(&format!("`{key}` must be in (0, 1e6] pixels")),
            "{err}"
        );
    }
    let mut v = full;
    v["fx"] = MAX_FOCAL_PX.into();
    Camera::from_json_str(&v.to_string(), "CAM.json").unwrap();
}

#[test]
fn non_finite_and_non_numeric_values_are_refused() {
    let text = single_json();
    // JSON has no NaN or infinity: an overflowing number is refused as not JSON.
    let huge = text.replacen("\"cx\":31.5", "\"cx\":1e999", 1);
    assert_ne!(huge, text);
    assert!(single_error(&huge).contains("not JSON"));
    let text_cy = text.replacen("\"cy\":23.5", "\"cy\":\"centre\"", 1);
    assert_ne!(text_cy, text);
    assert!(single_error(&text_cy).contains("`cy` must be a finite number"));
    let rt = text.replacen("\"rt\":[0.1", "\"rt\":[null", 1);
    assert_ne!(rt, text);
    assert!(single_error(&rt).contains("`rt` must be an array of 3 finite numbers"));
    assert!(single_error("[1, 2]").contains("not a JSON object"));
    assert!(single_error("{").contains("not JSON"));
}

#[test]
fn each_reader_explains_the_other_layout() {
    let err = single_error(&rgbd_json());
    assert!(err.contains("RGB-D pair"), "{err}");
    let err = RgbdCameras::from_json_str(&single_json(), "CAM.json")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("holds one camera") && err.contains("`depth`"),
        "{err}"
    );
}

#[test]
fn load_names_a_missing_file() {
    let path = std::path::Path::new("/nonexistent/CAM.json");
    let err = Camera::load(path).unwrap_err().to_string();
    assert!(err.contains("/nonexistent/CAM.json"), "{err}");
}
