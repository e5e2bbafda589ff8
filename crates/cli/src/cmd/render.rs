//! `bodykit render`: pose a body model and render it (SH-lit grey, depth) to PNG.

use std::path::PathBuf;

use anyhow::{bail, Context};
use bodykit_dr::render::{Attributes, Renderer};
use bodykit_dr::{Camera, CpuRasterizer, Light, Rasterizer, SphericalHarmonics};
use bodykit_smpl::{Model, Params, Skinning};

/// Render the first body of a parameter file.
#[derive(clap::Args)]
pub struct Args {
    /// Model file (.pkl/.npz) or built-in name ("default", "default-female", "default-male").
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Parameter file (`poses`, optional `betas`, `trans`).
    #[arg(long)]
    pub params: PathBuf,
    /// Camera JSON: fx fy cx cy k1 k2 p1 p2 k3 width height, extrinsics rt (Rodrigues) and t.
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
    /// Use the CPU rasteriser instead of the GPU (wgpu) one.
    #[arg(long)]
    pub cpu: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut camera = load_camera(&args.camera)?;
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
    let rasterizer: Box<dyn Rasterizer + Send + Sync> = if args.cpu {
        Box::new(CpuRasterizer)
    } else {
        Box::new(bodykit_dr::raster::GpuRasterizer::new()?)
    };
    let renderer = Renderer::new(model.faces.clone(), rasterizer);
    let light = SphericalHarmonics {
        coeffs: [2.2, 0.6, 0.3, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
        color: [1.0; 3],
    };
    let shading = light.shade(
        &out.vertices,
        &model.faces,
        &vec![[0.75; 3]; out.vertices.len()],
        false,
    )?;
    let colors = shading.colors.concat();
    let frame = renderer.render(
        &camera,
        &out.vertices,
        Attributes::PerVertex {
            values: &colors,
            channels: 3,
        },
    )?;
    frame.image.save_png(&args.output)?;
    println!(
        "wrote {} ({}x{})",
        args.output.display(),
        camera.width,
        camera.height
    );
    if let Some(path) = &args.depth {
        let depth = renderer.render(&camera, &out.vertices, Attributes::Depth)?;
        depth.image.save_depth_png_mm(path)?;
        println!("wrote {} (16-bit depth, mm)", path.display());
    }
    Ok(())
}

/// Reads `CAM.json`; every field is required.
fn load_camera(path: &PathBuf) -> anyhow::Result<Camera> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not valid JSON", path.display()))?;
    let num = |key: &str| -> anyhow::Result<f64> {
        json.get(key)
            .and_then(|v| v.as_f64())
            .with_context(|| format!("{}: field `{key}` must be a number", path.display()))
    };
    let vec3 = |key: &str| -> anyhow::Result<[f64; 3]> {
        let v: Vec<f64> = json
            .get(key)
            .and_then(|v| v.as_array())
            .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
            .unwrap_or_default();
        v.try_into().map_err(|_| {
            anyhow::anyhow!(
                "{}: field `{key}` must be an array of 3 numbers",
                path.display()
            )
        })
    };
    let size = |key: &str| -> anyhow::Result<u32> {
        let v = num(key)?;
        if v.fract() != 0.0 || !(1.0..=65535.0).contains(&v) {
            bail!(
                "{}: field `{key}` must be a positive integer, found {v}",
                path.display()
            );
        }
        Ok(v as u32)
    };
    let camera = Camera {
        fx: num("fx")?,
        fy: num("fy")?,
        cx: num("cx")?,
        cy: num("cy")?,
        dist: [num("k1")?, num("k2")?, num("p1")?, num("p2")?, num("k3")?],
        rt: vec3("rt")?,
        t: vec3("t")?,
        width: size("width")?,
        height: size("height")?,
    };
    camera
        .validate()
        .with_context(|| format!("{}", path.display()))?;
    Ok(camera)
}
