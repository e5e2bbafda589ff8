//! Renderer outputs against closed forms (constant colours, depth of a plane, silhouettes,
//! background images, texture of a fronto-parallel quad), image operators, and bad input.

use bodykit_autodiff::Array;
use bodykit_dr::image_ops::{edge_operator, moments_operator, pyr_down};
use bodykit_dr::render::{
    boundary_image, Attributes, Background, Renderer, Texture, TexturedSurface,
};
use bodykit_dr::{gaussian_pyramid, Camera, CpuRasterizer, Image, Normalization};
use glam::DVec3;

fn quad_renderer() -> Renderer {
    Renderer::new(
        vec![[0, 1, 2], [0, 2, 3]],
        Box::new(CpuRasterizer::default()),
    )
}

/// A fronto-parallel square at depth `z` covering ±`s` metres.
fn quad(s: f64, z: f64) -> Vec<DVec3> {
    vec![
        DVec3::new(-s, -s, z),
        DVec3::new(s, -s, z),
        DVec3::new(s, s, z),
        DVec3::new(-s, s, z),
    ]
}

#[test]
fn constant_colour_depth_and_silhouette() {
    let r = quad_renderer().with_background(Background::Constant(vec![0.1, 0.2, 0.3]));
    let cam = Camera::pinhole(40.0, 32, 24);
    let v = quad(0.5, 2.0);
    let colors = [0.7, 0.5, 0.25].repeat(4);
    let img = r
        .render(
            &cam,
            &v,
            Attributes::PerVertex {
                values: &colors,
                channels: 3,
            },
        )
        .unwrap()
        .image;
    // The quad projects to ±10 px around the centre (15.5, 11.5).
    let at = |x: usize, y: usize, c: usize| img.data[img.index(x, y, c)];
    assert!((at(15, 11, 0) - 0.7).abs() < 1e-6 && (at(15, 11, 2) - 0.25).abs() < 1e-6);
    assert_eq!((at(0, 0, 0), at(0, 0, 1), at(0, 0, 2)), (0.1, 0.2, 0.3));
    let r = quad_renderer();
    let depth = r.render(&cam, &v, Attributes::Depth).unwrap().image;
    assert!((depth.data[11 * 32 + 15] - 2.0).abs() < 1e-5);
    let sil = r.render(&cam, &v, Attributes::Silhouette).unwrap();
    let covered = sil.image.data.iter().filter(|&&x| x > 0.5).count();
    assert_eq!(
        covered,
        20 * 20,
        "a 20x20 px square covers 400 pixel centres"
    );
    let b = boundary_image(&sil.buffers);
    assert!(b.data.iter().filter(|&&x| x == 1.0).count() >= 4 * 19);
}

#[test]
fn background_image_shows_behind_geometry() {
    let cam = Camera::pinhole(40.0, 8, 6);
    let bg = Image::from_data(8, 6, 1, (0..48).map(|i| i as f64).collect()).unwrap();
    let r = quad_renderer().with_background(Background::Image(bg));
    let img = r
        .render(&cam, &quad(0.05, 2.0), Attributes::Silhouette)
        .unwrap()
        .image;
    assert_eq!(img.data[0], 0.0);
    assert_eq!(img.data[47], 47.0);
}

#[test]
fn textured_quad_shows_its_texture() {
    // A 2x2 checker texture over a quad mapped to [0,1]²: each image quadrant one texel colour.
    let tex = Image::from_data(2, 2, 1, vec![0.0, 1.0, 0.5, 0.25]).unwrap();
    let surface = TexturedSurface {
        texture: Texture::new(tex).unwrap(),
        vt: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        ft: vec![[0, 1, 2], [0, 2, 3]],
    };
    let r = quad_renderer().with_texture(surface).unwrap();
    let cam = Camera::pinhole(40.0, 32, 32);
    // Image y points down, world y up: flip y so texture v (up) matches image up.
    let v: Vec<DVec3> = quad(0.8, 2.0)
        .into_iter()
        .map(|p| DVec3::new(p.x, -p.y, p.z))
        .collect();
    let ones = [1.0; 4];
    let img = r
        .render(
            &cam,
            &v,
            Attributes::PerVertex {
                values: &ones,
                channels: 1,
            },
        )
        .unwrap()
        .image;
    let at = |x: usize, y: usize| img.data[y * 32 + x];
    // Texel centres at the quadrant centres: top-left texel 0 is (0, 0) = top row of the image.
    // Pixels 8 and 23 sit half a pixel off those centres, so bilinear filtering blends in a few
    // per cent of the neighbours; texel values differ by at least 0.25.
    assert!((at(8, 8) - 0.0).abs() < 0.08, "{}", at(8, 8));
    assert!((at(23, 8) - 1.0).abs() < 0.08, "{}", at(23, 8));
    assert!((at(8, 23) - 0.5).abs() < 0.08, "{}", at(8, 23));
    assert!((at(23, 23) - 0.25).abs() < 0.08, "{}", at(23, 23));
}

#[test]
fn mip_levels_average_their_texels() {
    let tex = Texture::new(
        Image::from_data(4, 2, 1, vec![1.0, 3.0, 5.0, 7.0, 1.0, 3.0, 5.0, 7.0]).unwrap(),
    )
    .unwrap();
    assert_eq!(tex.num_levels(), 3);
    let m = tex.mip_operator().unwrap();
    let all = m.mul_vec(&tex.base().data).unwrap();
    assert_eq!(all[8..], [2.0, 6.0, 4.0]);
}

#[test]
fn pyramid_edges_and_moments_are_the_closed_forms() {
    // pyrDown of a constant image is the constant; of a linear ramp, the subsampled ramp inside.
    let (w, h) = (9, 7);
    let ramp: Vec<f64> = (0..w * h).map(|i| (i % w) as f64).collect();
    let (op, w2, h2) = pyr_down(w, h, 1).unwrap();
    assert_eq!((w2, h2), (5, 4));
    let d = op.mul_vec(&ramp).unwrap();
    assert!((d[w2 + 2] - 4.0).abs() < 1e-12);
    let x = Array::variable(ramp.clone(), &[w * h]).unwrap();
    let p = gaussian_pyramid(&x, (w, h, 1), 3, Normalization::Size).unwrap();
    assert_eq!(p.len(), 63 + 20 + 6);
    let j = p.jacobian(&[&x]).unwrap();
    assert!((j.get(0, 0) - 1.0 / 63f64.sqrt()).abs() < 1e-12);
    let e = edge_operator(w, h, 1).unwrap().mul_vec(&ramp).unwrap();
    assert!(
        e[..(w - 1) * h].iter().all(|&v| v == 1.0) && e[(w - 1) * h..].iter().all(|&v| v == 0.0)
    );
    let m = moments_operator(w, h, 1, 1)
        .unwrap()
        .mul_vec(&vec![1.0; w * h])
        .unwrap();
    // m00, m01 (Σy), m10 (Σx)
    assert_eq!(m, vec![63.0, 9.0 * 21.0, 7.0 * 36.0]);
}

#[test]
fn bad_input_gives_clear_errors() {
    let r = quad_renderer();
    let cam = Camera::pinhole(40.0, 32, 24);
    let err = |v: &[DVec3], a: Attributes| r.render(&cam, v, a).unwrap_err().to_string();
    assert!(err(&quad(0.5, -1.0), Attributes::Silhouette).contains("behind the camera"));
    let mut nan = quad(0.5, 2.0);
    nan[2][0] = f64::NAN;
    assert!(err(&nan, Attributes::Silhouette).contains("not finite"));
    assert!(err(&quad(0.5, 2.0)[..3], Attributes::Silhouette).contains("vertex 3"));
    let short = [1.0; 5];
    assert!(err(
        &quad(0.5, 2.0),
        Attributes::PerVertex {
            values: &short,
            channels: 3
        }
    )
    .contains("expected 4 x 3"));
    let mut zero = cam.clone();
    zero.width = 0;
    assert!(r
        .render(&zero, &quad(0.5, 2.0), Attributes::Silhouette)
        .unwrap_err()
        .to_string()
        .contains("image size"));
    // Degenerate triangles are skipped, not an error.
    let flat = vec![
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(0.1, 0.1, 2.0),
    ];
    let img = r.render(&cam, &flat, Attributes::Silhouette).unwrap().image;
    assert!(img.data.iter().all(|&v| v == 0.0));
    // Textures of the wrong size / channels / face count.
    assert!(Image::from_data(4, 4, 3, vec![0.0; 47])
        .unwrap_err()
        .to_string()
        .contains("needs 48"));
    let tex = Texture::new(Image::filled(4, 4, 3, 0.5)).unwrap();
    let surface = TexturedSurface {
        texture: tex.clone(),
        vt: vec![[0.0; 2]; 4],
        ft: vec![[0, 1, 2]],
    };
    assert!(quad_renderer()
        .with_texture(surface)
        .err()
        .unwrap()
        .to_string()
        .contains("one per face"));
    let surface = TexturedSurface {
        texture: tex,
        vt: vec![[0.0; 2]; 4],
        ft: vec![[0, 1, 2], [0, 2, 3]],
    };
    let r = quad_renderer().with_texture(surface).unwrap();
    let grey = [0.5; 4];
    let e = r
        .render(
            &cam,
            &quad(0.5, 2.0),
            Attributes::PerVertex {
                values: &grey,
                channels: 1,
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("3 channels"), "{e}");
    let bg = quad_renderer().with_background(Background::Constant(vec![0.0, 0.0]));
    assert!(bg
        .render(&cam, &quad(0.5, 2.0), Attributes::Silhouette)
        .unwrap_err()
        .to_string()
        .contains("background"));
}

#[test]
fn png_writers_round_trip() {
    let dir = std::env::temp_dir().join(format!("bodykit-dr-png-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let depth = Image::from_data(3, 1, 1, vec![1.234, 0.0, 2.5]).unwrap();
    let p = dir.join("d.png");
    std::fs::write(&p, depth.encode_depth_png_mm().unwrap()).unwrap();
    let back = image::open(&p).unwrap().into_luma16();
    assert_eq!(back.as_raw(), &vec![1234u16, 0, 2500]);
    std::fs::remove_dir_all(&dir).unwrap();
}
