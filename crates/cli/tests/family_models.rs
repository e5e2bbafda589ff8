//! `bodykit model info/convert`, `forward` and `export` on SMPL+H and SMPL-X: the synthetic
//! models of testdata/smpl/family and smplx's outputs on them (crates/smpl/scripts/family_fixtures.py).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use bodykit_io::array::Field;
use bodykit_io::npz::{read_npz, write_npz, Compression};
use bodykit_smpl::family_params::KEYWORDS;
use bodykit_smpl::{Model, ModelType};

fn fixture(name: &str) -> PathBuf {
    bodykit_testdata::test_data(&format!("smpl/family/{name}"))
}

fn bodykit(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(args)
        .output()
        .expect("bodykit runs");
    assert!(
        out.status.success(),
        "bodykit {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn array(fields: &HashMap<String, Field>, key: &str) -> bodykit_io::array::Array {
    match fields.get(key) {
        Some(Field::Array(a)) => a.clone(),
        _ => panic!("no array {key}"),
    }
}

fn max_abs(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn info_names_the_type_and_its_family_data() {
    for (file, kind, extra) in [
        ("smplh.pkl", "smplh", "hand PCA:      45 + 45"),
        ("smplh_amass.npz", "smplh", "shape betas:   16"),
        ("smplx_v1.pkl", "smplx", "expression:    10"),
        ("smplx_2020.npz", "smplx", "expression:    100"),
    ] {
        let out = bodykit(&["model", "info", fixture(file).to_str().unwrap()]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.contains(&format!("type:          {kind}")),
            "{file}: {text}"
        );
        assert!(text.contains(extra), "{file}: {text}");
    }
}

#[test]
fn convert_keeps_every_type_whole_and_cuts_only_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    for file in ["smplh.pkl", "smplx_v1.pkl", "smplx_2020.npz"] {
        let input = Model::load(fixture(file).to_str().unwrap()).unwrap();
        for ext in ["npz", "pkl"] {
            let out = dir.path().join(format!("m.{ext}"));
            bodykit(&[
                "model",
                "convert",
                fixture(file).to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ]);
            let back = Model::load(out.to_str().unwrap()).unwrap();
            assert_eq!(back.model_type(), input.model_type(), "{file} as {ext}");
            assert_eq!(back.family, input.family, "{file} as {ext}");
            assert_eq!(back.shapedirs, input.shapedirs, "{file} as {ext}");
        }
    }
    let out = dir.path().join("body.npz");
    bodykit(&[
        "model",
        "convert",
        fixture("smplh.pkl").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--joints",
        "22",
    ]);
    let body = Model::load(out.to_str().unwrap()).unwrap();
    assert_eq!(
        (body.num_joints(), body.model_type()),
        (22, ModelType::Smpl)
    );
}

/// Writes case `case` of a reference file as a params npz under smplx's keyword names.
fn keyword_params(reference: &Path, case: usize, out: &Path) -> HashMap<String, Field> {
    let fields = read_npz(reference).unwrap();
    write_npz(out, Compression::Stored, |npz| {
        for key in KEYWORDS {
            if let Some(Field::Array(a)) = fields.get(&format!("{case}_{key}")) {
                let shape: Vec<u64> = a.shape.iter().map(|&d| d as u64).collect();
                npz.array(key, &shape, &a.data)?;
            }
        }
        Ok(())
    })
    .unwrap();
    fields
}

#[test]
fn forward_takes_smplx_keywords_as_smplx_does() {
    let dir = tempfile::tempdir().unwrap();
    // (model, reference, case, flags): the case's options as command-line flags
    for (file, reference, case, flags) in [
        ("smplh.pkl", "smplh_ref.npz", 0, &[][..]),
        ("smplh.pkl", "smplh_ref.npz", 1, &["--flat-hand-mean"][..]),
        (
            "smplh_amass.npz",
            "smplh_amass_ref.npz",
            0,
            &["--flat-hand-mean"][..],
        ),
        ("smplx_v1.npz", "smplx_v1_ref.npz", 0, &[][..]),
        ("smplx_v1.pkl", "smplx_v1_ref.npz", 3, &[][..]),
        ("smplx_2020.npz", "smplx_2020_ref.npz", 0, &[][..]),
    ] {
        let params = dir.path().join("p.npz");
        let refs = keyword_params(&fixture(reference), case, &params);
        let out = dir.path().join("out.npz");
        let model = fixture(file);
        let args = [
            &[
                "forward",
                "--model",
                model.to_str().unwrap(),
                "--params",
                params.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ][..],
            flags,
        ]
        .concat();
        bodykit(&args);
        let got = read_npz(&out).unwrap();
        for key in ["vertices", "joints", "landmarks"] {
            let Some(Field::Array(expected)) = refs.get(&format!("{case}_{key}")) else {
                assert!(
                    !got.contains_key(key),
                    "{file}: `{key}` where smplx has none"
                );
                continue;
            };
            let a = array(&got, key);
            assert_eq!(a.shape, expected.shape, "{file} {key}");
            let e = max_abs(&a.data, &expected.data);
            assert!(e < 1e-4, "{file} case {case} {key}: f32 error {e}");
        }
    }
}

#[test]
fn forward_and_export_take_amass_poses_for_every_type() {
    let dir = tempfile::tempdir().unwrap();
    for (file, k) in [("smplh_amass.npz", 52), ("smplx_2020.npz", 55)] {
        let params = dir.path().join("poses.npz");
        let t = 3;
        let poses: Vec<f64> = (0..t * 3 * k)
            .map(|i| 0.1 * ((i * 7 % 13) as f64 - 6.0) / 6.0)
            .collect();
        write_npz(&params, Compression::Stored, |npz| {
            npz.array("poses", &[t as u64, 3 * k as u64], &poses)?;
            npz.array("trans", &[t as u64, 3], &vec![0.1; 3 * t])?;
            npz.array("betas", &[16], &[0.5; 16])
        })
        .unwrap();
        let out = dir.path().join("out.npz");
        let model = fixture(file);
        let (model, params_s, out_s) = (
            model.to_str().unwrap(),
            params.to_str().unwrap(),
            out.to_str().unwrap(),
        );
        bodykit(&[
            "forward", "--model", model, "--params", params_s, "-o", out_s,
        ]);
        let joints = array(&read_npz(&out).unwrap(), "joints");
        assert_eq!(joints.shape, [t, k, 3], "{file}");
        let glb = dir.path().join("out.glb");
        let text = bodykit(&[
            "export",
            "--model",
            model,
            "--params",
            params_s,
            "-o",
            glb.to_str().unwrap(),
        ]);
        let text = String::from_utf8_lossy(&text.stdout);
        assert!(text.contains(&format!("{k} joints")), "{file}: {text}");
    }
}
