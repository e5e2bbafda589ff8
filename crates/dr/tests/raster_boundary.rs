//! Occlusion-boundary pixels and pixel classes (Sec 4.4.3) of the CPU reference, checked against the
//! closed-form outlines of quads and spheres.

use bodykit_dr::raster::meshes::uv_sphere;
use bodykit_dr::raster::{BLOCKED_DOWN, BLOCKED_LEFT, BLOCKED_RIGHT, BLOCKED_UP};
use bodykit_dr::{PixelClass, RasterBuffers};
use glam::Vec3;

mod raster_support;
use raster_support::raster;

/// Axis-aligned rectangle [x0, x1] × [y0, y1] at depth z as two triangles appended to a mesh.
fn push_rect(verts: &mut Vec<Vec3>, faces: &mut Vec<[u32; 3]>, r: [f32; 4], z: f32) {
    let b = verts.len() as u32;
    verts.extend([
        Vec3::new(r[0], r[1], z),
        Vec3::new(r[2], r[1], z),
        Vec3::new(r[2], r[3], z),
        Vec3::new(r[0], r[3], z),
    ]);
    faces.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
}

/// Distance from a point to the outline of an axis-aligned rectangle.
fn dist_to_rect_outline(p: [f32; 2], r: [f32; 4]) -> f32 {
    let inside = p[0] >= r[0] && p[0] <= r[2] && p[1] >= r[1] && p[1] <= r[3];
    if inside {
        (p[0] - r[0])
            .min(r[2] - p[0])
            .min(p[1] - r[1])
            .min(r[3] - p[1])
    } else {
        let dx = (r[0] - p[0]).max(p[0] - r[2]).max(0.0);
        let dy = (r[1] - p[1]).max(p[1] - r[3]).max(0.0);
        dx.hypot(dy)
    }
}

fn pixels(buf: &RasterBuffers) -> impl Iterator<Item = (usize, [f32; 2])> + '_ {
    (0..buf.len()).map(|p| {
        (
            p,
            [
                (p % buf.width as usize) as f32,
                (p / buf.width as usize) as f32,
            ],
        )
    })
}

#[test]
fn quad_on_background_marks_its_outline_only() {
    let rect = [5.3, 4.6, 27.8, 19.2];
    let (mut verts, mut faces) = (vec![], vec![]);
    push_rect(&mut verts, &mut faces, rect, 2.0);
    let buf = raster(&verts, &faces, 34, 24);
    let (w, h) = (34usize, 24usize);
    for (p, xy) in pixels(&buf) {
        let d = dist_to_rect_outline(xy, rect);
        let fg = buf.tri_id[p] != 0;
        let bg_neighbour = [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)]
            .iter()
            .any(|&(di, dj)| {
                let (i, j) = (xy[0] as i32 + di, xy[1] as i32 + dj);
                i >= 0
                    && j >= 0
                    && (i as usize) < w
                    && (j as usize) < h
                    && (buf.tri_id[j as usize * w + i as usize] != 0) != fg
            });
        if bg_neighbour {
            assert_eq!(buf.boundary[p], 1, "pixel {xy:?} next to background");
        }
        if buf.boundary[p] == 1 {
            assert!(d <= 1.0, "boundary pixel {xy:?} is {d} px from the outline");
            assert_eq!(buf.class[p], PixelClass::InteriorBoundary);
        } else {
            assert_eq!(
                buf.class[p],
                if fg {
                    PixelClass::Interior
                } else {
                    PixelClass::Background
                }
            );
        }
        if d > 1.5 {
            assert_eq!(
                buf.boundary[p], 0,
                "pixel {xy:?} far from the outline (the diagonal is not a boundary)"
            );
        }
    }
    // Column 6 is the first interior column: its left neighbour (column 5) is a boundary pixel.
    let p = buf.index(7, 10);
    assert_eq!(buf.class[p], PixelClass::Interior);
    assert_eq!(buf.blocked[p], BLOCKED_LEFT);
    assert_eq!(
        buf.derivative_kernels(p),
        ([0.0, -1.0, 1.0], [-0.5, 0.0, 0.5])
    );
    let p = buf.index(16, 10);
    assert_eq!(
        (buf.blocked[p], buf.derivative_kernels(p).0),
        (0, [-0.5, 0.0, 0.5])
    );
    // Boundary pixels filter across the boundary; the image border blocks everything.
    let p = buf.index(5, 10);
    assert_eq!((buf.boundary[p], buf.blocked[p]), (1, 0));
    assert_eq!(buf.blocked[buf.index(0, 0)], BLOCKED_LEFT | BLOCKED_UP);
    assert_eq!(buf.blocked[buf.index(33, 23)], BLOCKED_RIGHT | BLOCKED_DOWN);
}

/// Unit sphere projected with focal `f`, centre `c`, at depth `z`: its vertices and image radius.
fn sphere(f: f32, c: [f32; 2], z: f32, scale: f32) -> (Vec<Vec3>, Vec<[u32; 3]>, f32) {
    let mesh = uv_sphere(48, 96);
    let verts = mesh
        .verts
        .iter()
        .map(|p| {
            let q = [
                p[0] as f32 * scale,
                p[1] as f32 * scale,
                p[2] as f32 * scale + z,
            ];
            Vec3::new(f * q[0] / q[2] + c[0], f * q[1] / q[2] + c[1], q[2])
        })
        .collect();
    (
        verts,
        mesh.faces,
        f * scale / (z * z - scale * scale).sqrt(),
    )
}

#[test]
fn closed_sphere_boundary_is_its_silhouette() {
    let c = [40.3, 31.7];
    let (verts, faces, radius) = sphere(90.0, c, 4.0, 1.0);
    let buf = raster(&verts, &faces, 80, 64);
    let mut on_rim = 0;
    for (p, xy) in pixels(&buf) {
        let r = (xy[0] - c[0]).hypot(xy[1] - c[1]);
        if buf.boundary[p] == 1 {
            on_rim += 1;
            assert!(
                (r - radius).abs() < 1.6,
                "boundary pixel {xy:?} at r = {r}, rim at {radius}"
            );
        } else if buf.tri_id[p] != 0 {
            assert_eq!(buf.class[p], PixelClass::Interior);
        }
    }
    // The rim is about 2 · 2πR pixels long (both sides of the silhouette).
    let rim = 4.0 * std::f32::consts::PI * radius;
    assert!(
        on_rim as f32 > 0.8 * rim,
        "{on_rim} boundary pixels, rim {rim}"
    );
}

#[test]
fn self_occlusion_silhouette_is_found_by_edges_and_hidden_edges_are_not() {
    // A sphere in front of a large quad (its rim is a silhouette against geometry, not background),
    // and a second sphere behind the quad (its rim is hidden).
    let c = [40.3, 31.7];
    let (mut verts, mut faces, radius) = sphere(90.0, c, 4.0, 1.0);
    let (hidden, hidden_faces, _) = sphere(90.0, [20.2, 20.1], 12.0, 1.0);
    push_rect(&mut verts, &mut faces, [-5.0, -5.0, 85.0, 70.0], 8.0);
    let base = verts.len() as u32;
    verts.extend(hidden);
    faces.extend(hidden_faces.iter().map(|f| f.map(|v| v + base)));
    let buf = raster(&verts, &faces, 80, 64);
    assert!(
        buf.tri_id.iter().all(|&t| t != 0),
        "the quad fills the image"
    );
    for (p, xy) in pixels(&buf) {
        let r = (xy[0] - c[0]).hypot(xy[1] - c[1]);
        if (r - radius).abs() < 0.5 {
            assert_eq!(buf.boundary[p], 1, "rim pixel {xy:?}");
        }
        if (r - radius).abs() > 1.6 {
            assert_eq!(
                buf.boundary[p], 0,
                "pixel {xy:?} at r = {r}, rim at {radius}"
            );
            assert_eq!(buf.class[p], PixelClass::Interior);
        }
    }
}

#[test]
fn t_junctions_of_two_outlines_are_many_boundary() {
    let (near, far) = ([10.3, 10.4, 30.3, 30.4], [20.6, 15.7, 45.6, 25.7]);
    let (mut verts, mut faces) = (vec![], vec![]);
    push_rect(&mut verts, &mut faces, near, 1.0);
    push_rect(&mut verts, &mut faces, far, 2.0);
    let buf = raster(&verts, &faces, 50, 40);
    let junctions = [[30.3, 15.7], [30.3, 25.7]];
    let mut near_junction = [0; 2];
    for (p, xy) in pixels(&buf) {
        if buf.class[p] == PixelClass::ManyBoundary {
            let d = junctions.map(|q| (xy[0] - q[0]).hypot(xy[1] - q[1]));
            assert!(
                d[0].min(d[1]) < 2.0,
                "many-boundary pixel {xy:?} away from the junctions"
            );
            near_junction[(d[1] < d[0]) as usize] += 1;
        }
        // The far quad's outline behind the near quad is hidden.
        let inside_near = xy[0] > near[0] && xy[0] < near[2] && xy[1] > near[1] && xy[1] < near[3];
        if inside_near && dist_to_rect_outline(xy, near) > 1.5 {
            assert_eq!(buf.boundary[p], 0, "hidden outline at {xy:?}");
        }
    }
    assert!(
        near_junction.iter().all(|&n| n > 0),
        "many-boundary pixels per junction: {near_junction:?}"
    );
    let p = buf.index(38, 15);
    assert_eq!(
        buf.class[p],
        PixelClass::InteriorBoundary,
        "visible far outline"
    );
    assert_eq!(buf.blocked[buf.index(38, 17)] & BLOCKED_UP, BLOCKED_UP);
}
