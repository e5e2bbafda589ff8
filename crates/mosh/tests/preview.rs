//! Marker previews: every panel is framed around its own body (nothing drawn within the margin
//! of its edges, wherever the body stands and whichever way is up), a simulated marker on top of
//! an observed one leaves both visible, and captions and legend are drawn in their own strips.

mod common;

use bodykit_dr::image::Image;
use bodykit_mosh::preview::{Marker, Panel, Sheet, BACKGROUND, GREEN, RED};
use bodykit_smpl::BodyParams;
use bodykit_smpl::{Model, Skinning};
use glam::DVec3;

/// The toy body posed with root rotation `root` (axis-angle), arms swung by `arms` radians,
/// translated by `trans`.
fn body(model: &Model, root: DVec3, arms: f64, trans: DVec3) -> Vec<DVec3> {
    let mut pose = vec![0.0; 3 * model.num_joints()];
    pose[..3].copy_from_slice(&root.to_array());
    pose[3 * 16 + 2] = -arms;
    pose[3 * 17 + 2] = arms;
    let out = model
        .forward(
            &BodyParams::new(vec![0.0; model.num_betas], pose.to_vec(), trans),
            Skinning::Lbs,
        )
        .unwrap();
    out.vertices
}

/// Markers a centimetre off a spread of vertices, plus a stray one 30 cm beyond the body's
/// highest vertex along `up` (outside the mesh's box, so framing must include it).
fn markers(vertices: &[DVec3], up: DVec3) -> Vec<Marker> {
    let centre = vertices.iter().sum::<DVec3>() / vertices.len() as f64;
    let mut out: Vec<Marker> = vertices
        .iter()
        .step_by(23)
        .flat_map(|&v| {
            let p = v + (v - centre).normalize() * 0.01;
            [
                Marker::observed(p),
                Marker::simulated(p + DVec3::splat(0.004)),
            ]
        })
        .collect();
    let top = vertices
        .iter()
        .copied()
        .max_by(|a, b| a.dot(up).total_cmp(&b.dot(up)));
    out.push(Marker::simulated(top.unwrap() + up * 0.3));
    out
}

/// The bounding box `[x0, y0, x1, y1]` (inclusive) of non-background pixels in the rectangle
/// at `(x, y)` of size `w×h`, or `None` if it is blank.
fn drawn_box(c: &Image, x: usize, y: usize, w: usize, h: usize) -> Option<[usize; 4]> {
    let mut b: Option<[usize; 4]> = None;
    for py in y..y + h {
        for px in x..x + w {
            if c.pixel(px, py) != BACKGROUND {
                let e = b.get_or_insert([px, py, px, py]);
                *e = [e[0].min(px), e[1].min(py), e[2].max(px), e[3].max(py)];
            }
        }
    }
    b
}

#[test]
fn panels_frame_their_bodies_far_from_the_origin_whichever_way_is_up() {
    let model = common::toy_model();
    let half_pi = std::f64::consts::FRAC_PI_2;
    // (root rotation, arm swing, translation, view up, view forward): Y-up and Z-up captures,
    // bodies far from the origin, one lying down, one seen along a skew axis.
    let cases = [
        (
            DVec3::ZERO,
            0.3,
            DVec3::new(40.0, 2.0, -25.0),
            DVec3::Y,
            DVec3::Z,
        ),
        (
            DVec3::X * half_pi,
            1.4,
            DVec3::new(-3.0, 120.0, 0.5),
            DVec3::Z,
            -DVec3::Y,
        ),
        (
            DVec3::Z * half_pi,
            0.0,
            DVec3::new(0.0, -7.0, 60.0),
            DVec3::Y,
            DVec3::Z,
        ),
        (
            DVec3::new(0.3, 2.0, -0.4),
            1.0,
            DVec3::new(-500.0, 3.0, 9.0),
            DVec3::new(0.2, 1.0, 0.3).normalize(),
            DVec3::new(1.0, 0.1, -0.5),
        ),
    ];
    let bodies: Vec<(Vec<DVec3>, DVec3, DVec3)> = cases
        .iter()
        .map(|&(root, arms, trans, up, forward)| (body(&model, root, arms, trans), up, forward))
        .collect();
    let panels: Vec<Panel> = bodies
        .iter()
        .map(|(v, up, forward)| Panel {
            vertices: v.clone(),
            faces: &model.faces,
            markers: markers(v, *up),
            up: *up,
            forward: *forward,
            caption: String::new(),
        })
        .collect();
    let sheet = Sheet::new(300);
    let canvas = sheet.draw(&panels, &[]).unwrap();
    let (w, h, m) = (sheet.panel_width, sheet.body_height, sheet.margin);
    assert_eq!(canvas.width, w * panels.len());
    assert_eq!(canvas.height, h);
    let reach = m as f64 + sheet.ring_radii().1.ceil();
    let mut fill: f64 = 0.0;
    for i in 0..panels.len() {
        let b = drawn_box(&canvas, i * w, 0, w, h).expect("panel draws its body");
        let (x0, x1) = (b[0] - i * w, b[2] - i * w);
        assert!(
            x0 >= m && b[1] >= m && x1 + m < w && b[3] + m < h,
            "panel {i}: drawn box {:?} within {m} px of the {w}x{h} panel's edge",
            [x0, b[1], x1, b[3]]
        );
        // Centred on its own body: equal free space on opposite sides (to a pixel and a half).
        let (left, right) = (x0 as f64, (w - 1 - x1) as f64);
        let (top, bottom) = (b[1] as f64, (h - 1 - b[3]) as f64);
        assert!(
            (left - right).abs() <= 3.0,
            "panel {i}: {left} vs {right} px"
        );
        assert!(
            (top - bottom).abs() <= 3.0,
            "panel {i}: {top} vs {bottom} px"
        );
        let used_w = (x1 - x0 + 1) as f64 / (w as f64 - 2.0 * reach);
        let used_h = (b[3] - b[1] + 1) as f64 / (h as f64 - 2.0 * reach);
        fill = fill.max(used_w).max(used_h);
    }
    // The common scale is the largest that fits: the tightest panel fills its free space.
    assert!(
        fill > 0.97,
        "the tightest panel fills {fill:.3} of its free space"
    );
}

/// The pixels of `color`, as pixel-centre coordinates.
fn pixels(canvas: &Image, color: [f64; 3]) -> Vec<(f64, f64)> {
    (0..canvas.height)
        .flat_map(|y| (0..canvas.width).map(move |x| (x, y)))
        .filter(|&(x, y)| canvas.pixel(x, y) == color)
        .map(|(x, y)| (x as f64 + 0.5, y as f64 + 0.5))
        .collect()
}

#[test]
fn a_simulated_marker_on_an_observed_one_leaves_both_visible() {
    let model = common::toy_model();
    let vertices = body(&model, DVec3::ZERO, 0.2, DVec3::new(3.0, 0.0, 5.0));
    // In front of the chest, nearer the viewer (+z) than any vertex.
    let front = vertices
        .iter()
        .map(|v| v.z)
        .fold(f64::NEG_INFINITY, f64::max);
    let spot = DVec3::new(3.0, 1.3, front + 0.01);
    // Behind the body: hidden by the mesh.
    let back = Marker::observed(DVec3::new(3.0, 1.0, 5.0 - 0.5));
    let sheet = Sheet::new(400);
    let draw = |markers: Vec<Marker>| {
        let panel = Panel {
            vertices: vertices.clone(),
            faces: &model.faces,
            markers,
            up: DVec3::Y,
            forward: DVec3::Z,
            caption: String::new(),
        };
        sheet.draw(&[panel], &[]).unwrap()
    };
    // The simulated marker comes first: rings are drawn after balls whatever the order.
    let exact = draw(vec![Marker::simulated(spot), Marker::observed(spot), back]);
    let (green, red) = (pixels(&exact, GREEN), pixels(&exact, RED));
    let centroid = |p: &[(f64, f64)]| {
        let n = p.len() as f64;
        (
            p.iter().map(|q| q.0).sum::<f64>() / n,
            p.iter().map(|q| q.1).sum::<f64>() / n,
        )
    };
    let (g, r) = (centroid(&green), centroid(&red));
    assert!(
        (g.0 - r.0).hypot(g.1 - r.1) < 1.0,
        "one spot: green {g:?}, red {r:?} (the hidden marker drew green elsewhere?)"
    );
    let (inner, outer) = sheet.ring_radii();
    // The whole ball shows inside the ring, and the ring is whole around it.
    let ball_area = std::f64::consts::PI * sheet.ball_radius.powi(2);
    let ring_area = std::f64::consts::PI * (outer.powi(2) - inner.powi(2));
    let n = |p: &[(f64, f64)], area: f64| (p.len() as f64 - area).abs() / area;
    assert!(n(&green, ball_area) < 0.25, "{} green px", green.len());
    assert!(n(&red, ring_area) < 0.25, "{} red px", red.len());
    for &(x, y) in &green {
        assert!(
            (x - r.0).hypot(y - r.1) < inner + 0.5,
            "green pixel under the ring"
        );
    }
    // A simulated marker 1 cm off the observed one: its ring overlaps the ball and is drawn
    // whole on top (the same pixels as the ring alone), and the ball still shows.
    let near = spot + DVec3::X * 0.01;
    let over = draw(vec![Marker::simulated(near), Marker::observed(spot), back]);
    let alone = draw(vec![Marker::simulated(near), back]);
    assert_eq!(pixels(&over, RED), pixels(&alone, RED));
    let shown = pixels(&over, GREEN).len();
    assert!(
        shown > 0 && shown < green.len(),
        "{shown} of {} green px",
        green.len()
    );
}

#[test]
fn captions_and_legend_have_their_own_strips() {
    let model = common::toy_model();
    let vertices = body(
        &model,
        DVec3::X * -std::f64::consts::FRAC_PI_2,
        0.5,
        DVec3::ZERO,
    );
    let captions = ["frame 412\nobserved 0.71 cm\nheld-out 6.30 cm", "frame 7"];
    let panels: Vec<Panel> = captions
        .iter()
        .map(|c| Panel {
            vertices: vertices.clone(),
            faces: &model.faces,
            markers: markers(&vertices, -DVec3::Z),
            up: -DVec3::Z,
            forward: DVec3::Y,
            caption: c.to_string(),
        })
        .collect();
    let legend = [
        (Marker::observed(DVec3::ZERO), "observed"),
        (Marker::simulated(DVec3::ZERO), "simulated"),
    ];
    let sheet = Sheet::new(400);
    let canvas = sheet.draw(&panels, &legend).unwrap();
    let (w, h, m) = (sheet.panel_width, sheet.body_height, sheet.margin);
    let top = sheet.caption_height(3);
    assert_eq!(canvas.height, top + h + sheet.legend_height());
    for (i, caption) in captions.iter().enumerate() {
        // The caption's ink: as many pixels as its glyphs set in the 8×8 font, scaled.
        let s = sheet.text_scale;
        let set: usize = caption
            .chars()
            .filter(|c| *c != '\n')
            .map(|c| {
                let glyph = font8x8::legacy::BASIC_LEGACY[c as usize];
                glyph.iter().map(|r| r.count_ones() as usize).sum::<usize>() * s * s
            })
            .sum();
        let ink = (0..top)
            .flat_map(|y| (i * w..(i + 1) * w).map(move |x| (x, y)))
            .filter(|&(x, y)| canvas.pixel(x, y) != BACKGROUND)
            .count();
        assert_eq!(ink, set, "panel {i}: caption pixels");
        // The first glyph ('f') upright and unmirrored: font8x8 rows top down, bit 0 leftmost.
        let glyph = font8x8::legacy::BASIC_LEGACY[b'f' as usize];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                let (x, y) = (i * w + m + col * s, m + row * s);
                let inked = canvas.pixel(x, y) != BACKGROUND;
                assert_eq!(
                    inked,
                    bits & (1 << col) != 0,
                    "panel {i}: 'f' at {col},{row}"
                );
            }
        }
        // The body area below is still framed with its margin.
        let b = drawn_box(&canvas, i * w, top, w, h).expect("body drawn");
        assert!(b[0] >= i * w + m && b[2] + m < (i + 1) * w);
        assert!(b[1] >= top + m && b[3] + m < top + h, "panel {i}: {b:?}");
    }
    // The legend strip shows a green ball and a red ring, and text.
    let strip = |color: [f64; 3]| {
        (top + h..canvas.height)
            .flat_map(|y| (0..canvas.width).map(move |x| (x, y)))
            .filter(|&(x, y)| canvas.pixel(x, y) == color)
            .count()
    };
    assert!(strip(GREEN) > 0 && strip(RED) > 0);
    let text = (top + h..canvas.height)
        .flat_map(|y| (0..canvas.width).map(move |x| (x, y)))
        .filter(|&(x, y)| ![BACKGROUND, GREEN, RED].contains(&canvas.pixel(x, y)))
        .count();
    assert!(text > 0, "legend text");
}

#[test]
fn a_marker_ball_lands_where_its_point_projects() {
    // A flat 1 m × 2 m rectangle facing the viewer: a marker on it lands at the same fractions
    // of the rectangle's drawn box as of the rectangle.
    let (x0, x1, y0, y1) = (-0.5, 0.5, 0.0, 2.0);
    let vertices = vec![
        DVec3::new(x0, y0, 0.0),
        DVec3::new(x1, y0, 0.0),
        DVec3::new(x1, y1, 0.0),
        DVec3::new(x0, y1, 0.0),
    ];
    let faces = [[0, 1, 2], [0, 2, 3]];
    let sheet = Sheet::new(300);
    for spot in [DVec3::new(0.2, 1.5, 0.01), DVec3::new(-0.35, 0.3, 0.01)] {
        let panel = Panel {
            vertices: vertices.clone(),
            faces: &faces,
            markers: vec![Marker::observed(spot)],
            up: DVec3::Y,
            forward: DVec3::Z,
            caption: String::new(),
        };
        let canvas = sheet.draw(&[panel], &[]).unwrap();
        let b = drawn_box(&canvas, 0, 0, canvas.width, canvas.height).unwrap();
        // Pixel-centre coordinates as `pixels` gives them: the box's edges are b[0] and b[2] + 1.
        let fraction = |t: f64, lo: usize, hi: usize| lo as f64 + t * (hi + 1 - lo) as f64;
        let want = (
            fraction((spot.x - x0) / (x1 - x0), b[0], b[2]),
            fraction((y1 - spot.y) / (y1 - y0), b[1], b[3]),
        );
        let green = pixels(&canvas, GREEN);
        let n = green.len() as f64;
        let got = (
            green.iter().map(|p| p.0).sum::<f64>() / n,
            green.iter().map(|p| p.1).sum::<f64>() / n,
        );
        assert!(
            (got.0 - want.0).hypot(got.1 - want.1) < 1.0,
            "marker at {spot}: drawn at {got:?}, projects to {want:?}"
        );
        let area = std::f64::consts::PI * sheet.ball_radius.powi(2);
        assert!((n - area).abs() < 0.5 * area, "{n} green px");
    }
}
