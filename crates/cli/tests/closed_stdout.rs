//! A closed stdout (`bodykit ... | head -1`) ends `bodykit` by SIGPIPE, the conventional
//! status, with no panic; files a command writes are complete all the same.
#![cfg(unix)]

use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};

use bodykit_io::npz::write_f32_npz;

/// Runs `bodykit args...` with its stdout a pipe whose reading end is closed at once;
/// returns the exit status and stderr.
fn with_closed_stdout(args: &[&str]) -> (std::process::ExitStatus, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    (
        out.status,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn printing_commands_end_by_sigpipe_without_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("params.npz");
    write_f32_npz(&params, &[("poses", &[1, 72], &[0.0; 72])]).unwrap();
    let json = dir.path().join("measurements.json");
    let posed = dir.path().join("posed.npz");
    let p = params.to_str().unwrap();
    let layout = dir.path().join("layout.json");
    let runs: [&[&str]; 4] = [
        &["model", "info", "default"],
        &[
            "markers",
            "show",
            "cmu41",
            "--json",
            layout.to_str().unwrap(),
        ],
        &[
            "forward",
            "--model",
            "default",
            "--params",
            p,
            "-o",
            posed.to_str().unwrap(),
        ],
        &["measure", "--params", p, "-o", json.to_str().unwrap()],
    ];
    for args in runs {
        let (status, stderr) = with_closed_stdout(args);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_eq!(
            status.signal(),
            Some(libc::SIGPIPE),
            "{args:?}: {status:?} {stderr}"
        );
    }
    // The commands wrote their files before printing.
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(written["measurements"]["height"].as_f64().unwrap() > 100.0);
    assert!(posed.is_file());
    assert!(std::fs::read_to_string(&layout)
        .unwrap()
        .contains("markersets"));
}
