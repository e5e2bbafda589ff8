//! External checks of the glTF export, ignored by plain `cargo test` (they need the tools, and
//! fail naming a missing one): the Khronos glTF-Validator must report 0 errors and 0 warnings;
//! Blender 3.4 and three.js's GLTFLoader must import the GLB and evaluate vertices
//! within 0.01 mm of `Model::forward` at several frames, for a body in SMPL's Y-up axes and
//! for a MoSh-style Z-up capture with sparse morph targets, which must stand (head above
//! foot) in both, and in Blender match the capture's OBJs as they are. `gltf_check/run.sh`
//! installs the tools and runs these with `--ignored --nocapture`.

mod export_support;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use bodykit_smpl::export::{self, Axis, GltfDocument, GltfOptions, Motion};
use glam::DVec3;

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

/// The world a fixture's motion lives in.
#[derive(Clone, Copy, PartialEq)]
enum World {
    /// SMPL's own axes (y up): the synthetic body with dense pose correctives.
    YUp,
    /// A Z-up capture world exported as `bodykit mosh` does (`GltfOptions::up` = +Z), with
    /// the body whose correctives are sparse morph targets.
    ZUp,
}

/// Fails the test, naming the missing `tool` and what installs it, unless `present`.
fn require(present: bool, tool: &str) {
    assert!(
        present,
        "{tool} is not installed: crates/smpl/tests/gltf_check/run.sh installs it and runs these"
    );
}

/// The exported files: an animated GLB and .gltf, a static GLB of one frame, and references:
/// `reference.json` (forward pass in glTF axes) and, for [`World::ZUp`], each checked frame's
/// OBJ in the capture world and `capture.json` (those OBJs read back, in Blender's axes).
struct Fixture {
    dir: PathBuf,
}

impl Fixture {
    fn new(name: &str, world: World) -> Fixture {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("gltf_check_{name}"));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let (model, (betas, poses, trans), up) = match world {
            World::YUp => (
                export_support::model(4, 0.01),
                export_support::motion(FRAMES),
                Axis::Y,
            ),
            World::ZUp => (
                export_support::localised_model(),
                export_support::z_up_motion(FRAMES),
                Axis::Z,
            ),
        };
        let motion = Motion {
            betas: &betas,
            poses: &poses,
            trans: &trans,
            fps: FPS,
        };
        let options = GltfOptions {
            up,
            ..GltfOptions::default()
        };
        let doc = GltfDocument::animated(&model, &motion, &options).unwrap();
        doc.write(&dir.join("body.glb")).unwrap();
        doc.write(&dir.join("body.gltf")).unwrap();
        let (mut gltf_axes, mut capture) = (Vec::new(), Vec::new());
        for &t in &CHECKED_FRAMES {
            let posed = export_support::posed(&model, (&betas, &poses, &trans), t);
            let vertices = match world {
                World::YUp => posed.clone(),
                World::ZUp => {
                    let obj = dir.join(format!("frame{t}.obj"));
                    export::obj::write(&obj, &posed, &model.faces).unwrap();
                    export_support::read_obj(&obj)
                }
            };
            let bytes = |v: DVec3| v.to_array().into_iter().flat_map(f64::to_le_bytes);
            capture.extend(vertices.iter().flat_map(|&v| bytes(v)));
            // Capture to glTF axes: +Z up to +Y up is (x, y, z) -> (x, z, -y).
            let turned = vertices.iter().map(|&v| match world {
                World::YUp => v,
                World::ZUp => DVec3::new(v.x, v.z, -v.y),
            });
            gltf_axes.extend(turned.flat_map(bytes));
            if t == CHECKED_FRAMES[1] {
                GltfDocument::static_mesh(&posed, &model.faces, up)
                    .unwrap()
                    .write(&dir.join("frame.glb"))
                    .unwrap();
            }
        }
        let meta = |vertices: &str, axes: &str| {
            let mut meta = serde_json::json!({
                "frames": CHECKED_FRAMES, "fps": FPS, "num_vertices": model.num_vertices(),
                "vertices": vertices,
                "head": export_support::HEAD_VERTEX, "foot": export_support::FOOT_VERTEX,
            });
            if !axes.is_empty() {
                meta["axes"] = axes.into();
            }
            meta.to_string()
        };
        fs::write(dir.join("reference.bin"), gltf_axes).unwrap();
        fs::write(dir.join("reference.json"), meta("reference.bin", "")).unwrap();
        if world == World::ZUp {
            fs::write(dir.join("capture.bin"), capture).unwrap();
            fs::write(dir.join("capture.json"), meta("capture.bin", "blender")).unwrap();
        }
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

/// Asserts that every checked frame has the head at least 0.5 m above the foot.
fn assert_stands(result: &serde_json::Value, viewer: &str) {
    let heights = result["head_above_foot_m"].as_array().unwrap();
    assert!(
        heights.iter().all(|h| h.as_f64().unwrap() > 0.5),
        "{viewer}: the body does not stand: head above foot {heights:?}"
    );
}

/// Largest deviation a viewer may show from bodykit's vertices: 0.01 mm.
const TOLERANCE_M: f64 = 1e-5;

#[test]
#[ignore = "needs the glTF validator, three.js and Blender: run crates/smpl/tests/gltf_check/run.sh"]
fn khronos_validator_reports_no_errors_or_warnings() {
    require(node_package("gltf-validator"), "gltf-validator");
    for (name, world) in [("validator", World::YUp), ("validator_zup", World::ZUp)] {
        let fixture = Fixture::new(name, world);
        for file in ["body.glb", "body.gltf", "frame.glb"] {
            let mut command = Command::new("node");
            command
                .arg(check_dir().join("validate.mjs"))
                .arg(fixture.path(file));
            let out = command.output().unwrap();
            let report = json_line(&String::from_utf8_lossy(&out.stdout), "");
            println!("gltf-validator {name}/{file}: {report}");
            assert_eq!(report["errors"], 0, "{file}: {report}");
            assert_eq!(report["warnings"], 0, "{file}: {report}");
            assert!(out.status.success());
        }
    }
}

/// Imports `glb` into Blender and measures it against `reference` (see blender_check.py).
fn blender(fixture: &Fixture, reference: &str) -> serde_json::Value {
    let stdout = run(Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(check_dir().join("blender_check.py"))
        .arg("--")
        .args([fixture.path("body.glb"), fixture.path(reference)]));
    json_line(&stdout, "BODYKIT_BLENDER ")
}

#[test]
#[ignore = "needs the glTF validator, three.js and Blender: run crates/smpl/tests/gltf_check/run.sh"]
fn blender_import_matches_the_forward_pass() {
    require(installed("blender"), "blender");
    let fixture = Fixture::new("blender", World::YUp);
    let result = blender(&fixture, "reference.json");
    println!("blender (y-up, dense morph targets): {result}");
    let deviation = result["max_deviation_m"].as_f64().unwrap();
    assert!(deviation < TOLERANCE_M, "Blender deviates {deviation} m");
}

#[test]
#[ignore = "needs the glTF validator, three.js and Blender: run crates/smpl/tests/gltf_check/run.sh"]
fn blender_shows_a_z_up_capture_standing_in_its_own_coordinates() {
    require(installed("blender"), "blender");
    let fixture = Fixture::new("blender_zup", World::ZUp);
    // Blender's importer turns glTF's +Y up back to its own +Z: the capture's OBJ as it is.
    let result = blender(&fixture, "capture.json");
    println!("blender (z-up capture, sparse morph targets) vs the OBJs: {result}");
    let deviation = result["max_deviation_m"].as_f64().unwrap();
    assert!(deviation < TOLERANCE_M, "Blender deviates {deviation} m");
    assert_stands(&result, "Blender");
}

/// Loads `body.glb` with three.js and measures it against `reference.json`.
fn three(fixture: &Fixture) -> serde_json::Value {
    let stdout = run(Command::new("node")
        .arg(check_dir().join("three_check.mjs"))
        .args([fixture.path("body.glb"), fixture.path("reference.json")]));
    json_line(&stdout, "")
}

#[test]
#[ignore = "needs the glTF validator, three.js and Blender: run crates/smpl/tests/gltf_check/run.sh"]
fn three_js_import_matches_the_forward_pass() {
    require(node_package("three"), "three");
    for (name, world) in [("three", World::YUp), ("three_zup", World::ZUp)] {
        let result = three(&Fixture::new(name, world));
        println!("three.js {name}: {result}");
        let deviation = result["max_deviation_m"].as_f64().unwrap();
        assert!(deviation < TOLERANCE_M, "three.js deviates {deviation} m");
        if world == World::ZUp {
            assert_stands(&result, "three.js");
        }
    }
}
