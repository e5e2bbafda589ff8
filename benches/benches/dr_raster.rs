//! Rasteriser cost vs resolution (160×120 … 1920×1080) for a 1024-triangle subdivided tetrahedron and
//! a 26k-triangle sphere, CPU reference and GPU (skipped when no adapter exists).

use bodykit_dr::raster::meshes::{subdivided_tetrahedron, uv_sphere, Mesh};
use bodykit_dr::{CpuRasterizer, GpuRasterizer, RasterInput, Rasterizer};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use glam::Vec3;

const SIZES: [[u32; 2]; 5] = [
    [160, 120],
    [320, 240],
    [640, 480],
    [1280, 720],
    [1920, 1080],
];

/// The mesh turned a little, 3 units in front of a camera whose focal length scales with the image.
fn project(mesh: &Mesh, size: [u32; 2]) -> Vec<Vec3> {
    let f = 1.2 * size[1] as f64;
    let (s, c) = (0.5f64.sin(), 0.5f64.cos());
    mesh.verts
        .iter()
        .map(|p| {
            let q = [c * p[0] + s * p[2], p[1], -s * p[0] + c * p[2] + 3.0];
            Vec3::new(
                (f * q[0] / q[2] + size[0] as f64 / 2.0) as f32,
                (f * q[1] / q[2] + size[1] as f64 / 2.0) as f32,
                q[2] as f32,
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let gpu = GpuRasterizer::new()
        .map_err(|e| eprintln!("GPU benches skipped: {e}"))
        .ok();
    let meshes = [
        ("tetrahedron_1024", subdivided_tetrahedron(4)),
        ("sphere_26k", uv_sphere(103, 128)),
    ];
    for (name, mesh) in &meshes {
        let cpu = CpuRasterizer::default();
        let mut group = c.benchmark_group(format!("raster/{name}"));
        group.sample_size(10);
        for size in SIZES {
            let verts = project(mesh, size);
            let input = RasterInput {
                verts: &verts,
                faces: &mesh.faces,
                width: size[0],
                height: size[1],
            };
            let id = format!("{}x{}", size[0], size[1]);
            group.bench_with_input(BenchmarkId::new("cpu", &id), &input, |b, i| {
                b.iter(|| cpu.rasterize(i).unwrap())
            });
            if let Some(gpu) = &gpu {
                group.bench_with_input(BenchmarkId::new("gpu", &id), &input, |b, i| {
                    b.iter(|| gpu.rasterize(i).unwrap())
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
