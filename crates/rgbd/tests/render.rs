//! `bodykit_rgbd::render`, the grey body images of `bodykit render`: the default body seen from
//! 3 m covers the image centre at ~3 m depth, the PNGs written hold the rendered images (depth
//! in whole millimetres), and bad input is an error before any rendering or writing.

use std::path::Path;

use bodykit_dr::raster::Choice;
use bodykit_dr::render::Renderer;
use bodykit_dr::{Camera, CpuRasterizer, Image};
use bodykit_rgbd::render::{render_first_body, BodyImages, PngOutputs};
use bodykit_rgbd::RgbdError;
use bodykit_smpl::{Model, Params};
use glam::DVec3;

/// 160×120, 150 px focal length, turned by π about x (y down, looking at the body's front),
/// 3 m in front of a body standing at the origin.
fn camera() -> Camera {
    Camera {
        rt: DVec3::new(std::f64::consts::PI, 0.0, 0.0),
        t: DVec3::new(0.0, 0.05, 3.0),
        ..Camera::pinhole(150.0, 160, 120)
    }
}

/// The parameters of `bodies` default-model bodies at rest.
fn rest_params(model: &Model, bodies: usize) -> Params {
    Params {
        betas: Vec::new(),
        num_betas: 0,
        poses: vec![0.0; bodies * 3 * model.num_joints()],
        pose_dim: 3 * model.num_joints(),
        trans: vec![DVec3::ZERO; bodies],
        framerate: None,
        source: "rest.npz".into(),
    }
}

/// The images of the default body at rest seen by [`camera`].
fn rest_images(model: &Model) -> BodyImages {
    let params = rest_params(model, 1);
    let out = model
        .forward(&params.body(0, model).unwrap(), bodykit_smpl::Skinning::Lbs)
        .unwrap();
    let renderer = Renderer::new(model.faces.clone(), Box::new(CpuRasterizer::default()));
    BodyImages::render(&renderer, &camera(), &out.vertices, true).unwrap()
}

#[test]
fn default_body_renders_with_depth() {
    let model = Model::load("default").unwrap();
    let images = rest_images(&model);
    let (color, depth) = (&images.color, images.depth.as_ref().unwrap());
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

#[test]
fn an_oversized_image_is_refused_before_rendering() {
    let cam = Camera {
        width: 16384,
        height: 16384,
        ..camera()
    };
    let renderer = Renderer::new(vec![[0, 1, 2]], Box::new(CpuRasterizer::default()));
    let verts = [
        DVec3::ZERO,
        DVec3::new(0.1, 0.0, 0.0),
        DVec3::new(0.0, 0.1, 0.0),
    ];
    let err = BodyImages::render(&renderer, &cam, &verts, true).unwrap_err();
    assert!(err.to_string().contains("16384x16384"), "{err}");
}

/// The pixels of an 8-bit RGB or 16-bit grey PNG, as integers.
fn png_pixels(path: &Path) -> Vec<u16> {
    match image::open(path).unwrap() {
        image::DynamicImage::ImageRgb8(rgb) => rgb.into_raw().into_iter().map(u16::from).collect(),
        image::DynamicImage::ImageLuma16(grey) => grey.into_raw(),
        other => panic!(
            "{}: unexpected PNG type {:?}",
            path.display(),
            other.color()
        ),
    }
}

/// `image` quantised as the PNGs store it: `scale · value` rounded.
fn quantised(image: &Image, scale: f64) -> Vec<u16> {
    image
        .data
        .iter()
        .map(|&v| (v * scale).round() as u16)
        .collect()
}

#[test]
fn the_pngs_hold_the_rendered_colour_and_the_depth_in_millimetres() {
    let model = Model::load("default").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (color, depth) = (dir.path().join("c.png"), dir.path().join("d.png"));
    let out = PngOutputs {
        color: &color,
        depth: Some(&depth),
    };
    let params = rest_params(&model, 2);
    render_first_body(&model, &params, &camera(), Choice::Cpu, &out).unwrap();
    let images = rest_images(&model);
    assert_eq!(png_pixels(&color), quantised(&images.color, 255.0));
    let mm = png_pixels(&depth);
    assert_eq!(mm, quantised(images.depth.as_ref().unwrap(), 1000.0));
    assert!(
        mm.iter().any(|&d| (2700..3300).contains(&d)),
        "the body is ~3 m away"
    );
    // Without a depth output only the colour PNG is written.
    let alone = dir.path().join("alone");
    std::fs::create_dir(&alone).unwrap();
    let color_only = PngOutputs {
        color: &alone.join("c.png"),
        depth: None,
    };
    render_first_body(&model, &params, &camera(), Choice::Cpu, &color_only).unwrap();
    let names: Vec<_> = std::fs::read_dir(&alone)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["c.png"]);
}

#[test]
fn a_file_without_bodies_is_an_error_naming_it_and_writes_nothing() {
    let model = Model::load("default").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let color = dir.path().join("c.png");
    let out = PngOutputs {
        color: &color,
        depth: None,
    };
    let err = render_first_body(
        &model,
        &rest_params(&model, 0),
        &camera(),
        Choice::Cpu,
        &out,
    )
    .unwrap_err();
    assert!(matches!(err, RgbdError::NoBodies(_)));
    assert_eq!(err.to_string(), "rest.npz: no bodies in the parameter file");
    assert!(!color.exists());
}
