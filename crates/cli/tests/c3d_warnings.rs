//! `bodykit c3d info` on a file whose label is not UTF-8 reads it, decoded lossily, and says
//! which label it repaired on stderr.

use std::process::Command;

use bodykit_c3d::{write_bytes, Points, WriteOptions};

#[test]
fn a_non_utf8_label_is_read_with_a_warning_naming_it() {
    let points = Points::markers(
        vec!["LASI".into(), "RASI".into()],
        100.0,
        vec![[0.1, 1.0, 0.0]; 4],
    );
    let mut bytes = write_bytes(&points, &WriteOptions::default()).unwrap();
    let at = bytes.windows(4).position(|w| w == b"RASI").unwrap();
    bytes[at + 1] = 0xFF;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("latin1.c3d");
    std::fs::write(&file, bytes).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(["c3d", "info", "--json"])
        .arg(&file)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("latin1.c3d: POINT:LABELS entry 1 is not UTF-8 (bytes 52 FF 53 49)"),
        "{stderr}"
    );
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["points"][0]["label"], "LASI", "{info}");
    assert_eq!(info["points"][1]["label"], "R\u{FFFD}SI", "{info}");
}
