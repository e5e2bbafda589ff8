//! External check of `model convert -o SMPL_*.pkl` with the real smplx, numpy and scipy
//! (`crates/smpl/tests/smplx_check/check_pkl.py`): smplx loads the files as they are and poses
//! like `bodykit forward` to 1e-6 m. Ignored by plain `cargo test`: it needs a Python with
//! smplx and torch (`SMPLX_PYTHON`, or the venv `smplx_check/run.sh` makes and runs it with).

use std::path::{Path, PathBuf};
use std::process::Command;

fn check_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../smpl/tests/smplx_check")
}

/// A Python that imports smplx, torch and scipy, if there is one.
fn smplx_python() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("SMPLX_PYTHON").map(PathBuf::from),
        Some(check_dir().join(".venv/bin/python")),
    ];
    candidates.into_iter().flatten().find(|python| {
        Command::new(python)
            .args(["-c", "import smplx, torch, scipy"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

#[test]
#[ignore = "needs Python with smplx and torch: run crates/smpl/tests/smplx_check/run.sh"]
fn smplx_loads_converted_pkl_and_poses_like_bodykit() {
    let python = smplx_python().expect(
        "no Python with smplx, torch and scipy: crates/smpl/tests/smplx_check/run.sh makes one",
    );
    let work = tempfile::tempdir().unwrap();
    let fixtures = bodykit_testdata::test_data("smpl/chumpy");
    let out = Command::new(python)
        .arg(check_dir().join("check_pkl.py"))
        .arg(env!("CARGO_BIN_EXE_bodykit"))
        .arg(work.path())
        .arg(fixtures)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        out.status.success(),
        "check_pkl.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
