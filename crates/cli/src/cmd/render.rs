//! `bodykit render`: pose a body model and render it (SH-lit grey, depth) to PNG. The camera
//! file's format, with a complete example ([`EXAMPLE_CAMERA`]), is in `render --help`.

use std::path::PathBuf;

use anyhow::{bail, Context};
use bodykit_dr::render::{Attributes, Renderer};
use bodykit_dr::{Camera, CpuRasterizer, Image, Light, Rasterizer, SphericalHarmonics};
use bodykit_smpl::{Model, Params, Skinning};
use glam::DVec3;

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
    let mut camera = Camera::load(&args.camera)?;
    camera.width = args.width.unwrap_or(camera.width);
    camera.height = args.height.unwrap_or(camera.height);
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let params = Params::load(&args.params)?;
    if params.num_bodies() == 0 {
        bail!("{}: no bodies in the parameter file", args.params.display());
    }
    let out = model.forward(
        params.betas_for(0, &model),
        params.pose_for(0, &model)?,
        params.trans[0],
        Skinning::Lbs,
    )?;
    let rasterizer: Box<dyn Rasterizer + Send + Sync> = match args.rasterizer.as_str() {
        "cpu" => Box::new(CpuRasterizer::default()),
        "gpu" => Box::new(bodykit_dr::raster::GpuRasterizer::new()?),
        _ => bodykit_dr::raster::best_available().0,
    };
    let renderer = Renderer::new(model.faces.clone(), rasterizer);
    let (color, depth) = render_body(&renderer, &camera, &out.vertices, args.depth.is_some())?;
    bodykit_io::atomic::write_bytes(&args.output, &color.encode_png()?)?;
    println!(
        "wrote {} ({}x{})",
        args.output.display(),
        camera.width,
        camera.height
    );
    if let (Some(path), Some(depth)) = (&args.depth, depth) {
        bodykit_io::atomic::write_bytes(path, &depth.encode_depth_png_mm()?)?;
        println!("wrote {} (16-bit depth, mm)", path.display());
    }
    Ok(())
}

/// The SH-lit grey image of `vertices` and, if asked, its depth image (metres, 0 = no body).
fn render_body(
    renderer: &Renderer,
    camera: &Camera,
    vertices: &[DVec3],
    with_depth: bool,
) -> anyhow::Result<(Image, Option<Image>)> {
    let light = SphericalHarmonics {
        coeffs: [2.2, 0.6, 0.3, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
        color: [1.0; 3],
    };
    let shading = light.shade(
        vertices,
        &renderer.faces,
        &vec![[0.75; 3]; vertices.len()],
        false,
    )?;
    let colors = shading.colors.concat();
    let attrs = Attributes::PerVertex {
        values: &colors,
        channels: 3,
    };
    let color = renderer.render(camera, vertices, attrs)?.image;
    let depth = with_depth
        .then(|| renderer.render(camera, vertices, Attributes::Depth))
        .transpose()?
        .map(|f| f.image);
    Ok((color, depth))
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

    /// The default body seen by the example camera (reduced to 160×120): the body covers the
    /// image centre, depth there is ~3 m (the camera distance) and 0 off the body.
    #[test]
    fn an_oversized_image_is_refused_before_rendering() {
        let mut cam = Camera::from_json_str(EXAMPLE_CAMERA, "CAM.json").unwrap();
        (cam.width, cam.height) = (16384, 16384);
        let renderer = Renderer::new(vec![[0, 1, 2]], Box::new(CpuRasterizer::default()));
        let verts = [
            DVec3::ZERO,
            DVec3::new(0.1, 0.0, 0.0),
            DVec3::new(0.0, 0.1, 0.0),
        ];
        let err = render_body(&renderer, &cam, &verts, true).unwrap_err();
        assert!(err.to_string().contains("16384x16384"), "{err}");
    }

    #[test]
    fn default_body_renders_with_depth() {
        let model = Model::load("default").unwrap();
        let out = model
            .forward(
                &vec![0.0; model.num_betas],
                &vec![0.0; 3 * model.num_joints()],
                DVec3::ZERO,
                Skinning::Lbs,
            )
            .unwrap();
        let mut cam = Camera::from_json_str(EXAMPLE_CAMERA, "CAM.json").unwrap();
        (cam.fx, cam.fy, cam.cx, cam.cy) = (150.0, 150.0, 79.5, 59.5);
        (cam.width, cam.height) = (160, 120);
        let renderer = Renderer::new(model.faces.clone(), Box::new(CpuRasterizer::default()));
        let (color, depth) = render_body(&renderer, &cam, &out.vertices, true).unwrap();
        let depth = depth.unwrap();
        let covered = depth.data.iter().filter(|&&d| d > 0.0).count();
        assert!(
            covered > 300 && covered < 160 * 120 / 2,
            "{covered} body pixels"
        );
        let body: Vec<f64> = depth.data.iter().copied().filter(|&d| d > 0.0).collect();
        let mean = body.iter().sum::<f64>() / body.len() as f64;
        assert!((mean - 3.0).abs() < 0.2, "mean body depth {mean}");
        let p = depth.index(80, 60, 0);
        assert!(
            depth.data[p] > 2.7 && depth.data[p] < 3.3,
            "centre depth {}",
            depth.data[p]
        );
        assert!(
            color.data[3 * p] > 0.1,
            "the lit body is not black at the centre"
        );
        assert_eq!(depth.data[0], 0.0);
    }
}
