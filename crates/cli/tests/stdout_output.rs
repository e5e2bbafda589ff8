//! `-o -` writes a command's one output file to stdout (#23): the bytes on stdout equal those
//! the same command writes to a file, and nothing else is printed there.

use std::path::Path;
use std::process::Command;

use bodykit_io::npz::write_f32_npz;

/// Runs `bodykit args...` and returns its stdout, asserting success.
fn bodykit(args: &[&str]) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// Runs `args` with `-o FILE` and with `-o -`: stdout of the second equals FILE.
fn same_bytes_on_stdout(args: &[&str], file: &Path) {
    bodykit(&[args, &["-o", file.to_str().unwrap()]].concat());
    let stdout = bodykit(&[args, &["-o", "-"]].concat());
    assert_eq!(stdout, std::fs::read(file).unwrap(), "{args:?}");
}

#[test]
fn measure_forward_and_c3d_export_write_their_file_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("params.npz");
    write_f32_npz(&params, &[("poses", &[1, 72], &[0.0; 72])]).unwrap();
    let p = params.to_str().unwrap();
    same_bytes_on_stdout(&["measure", "--params", p], &dir.path().join("m.json"));
    same_bytes_on_stdout(
        &["forward", "--model", "default", "--params", p],
        &dir.path().join("posed.npz"),
    );
    let c3d = bodykit_testdata::test_data("mocap/ezc3d_BTS.c3d");
    same_bytes_on_stdout(
        &["c3d", "export", c3d.to_str().unwrap()],
        &dir.path().join("markers.npz"),
    );
}

/// Commands whose output is a folder of files refuse `-` before any work, and create nothing.
#[test]
fn folder_outputs_refuse_stdout() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &[
            "rgbd-synthetic",
            "-o",
            "-",
            "--subjects",
            "1",
            "--rasterizer",
            "cpu",
        ][..],
        &["demo", "--out", "-", "--frames", "2"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} accepted `-`");
        assert!(stderr.contains("not stdout"), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?} printed to stdout");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{args:?}"
        );
    }
}
