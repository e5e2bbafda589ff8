//! OpenDR's "hello world" (thesis Fig 4-2 to 4-4) as a reusable fit: a textured, SH-lit earth
//! is rendered at a hidden pose; from a start ≥ 20 % off, a Gaussian-pyramid energy of
//! `rendered − observed` is minimised over translation, then over translation + rotation +
//! light. The example `hello_world` runs it at full size and writes the Fig 4-4 panels; a test
//! runs it small and checks convergence.

use std::path::Path;

use bodykit_autodiff::solve::{dogleg, DoglegOptions, SolveReport};
use bodykit_autodiff::{Array, ArrayProblem, AutodiffError};

use crate::earth::earth;
use bodykit_dr::camera::Camera;
use bodykit_dr::image::Image;
use bodykit_dr::image_ops::{gaussian_pyramid, Normalization};
use bodykit_dr::light::SphericalHarmonics;
use bodykit_dr::raster::Rasterizer;
use bodykit_dr::render::{Appearance, Renderer, SceneNode};
use bodykit_dr::DrError;

/// Translation, Rodrigues rotation and the 9 SH coefficients of the earth (Fig 4-3's unknowns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthPose {
    pub translation: [f64; 3],
    pub rotation: [f64; 3],
    pub light: [f64; 9],
}

impl EarthPose {
    /// The hidden pose the observed image is rendered at (turned by 21°; from 55° on the fit
    /// falls into a local minimum of the texture alignment).
    pub const TRUTH: EarthPose = EarthPose {
        translation: [0.0, 0.0, 4.0],
        rotation: [0.1, 0.35, 0.05],
        light: [2.6, 0.5, -0.4, 0.6, 0.0, 0.1, 0.0, 0.0, 0.0],
    };
    /// The start: 25 % of the radius sideways and up, 20 % too far, unrotated, a dimmer flat light.
    pub const START: EarthPose = EarthPose {
        translation: [0.25, -0.25, 4.8],
        rotation: [0.0; 3],
        light: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
}

/// Size of the scene; the focal length scales with the width (150 px at 160 px wide).
#[derive(Clone, Copy, Debug)]
pub struct HelloWorld {
    pub width: u32,
    pub height: u32,
    /// Sphere tessellation.
    pub rings: u32,
    pub segments: u32,
    /// Texture map width (height is half of it).
    pub texture_width: usize,
    /// Pyramid levels of the energy.
    pub levels: usize,
    /// Dogleg iterations of the second stage (the first gets half).
    pub max_iter: usize,
    /// The hidden pose and the start of the fit.
    pub truth: EarthPose,
    pub start: EarthPose,
}

impl Default for HelloWorld {
    /// The example's settings: 160×120, a 24×32 sphere, a 256×128 map, 6 levels.
    fn default() -> Self {
        HelloWorld {
            width: 160,
            height: 120,
            rings: 24,
            segments: 32,
            texture_width: 256,
            levels: 6,
            max_iter: 60,
            truth: EarthPose::TRUTH,
            start: EarthPose::START,
        }
    }
}

/// The Fig 4-4 panels.
#[derive(Clone, Debug)]
pub struct Panels {
    pub observed: Image,
    pub initial_difference: Image,
    pub final_difference: Image,
    pub result: Image,
}

impl Panels {
    /// Writes `observed.png`, `initial_difference.png`, `final_difference.png`, `result.png`.
    pub fn save(&self, dir: &Path) -> Result<(), Box<dyn std::error::Error>> {
        for (name, image) in [
            ("observed", &self.observed),
            ("initial_difference", &self.initial_difference),
            ("final_difference", &self.final_difference),
            ("result", &self.result),
        ] {
            image.save_png(&dir.join(format!("{name}.png")))?;
        }
        Ok(())
    }
}

/// What the two stages did.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Translation-only stage.
    pub stage1: SolveReport,
    /// Translation + rotation + light stage.
    pub stage2: SolveReport,
    pub fitted: EarthPose,
    pub panels: Panels,
}

impl HelloWorld {
    /// Renders the observation at `truth` and fits from `start`.
    pub fn run(&self, rasterizer: Box<dyn Rasterizer + Send + Sync>) -> Result<Outcome, DrError> {
        let (w, h) = (self.width as usize, self.height as usize);
        let (v0, faces, surface) = earth(self.rings, self.segments, self.texture_width)?;
        let n = v0.len();
        let renderer = Renderer::new(faces, rasterizer).with_texture(surface)?;
        let camera = Camera::pinhole(150.0 * self.width as f64 / 160.0, self.width, self.height);
        let color = [1.0; 3];
        let scene = |observed: Option<Image>| SceneNode {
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
        let base = Array::constant(bytemuck::cast_slice(&v0).to_vec(), &[n, 3])?;
        let light_color = Array::vector(color.to_vec());
        // f.v = translation + V.dot(Rodrigues(rotation)); the light is the 9 SH coefficients.
        let image_of = |node: &SceneNode, t: &Array, r: &Array, sh: &Array| {
            let v = base.matmul(&r.rodrigues()?)?.add(t)?;
            Array::concat(&[&v, sh, &light_color]).apply(node)
        };
        let c = |v: &[f64]| Array::vector(v.to_vec());
        let plain = scene(None);
        let render_at = |p: &EarthPose| -> Result<Image, DrError> {
            let img = image_of(&plain, &c(&p.translation), &c(&p.rotation), &c(&p.light))?;
            Image::from_data(w, h, 3, img.value().to_vec())
        };
        let observed = render_at(&self.truth)?;
        let start = self.start;
        let initial = render_at(&start)?;

        let fit = scene(Some(observed.clone()));
        let energy = |img: Array| {
            gaussian_pyramid(&img, (w, h, 3), self.levels, Normalization::Sse)
                .map_err(AutodiffError::from)
        };
        let opts = |max_iter| DoglegOptions {
            max_iter,
            ..Default::default()
        };
        // ch.minimize(E, x0=[translation])
        let stage1 = ArrayProblem::new(
            vec![vec![3]],
            |x: &[Array]| {
                energy(image_of(
                    &fit,
                    &x[0],
                    &c(&start.rotation),
                    &c(&start.light),
                )?)
            },
            &start.translation,
        )?;
        let r1 = dogleg(&stage1, &start.translation, &opts(self.max_iter / 2))?;
        // ch.minimize(E, x0=[translation, rotation, light_parms])
        let x0: Vec<f64> = [&r1.x[..], &start.rotation, &start.light].concat();
        let stage2 = ArrayProblem::new(
            vec![vec![3], vec![3], vec![9]],
            |x: &[Array]| energy(image_of(&fit, &x[0], &x[1], &x[2])?),
            &x0,
        )?;
        let r2 = dogleg(&stage2, &x0, &opts(self.max_iter))?;
        let fitted = EarthPose {
            translation: std::array::from_fn(|i| r2.x[i]),
            rotation: std::array::from_fn(|i| r2.x[3 + i]),
            light: std::array::from_fn(|i| r2.x[6 + i]),
        };
        let result = render_at(&fitted)?;
        Ok(Outcome {
            stage1: r1,
            stage2: r2,
            fitted,
            panels: Panels {
                initial_difference: initial.abs_diff(&observed),
                final_difference: result.abs_diff(&observed),
                observed,
                result,
            },
        })
    }
}
