//! Hostile and broken pickles: code-calling globals as Python's `pickle` writes them (fixtures/
//! pickles/malicious.json), truncation anywhere, lengths and shapes past the file, memo
//! amplification, deep nesting and the opcodes a model file cannot use.

mod common;

use bodykit_smpl::pickle::parse_pickle;
use bodykit_smpl::Model;
use common::fixture;

fn parse_err(bytes: &[u8]) -> String {
    parse_pickle(bytes, "hostile.pkl")
        .expect_err("must be refused")
        .to_string()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

#[test]
fn every_code_calling_global_is_refused_by_name() {
    let text = std::fs::read_to_string(fixture("pickles/malicious.json")).unwrap();
    let cases: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert!(cases.len() >= 70, "{} cases", cases.len());
    for case in &cases {
        let (name, global) = (
            case["case"].as_str().unwrap(),
            case["global"].as_str().unwrap(),
        );
        let err = parse_err(&unhex(case["hex"].as_str().unwrap()));
        assert!(
            err.contains(&format!("refusing global `{global}`")) && err.contains("hostile.pkl"),
            "{name}: {err}"
        );
    }
}

#[test]
fn a_malicious_file_is_refused_through_model_load_too() {
    let dir = tempfile::tempdir().unwrap();
    // Protocol 0 starts with MARK, not PROTO: still read (and refused) as a pickle.
    let path = dir.path().join("evil.pkl");
    std::fs::write(&path, b"(S'echo pwned'\nios\nsystem\n.").unwrap();
    let err = Model::load(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(err.contains("refusing global `os.system`"), "{err}");
}

#[test]
fn truncation_anywhere_is_an_error() {
    for name in [
        "chumpy/smpl_tiny_py3.pkl",
        "chumpy/smpl_tiny_py2.pkl",
        "pickles/chumpy_p0.pkl",
        "pickles/plain_p5.pkl",
    ] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        let n = bytes.len();
        let offsets = (0..2048.min(n)).chain((0..200).map(|i| i * n / 200));
        for end in offsets {
            let r = parse_pickle(&bytes[..end], "cut.pkl");
            assert!(r.is_err(), "{name} cut at {end} of {n} parsed");
        }
    }
}

#[test]
fn huge_declared_shapes_and_lengths_fail_before_allocating() {
    // An ndarray whose shape claims (10^12, 10^12) or (10^6, 10^6) float64 over 8 bytes of data:
    // {'v_template': _reconstruct(ndarray, (0,), b'b') BUILD (1, shape, dtype('f8'), False, 8 B)}.
    let array = |dims: &[u8]| {
        let mut p = b"\x80\x02}X\x0a\x00\x00\x00v_template".to_vec();
        p.extend(b"cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\nK\x00\x85C\x01b\x87R");
        p.extend(b"(K\x01");
        p.extend(dims);
        p.extend(b"\x86cnumpy\ndtype\nX\x02\x00\x00\x00f8\x89\x88\x87R");
        p.extend(b"(K\x03X\x01\x00\x00\x00<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb");
        p.extend(b"\x89C\x08\x00\x00\x00\x00\x00\x00\x00\x00tbs.");
        p
    };
    let tera = b"\x8a\x06\x00\x10\xa5\xd4\xe8\x00";
    let err = parse_err(&array(&[&tera[..], &tera[..]].concat()));
    assert!(
        err.contains("`v_template`") && err.contains("overflows"),
        "{err}"
    );
    let mega = b"J\x40\x42\x0f\x00";
    let err = parse_err(&array(&[&mega[..], &mega[..]].concat()));
    assert!(err.contains("needs 8000000000000 bytes, found 8"), "{err}");
    let ok = array(b"K\x01K\x01");
    assert!(parse_pickle(&ok, "ok.pkl").is_ok());

    // BINBYTES8 / BINUNICODE8 / BYTEARRAY8 / FRAME claiming 2^60 bytes.
    for op in [0x8eu8, 0x8d, 0x96, 0x95] {
        let mut p = vec![0x80, 0x05, op];
        p.extend((1u64 << 60).to_le_bytes());
        p.extend(b"abc.");
        let err = parse_err(&p);
        assert!(
            err.contains("truncated") && err.contains("1152921504606846976"),
            "0x{op:02x}: {err}"
        );
    }
    // BINSTRING / LONG4 with a negative length.
    for op in [b'T', 0x8b] {
        let err = parse_err(&[&[0x80, 0x02, op][..], &(-5i32).to_le_bytes(), b"."].concat());
        assert!(err.contains("negative length -5"), "{err}");
    }
}

#[test]
fn memo_aliases_cannot_amplify_memory() {
    // A 4000-item list, then `set(list)` 4000 times from the memo: 16 million copied items
    // from 40 kB. Python would build them; this reader stops at a few elements per file byte.
    let mut p = b"\x80\x02]q\x00(".to_vec();
    p.extend(std::iter::repeat_n(b'N', 4000));
    p.extend(b"e(");
    for _ in 0..4000 {
        p.extend(b"c__builtin__\nset\nh\x00\x85R");
    }
    p.extend(b"t.");
    let err = parse_err(&p);
    assert!(err.contains("outgrows the file"), "{err}");

    // One 100 kB string as the value of 2000 model entries: 200 MB of text fields.
    let mut p = b"\x80\x02}X\xa0\x86\x01\x00".to_vec();
    p.extend(std::iter::repeat_n(b's', 100_000));
    p.extend(b"q\x000"); // memo 0, then POP
    for i in 0..2000 {
        let key = format!("k{i:04}");
        p.extend([0x8c, key.len() as u8]);
        p.extend(key.as_bytes());
        p.extend(b"h\x00s");
    }
    p.push(b'.');
    let err = parse_err(&p);
    assert!(err.contains("outgrows the file"), "{err}");
}

#[test]
fn deep_nesting_and_cycles_cost_no_stack() {
    // 200 000 nested 1-tuples (Python loads this too): a clear error, not a stack overflow.
    let p = [&b"\x80\x02)"[..], &vec![0x85; 200_000], b"."].concat();
    assert!(parse_err(&p).contains("top-level object is not a dict"));

    // A model dict with an extra entry: a list nested 200 000 deep, built top-down through
    // the memo (the outer lists first), and a list containing itself. The dict still reads.
    let mut p = b"\x80\x02}X\x04\x00\x00\x00deep]q\x00".to_vec();
    for _ in 0..200_000 {
        p.extend(b"h\x00]q\x00a0");
    }
    p.extend(b"sX\x04\x00\x00\x00loop]q\x01h\x01asX\x01\x00\x00\x00xX\x01\x00\x00\x00ys.");
    let fields = parse_pickle(&p, "deep.pkl").unwrap();
    assert!(fields.contains_key("x"));
}

#[test]
fn opcodes_no_model_file_uses_are_refused_clearly() {
    let cases: [(&[u8], &str); 6] = [
        (b"\x80\x06}.", "pickle protocol 6"),
        (b"\x80\x05\x97.", "out-of-band buffer"),
        (b"(Pid\n.", "persistent id"),
        (b"\x80\x02X\x01\x00\x00\x00aQ.", "persistent id"),
        (b"\x80\x02\x82\x01.", "extension registry"),
        (b"\x80\x02\xff.", "unknown pickle opcode 0xff"),
    ];
    for (p, want) in cases {
        let err = parse_err(p);
        assert!(err.contains(want), "{want}: {err}");
    }
}

#[test]
fn corrupted_bytes_anywhere_give_errors_not_panics() {
    // 3000 single-byte corruptions of real pickles (protocols 0, 2, 5), each loaded as a model.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("corrupt.pkl");
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    for name in [
        "pickles/plain_p0.pkl",
        "pickles/chumpy_p2.pkl",
        "pickles/plain_p5.pkl",
    ] {
        let original = std::fs::read(fixture(name)).unwrap();
        for _ in 0..1000 {
            let mut bytes = original.clone();
            let at = next() as usize % bytes.len();
            bytes[at] = next() as u8;
            std::fs::write(&path, &bytes).unwrap();
            // Either outcome is fine (some bytes are array data); a panic fails the test.
            let _ = Model::load(path.to_str().unwrap());
        }
    }
}
