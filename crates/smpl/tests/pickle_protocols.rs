//! Pickle protocols 0–5 as Python's `pickle` writes them, of a tiny model in the official
//! chumpy layout and in the plain-numpy layout smplx's `clean_ch.py` re-saves (fixtures/pickles,
//! make_pickles.py): every field equals what numpy itself saved of the same arrays.

mod common;

use std::collections::HashMap;

use bodykit_io::array::{Csc, Field};
use bodykit_io::npz::read_npz;
use bodykit_smpl::pickle::read_pickle;
use bodykit_smpl::Model;
use common::{fixture, same_data};

fn pickles(layout: &str) -> Vec<String> {
    (0..=5)
        .map(|p| format!("pickles/{layout}_p{p}.pkl"))
        .collect()
}

fn read(name: &str) -> HashMap<String, Field> {
    read_pickle(&fixture(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// The reference arrays numpy saved (J_regressor dense, scalars as float64).
fn reference() -> HashMap<String, Field> {
    read_npz(&fixture("pickles/tiny_arrays.npz")).unwrap()
}

fn dense(m: &Csc) -> Vec<f64> {
    let (rows, cols) = m.shape;
    let mut d = vec![0.0; rows * cols];
    for c in 0..cols {
        for p in m.indptr[c]..m.indptr[c + 1] {
            d[m.indices[p] * cols + c] = m.data[p];
        }
    }
    d
}

/// Every reference field is in `fields` with equal shape and values (bit for bit).
fn matches_reference(name: &str, fields: &HashMap<String, Field>, keys: &[&str]) {
    let reference = reference();
    for &key in keys {
        let Some(Field::Array(want)) = reference.get(key) else {
            panic!("tiny_arrays.npz lacks {key}")
        };
        match fields.get(key) {
            Some(Field::Array(got)) => assert_eq!(got, want, "{name}: {key}"),
            Some(Field::Sparse(m)) => {
                assert_eq!([m.shape.0, m.shape.1], want.shape[..], "{name}: {key}");
                assert_eq!(dense(m), want.data, "{name}: {key}");
            }
            other => panic!("{name}: {key} is {other:?}"),
        }
    }
}

const MODEL_KEYS: [&str; 10] = [
    "v_template",
    "shapedirs",
    "posedirs",
    "weights",
    "weights_prior",
    "J",
    "J_regressor",
    "kintree_table",
    "f",
    "vert_sym_idxs",
];

#[test]
fn chumpy_layout_loads_at_every_protocol() {
    for name in pickles("chumpy") {
        let fields = read(&name);
        matches_reference(&name, &fields, &MODEL_KEYS);
        assert_eq!(
            fields["bs_type"],
            Field::Text(vec!["lrotmin".into()]),
            "{name}"
        );
    }
}

#[test]
fn plain_numpy_layout_loads_at_every_protocol_with_its_scalars() {
    let extra = ["scale", "num_betas", "flag", "height", "big", "neg"];
    let names = pickles("plain")
        .into_iter()
        .chain(["pickles/plain_csr_p4.pkl".into()])
        .chain(["pickles/plain_csr_array_p5.pkl".into()]);
    for name in names {
        let fields = read(&name);
        matches_reference(&name, &fields, &MODEL_KEYS);
        matches_reference(&name, &fields, &extra);
    }
}

#[test]
fn every_protocol_gives_the_same_model_through_model_load() {
    let load =
        |n: &str| Model::load(fixture(n).to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    let first = load("pickles/chumpy_p0.pkl");
    assert_eq!(first.num_joints(), 24);
    for name in pickles("chumpy").iter().chain(&pickles("plain")) {
        same_data(&first, &load(name), name);
    }
}

#[test]
fn a_derived_chumpy_node_is_named_in_a_clear_error() {
    let err = read_pickle(&fixture("pickles/derived_p2.pkl"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`J`") && err.contains("derived chumpy node `chumpy.ch_ops.dot`"),
        "{err}"
    );
}

#[test]
fn protocol_0_string_literals_and_unicode_escapes_decode_as_python_reads_them() {
    let text = std::fs::read_to_string(fixture("pickles/text_forms.json")).unwrap();
    let cases: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    for case in &cases {
        let hex = case["hex"].as_str().unwrap();
        let bytes: Vec<u8> = (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
            .collect();
        let fields = bodykit_smpl::pickle::parse_pickle(&bytes, "text.pkl").unwrap();
        let want = case["text"].as_str().unwrap();
        assert_eq!(fields["value"], Field::Text(vec![want.into()]), "{hex}");
    }
}

#[test]
fn opcodes_python_writes_only_for_huge_or_unusual_objects_read_as_python_reads_them() {
    let text = std::fs::read_to_string(fixture("pickles/rare_opcodes.json")).unwrap();
    let case: serde_json::Value = serde_json::from_str(&text).unwrap();
    let hex = case["hex"].as_str().unwrap();
    let bytes: Vec<u8> = (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
        .collect();
    let fields = bodykit_smpl::pickle::parse_pickle(&bytes, "rare.pkl").unwrap();
    for (key, want) in case["text"].as_object().unwrap() {
        let want = Field::Text(vec![want.as_str().unwrap().into()]);
        assert_eq!(fields[key.as_str()], want, "{key}");
    }
    for (key, want) in case["numbers"].as_object().unwrap() {
        let Field::Array(a) = &fields[key.as_str()] else {
            panic!("{key}")
        };
        assert_eq!(
            (a.shape.len(), a.data[0]),
            (0, want.as_f64().unwrap()),
            "{key}"
        );
    }
}
