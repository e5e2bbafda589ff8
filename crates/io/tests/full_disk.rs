//! A full disk (#23), simulated by lowering RLIMIT_FSIZE to 0 so that every write to a file
//! fails with EFBIG: the writer returns the error naming the file, the target keeps its old
//! content, and no temporary file is left. The writes run in a child (this test binary again,
//! under `ulimit -f 0` with SIGXFSZ ignored), so the limit binds no other test.
#![cfg(unix)]

use std::path::Path;
use std::process::Command;

use bodykit_io::npz::{write_npz, Compression};

/// Set in the child to the target it writes; unset, the child test does nothing.
const TARGET: &str = "BODYKIT_IO_FULL_DISK_TARGET";

/// The child: writes the target with both writers and prints their errors.
#[test]
fn writes_under_a_zero_file_size_limit() {
    let Some(target) = std::env::var_os(TARGET) else {
        return;
    };
    let target = Path::new(&target);
    let bytes = bodykit_io::atomic::write_bytes(target, &[7u8; 1 << 16]).unwrap_err();
    let npz = write_npz(target, Compression::Stored, |npz| {
        npz.array("data", &[1 << 14], &[1.0f32; 1 << 14])
    })
    .unwrap_err();
    println!("bytes error: {bytes}\nnpz error: {npz}");
}

#[test]
fn a_full_disk_is_an_error_and_keeps_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out.bin");
    std::fs::write(&target, b"old content").unwrap();
    let out = Command::new("sh")
        .args(["-c", "ulimit -f 0; trap '' XFSZ; exec \"$0\" \"$@\""])
        .arg(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "writes_under_a_zero_file_size_limit",
            "--nocapture",
        ])
        .env(TARGET, &target)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let name = target.display().to_string();
    for line in ["bytes error: ", "npz error: "] {
        let message = stdout
            .lines()
            .find_map(|l| l.strip_prefix(line))
            .unwrap_or_else(|| panic!("no `{line}` in {stdout}"));
        assert!(message.contains(&name), "{message}");
        assert!(message.contains("File too large"), "{message}");
    }
    assert!(
        stdout.contains("`data`"),
        "the npz error names the array: {stdout}"
    );
    assert_eq!(std::fs::read(&target).unwrap(), b"old content");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["out.bin"], "a temporary file was left behind");
}
