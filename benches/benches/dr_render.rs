//! Fig 4-6 and Sec 4.6: render only vs render + derivatives over resolutions (160×120 …
//! 1920×1080) for a 1024-triangle subdivided tetrahedron lit by spherical harmonics and moved by
//! 6 pose parameters, and for the default body (26,756 triangles) with the Jacobian w.r.t. all
//! vertices, split into rasterisation (GPU or CPU, readback included) and the CPU side
//! (shading, derivative filters, sparse Jacobian); analytic vs forward finite differences
//! (6 parameters, and all vertices extrapolated from 16 columns) at 640×480.
//!
//! Short runs: `cargo bench -p bodykit-benches --bench dr_render -- --warm-up-time 1
//! --measurement-time 3` (append `body` or `tetrahedron` to run one scene).

use std::time::Duration;

use bodykit_autodiff::{Array, Node};
use bodykit_dr::raster::meshes::subdivided_tetrahedron;
use bodykit_dr::raster::{GpuRasterizer, RasterInput};
use bodykit_dr::render::{Appearance, Attributes, Renderer, SceneNode, Wrt};
use bodykit_dr::{Camera, CpuRasterizer, Rasterizer, SphericalHarmonics};
use bodykit_smpl::points::flat;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use glam::DVec3;

fn rasterizer(gpu: bool) -> Box<dyn Rasterizer + Send + Sync> {
    if gpu {
        Box::new(GpuRasterizer::new().expect("a wgpu adapter (lavapipe) for the GPU benches"))
    } else {
        Box::new(CpuRasterizer::default())
    }
}

fn camera(w: u32, h: u32) -> Camera {
    let mut c = Camera::pinhole(1.2 * w as f64, w, h);
    c.t = DVec3::new(0.0, 0.0, 3.0);
    c
}

/// The tetrahedron scene as a function of 6 pose parameters (translation, rotation) via Array.
fn pose_image(node: &SceneNode, v0: &Array, light: &Array, x: &[f64], live: bool) -> Vec<f64> {
    let mk = |v: &[f64]| {
        if live {
            Array::variable(v.to_vec(), &[3]).unwrap()
        } else {
            Array::vector(v.to_vec())
        }
    };
    let (t, r) = (mk(&x[..3]), mk(&x[3..]));
    let v = v0.matmul(&r.rodrigues().unwrap()).unwrap().add(&t).unwrap();
    let img = Array::concat(&[&v, light]).apply(node).unwrap();
    if live {
        std::hint::black_box(img.jacobian(&[&t, &r]).unwrap());
    }
    img.value().to_vec()
}

fn tetrahedron(c: &mut Criterion) {
    let mesh = subdivided_tetrahedron(4);
    let n = mesh.verts.len();
    let light = SphericalHarmonics {
        coeffs: [2.0, 0.5, 0.3, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
        color: [1.0; 3],
    };
    let light_x = Array::vector(bodykit_dr::Light::params(&light));
    let v0 = Array::constant(flat(&mesh.verts).to_vec(), &[n, 3]).unwrap();
    let x = [0.05, -0.02, 0.0, 0.3, 0.5, 0.1];
    let mut g = c.benchmark_group("dr_render/tetrahedron_1024");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for gpu in [true, false] {
        let renderer = Renderer::new(mesh.faces.clone(), rasterizer(gpu));
        let tag = if gpu { "gpu" } else { "cpu" };
        for (w, h) in SIZES {
            let node = SceneNode {
                renderer: &renderer,
                camera: camera(w, h),
                appearance: Appearance::Lit {
                    light: Box::new(light.clone()),
                    albedo: vec![[0.8; 3]; n],
                },
                num_vertices: n,
                camera_is_input: false,
                observed: None,
            };
            let id = format!("{tag}/{w}x{h}");
            g.bench_function(BenchmarkId::new("render", &id), |b| {
                b.iter(|| pose_image(&node, &v0, &light_x, &x, false))
            });
            g.bench_function(BenchmarkId::new("render+d6_analytic", &id), |b| {
                b.iter(|| pose_image(&node, &v0, &light_x, &x, true))
            });
            if (w, h) == (640, 480) {
                // Forward differences: one base render + one per parameter.
                g.bench_function(BenchmarkId::new("render+d6_forward_fd", &id), |b| {
                    b.iter(|| {
                        let f0 = pose_image(&node, &v0, &light_x, &x, false);
                        (0..6)
                            .map(|k| {
                                let mut xk = x;
                                xk[k] += 1e-4;
                                pose_image(&node, &v0, &light_x, &xk, false)[0] - f0[0]
                            })
                            .sum::<f64>()
                    })
                });
                // All vertices analytically (3N columns), vs forward FD estimated from 16 columns.
                let xv: Vec<f64> = flat(&mesh.verts)
                    .iter()
                    .copied()
                    .chain(bodykit_dr::Light::params(&light))
                    .collect();
                g.bench_function(BenchmarkId::new("render+dV_analytic", &id), |b| {
                    b.iter(|| node.eval(&xv, true).unwrap())
                });
                g.bench_function(
                    BenchmarkId::new("render+dV_forward_fd_16_columns", &id),
                    |b| {
                        b.iter(|| {
                            let f0 = node.eval(&xv, false).unwrap().0;
                            (0..16)
                                .map(|k| {
                                    let mut xk = xv.clone();
                                    xk[k] += 1e-4;
                                    node.eval(&xk, false).unwrap().0[0] - f0[0]
                                })
                                .sum::<f64>()
                        })
                    },
                );
            }
        }
    }
    g.finish();
}

/// Image sizes of the resolution sweep.
const SIZES: [(u32, u32); 5] = [
    (160, 120),
    (320, 240),
    (640, 480),
    (1280, 720),
    (1920, 1080),
];

fn body_26k(c: &mut Criterion) {
    let model = bodykit_smpl::Model::load("default").expect("the built-in default model");
    let faces = model.faces.clone();
    let verts = model.v_template.clone();
    let colors: Vec<f64> = verts
        .iter()
        .flat_map(|v| [0.5 + 0.3 * v[0], 0.6, 0.5 - 0.2 * v[1]])
        .collect();
    let attrs = Attributes::PerVertex {
        values: &colors,
        channels: 3,
    };
    let dv = Wrt {
        vertices: true,
        ..Default::default()
    };
    let mut g = c.benchmark_group("dr_render/body_26k");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3));
    for gpu in [true, false] {
        let tag = if gpu { "gpu" } else { "cpu" };
        let renderer = Renderer::new(faces.clone(), rasterizer(gpu));
        let r = rasterizer(gpu);
        for (w, h) in SIZES {
            // 3 m in front of the body, turned by π about x (image y down); f = 600 px at 640×480.
            let mut cam = Camera::pinhole(600.0 * w as f64 / 640.0, w, h);
            (cam.rt, cam.t) = (
                DVec3::new(std::f64::consts::PI, 0.0, 0.0),
                DVec3::new(0.0, 0.05, 3.0),
            );
            let id = format!("{tag}/{w}x{h}");
            let pix = cam.project(&verts).unwrap().raster_vertices();
            let input = RasterInput {
                verts: &pix,
                faces: &faces,
                width: w,
                height: h,
            };
            g.bench_function(BenchmarkId::new("rasterize_only", &id), |b| {
                b.iter(|| r.rasterize(&input).unwrap())
            });
            g.bench_function(BenchmarkId::new("render", &id), |b| {
                b.iter(|| renderer.render(&cam, &verts, attrs).unwrap())
            });
            g.bench_function(BenchmarkId::new("render+dV_all_vertices", &id), |b| {
                b.iter(|| {
                    let f = renderer.render(&cam, &verts, attrs).unwrap();
                    renderer.jacobians(&f, &verts, dv).unwrap()
                })
            });
            let frame = renderer.render(&cam, &verts, attrs).unwrap();
            g.bench_function(
                BenchmarkId::new("jacobian_only_dV_all_vertices", &id),
                |b| b.iter(|| renderer.jacobians(&frame, &verts, dv).unwrap()),
            );
            if (w, h) == (640, 480) {
                // Forward differences for all vertices, measured on 16 columns (one base render
                // plus one per column); the full cost is (3N + 1) / 17 times this.
                g.bench_function(
                    BenchmarkId::new("render+dV_forward_fd_16_columns", &id),
                    |b| {
                        b.iter(|| {
                            let f0 = renderer.render(&cam, &verts, attrs).unwrap().image.data;
                            (0..16)
                                .map(|k| {
                                    let mut vk = verts.clone();
                                    vk[k / 3][k % 3] += 1e-4;
                                    let f = renderer.render(&cam, &vk, attrs).unwrap().image.data;
                                    f[0] - f0[0]
                                })
                                .sum::<f64>()
                        })
                    },
                );
            }
        }
    }
    g.finish();
}

criterion_group!(benches, tetrahedron, body_26k);
criterion_main!(benches);
