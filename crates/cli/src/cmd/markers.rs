//! `bodykit markers`: the built-in marker sets, a layout on a body model (table, moshpp JSON,
//! PNG), and a capture's layout inferred from its labels and marker positions.

use std::path::PathBuf;

use anyhow::Context;
use bodykit_mosh::body::Body;
use bodykit_mosh::energy::Placement;
use bodykit_mosh::preview;
use bodykit_mosh::stage1;
use bodykit_smpl::{Betas, Model};
use glam::DVec3;

use bodykit_mosh::layout_choice;
use bodykit_mosh::markerset_catalog;
use bodykit_mosh::markerset_default::{self, layout_on};
use bodykit_mosh::stage1::Stage1Options;

#[derive(clap::Subcommand)]
pub enum Command {
    /// The built-in marker sets: name, size and the protocol each is.
    List,
    /// A capture's layout, inferred: the built-in set matching most of its labels, its other
    /// markers attached to the body fitted with those, non-body markers left out and listed.
    Infer {
        /// C3D capture.
        c3d: PathBuf,
        /// The inferred layout as moshpp JSON.
        #[arg(short, long, value_name = "LAYOUT.json")]
        output: PathBuf,
        /// Body model: `default` or a path to an SMPL .pkl/.npz file.
        #[arg(long, default_value = "default")]
        model: String,
        /// Front and back views of the rest body with the layout's markers (red: the built-in
        /// set's, green: attached); default: the output path with `.png`.
        #[arg(long, value_name = "OUT.png")]
        png: Option<PathBuf>,
    },
    /// Each marker's label, vertex, distance from the skin, rest position and nearest joint;
    /// optionally the layout as moshpp JSON and a front/back PNG of the placement.
    Show {
        /// A built-in set placed on the model (`bodykit markers list`), a built-in moshpp
        /// layout (cmu41-smpl) or a moshpp JSON file.
        layout: String,
        /// Body model: `default` or a path to an SMPL .pkl/.npz file.
        #[arg(long, default_value = "default")]
        model: String,
        /// Write the layout (vertex ids and distance_from_skin per marker set) as moshpp JSON.
        #[arg(long, value_name = "LAYOUT.json")]
        json: Option<PathBuf>,
        /// Write front and back views of the rest body with the markers (red balls).
        #[arg(long, value_name = "OUT.png")]
        png: Option<PathBuf>,
    },
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::List => list(),
        Command::Infer {
            c3d,
            output,
            model,
            png,
        } => infer(c3d, output, model, png),
        Command::Show {
            layout,
            model,
            json,
            png,
        } => show(layout, model, json, png),
    }
}

/// `markers list`: each built-in set with its marker count on the default model.
fn list() -> anyhow::Result<()> {
    let model = Model::load("default").context("loading model default")?;
    println!("{:<13} {:>7}  protocol", "name", "markers");
    for set in markerset_catalog::SETS {
        let layout = markerset_default::place_set(&model, set)?;
        println!("{:<13} {:>7}  {}", set.name, layout.len(), set.description);
    }
    for (name, _) in bodykit_mosh::markers::BUILTIN_LAYOUTS {
        let layout = markerset_default::layout_file(name)?;
        println!(
            "{name:<13} {:>7}  moshpp layout file (SMPL's 6890-vertex template)",
            layout.len()
        );
    }
    Ok(())
}

/// `markers show`: the table, and the JSON and PNG when asked.
fn show(
    layout: String,
    model: String,
    json: Option<PathBuf>,
    png: Option<PathBuf>,
) -> anyhow::Result<()> {
    let model_arg = model;
    let model = Model::load(&model_arg).with_context(|| format!("loading model {model_arg}"))?;
    let name = layout;
    let layout = layout_on(&model, &name)?;
    layout
        .check_vertices(model.num_vertices())
        .with_context(|| format!("layout {name} on model {}", model.source))?;
    let body = Body::new(&model);
    let (labels, placements) = Placement::from_layout(&layout);
    let betas = Betas::zeros(model.num_betas);
    let markers = stage1::initial_markers(&body, &betas, &placements);
    // Files first: a closed stdout ends the program at the first line printed.
    if let Some(path) = &json {
        layout
            .save(path)
            .with_context(|| format!("{}: cannot write the layout", path.display()))?;
    }
    if let Some(path) = &png {
        let red = vec![preview::RED; markers.len()];
        save_png(
            &model,
            &markers,
            &red,
            &[(preview::RED, &format!("{name} marker"))],
            path,
        )?;
    }
    let joints = model.rest_joints(&betas);
    println!(
        "{name} on {}: {} markers\n{:<6} {:>6} {:>9} {:>8} {:>8} {:>8}  nearest joint",
        model.source,
        labels.len(),
        "label",
        "vertex",
        "skin (m)",
        "x",
        "y",
        "z"
    );
    for ((label, p), m) in labels.iter().zip(&placements).zip(&markers) {
        let (j, _) = joints
            .iter()
            .enumerate()
            .map(|(j, q)| (j, q.distance(*m)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        println!(
            "{label:<6} {:>6} {:>9.4} {:>8.3} {:>8.3} {:>8.3}  {}",
            p.vertex, p.distance, m.x, m.y, m.z, model.joint_names[j]
        );
    }
    Ok(())
}

/// `markers infer`: the layout JSON and PNG, and what was assumed on stderr.
fn infer(c3d: PathBuf, output: PathBuf, model: String, png: Option<PathBuf>) -> anyhow::Result<()> {
    let capture = super::c3d::read(&c3d)?;
    let model_arg = model;
    let model = Model::load(&model_arg).with_context(|| format!("loading model {model_arg}"))?;
    let points = &capture.points;
    let inferred = layout_choice::infer(
        &model,
        points,
        model_arg != "default",
        0..points.n_frames,
        &Stage1Options::default(),
    )?;
    inferred
        .layout
        .save(&output)
        .with_context(|| format!("{}: cannot write the layout", output.display()))?;
    eprintln!("{}: {}", c3d.display(), inferred.summary);
    let body = Body::new(&model);
    let (labels, placements) = Placement::from_layout(&inferred.layout);
    let markers = stage1::initial_markers(&body, &Betas::zeros(model.num_betas), &placements);
    let colors: Vec<[f64; 3]> = (labels.iter())
        .map(|l| match inferred.attached.iter().any(|a| &a.0 == l) {
            true => preview::GREEN,
            false => preview::RED,
        })
        .collect();
    let png = png.unwrap_or_else(|| output.with_extension("png"));
    let legend = [
        (preview::RED, &format!("{} marker", inferred.name)[..]),
        (preview::GREEN, "attached marker"),
    ];
    save_png(&model, &markers, &colors, &legend, &png)?;
    eprintln!(
        "{}: {} markers ({} attached), {} left out",
        output.display(),
        inferred.layout.len(),
        inferred.attached.len(),
        inferred.left_out.len()
    );
    Ok(())
}

/// Front and back views of `model`'s rest body with balls at `markers` in `colors`.
fn save_png(
    model: &Model,
    markers: &[DVec3],
    colors: &[[f64; 3]],
    legend: &[([f64; 3], &str)],
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let ball = |position, color| preview::Marker {
        position,
        color,
        mark: preview::Mark::Ball,
    };
    let balls: Vec<preview::Marker> = (markers.iter().zip(colors))
        .map(|(&m, &c)| ball(m, c))
        .collect();
    let panels = preview::front_back(&model.v_template, &model.faces, &balls, DVec3::Y, DVec3::Z);
    let legend: Vec<(preview::Marker, &str)> = (legend.iter())
        .map(|&(c, text)| (ball(DVec3::ZERO, c), text))
        .collect();
    preview::Sheet::new(800)
        .draw(&panels, &legend)?
        .save_png(path)?;
    eprintln!("{}: front and back views", path.display());
    Ok(())
}
