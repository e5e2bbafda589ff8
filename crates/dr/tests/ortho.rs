//! Orthographic previews through the CPU rasteriser: a known triangle covers exactly the pixels
//! whose centre its projection holds (its area to within a pixel's border), the nearer of two surfaces shows with its height,
//! brightness follows the angle to the viewer on either side, and bad views are refused.

use bodykit_dr::ortho::OrthoCamera;
use glam::DVec3;

const WHITE: [f64; 3] = [1.0; 3];
const SKIN: [f64; 3] = [0.9, 0.8, 0.7];

fn skin(_: usize, _: [f64; 3]) -> [f64; 3] {
    SKIN
}

/// The camera from +z with y up, `scale` px/m, centre `centre`, on a `w×h` image.
fn front(centre: DVec3, scale: f64, (w, h): (u32, u32)) -> OrthoCamera {
    OrthoCamera::new(DVec3::Z, DVec3::Y, centre, scale, (w, h)).unwrap()
}

/// Signed distance (pixels, positive inside) of `p` from the boundary of triangle `t`.
fn inside_distance(t: [[f64; 2]; 3], p: [f64; 2]) -> f64 {
    let area =
        (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]);
    (0..3)
        .map(|k| {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
            area.signum() * cross / (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_triangle_covers_exactly_the_pixel_centres_its_projection_holds() {
    let (w, h, scale, centre) = (64u32, 48u32, 40.0, DVec3::new(0.1, -0.2, 3.0));
    let camera = front(centre, scale, (w, h));
    let tri = [[-0.55, -0.6, 3.0], [0.6, -0.1, 3.2], [-0.2, 0.3, 2.9]].map(DVec3::from_array);
    let drawing = camera.draw(&tri, &[[0, 1, 2]], &skin, WHITE).unwrap();
    // Independent projection: x right, y up, pixel (i, j) centred at (i, j).
    let uv = tri.map(|p| {
        [
            (w as f64 - 1.0) / 2.0 + scale * (p[0] - centre[0]),
            (h as f64 - 1.0) / 2.0 - scale * (p[1] - centre[1]),
        ]
    });
    let mut drawn = 0;
    for y in 0..h as usize {
        for x in 0..w as usize {
            let d = inside_distance(uv, [x as f64, y as f64]);
            let on = drawing.image.pixel(x, y) != WHITE;
            drawn += on as usize;
            // Covered exactly when the centre is inside (f32 vertices: to 1e-3 px).
            if d > 1e-3 {
                assert!(on, "pixel {x},{y} is {d:.4} px inside but not drawn");
            } else if d < -1e-3 {
                assert!(!on, "pixel {x},{y} is {:.4} px outside but drawn", -d);
            }
            let height = drawing.heights[y * w as usize + x];
            assert_eq!(on, height.is_finite(), "pixel {x},{y}: height {height}");
        }
    }
    let area = 0.5
        * ((uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1])
            - (uv[1][1] - uv[0][1]) * (uv[2][0] - uv[0][0]))
            .abs();
    let perimeter: f64 = (0..3)
        .map(|k| (uv[k][0] - uv[(k + 1) % 3][0]).hypot(uv[k][1] - uv[(k + 1) % 3][1]))
        .sum();
    assert!(
        (drawn as f64 - area).abs() < 0.5 * perimeter,
        "{drawn} pixels for an area of {area:.1}"
    );
}

#[test]
fn project_puts_the_centre_mid_image_and_keeps_distances_in_the_image_plane() {
    let (forward, up0, centre) = (
        DVec3::new(0.3, -1.0, 0.4),
        DVec3::new(0.0, 0.2, 1.0),
        DVec3::new(1.0, 2.0, 3.0),
    );
    let camera = OrthoCamera::new(forward, up0, centre, 50.0, (41, 31)).unwrap();
    let [right, up, fwd] = camera.axes();
    for (a, b, want) in [
        (right, right, 1.0),
        (up, up, 1.0),
        (fwd, fwd, 1.0),
        (right, up, 0.0),
        (right, fwd, 0.0),
        (up, fwd, 0.0),
    ] {
        assert!((a.dot(b) - want).abs() < 1e-12);
    }
    // Forward is the given direction, towards the viewer; up is the given up made orthogonal.
    let n = forward.length();
    assert!((fwd.dot(forward) - n).abs() < 1e-12);
    assert!(up.dot(up0) > 0.0);
    assert_eq!(camera.project(centre), DVec3::new(20.0, 15.0, 0.0));
    let along = |axis: DVec3, t: f64| camera.project(centre + t * axis);
    let q = along(right, 0.1);
    assert!((q[0] - 25.0).abs() < 1e-9 && (q[1] - 15.0).abs() < 1e-9 && q[2].abs() < 1e-12);
    let q = along(up, 0.1);
    assert!((q[0] - 20.0).abs() < 1e-9 && (q[1] - 10.0).abs() < 1e-9);
    let q = along(fwd, 0.7);
    assert!((q[0] - 20.0).abs() < 1e-9 && (q[2] - 0.7).abs() < 1e-12);
}

/// A square of side `2 half` at height `z`, facing ±z, centred on (x, y).
fn square(x: f64, y: f64, z: f64, half: f64) -> Vec<DVec3> {
    vec![
        DVec3::new(x - half, y - half, z),
        DVec3::new(x + half, y - half, z),
        DVec3::new(x + half, y + half, z),
        DVec3::new(x - half, y + half, z),
    ]
}

#[test]
fn the_nearer_surface_shows_with_its_height() {
    // Heights are measured from the plane through the centre, here 50 m behind the squares:
    // they stay exact to 0.1 mm however far that plane is.
    let camera = front(DVec3::new(0.0, 0.0, -50.0), 20.0, (40, 40));
    let mut v = square(-0.2, 0.0, 0.1, 0.5);
    v.extend(square(0.2, 0.0, -0.3, 0.5));
    let faces = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
    // Near square red, far one blue; the far one listed last, then first.
    let color = |f: usize, _| {
        if f < 2 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        }
    };
    let drawing = camera.draw(&v, &faces, &color, WHITE).unwrap();
    let at = |x: usize| (drawing.image.pixel(x, 20), drawing.heights[20 * 40 + x]);
    // Overlap (x from −0.3 to 0.3 m: columns 14 to 25): the near square.
    let (c, height) = at(20);
    assert!(c[0] > 0.5 && c[2] == 0.0, "{c:?}");
    assert!((height - 50.1).abs() < 1e-4, "{height}");
    // Right of the near square: the far one.
    let (c, height) = at(32);
    assert!(c[2] > 0.5 && c[0] == 0.0, "{c:?}");
    assert!((height - 49.7).abs() < 1e-4, "{height}");
    let reversed = [faces[2], faces[3], faces[0], faces[1]];
    let swapped = |f: usize, b| color((f + 2) % 4, b);
    let again = camera.draw(&v, &reversed, &swapped, WHITE).unwrap();
    assert_eq!(again.image, drawing.image);
}

#[test]
fn brightness_falls_with_the_angle_to_the_viewer_on_either_side() {
    let camera = front(DVec3::ZERO, 20.0, (20, 20));
    let brightness = |tilt: f64, flip: bool| {
        let (c, s) = (tilt.cos(), tilt.sin());
        // The square tilted by `tilt` about x: its normal makes that angle with +z.
        let v: Vec<DVec3> = square(0.0, 0.0, 0.0, 0.3)
            .iter()
            .map(|p| DVec3::new(p.x, c * p.y, s * p.y))
            .collect();
        let faces = if flip {
            [[0, 2, 1], [0, 3, 2]]
        } else {
            [[0, 1, 2], [0, 2, 3]]
        };
        let d = camera.draw(&v, &faces, &skin, WHITE).unwrap();
        let p = d.image.pixel(10, 10);
        assert!(p[0] < 1.0, "centre not drawn at tilt {tilt}");
        p[0] / SKIN[0]
    };
    let mut last = f64::INFINITY;
    for k in 0..8 {
        let tilt = k as f64 * 0.2;
        let b = brightness(tilt, false);
        assert!(b < last, "tilt {tilt}: {b} after {last}");
        assert!(
            (brightness(tilt, true) - b).abs() < 1e-9,
            "both sides lit alike"
        );
        last = b;
    }
    // Facing the viewer a white surface stays darker than a white background.
    assert!(brightness(0.0, false) * SKIN[0] < 1.0);
}

#[test]
fn unusable_views_and_meshes_are_refused() {
    let size = (10, 10);
    let z = DVec3::Z;
    for (forward, up) in [
        (DVec3::ZERO, z),
        (z, DVec3::new(0.0, 0.0, -2.0)),
        (DVec3::new(f64::NAN, 0.0, 1.0), z),
    ] {
        let e = OrthoCamera::new(forward, up, DVec3::ZERO, 1.0, size).unwrap_err();
        assert!(e.to_string().contains("orthographic camera"), "{e}");
    }
    assert!(OrthoCamera::new(z, DVec3::Y, DVec3::ZERO, 0.0, size).is_err());
    assert!(OrthoCamera::new(z, DVec3::Y, DVec3::ZERO, 1.0, (0, 10)).is_err());
    let camera = front(DVec3::ZERO, 10.0, size);
    let v = [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [f64::NAN, 0.3, 0.0]].map(DVec3::from_array);
    let e = camera.draw(&v, &[[0, 1, 2]], &skin, WHITE).unwrap_err();
    assert!(e.to_string().contains("vertex 2"), "{e}");
    let e = camera
        .draw(&v[..2], &[[0, 1, 2]], &skin, WHITE)
        .unwrap_err();
    assert!(e.to_string().contains("face 0"), "{e}");
    // No faces: background only.
    let d = camera.draw(&v[..2], &[], &skin, WHITE).unwrap();
    assert!(d.heights.iter().all(|h| *h == f64::NEG_INFINITY));
}
