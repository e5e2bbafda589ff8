//! Runs the Python package's pytest suite (tests/python) as part of `cargo test`.
//!
//! It loads the extension this `cargo test` built (`deps/libbodykit_native.so`, a dependency of
//! this test, so no nested cargo and no second target directory): the package's Python files
//! and that library are linked into `<target>/<profile>/py-stage/bodykit`, which goes on
//! PYTHONPATH. The suite compares against the `bodykit` binary of the same build
//! (`BODYKIT_CLI`), which `cargo test --workspace` builds for the CLI's tests. The venv
//! (numpy, scipy, pytest from requirements.txt) is made once in `<target>/py-venv` and remade
//! when requirements.txt or the Python changes. `PYTHON` names the interpreter (default
//! `python3`); `PYTEST_ARGS` adds arguments (e.g. `-k mosh`).

use std::path::{Path, PathBuf};
use std::process::Command;

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

/// `<target>/<profile>`: this test binary lives in its `deps/`.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    exe.parent()
        .and_then(Path::parent)
        .expect("test binary in <profile>/deps")
        .to_path_buf()
}

fn run(cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{cmd:?} failed:\n{text}");
    text
}

/// The venv's python, made or remade when its stamp (requirements + interpreter version)
/// differs.
fn venv(target: &Path) -> PathBuf {
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let version = run(Command::new(&python).arg("--version"));
    let requirements = Path::new(MANIFEST).join("tests/requirements.txt");
    let wanted = version + &std::fs::read_to_string(&requirements).expect("requirements.txt");
    let dir = target.join("py-venv");
    let stamp = dir.join("bodykit-stamp.txt");
    let venv_python = dir.join("bin/python");
    if std::fs::read_to_string(&stamp).ok().as_deref() == Some(wanted.as_str()) {
        return venv_python;
    }
    if dir.exists() {
        std::fs::remove_dir_all(&dir).expect("removing the old venv");
    }
    run(Command::new(&python).args(["-m", "venv"]).arg(&dir));
    run(Command::new(&venv_python)
        .args(["-m", "pip", "install", "-q", "-r"])
        .arg(&requirements));
    std::fs::write(&stamp, wanted).expect("writing the venv stamp");
    venv_python
}

/// `<profile>/py-stage`, holding `bodykit/` as an installed wheel would: the Python files and
/// the extension built by this `cargo test`.
fn stage(profile: &Path) -> PathBuf {
    let library = profile.join("deps").join(format!(
        "{}bodykit_native{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    assert!(library.is_file(), "{} not built", library.display());
    let root = profile.join("py-stage");
    let package = root.join("bodykit");
    if root.exists() {
        std::fs::remove_dir_all(&root).expect("clearing py-stage");
    }
    std::fs::create_dir_all(&package).expect("creating py-stage");
    let source = Path::new(MANIFEST).join("python/bodykit");
    for entry in std::fs::read_dir(&source).expect("python/bodykit") {
        let path = entry.expect("python/bodykit entry").path();
        if path
            .extension()
            .is_some_and(|e| e == "py" || e == "pyi" || e == "typed")
        {
            link(&path, &package.join(path.file_name().expect("file name")));
        }
    }
    link(&library, &package.join("_native.abi3.so"));
    root
}

fn link(from: &Path, to: &Path) {
    std::os::unix::fs::symlink(from, to)
        .unwrap_or_else(|e| panic!("linking {} to {}: {e}", to.display(), from.display()));
}

#[test]
fn pytest_suite_passes() {
    let profile = profile_dir();
    let target = profile.parent().expect("target dir");
    let python = venv(target);
    let stage = stage(&profile);
    let mut cmd = Command::new(&python);
    cmd.args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(Path::new(MANIFEST).join("tests/python"))
        .env("PYTHONPATH", &stage)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env("BODYKIT_CLI", profile.join("bodykit"))
        .env(
            "BODYKIT_TESTDATA",
            Path::new(MANIFEST).join("../../testdata"),
        );
    if let Ok(extra) = std::env::var("PYTEST_ARGS") {
        cmd.args(extra.split_whitespace());
    }
    println!("{}", run(&mut cmd));
}
