//! Report files of a default-model build: CSV and chart of explained variance and held-out
//! errors, CSV of joint errors, PNG of the first shape components at ±2σ (thesis Fig 5-9) and of the skin-weight segmentation,
//! CSV and heat map of the pose correctives' errors against DQBS.

use crate::default_model::ModelReport;
use bodykit_dr::image::Image;
use bodykit_dr::ortho::OrthoCamera;
use bodykit_dr::DrError;
use bodykit_smpl::joints::NAMES;
use bodykit_smpl::{Betas, Gender, Model, SmplError};
use glam::DVec3;
use std::fmt::Write as _;
use std::path::Path;

/// Directions towards the viewer of the front view (from +z, the body's left on the image's
/// right) and the back view; y is up in both.
const FRONT_BACK: [DVec3; 2] = [DVec3::Z, DVec3::NEG_Z];

/// One row per model and number of components.
pub fn components_csv(reports: &[ModelReport]) -> String {
    let mut s = String::from("model,components,explained_variance,heldout_explained_variance,heldout_mean_vertex_error_mm,heldout_max_vertex_error_mm\n");
    for r in reports {
        for (k, h) in r.held_out.iter().enumerate() {
            let _ = writeln!(
                s,
                "{},{k},{:.6},{:.6},{:.4},{:.3}",
                r.gender.as_str(),
                r.explained[k],
                h.explained,
                h.mean * 1e3,
                h.max * 1e3
            );
        }
    }
    s
}

/// Line colour of each model in [`components_chart`]: female red, male blue, neutral green.
pub fn model_colour(gender: Gender) -> [f64; 3] {
    match gender {
        Gender::Female => [0.82, 0.16, 0.16],
        Gender::Male => [0.16, 0.31, 0.82],
        Gender::Neutral => [0.12, 0.59, 0.24],
    }
}

/// PNG companion of [`components_csv`]: held-out mean vertex error (mm, log scale) against
/// the number of components (x ticks every 5), one line per model in [`model_colour`].
pub fn components_chart(reports: &[ModelReport]) -> Image {
    let series: Vec<([f64; 3], Vec<f64>)> = reports
        .iter()
        .map(|r| {
            let mm = r.held_out.iter().map(|h| h.mean * 1e3).collect();
            (model_colour(r.gender), mm)
        })
        .collect();
    crate::chart::log_lines(&series, 0.1, 1000.0, (640, 400))
}

/// One row per model and joint, then one `all` row per model: joint-regressor accuracy on held-out
/// bodies.
pub fn joints_csv(reports: &[ModelReport]) -> String {
    let mut s = String::from("model,joint,training_samples,heldout_samples,regressor_nonzeros,heldout_joint_error_mean_mm,heldout_joint_error_max_mm\n");
    for r in reports {
        let rows = NAMES
            .iter()
            .zip(&r.joint_errors)
            .map(|(name, &e)| (*name, e))
            .chain([("all", (r.joint_error_mean, r.joint_error_max))]);
        for (joint, (mean, max)) in rows {
            let _ = writeln!(
                s,
                "{},{joint},{},{},{},{:.3},{:.3}",
                r.gender.as_str(),
                r.training_samples,
                r.held_out_samples,
                r.regressor_nnz,
                mean * 1e3,
                max * 1e3
            );
        }
    }
    s
}

/// Rest-pose body T̄ + B_S(β).
fn shaped(model: &Model, betas: &Betas) -> Vec<DVec3> {
    (0..model.num_vertices())
        .map(|v| model.shaped_vertex(betas, v))
        .collect()
}

/// Framing shared by all panels: the bounding square of all `bodies` (x and y) with a margin.
fn frame<'a>(bodies: impl IntoIterator<Item = &'a [DVec3]>) -> (f64, f64, f64) {
    let (lo, hi) = bodies.into_iter().flatten().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let half = 0.5 * (hi.x - lo.x).max(hi.y - lo.y) * 1.05;
    (0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), half)
}

/// A white `size`² panel of `vertices` seen from `forward` (one of [`FRONT_BACK`]) showing the
/// square `frame` (centre x, y and half side, metres), faces coloured by
/// `color(face, barycentrics)` and shaded.
fn panel(
    vertices: &[DVec3],
    faces: &[[u32; 3]],
    color: &dyn Fn(usize, [f64; 3]) -> [f64; 3],
    forward: DVec3,
    (cx, cy, half): (f64, f64, f64),
    size: usize,
) -> Result<Image, DrError> {
    let scale = size as f64 / (2.0 * half);
    let camera = OrthoCamera::new(
        forward,
        DVec3::Y,
        DVec3::new(cx, cy, 0.0),
        scale,
        (size as u32, size as u32),
    )?;
    Ok(camera.draw(vertices, faces, color, [1.0; 3])?.image)
}

/// Rows: the first `rows` components; columns: −2σ, mean, +2σ (front view), all at one scale.
pub fn components_figure(model: &Model, rows: usize, size: usize) -> Result<Image, DrError> {
    let rows = rows.min(model.num_betas);
    let grey = |_, _| [0.75, 0.75, 0.78];
    let bodies: Vec<Vec<DVec3>> = (0..rows)
        .flat_map(|k| {
            [-2.0, 0.0, 2.0].map(|x| {
                let mut betas = Betas::zeros(model.num_betas);
                betas[k] = x;
                shaped(model, &betas)
            })
        })
        .collect();
    let frame = frame(bodies.iter().map(Vec::as_slice));
    let mut img = Image::rgb(3 * size, rows * size, [1.0; 3]);
    for (i, body) in bodies.iter().enumerate() {
        let panel = panel(body, &model.faces, &grey, FRONT_BACK[0], frame, size)?;
        img.paste(&panel, (i % 3) * size, (i / 3) * size);
    }
    Ok(img)
}

/// Front and back views coloured by each face's dominant joint (largest skin weight of its first
/// vertex).
pub fn segmentation_figure(model: &Model, size: usize) -> Result<Image, DrError> {
    let dominant = crate::pose_training::initial::segmentation(model);
    // Neighbouring joints can get similar hues: odd tree depths are drawn darker to tell them apart.
    let depth = |mut j: usize| {
        let mut d = 0;
        while let Some(p) = model.parents[j] {
            (j, d) = (p, d + 1);
        }
        d
    };
    let color = |f: usize, _| {
        let j = dominant[model.faces[f][0] as usize];
        let dim = if depth(j) % 2 == 1 { 0.6 } else { 1.0 };
        palette(j).map(|c| c * dim)
    };
    let mut img = Image::rgb(2 * size, size, [1.0; 3]);
    rest_front_back(&mut img, model, &color, size, 0)?;
    Ok(img)
}

/// The rest template from the front and the back side by side in row `row` of `size`² panels
/// of `img`, faces coloured by `color(face, barycentrics)`.
fn rest_front_back(
    img: &mut Image,
    model: &Model,
    color: &dyn Fn(usize, [f64; 3]) -> [f64; 3],
    size: usize,
    row: usize,
) -> Result<(), DrError> {
    let frame = frame([model.v_template.as_slice()]);
    for (i, forward) in FRONT_BACK.into_iter().enumerate() {
        let view = panel(&model.v_template, &model.faces, color, forward, frame, size)?;
        img.paste(&view, i * size, row * size);
    }
    Ok(())
}

/// A distinct colour per index (golden-angle hues).
fn palette(i: usize) -> [f64; 3] {
    let h = (i as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as usize {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [0.25 + 0.75 * r, 0.25 + 0.75 * g, 0.25 + 0.75 * b]
}

/// One row per model and body set: plain LBS and LBS + correctives against the DQBS targets.
pub fn correctives_csv(reports: &[ModelReport]) -> String {
    let mut s = String::from("model,set,bodies,lbs_mean_mm,lbs_max_mm,corrected_mean_mm,corrected_max_mm,corrected_vertices,joint_blocks\n");
    for r in reports {
        let c = &r.correctives;
        for (set, e) in [("train", &c.train), ("held_out", &c.held_out)] {
            let _ = writeln!(
                s,
                "{},{set},{},{:.4},{:.3},{:.4},{:.3},{},{}",
                r.gender.as_str(),
                e.bodies,
                e.lbs_mean * 1e3,
                e.lbs_max * 1e3,
                e.corrected_mean * 1e3,
                e.corrected_max * 1e3,
                c.vertices,
                c.blocks
            );
        }
    }
    s
}

/// Per-vertex error (mean over the bodies) at which the heat map saturates (m).
pub const HEAT_MAX: f64 = 0.005;

/// The heat-map colour of a per-vertex error `e` (m): white at 0, through yellow and red to
/// black at [`HEAT_MAX`] and above, darker with every step.
pub fn heat(e: f64) -> [f64; 3] {
    let t = (e / HEAT_MAX).clamp(0.0, 1.0);
    let ramp = [
        [1.0, 1.0, 1.0],
        [1.0, 0.9, 0.2],
        [0.85, 0.1, 0.05],
        [0.1, 0.0, 0.0],
    ];
    let x = 3.0 * t;
    let i = (x as usize).min(2);
    let f = x - i as f64;
    std::array::from_fn(|c| ramp[i][c] * (1.0 - f) + ramp[i + 1][c] * f)
}

/// Heat map ([`heat`]) of the held-out errors `errors` (per vertex: plain LBS, LBS +
/// correctives) against DQBS on the rest template, front and back: top row plain LBS, bottom row
/// LBS + correctives, each error interpolated across the faces.
pub fn correctives_figure(
    model: &Model,
    errors: &[(f64, f64)],
    size: usize,
) -> Result<Image, DrError> {
    let mut img = Image::rgb(2 * size, 2 * size, [1.0; 3]);
    for row in 0..2 {
        let of = |v: u32| {
            let e = errors[v as usize];
            if row == 0 {
                e.0
            } else {
                e.1
            }
        };
        let color = |f: usize, b: [f64; 3]| {
            let corners = model.faces[f];
            heat((0..3).map(|k| b[k] * of(corners[k])).sum())
        };
        rest_front_back(&mut img, model, &color, size, row)?;
    }
    Ok(img)
}

/// Writes `text` to `path` atomically.
pub fn save_text(path: &Path, text: &str) -> Result<(), SmplError> {
    Ok(bodykit_io::atomic::write_bytes(path, text.as_bytes())?)
}
