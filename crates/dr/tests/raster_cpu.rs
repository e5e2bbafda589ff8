//! CPU reference rasteriser: coverage (top-left rule, watertightness), perspective-correct
//! barycentrics and depth against an independent pinhole back-projection, occlusion, bad input.

use bodykit_dr::raster::meshes::uv_sphere;
use bodykit_dr::raster::{check_image_size, MAX_IMAGE_SIDE};
use bodykit_dr::{CpuRasterizer, DrError, RasterInput, Rasterizer};
use glam::Vec3;
use rand::{Rng, SeedableRng};

mod raster_support;
use raster_support::raster;

/// Pinhole projection with focal length `f` and principal point `c`.
fn project(p: [f64; 3], f: f64, c: [f64; 2]) -> Vec3 {
    Vec3::new(
        (f * p[0] / p[2] + c[0]) as f32,
        (f * p[1] / p[2] + c[1]) as f32,
        p[2] as f32,
    )
}

#[test]
fn axis_aligned_quad_covers_half_open_pixel_range() {
    // Corners on pixel centres: the top-left rule covers columns 2..=9 and rows 3..=7 exactly once.
    let verts = [
        Vec3::new(2.0, 3.0, 1.0),
        Vec3::new(10.0, 3.0, 1.0),
        Vec3::new(10.0, 8.0, 1.0),
        Vec3::new(2.0, 8.0, 1.0),
    ];
    for faces in [[[0, 1, 2], [0, 2, 3]], [[0, 2, 1], [0, 3, 2]]] {
        let buf = raster(&verts, &faces, 12, 10);
        for j in 0..10 {
            for i in 0..12 {
                let inside = (2..10).contains(&i) && (3..8).contains(&j);
                assert_eq!(buf.tri_id[buf.index(i, j)] != 0, inside, "pixel ({i}, {j})");
            }
        }
        let both = (1..=2).all(|t| buf.tri_id.contains(&t));
        assert!(both, "both triangles of the quad are visible");
    }
}

#[test]
fn triangle_fan_is_watertight_without_double_coverage() {
    // A fan of random triangles around a shared centre: each pixel centre inside the polygon is covered
    // by exactly one triangle when the triangles are rasterised one at a time.
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let n = 23;
    let mut angles: Vec<f64> = (0..n)
        .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
        .collect();
    angles.sort_by(f64::total_cmp);
    let mut verts = vec![Vec3::new(32.37f32, 30.61, 2.0)];
    for &a in &angles {
        let r = rng.gen_range(20.0..28.0);
        verts.push(Vec3::new(
            32.37 + (r * a.cos()) as f32,
            30.61 + (r * a.sin()) as f32,
            2.0,
        ));
    }
    let faces: Vec<[u32; 3]> = (0..n).map(|k| [0, 1 + k, 1 + (k + 1) % n]).collect();
    let mut count = vec![0u32; 64 * 64];
    for f in &faces {
        let buf = raster(&verts, std::slice::from_ref(f), 64, 64);
        for (c, &t) in count.iter_mut().zip(&buf.tri_id) {
            *c += (t != 0) as u32;
        }
    }
    let all = raster(&verts, &faces, 64, 64);
    for (p, (&c, &t)) in count.iter().zip(&all.tri_id).enumerate() {
        assert!(c <= 1, "pixel {p} covered {c} times");
        assert_eq!(c == 1, t != 0, "pixel {p}");
    }
    // The centre region is certainly inside the polygon (radius ≥ 20 · cos(π · max gap)).
    assert!(count[30 * 64 + 32] == 1 && count[31 * 64 + 33] == 1);
}

#[test]
fn barycentrics_and_depth_back_project_to_the_pixel_centre() {
    let (f, c) = (60.0, [40.0, 30.0]);
    let world = [[-0.9, -0.6, 1.5], [1.1, -0.4, 3.5], [0.1, 0.9, 2.2]];
    let verts = world.map(|p| project(p, f, c));
    let buf = raster(&verts, &[[0, 1, 2]], 80, 60);
    let mut covered = 0;
    for j in 0..60 {
        for i in 0..80 {
            let p = buf.index(i, j);
            if buf.tri_id[p] == 0 {
                assert_eq!((buf.bary[p], buf.depth[p]), ([0.0; 3], f32::INFINITY));
                continue;
            }
            covered += 1;
            let b = buf.bary[p].map(f64::from);
            assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-6);
            assert!(b.iter().all(|&x| x >= -1e-6));
            let q = [0, 1, 2].map(|k| (0..3).map(|v| b[v] * world[v][k]).sum::<f64>());
            let uv = project(q, f, c);
            assert!(
                (uv[0] - i as f32).abs() < 1e-3 && (uv[1] - j as f32).abs() < 1e-3,
                "{uv:?} vs ({i}, {j})"
            );
            assert!(((q[2] as f32) - buf.depth[p]).abs() < 1e-5 * buf.depth[p]);
        }
    }
    assert!(covered > 500, "covered {covered}");
}

#[test]
fn nearer_triangle_wins_in_either_order() {
    let near = [
        Vec3::new(5.0, 5.0, 1.0),
        Vec3::new(30.0, 5.0, 1.0),
        Vec3::new(5.0, 30.0, 1.0),
    ];
    let far = [
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(35.0, 0.0, 2.0),
        Vec3::new(0.0, 35.0, 2.0),
    ];
    let verts: Vec<Vec3> = near.iter().chain(&far).copied().collect();
    for (faces, near_id) in [([[0, 1, 2], [3, 4, 5]], 1), ([[3, 4, 5], [0, 1, 2]], 2)] {
        let buf = raster(&verts, &faces, 40, 40);
        let p = buf.index(10, 10);
        assert_eq!((buf.tri_id[p], buf.depth[p]), (near_id, 1.0));
        assert_eq!(buf.tri_id[buf.index(2, 2)], 3 - near_id);
    }
}

#[test]
fn degenerate_triangles_are_skipped() {
    let verts = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(8.0, 8.0, 1.0),
        Vec3::new(15.0, 15.0, 1.0),
        Vec3::new(3.0, 12.0, 1.0),
    ];
    let buf = raster(&verts, &[[0, 1, 2], [0, 0, 3], [0, 2, 3]], 16, 16);
    assert!(!buf.tri_id.contains(&1) && !buf.tri_id.contains(&2));
    assert!(buf.tri_id.contains(&3));
}

#[test]
fn sphere_covers_its_projected_disc() {
    // Unit sphere at depth 4: its image is the disc of radius f / sqrt(4² − 1) (closed form).
    let (f, c) = (100.0, [63.7, 47.2]);
    let mesh = uv_sphere(40, 64);
    let verts: Vec<Vec3> = mesh
        .verts
        .iter()
        .map(|p| project([p[0], p[1], p[2] + 4.0], f, c))
        .collect();
    let buf = raster(&verts, &mesh.faces, 128, 96);
    let radius = f / 15f64.sqrt();
    for j in 0..96 {
        for i in 0..128 {
            let r = ((i as f64 - c[0]).powi(2) + (j as f64 - c[1]).powi(2)).sqrt();
            let covered = buf.tri_id[buf.index(i, j)] != 0;
            // The polygonal mesh is inscribed: allow its chord error near the rim.
            if r < radius - 0.5 {
                assert!(covered, "({i}, {j}) r = {r}");
            } else if r > radius {
                assert!(!covered, "({i}, {j}) r = {r}");
            }
        }
    }
}

#[test]
fn bad_input_is_rejected_with_named_culprits() {
    let verts = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(5.0, 1.0, 1.0),
        Vec3::new(1.0, 5.0, 1.0),
        Vec3::new(f32::NAN, 0.0, 1.0),
        Vec3::new(2.0, 2.0, -1.0),
    ];
    let input = |faces: &'static [[u32; 3]], width, height| RasterInput {
        verts: &verts,
        faces,
        width,
        height,
    };
    let err = |i: RasterInput| CpuRasterizer::default().rasterize(&i).unwrap_err();

    assert!(matches!(
        err(input(&[[0, 1, 2]], 0, 8)),
        DrError::ImageSize { width: 0, .. }
    ));
    assert!(matches!(
        err(input(&[[0, 1, 2]], 8, 0)),
        DrError::ImageSize { height: 0, .. }
    ));
    // Each side within MAX_IMAGE_SIDE, the area within MAX_IMAGE_PIXELS (16384 x 4096).
    assert!(check_image_size(MAX_IMAGE_SIDE, 4096).is_ok());
    assert!(check_image_size(8192, 8192).is_ok());
    for (w, h) in [
        (MAX_IMAGE_SIDE, MAX_IMAGE_SIDE),
        (MAX_IMAGE_SIDE, 4097),
        (16385, 1),
    ] {
        assert!(matches!(
            err(input(&[[0, 1, 2]], w, h)),
            DrError::ImageSize { width, height, .. } if (width, height) == (w, h)
        ));
    }
    let nan = err(input(&[[0, 1, 2]], 8, 8));
    assert!(
        matches!(nan, DrError::NonFiniteVertex { vertex: 3, .. }),
        "{nan}"
    );
    assert!(nan.to_string().contains("vertex 3"));

    let finite = &verts[..3];
    let behind = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(5.0, 1.0, 1.0),
        Vec3::new(1.0, 5.0, 0.0),
    ];
    let e = CpuRasterizer::default()
        .rasterize(&RasterInput {
            verts: &behind,
            faces: &[[0, 1, 2]],
            width: 8,
            height: 8,
        })
        .unwrap_err();
    assert!(
        matches!(
            e,
            DrError::BehindCamera {
                face: 0,
                vertex: 2,
                ..
            }
        ),
        "{e}"
    );
    let e = CpuRasterizer::default()
        .rasterize(&RasterInput {
            verts: finite,
            faces: &[[0, 1, 7]],
            width: 8,
            height: 8,
        })
        .unwrap_err();
    assert!(
        matches!(
            e,
            DrError::FaceIndex {
                face: 0,
                corner: 2,
                vertex: 7,
                num_vertices: 3
            }
        ),
        "{e}"
    );
}
