//! `bodykit model info/convert` and `bodykit forward` on the official-layout SMPL pickles
//! written by the real chumpy (testdata/smpl/chumpy), both Python forms.

use std::path::PathBuf;
use std::process::Command;

use bodykit_io::array::Field;
use bodykit_io::npz::read_npz;
use bodykit_smpl::Model;

const FORMS: [&str; 2] = ["smpl_tiny_py3.pkl", "smpl_tiny_py2.pkl"];

fn fixture(name: &str) -> PathBuf {
    bodykit_testdata::test_data(&format!("smpl/chumpy/{name}"))
}

/// Runs `bodykit args...`, asserting success; returns stdout.
fn bodykit(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(args)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "bodykit {args:?}: {stdout}{stderr}");
    stdout.into_owned()
}

fn array(fields: &std::collections::HashMap<String, Field>, key: &str) -> Vec<f64> {
    match fields.get(key) {
        Some(Field::Array(a)) => a.data.clone(),
        other => panic!("{key}: {other:?}"),
    }
}

#[test]
fn model_info_reads_both_chumpy_forms() {
    for form in FORMS {
        let out = bodykit(&["model", "info", fixture(form).to_str().unwrap()]);
        assert!(out.contains("vertices:      600"), "{form}: {out}");
        assert!(out.contains("joints:        24"), "{form}: {out}");
        assert!(out.contains("shape betas:   10"), "{form}: {out}");
    }
}

#[test]
fn model_convert_writes_an_npz_holding_the_same_model() {
    let dir = tempfile::tempdir().unwrap();
    for form in FORMS {
        let pkl = fixture(form);
        let npz = dir.path().join(form.replace(".pkl", ".npz"));
        bodykit(&[
            "model",
            "convert",
            pkl.to_str().unwrap(),
            "-o",
            npz.to_str().unwrap(),
        ]);
        let a = Model::load(pkl.to_str().unwrap()).unwrap();
        let b = Model::load(npz.to_str().unwrap()).unwrap();
        // Every field equal; only `source` (the file path) differs.
        let b = Model {
            source: a.source.clone(),
            ..b
        };
        assert!(a == b, "{form}: the converted npz holds another model");
    }
}

#[test]
fn forward_matches_the_chumpy_outputs_to_1e6() {
    // smpl_tiny_expected.npz holds the parameters (betas, poses, trans) next to the outputs.
    let expected_path = fixture("smpl_tiny_expected.npz");
    let expected = read_npz(&expected_path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for form in FORMS {
        let out = dir.path().join("posed.npz");
        bodykit(&[
            "forward",
            "--model",
            fixture(form).to_str().unwrap(),
            "--params",
            expected_path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let got = read_npz(&out).unwrap();
        for key in ["vertices", "joints"] {
            let (g, e) = (array(&got, key), array(&expected, key));
            assert_eq!(g.len(), e.len(), "{form} {key}");
            let err = g
                .iter()
                .zip(&e)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-6, "{form} {key}: {err:e} m");
        }
    }
}
