//! Renderer Jacobians vs central finite differences on smooth interiors (thesis Sec 4.4):
//! vertices (through projection and lighting), camera, light, colours and texture.

mod deriv_support;

use bodykit_dr::camera::NUM_CAMERA_PARAMS;
use bodykit_dr::render::{Attributes, Texture, TexturedSurface, Wrt};
use bodykit_dr::Image;
use deriv_support::*;

#[test]
fn vertex_jacobian_matches_finite_differences_inside() {
    let (verts, renderer, camera) = sphere_scene(12, 16);
    let (node, x) = lit_node(&renderer, &camera, &verts);
    let mask = interior_mask(&renderer, &camera, &verts);
    assert!(mask.iter().filter(|&&m| m).count() > 300, "scene too small");
    let n = 3 * verts.len();
    for (seed, eps) in [(1, 1e-3), (2, 3e-4)] {
        let mut d = noise(x.len(), seed);
        d[n..].iter_mut().for_each(|v| *v = 0.0);
        let (a, f) = directional(&node, &x, &d, eps);
        let (a, f) = (masked(&a, &mask, 3), masked(&f, &mask, 3));
        let c = correlation(&a, &f);
        assert!(
            c >= 0.99,
            "vertex directional derivative: correlation {c} (eps {eps})"
        );
    }
}

#[test]
fn translation_derivative_matches_finite_differences_inside() {
    let (verts, renderer, camera) = sphere_scene(12, 16);
    let (node, x) = lit_node(&renderer, &camera, &verts);
    let mask = interior_mask(&renderer, &camera, &verts);
    for axis in 0..3 {
        let mut d = vec![0.0; x.len()];
        (0..verts.len()).for_each(|v| d[3 * v + axis] = 1.0);
        let (a, f) = directional(&node, &x, &d, 1e-3);
        let (a, f) = (masked(&a, &mask, 3), masked(&f, &mask, 3));
        let c = correlation(&a, &f);
        assert!(c >= 0.99, "translation along axis {axis}: correlation {c}");
    }
}

#[test]
fn camera_jacobian_matches_finite_differences_inside() {
    let (verts, renderer, camera) = sphere_scene(12, 16);
    let (node, x) = lit_node(&renderer, &camera, &verts);
    let mask = interior_mask(&renderer, &camera, &verts);
    let off = x.len() - NUM_CAMERA_PARAMS;
    // An epsilon per parameter that moves the fastest vertex by ~0.05 px.
    let cj = camera.param_jacobian(&verts);
    for k in 0..NUM_CAMERA_PARAMS {
        let speed = cj
            .iter()
            .map(|r| r[0][k].hypot(r[1][k]))
            .fold(0.0, f64::max);
        let mut d = vec![0.0; x.len()];
        d[off + k] = 1.0;
        let (a, f) = directional(&node, &x, &d, 0.05 / speed);
        let (a, f) = (masked(&a, &mask, 3), masked(&f, &mask, 3));
        let c = correlation(&a, &f);
        assert!(
            c >= 0.99,
            "camera parameter {}: correlation {c}",
            bodykit_dr::camera::CAMERA_PARAM_NAMES[k]
        );
    }
}

#[test]
fn light_jacobian_matches_finite_differences() {
    let (verts, renderer, camera) = sphere_scene(12, 16);
    let (node, x) = lit_node(&renderer, &camera, &verts);
    let frame = renderer
        .render(&camera, &verts, Attributes::Silhouette)
        .unwrap();
    let fg: Vec<bool> = frame.buffers.tri_id.iter().map(|&t| t != 0).collect();
    let off = 3 * verts.len();
    for k in 0..12 {
        let mut d = vec![0.0; x.len()];
        d[off + k] = 1.0;
        let (a, f) = directional(&node, &x, &d, 1e-4);
        let (a, f) = (masked(&a, &fg, 3), masked(&f, &fg, 3));
        let c = correlation(&a, &f);
        let err = max_abs_diff(&a, &f);
        assert!(
            c >= 0.99 && err < 1e-3,
            "light parameter {k}: correlation {c}, max error {err}"
        );
    }
}

#[test]
fn colour_and_texture_jacobians_match_finite_differences() {
    let (verts, renderer, camera) = sphere_scene(12, 16);
    // Spherical texture coordinates per vertex; a smooth 32x16 RGB texture.
    let vt: Vec<[f64; 2]> = verts
        .iter()
        .map(|v| {
            let (x, y, z) = (v[0] - 0.1, v[1] + 0.05, v[2]);
            [
                0.5 + z.atan2(x) / std::f64::consts::TAU,
                0.5 + y.clamp(-1.0, 1.0).asin() / std::f64::consts::PI,
            ]
        })
        .collect();
    let (tw, th) = (32, 16);
    let tex: Vec<f64> = (0..tw * th * 3)
        .map(|i| {
            let (x, y, c) = ((i / 3) % tw, i / 3 / tw, i % 3);
            0.5 + 0.4 * ((x as f64 * 0.4 + c as f64).sin() * (y as f64 * 0.5).cos())
        })
        .collect();
    let texture = Texture::new(Image::from_data(tw, th, 3, tex.clone()).unwrap()).unwrap();
    let ft = renderer.faces.clone();
    let renderer = renderer
        .with_texture(TexturedSurface {
            texture,
            vt: vt.clone(),
            ft: ft.clone(),
        })
        .unwrap();
    let colors: Vec<f64> = albedo(&verts).concat();
    let frame = renderer
        .render(
            &camera,
            &verts,
            Attributes::PerVertex {
                values: &colors,
                channels: 3,
            },
        )
        .unwrap();
    let j = renderer
        .jacobians(
            &frame,
            &verts,
            Wrt {
                attributes: true,
                texture: true,
                ..Default::default()
            },
        )
        .unwrap();

    // Colours: the image is linear in them, so FD is exact up to rounding everywhere.
    let d = noise(colors.len(), 7);
    let analytic = j.attributes.unwrap().mul_vec(&d).unwrap();
    let shifted: Vec<f64> = colors.iter().zip(&d).map(|(c, e)| c + 1e-3 * e).collect();
    let f1 = renderer
        .render(
            &camera,
            &verts,
            Attributes::PerVertex {
                values: &shifted,
                channels: 3,
            },
        )
        .unwrap();
    let fd = forward_difference(&f1.image, &frame.image, 1e-3);
    let err = max_abs_diff(&analytic, &fd);
    assert!(
        err < 1e-6 && correlation(&analytic, &fd) > 0.999,
        "colour jacobian error {err}"
    );

    // Texture (through the mip chain): also linear.
    let d = noise(tex.len(), 8);
    let analytic = j.texture.unwrap().mul_vec(&d).unwrap();
    let shifted: Vec<f64> = tex.iter().zip(&d).map(|(c, e)| c + 1e-3 * e).collect();
    let texture = Texture::new(Image::from_data(tw, th, 3, shifted).unwrap()).unwrap();
    let (v2, r2, _) = sphere_scene(12, 16);
    let r2 = r2
        .with_texture(TexturedSurface { texture, vt, ft })
        .unwrap();
    let f1 = r2
        .render(
            &camera,
            &v2,
            Attributes::PerVertex {
                values: &colors,
                channels: 3,
            },
        )
        .unwrap();
    let fd = forward_difference(&f1.image, &frame.image, 1e-3);
    let err = max_abs_diff(&analytic, &fd);
    let c = correlation(&analytic, &fd);
    assert!(
        err < 1e-6 && c > 0.999,
        "texture jacobian error {err}, correlation {c}"
    );
    assert!(
        analytic.iter().any(|v| v.abs() > 1e-3),
        "texture must matter"
    );
}

#[test]
fn depth_jacobian_matches_finite_differences_inside() {
    let (verts, renderer, camera) = sphere_scene(12, 16);
    let node = bodykit_dr::render::SceneNode {
        renderer: &renderer,
        camera: camera.clone(),
        appearance: bodykit_dr::render::Appearance::Depth,
        num_vertices: verts.len(),
        camera_is_input: true,
        observed: None,
    };
    let mut x = flat(&verts);
    x.extend(camera.params());
    let frame = renderer.render(&camera, &verts, Attributes::Depth).unwrap();
    let mask = smooth_mask(&frame.buffers, 2);
    let n = 3 * verts.len();
    let mut d = noise(x.len(), 3);
    d[n..].iter_mut().for_each(|v| *v = 0.0);
    (0..verts.len()).for_each(|v| d[3 * v + 2] += 2.0); // plus a push along z
    let (a, f) = directional(&node, &x, &d, 1e-3);
    let c = correlation(&masked(&a, &mask, 1), &masked(&f, &mask, 1));
    assert!(c >= 0.99, "depth vertex derivative: correlation {c}");
    let mut d = vec![0.0; x.len()];
    d[n + 14] = 1.0; // t_z moves every depth by about one: compare values, not correlation
    let (a, f) = directional(&node, &x, &d, 1e-3);
    let (a, f) = (masked(&a, &mask, 1), masked(&f, &mask, 1));
    let err = a.iter().zip(&f).map(|(p, q)| (p - q).abs()).sum::<f64>() / a.len() as f64;
    assert!(err < 0.05, "depth camera t_z derivative: mean error {err}");
}
