//! `bodykit mosh` checks that it can write every output before it fits, so a missing or
//! unwritable folder is reported at once, naming the path, not after the fit has run.

use std::process::Command;

use bodykit_c3d::{write, Points, WriteOptions};
use bodykit_mosh::markers::MarkerLayout;

#[test]
fn a_missing_output_folder_is_reported_before_fitting() {
    let layout = MarkerLayout::load("cmu41-smpl").unwrap();
    let labels: Vec<String> = layout.markers().into_iter().map(|m| m.label).collect();
    let positions = (0..3 * labels.len())
        .map(|i| [0.01 * i as f64, 1.0, 0.5])
        .collect();
    let points = Points::markers(labels, 120.0, positions);
    let dir = tempfile::tempdir().unwrap();
    let c3d = dir.path().join("capture.c3d");
    write(&c3d, &points, &WriteOptions::default()).unwrap();
    let npz = dir.path().join("fit.npz");
    let missing = dir.path().join("no_such_folder/report.json");
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(["mosh", "--markerset", "cmu41-smpl"])
        .arg(&c3d)
        .arg("-o")
        .arg(&npz)
        .arg("--report")
        .arg(&missing)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("no_such_folder/report.json"), "{stderr}");
    // Nothing was fitted: the npz, written right after the fit, does not exist.
    assert!(!npz.exists(), "it fitted first: {stderr}");
}
