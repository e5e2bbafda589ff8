//! Commands with several outputs (`mosh`, `train ...`, `render`) check that they can write every output before
//! they start, so a missing or unwritable folder is reported at once, naming the path, not
//! after the work has run.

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

/// Runs `bodykit args`, expecting a failure; returns stderr.
fn fails(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(args)
        .output()
        .unwrap();
    assert!(!out.status.success(), "bodykit {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The training commands name a missing output folder before reading any input: their inputs
/// here do not exist either, and the error is about the output.
#[test]
fn training_outputs_are_checked_before_reading_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_folder");
    let path = |name: &str| missing.join(name).display().to_string();
    let (bkm, json, npz) = (path("m.bkm"), path("e.json"), path("m.npz"));
    let cases = [
        vec![
            "train",
            "default-model",
            "--makehuman",
            "/nonexistent",
            "-o",
            &bkm,
        ],
        vec![
            "train",
            "eval",
            "default",
            "--registrations",
            "/nonexistent",
            "--report",
            &json,
        ],
        vec![
            "train",
            "smpl",
            "--template",
            "default",
            "--multipose",
            "/nonexistent",
            "--multishape",
            "/nonexistent",
            "-o",
            &npz,
        ],
    ];
    for args in cases {
        let stderr = fails(&args);
        assert!(stderr.contains("no_such_folder"), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("/nonexistent"),
            "{args:?} read its input first: {stderr}"
        );
    }
}

/// `render` writes two files: a missing folder for the second is reported before the first is
/// written.
#[test]
fn render_checks_its_depth_output_before_writing_the_colour_png() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("params.npz");
    bodykit_io::npz::write_f32_npz(&params, &[("poses", &[1, 72], &[0.0; 72])]).unwrap();
    let help = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(["render", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&help.stdout).into_owned();
    let camera = dir.path().join("CAM.json");
    std::fs::write(
        &camera,
        &help[help.find('{').unwrap()..=help.rfind('}').unwrap()],
    )
    .unwrap();
    let color = dir.path().join("color.png");
    let depth = dir.path().join("no_such_folder/depth.png");
    let path = |p: &std::path::Path| p.to_str().unwrap().to_owned();
    let stderr = fails(&[
        "render",
        "--params",
        &path(&params),
        "--camera",
        &path(&camera),
        "--rasterizer",
        "cpu",
        "-o",
        &path(&color),
        "--depth",
        &path(&depth),
    ]);
    assert!(stderr.contains("no_such_folder/depth.png"), "{stderr}");
    assert!(
        !color.exists(),
        "the colour PNG was written first: {stderr}"
    );
}
