//! The rotating quadrilateral of thesis Fig 4-7: the analytic derivative of the image w.r.t.
//! in-plane rotation against finite differences with several epsilons. Inside the quad every
//! epsilon agrees with the analytic derivative; on its boundary the finite difference depends
//! on the epsilon (the right epsilon is pixel-dependent), the analytic one does not need one.

mod deriv_support;

use bodykit_dr::render::{Attributes, Renderer, Wrt};
use bodykit_dr::{Camera, CpuRasterizer, PixelClass};
use deriv_support::{correlation, smooth_mask};
use glam::DVec3;

const Q: [DVec3; 4] = [
    DVec3::new(-0.5, -0.5, 2.0),
    DVec3::new(0.5, -0.5, 2.0),
    DVec3::new(0.5, 0.5, 2.0),
    DVec3::new(-0.5, 0.5, 2.0),
];
const COLORS: [f64; 12] = [0.9, 0.2, 0.1, 0.2, 0.8, 0.3, 0.1, 0.3, 0.9, 0.7, 0.7, 0.2];

fn rotated(theta: f64) -> Vec<DVec3> {
    let (s, c) = theta.sin_cos();
    Q.iter()
        .map(|p| DVec3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z))
        .collect()
}

#[test]
fn in_plane_rotation_derivative_matches_finite_differences() {
    let renderer = Renderer::new(
        vec![[0, 1, 2], [0, 2, 3]],
        Box::new(CpuRasterizer::default()),
    );
    let camera = Camera::pinhole(80.0, 64, 64);
    let attrs = Attributes::PerVertex {
        values: &COLORS,
        channels: 3,
    };
    let theta = 0.3;
    let v = rotated(theta);
    let frame = renderer.render(&camera, &v, attrs).unwrap();
    let j = renderer
        .jacobians(
            &frame,
            &v,
            Wrt {
                vertices: true,
                ..Default::default()
            },
        )
        .unwrap()
        .vertices
        .unwrap();
    // dV/dθ
    let dv: Vec<f64> = v.iter().flat_map(|p| [-p[1], p[0], 0.0]).collect();
    let analytic = j.mul_vec(&dv).unwrap();
    let fd = |eps: f64| -> Vec<f64> {
        let a = renderer
            .render(&camera, &rotated(theta + eps), attrs)
            .unwrap()
            .image
            .data;
        let b = renderer
            .render(&camera, &rotated(theta - eps), attrs)
            .unwrap()
            .image
            .data;
        a.iter()
            .zip(&b)
            .map(|(x, y)| (x - y) / (2.0 * eps))
            .collect()
    };
    let inside = smooth_mask(&frame.buffers, 1);
    let boundary: Vec<bool> = frame
        .buffers
        .class
        .iter()
        .map(|c| matches!(c, PixelClass::InteriorBoundary | PixelClass::ManyBoundary))
        .collect();
    let pick = |v: &[f64], m: &[bool]| -> Vec<f64> {
        v.iter()
            .enumerate()
            .filter(|(i, _)| m[i / 3])
            .map(|(_, x)| *x)
            .collect()
    };
    let a_in = pick(&analytic, &inside);
    assert!(a_in.len() > 1000 && a_in.iter().any(|x| x.abs() > 0.1));
    for eps in [1e-4, 1e-3, 1e-2] {
        let c = correlation(&a_in, &pick(&fd(eps), &inside));
        assert!(c >= 0.99, "interior, eps {eps}: correlation {c}");
    }
    // With an epsilon moving the edges by about a pixel, boundary FD and analytic agree in trend.
    let a_b = pick(&analytic, &boundary);
    let c = correlation(&a_b, &pick(&fd(0.04), &boundary));
    assert!(c > 0.6, "boundary, eps 0.04: correlation {c}");
}
