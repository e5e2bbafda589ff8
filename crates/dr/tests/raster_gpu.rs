//! GPU rasteriser against the CPU reference: identical buffers except at exact ties. Skips (with a
//! message) only when no wgpu adapter exists; lavapipe provides one here and in CI.

use bodykit_dr::raster::meshes::{subdivided_tetrahedron, uv_sphere, Mesh};
use bodykit_dr::{CpuRasterizer, DrError, GpuRasterizer, RasterBuffers, RasterInput, Rasterizer};
use glam::Vec3;

fn gpu() -> Option<GpuRasterizer> {
    match GpuRasterizer::new() {
        Ok(g) => Some(g),
        Err(e @ DrError::NoAdapter) => {
            eprintln!("SKIPPED: {e}");
            None
        }
        Err(e) => panic!("GPU rasteriser failed to start: {e}"),
    }
}

/// Rotates (about y then x), translates to depth `z` and projects a mesh with focal `f` at image centre.
fn project(mesh: &Mesh, angles: [f64; 2], z: f64, f: f64, size: [u32; 2]) -> Vec<Vec3> {
    let (sy, cy, sx, cx) = (
        angles[0].sin(),
        angles[0].cos(),
        angles[1].sin(),
        angles[1].cos(),
    );
    mesh.verts
        .iter()
        .map(|p| {
            let q = [cy * p[0] + sy * p[2], p[1], -sy * p[0] + cy * p[2]];
            let q = [q[0], cx * q[1] - sx * q[2], sx * q[1] + cx * q[2] + z];
            let c = [size[0] as f64 / 2.0 - 0.37, size[1] as f64 / 2.0 + 0.21];
            Vec3::new(
                (f * q[0] / q[2] + c[0]) as f32,
                (f * q[1] / q[2] + c[1]) as f32,
                q[2] as f32,
            )
        })
        .collect()
}

/// Counts of differing pixels: (tri_id, boundary, class); asserts barycentrics and depth agree wherever
/// the triangle ids do.
fn compare(cpu: &RasterBuffers, gpu: &RasterBuffers) -> (usize, usize, usize) {
    assert_eq!(
        (cpu.width, cpu.height, cpu.len()),
        (gpu.width, gpu.height, gpu.len())
    );
    let mut diff = (0, 0, 0);
    for p in 0..cpu.len() {
        if cpu.tri_id[p] != gpu.tri_id[p] {
            diff.0 += 1;
        } else if cpu.tri_id[p] != 0 {
            for k in 0..3 {
                assert!(
                    (cpu.bary[p][k] - gpu.bary[p][k]).abs() < 1e-4,
                    "pixel {p}: {:?} vs {:?}",
                    cpu.bary[p],
                    gpu.bary[p]
                );
            }
            assert!(
                (cpu.depth[p] - gpu.depth[p]).abs() <= 1e-5 * cpu.depth[p],
                "pixel {p} depth"
            );
        } else {
            assert_eq!((gpu.bary[p], gpu.depth[p]), ([0.0; 3], f32::INFINITY));
        }
        diff.1 += (cpu.boundary[p] != gpu.boundary[p]) as usize;
        diff.2 += (cpu.class[p] != gpu.class[p]) as usize;
    }
    diff
}

fn check_scene(gpu: &GpuRasterizer, verts: &[Vec3], faces: &[[u32; 3]], size: [u32; 2]) {
    let input = RasterInput {
        verts,
        faces,
        width: size[0],
        height: size[1],
    };
    let (c, g) = (
        CpuRasterizer::default().rasterize(&input).unwrap(),
        gpu.rasterize(&input).unwrap(),
    );
    let (tri, boundary, class) = compare(&c, &g);
    let n = c.len() as f64;
    let nb = c.boundary.iter().filter(|&&b| b != 0).count() as f64;
    eprintln!("{size:?}: {tri} tri_id, {boundary} boundary, {class} class mismatches of {n} pixels ({nb} boundary)");
    assert!((tri as f64) < 1e-3 * n, "{tri} tri_id mismatches");
    assert!(
        (boundary as f64) < 1e-2 * nb.max(100.0),
        "{boundary} boundary mismatches"
    );
    assert!((class as f64) < 2e-3 * n, "{class} class mismatches");
    assert!(
        c.blocked
            .iter()
            .zip(&g.blocked)
            .filter(|(a, b)| a != b)
            .count()
            < (2e-3 * n) as usize
    );
}

#[test]
fn gpu_matches_cpu_on_sphere_in_front_of_a_wall() {
    let Some(gpu) = gpu() else { return };
    let sphere = uv_sphere(103, 128);
    let size = [320, 240];
    let mut verts = project(&sphere, [0.3, 0.2], 3.0, 300.0, size);
    let mut faces = sphere.faces.clone();
    // A wall behind the sphere so its rim is a self-occlusion boundary, not only a background one.
    let b = verts.len() as u32;
    verts.extend([
        Vec3::new(-20.0, 60.0, 6.0),
        Vec3::new(250.0, 60.0, 6.0),
        Vec3::new(250.0, 300.0, 6.0),
        Vec3::new(-20.0, 300.0, 6.0),
    ]);
    faces.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
    check_scene(&gpu, &verts, &faces, size);
}

#[test]
fn gpu_matches_cpu_on_tetrahedron_at_several_sizes() {
    let Some(gpu) = gpu() else { return };
    let tet = subdivided_tetrahedron(4);
    assert_eq!(tet.faces.len(), 1024);
    for size in [[160, 120], [333, 97], [640, 480]] {
        let verts = project(&tet, [0.7, -0.4], 2.5, size[0] as f64 * 0.8, size);
        check_scene(&gpu, &verts, &tet.faces, size);
    }
}

#[test]
fn integer_aligned_quads_agree_exactly_with_the_top_left_rule() {
    let Some(gpu) = gpu() else { return };
    let verts = [
        Vec3::new(2.0, 3.0, 1.0),
        Vec3::new(10.0, 3.0, 1.0),
        Vec3::new(10.0, 8.0, 1.0),
        Vec3::new(2.0, 8.0, 1.0),
        Vec3::new(6.0, 1.0, 1.0),
    ];
    let faces = [[0, 1, 2], [0, 2, 3], [0, 4, 1]];
    let input = RasterInput {
        verts: &verts,
        faces: &faces,
        width: 12,
        height: 10,
    };
    let (c, g) = (
        CpuRasterizer::default().rasterize(&input).unwrap(),
        gpu.rasterize(&input).unwrap(),
    );
    assert_eq!(c.tri_id, g.tri_id);
    assert_eq!(c.boundary, g.boundary);
    assert_eq!(c.class, g.class);
}

#[test]
fn reused_buffers_give_the_same_result_as_a_fresh_rasteriser() {
    let Some(gpu) = gpu() else { return };
    let tet = subdivided_tetrahedron(3);
    let sphere = uv_sphere(20, 24);
    let size = [96, 64];
    let scenes = [
        (project(&tet, [0.1, 0.2], 3.0, 80.0, size), &tet.faces, size),
        (project(&tet, [0.9, 0.5], 3.0, 80.0, size), &tet.faces, size),
        (
            project(&sphere, [0.2, 0.1], 3.0, 80.0, size),
            &sphere.faces,
            size,
        ),
        (
            project(&sphere, [0.2, 0.1], 3.0, 60.0, [64, 80]),
            &sphere.faces,
            [64, 80],
        ),
    ];
    for (verts, faces, size) in &scenes {
        let input = RasterInput {
            verts,
            faces,
            width: size[0],
            height: size[1],
        };
        let fresh = GpuRasterizer::with_context(gpu.context().clone())
            .unwrap()
            .rasterize(&input)
            .unwrap();
        assert_eq!(gpu.rasterize(&input).unwrap(), fresh);
    }
}

#[test]
fn gpu_rejects_bad_input_and_keeps_working() {
    let Some(gpu) = gpu() else { return };
    let verts = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(9.0, 1.0, 1.0),
        Vec3::new(1.0, 9.0, 1.0),
        Vec3::new(f32::NAN, 1.0, 1.0),
    ];
    let bad = |faces: &[[u32; 3]], w, h| {
        gpu.rasterize(&RasterInput {
            verts: &verts,
            faces,
            width: w,
            height: h,
        })
    };
    assert!(matches!(
        bad(&[[0, 1, 2]], 0, 4),
        Err(DrError::ImageSize { .. })
    ));
    assert!(matches!(
        bad(&[[0, 1, 2]], 4, 4),
        Err(DrError::NonFiniteVertex { vertex: 3, .. })
    ));
    let huge = gpu.context().device.limits().max_texture_dimension_2d + 1;
    let ok = &verts[..3];
    let input = |faces: &'static [[u32; 3]], w| RasterInput {
        verts: ok,
        faces,
        width: w,
        height: 8,
    };
    assert!(matches!(
        gpu.rasterize(&input(&[[0, 1, 2]], huge)),
        Err(DrError::ImageSize { .. })
    ));
    assert!(matches!(
        gpu.rasterize(&input(&[[0, 1, 5]], 8)),
        Err(DrError::FaceIndex { .. })
    ));
    let empty = gpu.rasterize(&input(&[], 8)).unwrap();
    assert!(empty.tri_id.iter().all(|&t| t == 0));
    let one = gpu.rasterize(&input(&[[0, 1, 2]], 8)).unwrap();
    assert_eq!(
        compare(
            &CpuRasterizer::default()
                .rasterize(&input(&[[0, 1, 2]], 8))
                .unwrap(),
            &one
        ),
        (0, 0, 0)
    );
}
