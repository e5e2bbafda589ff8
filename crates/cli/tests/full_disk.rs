//! `measure -o` on a full disk (#23), simulated by `ulimit -f 0` (every write to a file fails
//! with EFBIG, SIGXFSZ ignored): a non-zero exit whose message names the file, the old file
//! kept, no temporary left, and nothing printed (the file is written before the JSON is).
#![cfg(unix)]

use std::process::Command;

use bodykit_io::npz::write_f32_npz;

#[test]
fn measure_on_a_full_disk_fails_naming_the_file_and_keeps_the_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("params.npz");
    write_f32_npz(&params, &[("poses", &[1, 72], &[0.0; 72])]).unwrap();
    let json = dir.path().join("m.json");
    std::fs::write(&json, "old").unwrap();
    let out = Command::new("sh")
        .args(["-c", "ulimit -f 0; trap '' XFSZ; exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_bodykit"))
        .args(["measure", "--params", params.to_str().unwrap(), "-o"])
        .arg(&json)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains(json.to_str().unwrap()), "{stderr}");
    assert!(stderr.contains("File too large"), "{stderr}");
    assert!(out.stdout.is_empty(), "printed before writing");
    assert_eq!(std::fs::read_to_string(&json).unwrap(), "old");
    let mut names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names, ["m.json", "params.npz"], "a temporary file was left");
}
