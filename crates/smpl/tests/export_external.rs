//! External checks of the glTF export, run only where the tools are installed (CI machines
//! without them print "skipped: ..."): the Khronos glTF-Validator must report 0 errors and
//! 0 warnings; Blender 3.4 and three.js's GLTFLoader must import the GLB and evaluate vertices
//! matching `Model::forward` at several frames. `gltf_check/run.sh` installs the tools and
//! runs this with `--nocapture`.

mod export_support;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use bodykit_smpl::export;
use bodykit_smpl::Skinning;

const FPS: f64 = 30.0;
const FRAMES: usize = 10;
const CHECKED_FRAMES: [usize; 4] = [0, 3, 6, 9];

fn check_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gltf_check")
}

/// Whether `program` runs (`--version` succeeds).
fn installed(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether node and the npm package `name` in `gltf_check/node_modules` are available.
fn node_package(name: &str) -> bool {
    installed("node") && check_dir().join("node_modules").join(name).is_dir()
}

/// The exported files: an animated GLB and .gltf, a static GLB, and the forward-pass reference.
struct Fixture {
    dir: PathBuf,
}

impl Fixture {
    fn new(name: &str) -> Fixture {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("gltf_check_{name}"));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let model = export_support::model(4, 0.01);
        let (doc, (betas, poses, trans)) = export_support::animated(&model, FRAMES, FPS);
        doc.write(&dir.join("body.glb")).unwrap();
        doc.write(&dir.join("body.gltf")).unwrap();
        let mut reference = Vec::new();
        for &t in &CHECKED_FRAMES {
            let out = model
                .forward(
                    &betas,
                    &poses[72 * t..72 * (t + 1)],
                    trans[t],
                    Skinning::Lbs,
                )
                .unwrap();
            reference.extend(out.vertices.iter().flatten().flat_map(|x| x.to_le_bytes()));
            if t == CHECKED_FRAMES[1] {
                export::write_mesh(&dir.join("frame.glb"), &out.vertices, &model.faces).unwrap();
            }
        }
        fs::write(dir.join("reference.bin"), reference).unwrap();
        let meta = serde_json::json!({
            "frames": CHECKED_FRAMES, "fps": FPS, "num_vertices": model.num_vertices(),
            "vertices": "reference.bin",
        });
        fs::write(dir.join("reference.json"), meta.to_string()).unwrap();
        Fixture { dir }
    }

    fn path(&self, name: &str) -> String {
        self.dir.join(name).to_string_lossy().into_owned()
    }
}

/// Runs a command, returning stdout; panics with its output when it fails.
fn run(command: &mut Command) -> String {
    let out = command.output().expect("command starts");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{command:?} failed: {}\nstdout:\n{stdout}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The JSON object on the last line of `stdout` that starts with `prefix`.
fn json_line(stdout: &str, prefix: &str) -> serde_json::Value {
    let line = stdout
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix(prefix))
        .unwrap_or_else(|| panic!("no `{prefix}` line in:\n{stdout}"));
    serde_json::from_str(line.trim()).unwrap()
}

#[test]
fn khronos_validator_reports_no_errors_or_warnings() {
    if !node_package("gltf-validator") {
        println!("skipped: gltf-validator not installed (run crates/smpl/tests/gltf_check/run.sh)");
        return;
    }
    let fixture = Fixture::new("validator");
    for file in ["body.glb", "body.gltf", "frame.glb"] {
        let mut command = Command::new("node");
        command
            .arg(check_dir().join("validate.mjs"))
            .arg(fixture.path(file));
        let out = command.output().unwrap();
        let report = json_line(&String::from_utf8_lossy(&out.stdout), "");
        println!("gltf-validator {file}: {report}");
        assert_eq!(report["errors"], 0, "{file}: {report}");
        assert_eq!(report["warnings"], 0, "{file}: {report}");
        assert!(out.status.success());
    }
}

#[test]
fn blender_import_matches_the_forward_pass() {
    if !installed("blender") {
        println!("skipped: blender not installed (apt-get install blender python3-numpy)");
        return;
    }
    let fixture = Fixture::new("blender");
    let stdout = run(Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(check_dir().join("blender_check.py"))
        .arg("--")
        .args([fixture.path("body.glb"), fixture.path("reference.json")]));
    let result = json_line(&stdout, "BODYKIT_BLENDER ");
    println!("blender: {result}");
    let deviation = result["max_deviation_m"].as_f64().unwrap();
    assert!(
        deviation < 1e-3,
        "Blender deviates {deviation} m (limit 1 mm)"
    );
}

#[test]
fn three_js_import_matches_the_forward_pass() {
    if !node_package("three") {
        println!("skipped: three not installed (run crates/smpl/tests/gltf_check/run.sh)");
        return;
    }
    let fixture = Fixture::new("three");
    let stdout = run(Command::new("node")
        .arg(check_dir().join("three_check.mjs"))
        .args([fixture.path("body.glb"), fixture.path("reference.json")]));
    let result = json_line(&stdout, "");
    println!("three.js: {result}");
    let deviation = result["max_deviation_m"].as_f64().unwrap();
    assert!(deviation < 1e-4, "three.js deviates {deviation} m");
}
