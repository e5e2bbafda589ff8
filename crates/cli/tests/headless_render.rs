//! `bodykit render` on the GPU rasteriser of a machine without a window-system session prints
//! nothing from the graphics stack's display probe (Mesa's device-select layer asking
//! libwayland for a compositor used to print "XDG_RUNTIME_DIR is invalid or not set").

use std::process::Command;

use bodykit_io::npz::write_f32_npz;

#[test]
fn gpu_render_without_a_session_prints_no_display_probe() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("headless_render");
    std::fs::create_dir_all(&dir).unwrap();
    let params = dir.join("params.npz");
    write_f32_npz(&params, &[("poses", &[1, 72], &[0.0; 72])]).unwrap();
    let camera = dir.join("cam.json");
    let help = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(["render", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    std::fs::write(
        &camera,
        &help[help.find('{').unwrap()..=help.rfind('}').unwrap()],
    )
    .unwrap();
    let png = dir.join("body.png");
    let out = Command::new(env!("CARGO_BIN_EXE_bodykit"))
        .args(["render", "--rasterizer", "gpu"])
        .arg("--params")
        .arg(&params)
        .arg("--camera")
        .arg(&camera)
        .arg("-o")
        .arg(&png)
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("NODEVICE_SELECT")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "render failed: {stderr}");
    assert!(png.is_file());
    assert!(
        !stderr.contains("XDG_RUNTIME_DIR"),
        "display probe output on stderr: {stderr}"
    );
}
