//! `bodykit model convert`: the output's extension picks the format, `--betas N` keeps the first
//! N shape components, and bad requests are clear errors.

use bodykit_smpl::BodyParams;
use std::path::Path;
use std::process::{Command, Output};

use bodykit_smpl::{Model, Skinning};

fn bodykit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(args)
        .output()
        .expect("bodykit runs")
}

fn convert(output: &Path, extra: &[&str]) -> Model {
    let out = bodykit(
        &[
            &[
                "model",
                "convert",
                "default",
                "-o",
                output.to_str().unwrap(),
            ],
            extra,
        ]
        .concat(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Model::load(output.to_str().unwrap()).unwrap()
}

#[test]
fn betas_keeps_the_first_components_in_pkl_and_npz() {
    let dir = tempfile::tempdir().unwrap();
    let full = Model::load("default").unwrap();
    let nb = full.num_betas;
    assert!(nb > 10);
    let betas: Vec<f64> = (0..10).map(|i| 0.3 * (i as f64) - 1.2).collect();
    let pose: Vec<f64> = (0..72)
        .map(|i| 0.05 * ((i * 7 % 11) as f64 - 5.0))
        .collect();
    let padded: Vec<f64> = betas.iter().copied().chain(vec![0.0; nb - 10]).collect();
    let reference = full
        .forward(
            &BodyParams::new(
                padded.to_vec(),
                pose.to_vec(),
                glam::DVec3::new(0.1, -0.2, 0.3),
            ),
            Skinning::Lbs,
        )
        .unwrap();
    for name in ["SMPL_NEUTRAL.pkl", "model.npz"] {
        let m = convert(&dir.path().join(name), &["--betas", "10"]);
        assert_eq!(m.num_betas, 10, "{name}");
        for (row, full_row) in m.shapedirs.chunks(10).zip(full.shapedirs.chunks(nb)) {
            assert_eq!(row, &full_row[..10], "{name}");
        }
        let out = m
            .forward(
                &BodyParams::new(
                    betas.to_vec(),
                    pose.to_vec(),
                    glam::DVec3::new(0.1, -0.2, 0.3),
                ),
                Skinning::Lbs,
            )
            .unwrap();
        assert_eq!(out.vertices, reference.vertices, "{name}");
    }
}

#[test]
fn pkl_without_betas_holds_the_whole_model() {
    let dir = tempfile::tempdir().unwrap();
    let m = convert(&dir.path().join("SMPL_NEUTRAL.pkl"), &[]);
    let full = Model::load("default").unwrap();
    assert_eq!(m.shapedirs, full.shapedirs);
    assert_eq!(m.posedirs, full.posedirs);
    assert_eq!(m.j_regressor, full.j_regressor);
}

#[test]
fn unknown_extension_and_too_many_betas_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("model.obj");
    let out = bodykit(&["model", "convert", "default", "-o", obj.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains(".npz, .pkl or .bkm"));
    let pkl = dir.path().join("SMPL_NEUTRAL.pkl");
    let out = bodykit(&[
        "model",
        "convert",
        "default",
        "-o",
        pkl.to_str().unwrap(),
        "--betas",
        "500",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`num_betas`: cannot keep 500 of 20 shape components"),
        "{err}"
    );
    assert!(!pkl.exists() && !obj.exists());
}
