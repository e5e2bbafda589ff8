//! Shared fixtures of the derivative tests: a lit sphere scene, smooth-interior masks and
//! finite-difference comparisons.
#![allow(dead_code)]

use bodykit_autodiff::{Csr, Node};
use bodykit_dr::raster::meshes::uv_sphere;
use bodykit_dr::render::{Appearance, Attributes, Renderer, SceneNode};
use bodykit_dr::{Camera, CpuRasterizer, Image, PixelClass, RasterBuffers, SphericalHarmonics};
use glam::DVec3;

/// A unit sphere 3 m in front of a slightly rotated, distorted 64×48 camera.
pub fn sphere_scene(rings: u32, segments: u32) -> (Vec<DVec3>, Renderer, Camera) {
    let mesh = uv_sphere(rings, segments);
    let verts = mesh
        .verts
        .iter()
        .map(|&v| v + DVec3::new(0.1, -0.05, 0.0))
        .collect();
    let mut camera = Camera::pinhole(60.0, 64, 48);
    camera.dist = [-0.1, 0.05, 0.002, -0.003, 0.01];
    camera.rt = DVec3::new(0.05, -0.1, 0.02);
    camera.t = DVec3::new(0.0, 0.0, 3.0);
    (
        verts,
        Renderer::new(mesh.faces, Box::new(CpuRasterizer::default())),
        camera,
    )
}

/// Smoothly varying albedo.
pub fn albedo(verts: &[DVec3]) -> Vec<[f64; 3]> {
    verts
        .iter()
        .map(|v| [0.5 + 0.3 * v[0], 0.5 + 0.2 * v[1], 0.6 - 0.25 * v[2]])
        .collect()
}

pub fn sh_light() -> SphericalHarmonics {
    SphericalHarmonics {
        coeffs: [0.9, 0.3, -0.4, 0.35, 0.1, -0.05, 0.08, 0.02, 0.1],
        color: [1.0, 0.9, 0.8],
    }
}

/// A node rendering the lit sphere: x = [V | 12 SH params | 15 camera params].
pub fn lit_node<'a>(
    renderer: &'a Renderer,
    camera: &Camera,
    verts: &[DVec3],
) -> (SceneNode<'a>, Vec<f64>) {
    let light = sh_light();
    let mut x = flat(verts);
    x.extend(bodykit_dr::Light::params(&light));
    x.extend(camera.params());
    let node = SceneNode {
        renderer,
        camera: camera.clone(),
        appearance: Appearance::Lit {
            light: Box::new(light),
            albedo: albedo(verts),
        },
        num_vertices: verts.len(),
        camera_is_input: true,
        observed: None,
    };
    (node, x)
}

/// The coordinates of `points`, 3 per point (a node's vertex inputs).
pub fn flat(points: &[DVec3]) -> Vec<f64> {
    points.iter().flat_map(|p| p.to_array()).collect()
}

/// Pixels whose whole `(2r+1)²` neighbourhood is `Interior`: smooth, away from any boundary.
pub fn smooth_mask(buf: &RasterBuffers, r: i64) -> Vec<bool> {
    let (w, h) = (buf.width as i64, buf.height as i64);
    (0..w * h)
        .map(|p| {
            let (i, j) = (p % w, p / w);
            (-r..=r).all(|dj| {
                (-r..=r).all(|di| {
                    let (x, y) = (i + di, j + dj);
                    x >= 0
                        && y >= 0
                        && x < w
                        && y < h
                        && buf.class[(y * w + x) as usize] == PixelClass::Interior
                })
            })
        })
        .collect()
}

/// The smooth interior (radius 2, see [`smooth_mask`]) of the silhouette of `verts`.
pub fn interior_mask(renderer: &Renderer, camera: &Camera, verts: &[DVec3]) -> Vec<bool> {
    let frame = renderer
        .render(camera, verts, Attributes::Silhouette)
        .unwrap();
    smooth_mask(&frame.buffers, 2)
}

/// `(shifted − base) / eps` per image value: the forward difference of two renders.
pub fn forward_difference(shifted: &Image, base: &Image, eps: f64) -> Vec<f64> {
    shifted
        .data
        .iter()
        .zip(&base.data)
        .map(|(a, b)| (a - b) / eps)
        .collect()
}

/// Largest `|a_i − b_i|`.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// Pearson correlation.
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// `J d` (analytic directional derivative) and the central difference of `node` along `d`.
pub fn directional(node: &dyn Node, x: &[f64], d: &[f64], eps: f64) -> (Vec<f64>, Vec<f64>) {
    let (_, j) = node.eval(x, true).unwrap();
    let j: Csr = j.unwrap();
    let analytic = j.mul_vec(d).unwrap();
    let at = |s: f64| {
        let xs: Vec<f64> = x.iter().zip(d).map(|(a, b)| a + s * b).collect();
        node.eval(&xs, false).unwrap().0
    };
    let (p, m) = (at(eps), at(-eps));
    let fd = p
        .iter()
        .zip(&m)
        .map(|(a, b)| (a - b) / (2.0 * eps))
        .collect();
    (analytic, fd)
}

/// Keeps the entries of per-pixel-channel vectors whose pixel is in `mask`.
pub fn masked(v: &[f64], mask: &[bool], channels: usize) -> Vec<f64> {
    v.iter()
        .enumerate()
        .filter(|(i, _)| mask[i / channels])
        .map(|(_, x)| *x)
        .collect()
}

/// Deterministic pseudo-random numbers in [-1, 1].
pub fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}
