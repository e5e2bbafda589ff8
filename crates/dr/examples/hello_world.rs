//! OpenDR's "hello world" (thesis Fig 4-2 to 4-4): a textured, SH-lit earth is rendered at a
//! hidden pose; starting ≥ 20 % off, a Gaussian-pyramid energy of `rendered − observed` is
//! minimised over translation, then over translation + rotation + light. Writes the Fig 4-4
//! panels (observed, initial |difference|, final |difference|, result) as PNG.
//!
//! `cargo run --release -p bodykit-dr --example hello_world -- [OUT_DIR] [--cpu]`

use bodykit_autodiff::solve::{dogleg, DoglegOptions};
use bodykit_autodiff::{Array, ArrayProblem, AutodiffError, LeastSquares};
use bodykit_dr::render::earth::earth;
use bodykit_dr::render::{Appearance, Renderer, SceneNode};
use bodykit_dr::{
    gaussian_pyramid, Camera, CpuRasterizer, Image, Normalization, Rasterizer, SphericalHarmonics,
};

const W: u32 = 160;
const H: u32 = 120;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = std::path::PathBuf::from(
        args.iter()
            .find(|a| !a.starts_with("--"))
            .map_or("hello_world_out", |s| s),
    );
    std::fs::create_dir_all(&out)?;
    let rasterizer: Box<dyn Rasterizer + Send + Sync> = if args.iter().any(|a| a == "--cpu") {
        Box::new(CpuRasterizer)
    } else {
        match bodykit_dr::raster::GpuRasterizer::new() {
            Ok(g) => Box::new(g),
            Err(e) => {
                eprintln!("GPU rasteriser unavailable ({e}); using the CPU rasteriser");
                Box::new(CpuRasterizer)
            }
        }
    };

    // V, A, U, f of Fig 4-2.
    let (v0, faces, surface) = earth(24, 32, 256)?;
    let n = v0.len();
    let renderer = Renderer::new(faces, rasterizer).with_texture(surface)?;
    let camera = Camera::pinhole(150.0, W, H);
    let color = [1.0, 1.0, 1.0];
    let node = |observed: Option<Image>| SceneNode {
        renderer: &renderer,
        camera: camera.clone(),
        appearance: Appearance::Lit {
            light: Box::new(SphericalHarmonics {
                coeffs: [0.0; 9],
                color,
            }),
            albedo: vec![[1.0; 3]; n],
        },
        num_vertices: n,
        camera_is_input: false,
        observed,
    };
    let base = Array::constant(v0.concat(), &[n, 3])?;
    let light_color = Array::vector(color.to_vec());
    // f.v = translation + V.dot(Rodrigues(rotation)); the light is the 9 SH coefficients.
    let image_of =
        |scene: &SceneNode, t: &Array, r: &Array, sh: &Array| -> Result<Array, AutodiffError> {
            let v = base.matmul(&r.rodrigues()?)?.add(t)?;
            Array::concat(&[&v, sh, &light_color]).apply(scene)
        };

    let truth = (
        [0.0, 0.0, 4.0],
        [0.3, 0.9, 0.15],
        [2.6, 0.5, -0.4, 0.6, 0.0, 0.1, 0.0, 0.0, 0.0],
    );
    let c = |v: &[f64]| Array::vector(v.to_vec());
    let observed = Image::from_data(
        W as usize,
        H as usize,
        3,
        image_of(&node(None), &c(&truth.0), &c(&truth.1), &c(&truth.2))?
            .value()
            .to_vec(),
    )?;
    observed.save_png(&out.join("observed.png"))?;

    // ≥ 20 % off: 25 % of the radius sideways, 20 % too far, unrotated, a dimmer flat light.
    let start = (
        [0.25, -0.25, 4.8],
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let scene = node(Some(observed.clone()));
    let energy = |img: Array| {
        gaussian_pyramid(&img, (W as usize, H as usize, 3), 6, Normalization::Sse)
            .map_err(AutodiffError::from)
    };
    let opts = DoglegOptions {
        max_iter: 30,
        ..Default::default()
    };

    let render_at =
        |t: &[f64], r: &[f64], sh: &[f64]| -> Result<Image, Box<dyn std::error::Error>> {
            Ok(Image::from_data(
                W as usize,
                H as usize,
                3,
                image_of(&node(None), &c(t), &c(r), &c(sh))?
                    .value()
                    .to_vec(),
            )?)
        };
    let initial = render_at(&start.0, &start.1, &start.2)?;
    initial
        .abs_diff(&observed)
        .save_png(&out.join("initial_difference.png"))?;

    // ch.minimize(E, x0=[translation])
    let stage1 = ArrayProblem::new(
        vec![vec![3]],
        |x: &[Array]| energy(image_of(&scene, &x[0], &c(&start.1), &c(&start.2))?),
        &start.0,
    )?;
    let t0 = std::time::Instant::now();
    let r1 = dogleg(&stage1, &start.0, &opts)?;
    println!(
        "stage 1 (translation): energy {:.4} -> {:.4} in {} iterations, {:.1} s; t = {:?}",
        r1.initial_cost,
        r1.final_cost,
        r1.iterations,
        t0.elapsed().as_secs_f64(),
        fmt(&r1.x)
    );

    // ch.minimize(E, x0=[translation, rotation, light_parms])
    let x0: Vec<f64> =
        r1.x.iter()
            .chain(&start.1)
            .chain(&start.2)
            .copied()
            .collect();
    let stage2 = ArrayProblem::new(
        vec![vec![3], vec![3], vec![9]],
        |x: &[Array]| energy(image_of(&scene, &x[0], &x[1], &x[2])?),
        &x0,
    )?;
    let t0 = std::time::Instant::now();
    let r2 = dogleg(
        &stage2,
        &x0,
        &DoglegOptions {
            max_iter: 60,
            ..opts.clone()
        },
    )?;
    println!(
        "stage 2 (translation + rotation + light): energy {:.4} -> {:.4} in {} iterations, {:.1} s",
        r2.initial_cost,
        r2.final_cost,
        r2.iterations,
        t0.elapsed().as_secs_f64()
    );
    let (t, r, sh) = (&r2.x[..3], &r2.x[3..6], &r2.x[6..]);
    println!("translation {:?} (truth {:?})", fmt(t), truth.0);
    println!("rotation    {:?} (truth {:?})", fmt(r), truth.1);
    println!("light       {:?}\n      truth {:?}", fmt(sh), truth.2);
    let result = render_at(t, r, sh)?;
    result
        .abs_diff(&observed)
        .save_png(&out.join("final_difference.png"))?;
    result.save_png(&out.join("result.png"))?;
    let mad =
        |img: &Image| img.abs_diff(&observed).data.iter().sum::<f64>() / img.data.len() as f64;
    println!(
        "mean |difference| {:.4} -> {:.4}; energy at the end {:.3e} (of {:.3e})",
        mad(&initial),
        mad(&result),
        stage2
            .evaluate(&r2.x, false)?
            .0
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            / 2.0,
        r1.initial_cost
    );
    println!(
        "wrote {}/{{observed,initial_difference,final_difference,result}}.png",
        out.display()
    );
    Ok(())
}

fn fmt(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| format!("{x:.3}")).collect()
}
