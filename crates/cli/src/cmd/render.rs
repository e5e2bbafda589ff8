//! `bodykit render`: pose a body model and render it (SH-lit grey, depth) to PNG
//! ([`bodykit_rgbd::render`]). The camera file's format, with a complete example
//! ([`EXAMPLE_CAMERA`]), is in `render --help`.

use std::path::PathBuf;

use anyhow::Context;
use bodykit_dr::Camera;
use bodykit_rgbd::render::{render_first_body, PngOutputs};
use bodykit_smpl::{Model, Params};

/// A complete `CAM.json`: 640×480, 600 px focal length, turned by π about x (y down, looking
/// at the body's front), 3 m away. `render --help` prints it.
pub const EXAMPLE_CAMERA: &str = r#"{
  "fx": 600.0, "fy": 600.0, "cx": 319.5, "cy": 239.5,
  "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0, "k3": 0.0,
  "width": 640, "height": 480,
  "rt": [3.141592653589793, 0.0, 0.0],
  "t": [0.0, 0.05, 3.0]
}"#;

/// Render the first body of a parameter file.
#[derive(clap::Args)]
#[command(after_help = camera_help())]
pub struct Args {
    /// Model file (.pkl/.npz) or built-in name ("default", "default-female", "default-male").
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Parameter file (`poses`, optional `betas`, `trans`).
    #[arg(long)]
    pub params: PathBuf,
    /// Camera JSON: fx fy cx cy k1 k2 p1 p2 k3 width height, extrinsics rt (Rodrigues) and t
    /// (a complete example follows below).
    #[arg(long)]
    pub camera: PathBuf,
    /// Output colour PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write a 16-bit depth PNG in millimetres (0 = no body).
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Override the image width from the camera file.
    #[arg(long)]
    pub width: Option<u32>,
    /// Override the image height from the camera file.
    #[arg(long)]
    pub height: Option<u32>,
    /// Rasteriser: `auto` (GPU on a hardware adapter, else CPU, which beats a software adapter
    /// such as lavapipe), `cpu` or `gpu`.
    #[arg(long, default_value = "auto", value_parser = ["auto", "cpu", "gpu"])]
    pub rasterizer: String,
}

/// The `--help` epilogue: the camera file's conventions and [`EXAMPLE_CAMERA`].
fn camera_help() -> String {
    format!(
        "CAM.json (OpenCV conventions, metres and radians): fx fy cx cy in pixels, distortion \
         k1 k2 p1 p2 k3, image width height, extrinsics rt (Rodrigues vector) and t with \
         x_cam = R(rt) x_world + t. This one looks at a body standing at the origin (y up, \
         facing +z) from 3 m in front of it:\n\n{EXAMPLE_CAMERA}"
    )
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_outputs([Some(args.output.as_path()), args.depth.as_deref()])?;
    let mut camera = Camera::load(&args.camera)?;
    camera.width = args.width.unwrap_or(camera.width);
    camera.height = args.height.unwrap_or(camera.height);
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let params = Params::load(&args.params)?;
    let out = PngOutputs {
        color: &args.output,
        depth: args.depth.as_deref(),
    };
    render_first_body(&model, &params, &camera, args.rasterizer.parse()?, &out)?;
    println!(
        "wrote {} ({}x{})",
        args.output.display(),
        camera.width,
        camera.height
    );
    if let Some(path) = &args.depth {
        println!("wrote {} (16-bit depth, mm)", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn help_shows_a_complete_camera_that_parses() {
        use clap::Args as _;
        let help = Args::augment_args(clap::Command::new("render"))
            .render_help()
            .to_string();
        let json = &help[help.find('{').unwrap()..=help.rfind('}').unwrap()];
        let cam = Camera::from_json_str(json, "--help").unwrap();
        assert_eq!((cam.width, cam.height), (640, 480));
        assert_eq!(json, EXAMPLE_CAMERA);
    }

    #[test]
    fn example_camera_parses_and_bad_fields_are_named() {
        let path = "CAM.json";
        let cam = Camera::from_json_str(EXAMPLE_CAMERA, path).unwrap();
        let bom = Camera::from_json_str(&format!("\u{feff}{EXAMPLE_CAMERA}"), path).unwrap();
        assert_eq!(bom.params(), cam.params());
        assert_eq!((cam.width, cam.height), (640, 480));
        assert_eq!((cam.fx, cam.cy, cam.t[2]), (600.0, 239.5, 3.0));
        let missing = EXAMPLE_CAMERA.replace("\"k3\": 0.0,", "");
        let err = Camera::from_json_str(&missing, path)
            .unwrap_err()
            .to_string();
        assert!(err.contains("k3"), "{err}");
        let bad = EXAMPLE_CAMERA.replace("\"width\": 640", "\"width\": 0.5");
        let err = Camera::from_json_str(&bad, path).unwrap_err().to_string();
        assert!(err.contains("width"), "{err}");
    }

    /// What the help says of the example camera: it looks at a body standing at the origin,
    /// from 3 m in front (the default body's pelvis and head are in the image, ~3 m deep).
    #[test]
    fn example_camera_looks_at_the_default_body() {
        use bodykit_smpl::joints::{HEAD, PELVIS};
        let cam = Camera::from_json_str(EXAMPLE_CAMERA, "CAM.json").unwrap();
        let joints = Model::load("default")
            .unwrap()
            .rest_joints(&bodykit_smpl::Betas::default());
        let seen = cam.project(&[joints[PELVIS], joints[HEAD]]).unwrap();
        for (uv, z) in seen.uv.iter().zip(&seen.depth) {
            assert!(
                (0.0..640.0).contains(&uv[0]) && (0.0..480.0).contains(&uv[1]),
                "{uv:?}"
            );
            assert!((z - 3.0).abs() < 0.3, "depth {z}");
        }
        assert!(
            seen.uv[1][1] < seen.uv[0][1],
            "the head is above the pelvis (y down)"
        );
    }
}
