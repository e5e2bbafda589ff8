//! `bodykit mosh`: body shape, pose and (optionally) soft tissue from a C3D file (thesis ch. 3).

use std::path::PathBuf;

use anyhow::{bail, Context};
use bodykit_c3d::C3d;
use bodykit_mosh::gender::GenderClassifier;
use bodykit_mosh::input::{self, Input};
use bodykit_mosh::markers::MarkerLayout;
use bodykit_mosh::markerset_default;
use bodykit_mosh::output::{self, npz_bytes};
use bodykit_mosh::pipeline::{self, MoshOptions, MoshResult};
use bodykit_mosh::preview;
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::stage1::Stage1Options;
use bodykit_mosh::stage2::FrameFit;
use bodykit_smpl::export::{Axis, GltfDocument, GltfOptions, Motion};
use bodykit_smpl::{Gender, Model, Skinning};
use glam::{DQuat, DVec3};

use super::export::{parse_up, resolve_up, Up};

/// Fit a body model to labelled mocap markers (MoSh).
#[derive(clap::Args)]
pub struct Args {
    /// C3D file with labelled markers.
    pub c3d: PathBuf,
    /// Marker layout: a set placed on the model (cmu41, ext67), a built-in layout (cmu41-smpl for
    /// SMPL files) or a moshpp JSON file. Defaults to the model's CMU 41-marker set.
    #[arg(long)]
    pub markerset: Option<String>,
    /// Body model: `default` or a path to an SMPL .pkl/.npz file.
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Gender of the default model; `auto` fits the neutral model and classifies its shape.
    #[arg(long, default_value = "auto")]
    pub gender: String,
    /// Also estimate per-frame soft-tissue shape deviations β_t.
    #[arg(long)]
    pub soft_tissue: bool,
    /// Frame range `A:B` (0-based, end exclusive; either end may be omitted).
    #[arg(long)]
    pub frames: Option<String>,
    /// Stage I's random frames, from which shape and marker placement are estimated (12 in the
    /// thesis; more frames give a better shape, stage I's time grows about linearly).
    #[arg(long, default_value_t = Stage1Options::default().num_frames, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub shape_frames: usize,
    /// Comma-separated labels to hold out: not fitted, only used to measure error.
    #[arg(long, value_delimiter = ',')]
    pub holdout: Vec<String>,
    /// Output `.npz` (AMASS layout).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the animated body as GLB.
    #[arg(long)]
    pub glb: Option<PathBuf>,
    /// Up axis of the capture's world (x, y, z, -x, -y, -z), turned to the GLB's +Y as glTF
    /// requires; `auto`: the axis of the C3D's POINT:Y_SCREEN, signed from the fitted body's
    /// pelvis to its head, else the body's mean pelvis-to-head direction. The npz keeps the
    /// capture's world, as AMASS does.
    #[arg(long, default_value = "auto", value_parser = parse_up)]
    pub up: Up,
    /// Also write a JSON report with errors and timings.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Also write a PNG of the fitted body at three frames with observed (green balls) and
    /// simulated (red rings) markers, each panel captioned with its frame and marker errors.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

/// Observed (green balls) vs simulated (red rings) markers on the fitted body at three frames
/// (Fig 3-10), each panel captioned with its frame and that frame's mean marker errors, the
/// capture's up axis vertical so that the floor stays level in every panel.
fn markers_png(
    model: &Model,
    result: &MoshResult,
    inp: &Input,
    up: Axis,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let fitted: Vec<(usize, &FrameFit)> = (result.fits.iter().enumerate())
        .filter_map(|(t, f)| f.as_ref().map(|f| (t, f)))
        .collect();
    // The fitted frames nearest to the quarters of the sequence.
    let mut frames: Vec<(usize, &FrameFit)> = [1, 2, 3]
        .iter()
        .filter_map(|q| {
            let t = q * inp.fit.num_frames() / 4;
            fitted.iter().copied().min_by_key(|(s, _)| s.abs_diff(t))
        })
        .collect();
    frames.dedup_by_key(|(t, _)| *t);
    let error_cm = |sim: &[DVec3], observed: &bodykit_mosh::energy::Frame| {
        pipeline::marker_errors(&[sim.to_vec()], std::slice::from_ref(observed))
            .1
            .map_or("-".to_string(), |e| format!("{:.2} cm", 100.0 * e))
    };
    let mut posed = Vec::new();
    for (t, f) in frames {
        let out = model.forward(
            &result.frame_betas(f),
            &f.pose,
            f.trans.to_array(),
            Skinning::Lbs,
        )?;
        posed.push((t, f, out.vertices));
    }
    let up = up.vector();
    let mut panels = Vec::new();
    for (t, f, vertices) in posed {
        let root = DVec3::from_slice(&f.pose[..3]);
        let facing = DQuat::from_scaled_axis(root) * DVec3::Z;
        let forward = (facing - up * facing.dot(up)).normalize_or(up.any_orthonormal_vector());
        let observed = &inp.fit.frames[t];
        let mut markers: Vec<preview::Marker> = observed
            .iter()
            .flatten()
            .map(|&o| preview::Marker::observed(o))
            .collect();
        markers.extend(f.simulated.iter().map(|&p| preview::Marker::simulated(p)));
        let mut caption = format!(
            "frame {}\nobserved {}",
            inp.first_frame + t,
            error_cm(&f.simulated, observed)
        );
        if let Some(h) = &inp.heldout {
            let sim = result.heldout_sim.get(t).map_or(&[][..], Vec::as_slice);
            caption += &format!("\nheld-out {}", error_cm(sim, &h.frames[t]));
        }
        panels.push(preview::Panel {
            vertices: vertices.iter().map(|&v| DVec3::from_array(v)).collect(),
            faces: &model.faces,
            markers,
            up,
            forward,
            caption,
        });
    }
    if panels.is_empty() {
        return Ok(());
    }
    let legend = [
        (preview::Marker::observed(DVec3::ZERO), "observed"),
        (preview::Marker::simulated(DVec3::ZERO), "simulated"),
    ];
    preview::Sheet::new(700)
        .draw(&panels, &legend)
        .save_png(path)?;
    Ok(())
}

/// The capture's up axis as the file states it: POINT:Y_SCREEN, the world axis shown
/// vertically on the vendor's screen (`+Z` in Vicon files, `-Z` in Qualisys' Z-up ones),
/// when present and readable.
fn screen_up(c3d: &C3d) -> Option<Axis> {
    let text = c3d.parameters.get("POINT", "Y_SCREEN")?.strings()?;
    std::str::from_utf8(text.first()?).ok()?.parse().ok()
}

/// Name of the CMU 41-marker layout of model `model_arg`: placed on the default model, the
/// moshpp file for SMPL files.
pub fn default_layout(model_arg: &str) -> &'static str {
    if model_arg == "default" {
        markerset_default::NAME
    } else {
        "cmu41-smpl"
    }
}

/// The layout called `name` for `model`: a set placed on it (`cmu41`, `ext67`), a built-in
/// file layout or a moshpp JSON path.
pub fn layout_on(model: &Model, name: &str) -> anyhow::Result<MarkerLayout> {
    match markerset_default::place_named(model, name) {
        Some(layout) => Ok(layout?),
        None => layout_file(name),
    }
}

/// A built-in file layout or a moshpp JSON path.
fn layout_file(name: &str) -> anyhow::Result<MarkerLayout> {
    MarkerLayout::load(name).with_context(|| {
        format!(
            "marker layout {name} (sets placed on the model: {})",
            markerset_default::NAMES.join(", ")
        )
    })
}

/// [`layout_on`] for the model named `model_arg`, loaded only when the layout is placed on it
/// (`bodykit mosh` picks its model later, by gender).
fn layout_for(name: Option<&str>, model_arg: &str) -> anyhow::Result<(MarkerLayout, String)> {
    let name = name.unwrap_or(default_layout(model_arg));
    let layout = if markerset_default::NAMES.contains(&name) {
        layout_on(&Model::load(model_arg)?, name)?
    } else {
        layout_file(name)?
    };
    Ok((layout, name.to_string()))
}

/// Runs the pipeline with the model the gender options ask for.
fn fit(
    args: &Args,
    inp: &Input,
    opts: &MoshOptions,
) -> anyhow::Result<(Model, MoshResult, String)> {
    let run = |model: &Model| -> anyhow::Result<MoshResult> {
        let prior = PosePrior::for_joints(model.num_joints());
        Ok(pipeline::run(
            model,
            &inp.fit,
            inp.heldout.as_ref(),
            &prior,
            opts,
        )?)
    };
    if args.model != "default" {
        let model =
            Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
        let result = run(&model)?;
        let g = model.gender.as_str().to_string();
        return Ok((model, result, g));
    }
    let builtin = |g: Gender| -> anyhow::Result<Model> {
        let name = match g {
            Gender::Female => "default-female",
            Gender::Male => "default-male",
            Gender::Neutral => "default",
        };
        Model::load(name).with_context(|| format!("loading built-in model {name}"))
    };
    match args.gender.as_str() {
        "auto" => {
            let neutral = builtin(Gender::Neutral)?;
            let first = run(&neutral)?;
            let (female, male) = (builtin(Gender::Female)?, builtin(Gender::Male)?);
            let classifier = GenderClassifier::train(&neutral, &female, &male, 2000, 0)?;
            let g = classifier.predict(&first.shape.betas);
            eprintln!(
                "gender: {} (score {:.2})",
                g.as_str(),
                classifier.score(&first.shape.betas)
            );
            let model = if g == Gender::Female { female } else { male };
            let result = run(&model)?;
            Ok((model, result, format!("{} (auto)", g.as_str())))
        }
        other => {
            let Some(g) = Gender::parse(other) else {
                bail!("--gender {other}: expected auto, female, male or neutral");
            };
            let model = builtin(g)?;
            let result = run(&model)?;
            Ok((model, result, g.as_str().to_string()))
        }
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let c3d = super::c3d::read(&args.c3d)?;
    let points = &c3d.points;
    let frames = match &args.frames {
        Some(spec) => input::parse_frames(spec, points.n_frames)?,
        None => 0..points.n_frames,
    };
    let (layout, layout_name) = layout_for(args.markerset.as_deref(), &args.model)?;
    let inp = input::from_points(points, &layout, &layout_name, &args.holdout, frames)?;
    eprintln!(
        "{}: {} frames at {} Hz, {} markers fitted, {} held out, {} labels ignored",
        args.c3d.display(),
        inp.fit.num_frames(),
        points.rate,
        inp.fit.labels.len(),
        inp.heldout.as_ref().map_or(0, |h| h.labels.len()),
        inp.ignored.len()
    );
    // Every output can be written: found now, not after the fit.
    super::check_outputs([
        Some(args.output.as_path()),
        args.report.as_deref(),
        args.glb.as_deref(),
        args.png.as_deref(),
    ])?;
    let mut opts = MoshOptions::default();
    opts.stage1.num_frames = args.shape_frames;
    opts.stage2.soft_tissue = args.soft_tissue;
    let (model, result, gender) = fit(&args, &inp, &opts)?;

    let gender_name = gender.split(' ').next().unwrap_or("neutral").to_string();
    let arrays = output::amass_arrays(&result, &inp.fit, &gender_name, points.rate);
    bodykit_io::atomic::write_bytes(&args.output, &npz_bytes(&arrays)?)?;
    let report = output::report(
        &result,
        &inp.fit,
        inp.heldout.as_ref(),
        inp.ignored.clone(),
        gender,
    );
    eprintln!(
        "observed error {:.2} cm{}, stage I {:.2} s, stage II {:.2} s ({:.0} frames/s)",
        report.observed_error_cm,
        report
            .heldout_error_cm
            .map_or(String::new(), |h| format!(", held-out {h:.2} cm")),
        report.timings_s.stage1,
        report.timings_s.stage2,
        report.frames_per_s
    );
    if !report.skipped_frames.is_empty() {
        eprintln!(
            "skipped {} frames with too few markers",
            report.skipped_frames.len()
        );
    }
    if let Some(path) = &args.report {
        bodykit_io::atomic::write_bytes(path, report.to_json().as_bytes())?;
    }
    if args.glb.is_none() && args.png.is_none() {
        return Ok(());
    }
    let poses: Vec<f64> = (0..inp.fit.num_frames())
        .flat_map(|t| {
            result
                .fit_or_nearest(t)
                .map(|f| f.pose.clone())
                .unwrap_or_default()
        })
        .collect();
    let trans: Vec<[f64; 3]> = (0..inp.fit.num_frames())
        .filter_map(|t| result.fit_or_nearest(t).map(|f| f.trans.to_array()))
        .collect();
    let motion = Motion {
        betas: &result.shape.betas,
        poses: &poses,
        trans: &trans,
        fps: points.rate,
    };
    // One vertical for the glTF (turned to +y) and the preview panels (floor level).
    let (up, how) = resolve_up(args.up, screen_up(&c3d), &model, &motion)?;
    eprintln!("capture up axis {up} ({how}): glTF turned to +y, preview panels upright");
    if let Some(path) = &args.glb {
        let options = GltfOptions {
            up,
            ..GltfOptions::default()
        };
        GltfDocument::animated(&model, &motion, &options)?.write(path)?;
    }
    if let Some(path) = &args.png {
        markers_png(&model, &result, &inp, up, path)?;
    }
    Ok(())
}
