//! `bodykit train`: `default-model` rebuilds the embedded default models from the MakeHuman
//! assets, `smpl` trains a model from registrations (thesis Sec 5.4), `eval` measures model and
//! pose generalisation (Sec 5.5.1). Ctrl-C stops at the next step; outputs are written only once
//! everything is computed, each atomically, so an interrupted run leaves the previous files
//! untouched.

use anyhow::Context;
use bodykit_smpl::{Gender, Model};
use bodykit_train::evaluation::{self, EvalOptions};
use bodykit_train::pose_training;
use bodykit_train::shape_training::{self, ShapeOptions};
use bodykit_train::{report, Registrations, Settings, TrainError};
use std::path::{Path, PathBuf};

use super::stage_bars::StageBars;

#[derive(clap::Subcommand)]
pub enum Command {
    /// Build the default female, male and neutral models (deterministic for a given seed).
    DefaultModel(DefaultModelArgs),
    /// Train a model from registrations: pose parameters on --multipose, then the shape space
    /// (pose normalisation + PCA) on --multishape.
    Smpl(SmplArgs),
    /// Model and pose generalisation of MODEL on registrations (mean vertex error against the
    /// number of shape coefficients).
    Eval(EvalArgs),
}

#[derive(clap::Args)]
pub struct SmplArgs {
    /// Template model (path or built-in name): topology, kinematic tree and initial parameters.
    #[arg(long)]
    template: String,
    /// Multi-pose registrations: a folder of OBJ/PLY files (one subfolder per subject) or an
    /// .npz with `vertices` (R, N, 3) and `subject` (R,).
    #[arg(long)]
    multipose: PathBuf,
    /// Multi-shape registrations (same formats).
    #[arg(long)]
    multishape: PathBuf,
    /// Output model (.npz).
    #[arg(short, long)]
    output: PathBuf,
    /// Shape components |β| of the trained model.
    #[arg(long, default_value_t = ShapeOptions::default().components)]
    components: usize,
    /// Shape-training refinements: refit each multi-shape registration with the trained shape
    /// space, pose-normalise it at that pose and redo the PCA.
    #[arg(long, default_value_t = ShapeOptions::default().refinements)]
    shape_refinements: usize,
    /// Gender label of the trained model (female, male, neutral): pass one gender's
    /// registrations per run.
    #[arg(long, default_value = "neutral", value_parser = parse_gender)]
    gender: Gender,
    /// Most pose-training rounds; training stops earlier once a round lowers the energy by less
    /// than 0.1 %.
    #[arg(long, default_value_t = pose_training::Options::default().rounds)]
    rounds: usize,
    /// Weight λ_Y of the symmetry term E_Y (the thesis' 100). Eq 5.14's regularisers do not grow
    /// with the data, so sets much smaller than the thesis' 1786 registrations may want less.
    #[arg(long, default_value_t = pose_training::Options::default().lambda_y)]
    lambda_y: f64,
    /// Weight λ_J of the joint term E_J (the thesis' 100).
    #[arg(long, default_value_t = pose_training::Options::default().lambda_j)]
    lambda_j: f64,
    /// Weight λ_P of the pose-blend-shape ridge E_P (the thesis' 25).
    #[arg(long, default_value_t = pose_training::Options::default().lambda_p)]
    lambda_p: f64,
    /// Weight of the blend-weight term E_W (the thesis' 1).
    #[arg(long, default_value_t = pose_training::Options::default().lambda_w)]
    lambda_w: f64,
    /// Sparse SMPL (Sec 5.5.2): a vertex's pose blend shapes driven only by the joints that
    /// influence it.
    #[arg(long)]
    sparse: bool,
}

#[derive(clap::Args)]
pub struct EvalArgs {
    /// Model to evaluate (path or built-in name).
    model: String,
    /// Held-out registrations (folder of OBJ/PLY files or .npz, as for `train smpl`).
    #[arg(long)]
    registrations: PathBuf,
    /// JSON report; `<stem>.csv` and `<stem>.png` go beside it.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Numbers of shape coefficients to evaluate, ascending (default: 0 to all of them).
    #[arg(long, value_delimiter = ',')]
    components: Option<Vec<usize>>,
}

fn parse_gender(s: &str) -> Result<Gender, String> {
    Gender::parse(s).ok_or_else(|| format!("`{s}` is not female, male or neutral"))
}

#[derive(clap::Args)]
pub struct DefaultModelArgs {
    /// The MakeHuman asset folder (`scripts/deps` fetches it into `.cache/makehuman`).
    #[arg(long)]
    makehuman: PathBuf,
    /// Neutral model file (.bkm); `<stem>-female.bkm` and `<stem>-male.bkm` go beside it.
    #[arg(short, long)]
    output: PathBuf,
    /// Folder for the reports `<stem>-components.{csv,png}`, `<stem>-joints.csv`,
    /// `<stem>-segmentation.png` and `<stem>-correctives.{csv,png}` (default: beside the output).
    #[arg(long)]
    reports: Option<PathBuf>,
    /// Training bodies per gender.
    #[arg(long, default_value_t = Settings::default().samples)]
    samples: usize,
    /// Held-out bodies per gender.
    #[arg(long, default_value_t = Settings::default().held_out)]
    held_out: usize,
    /// Shape components |β| per model.
    #[arg(long, default_value_t = Settings::default().components)]
    components: usize,
    /// Bodies the joint regressor is fitted on.
    #[arg(long, default_value_t = Settings::default().regressor_samples)]
    regressor_samples: usize,
    /// Sampler seed.
    #[arg(long, default_value_t = Settings::default().seed)]
    seed: u64,
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::DefaultModel(args) => default_model(args),
        Command::Smpl(args) => smpl(args),
        Command::Eval(args) => eval(args),
    }
}

/// Closes the last bar and turns an interruption into a "nothing written" error.
fn finish<T>(bars: &StageBars, result: bodykit_train::Result<T>, what: &str) -> anyhow::Result<T> {
    bars.close();
    match result {
        Err(TrainError::Interrupted) => anyhow::bail!("interrupted: nothing written"),
        other => other.with_context(|| what.to_string()),
    }
}

fn load_model(name: &str) -> anyhow::Result<Model> {
    Model::load(name).with_context(|| format!("loading model {name}"))
}

fn load_registrations(path: &Path, model: &Model) -> anyhow::Result<Registrations> {
    let regs = Registrations::load(path, model.num_vertices())?;
    println!(
        "{}: {} registrations of {} subjects",
        path.display(),
        regs.len(),
        regs.subjects().len()
    );
    Ok(regs)
}

fn smpl(args: SmplArgs) -> anyhow::Result<()> {
    let template = load_model(&args.template)?;
    let multipose = load_registrations(&args.multipose, &template)?;
    let multishape = load_registrations(&args.multishape, &template)?;
    multishape.require_subjects(args.components)?;
    if args.output.extension().is_none_or(|e| e != "npz") {
        anyhow::bail!(
            "{}: the output model must be an .npz",
            args.output.display()
        );
    }
    let bars = StageBars::new()?;
    let progress = |stage: &str, done: usize, total: usize| bars.report(stage, done, total);
    let started = std::time::Instant::now();
    // Pose training: 𝒲, 𝒫, 𝒥 and the subject templates T̂_i from the multi-pose set.
    let mut pose_progress = |stage: pose_training::Stage, done: usize, total: usize| {
        bars.report(stage.name(), done, total).is_continue()
    };
    let posed = finish(
        &bars,
        pose_training::train(
            &template,
            &multipose,
            &pose_training::Options {
                rounds: args.rounds,
                lambda_y: args.lambda_y,
                lambda_j: args.lambda_j,
                lambda_p: args.lambda_p,
                lambda_w: args.lambda_w,
                sparse: args.sparse,
                ..pose_training::Options::default()
            },
            &mut pose_progress,
        ),
        "pose training",
    )?;
    if let Some(e) = posed.energies.last() {
        println!(
            "pose training: {} subjects, E_D {:.4e} m² after {} rounds ({:.1} s)",
            posed.subjects.len(),
            e.data,
            posed.energies.len(),
            started.elapsed().as_secs_f64()
        );
    }
    let pose_model = posed.mean_subject_model(&template)?;
    let opts = ShapeOptions {
        components: args.components,
        gender: args.gender,
        refinements: args.shape_refinements,
        ..ShapeOptions::default()
    };
    let trained = finish(
        &bars,
        shape_training::train(&pose_model, &multishape, &opts, &progress),
        "shape training",
    )?;
    trained
        .model
        .save_npz(&args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    println!(
        "wrote {} ({} betas, {:.1} % of the shape variance; {:.1} s)",
        args.output.display(),
        trained.model.num_betas,
        100.0 * trained.explained.last().copied().unwrap_or(f64::NAN),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn eval(args: EvalArgs) -> anyhow::Result<()> {
    let model = load_model(&args.model)?;
    let regs = load_registrations(&args.registrations, &model)?;
    let bars = StageBars::new()?;
    let progress = |stage: &str, done: usize, total: usize| bars.report(stage, done, total);
    let opts = EvalOptions {
        components: args.components,
        ..EvalOptions::default()
    };
    let started = std::time::Instant::now();
    let report = finish(
        &bars,
        evaluation::evaluate(&model, &regs, &opts, &progress),
        "evaluating",
    )?;
    println!("evaluated in {:.1} s", started.elapsed().as_secs_f64());
    print!("{}", report.csv());
    if let Some(json) = &args.report {
        let text = serde_json::to_string_pretty(&report.json())?;
        report::save_text(json, &text)?;
        let (csv, png) = (json.with_extension("csv"), json.with_extension("png"));
        report::save_text(&csv, &report.csv())?;
        report::save_png(&png, &report.chart())?;
        println!(
            "wrote {}, {}, {}",
            json.display(),
            csv.display(),
            png.display()
        );
    }
    Ok(())
}

/// `dir/<stem><suffix>` for the output file's stem.
fn beside(output: &Path, suffix: &str) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "default".into());
    output.with_file_name(format!("{stem}{suffix}"))
}

fn default_model(args: DefaultModelArgs) -> anyhow::Result<()> {
    let settings = Settings {
        seed: args.seed,
        samples: args.samples,
        held_out: args.held_out,
        components: args.components,
        regressor_samples: args.regressor_samples,
        ..Settings::default()
    };
    let bars = StageBars::new()?;
    let progress = |stage: &str, done: usize, total: usize| bars.report(stage, done, total);
    let started = std::time::Instant::now();
    let built = finish(
        &bars,
        bodykit_train::build(&args.makehuman, &settings, &progress),
        &format!(
            "building the default models from {}",
            args.makehuman.display()
        ),
    )?;
    println!("built 3 models in {:.1} s", started.elapsed().as_secs_f64());
    let outputs = [
        (&built.neutral, args.output.clone()),
        (&built.female, beside(&args.output, "-female.bkm")),
        (&built.male, beside(&args.output, "-male.bkm")),
    ];
    for (model, path) in &outputs {
        bodykit_smpl::compact::save(model, path)?;
        let size = std::fs::metadata(path)?.len();
        println!(
            "wrote {} ({:.2} MiB, {} betas)",
            path.display(),
            size as f64 / (1 << 20) as f64,
            model.num_betas
        );
    }
    let report_path = |suffix: &str| {
        let path = beside(&args.output, suffix);
        match &args.reports {
            Some(dir) => dir.join(path.file_name().unwrap_or_default()),
            None => path,
        }
    };
    let csv = report_path("-components.csv");
    report::save_text(&csv, &report::components_csv(&built.reports))?;
    let joints = report_path("-joints.csv");
    report::save_text(&joints, &report::joints_csv(&built.reports))?;
    let chart = report_path("-components-error.png");
    report::save_png(&chart, &report::components_chart(&built.reports))?;
    let comps = report_path("-components.png");
    report::save_png(&comps, &report::components_figure(&built.neutral, 3, 256))?;
    let seg = report_path("-segmentation.png");
    report::save_png(&seg, &report::segmentation_figure(&built.neutral, 384))?;
    let corr = report_path("-correctives.csv");
    report::save_text(&corr, &report::correctives_csv(&built.reports))?;
    let heat = report_path("-correctives.png");
    let neutral_errors = &built.reports[2].correctives.held_out.per_vertex;
    report::save_png(
        &heat,
        &report::correctives_figure(&built.neutral, neutral_errors, 384),
    )?;
    println!(
        "wrote {}, {}, {}, {}, {}, {}, {}",
        csv.display(),
        chart.display(),
        joints.display(),
        comps.display(),
        seg.display(),
        corr.display(),
        heat.display()
    );
    for r in &built.reports {
        let at = |k: usize| r.explained.get(k).copied().unwrap_or(f64::NAN) * 100.0;
        let err = |k: usize| r.held_out.get(k).map_or(f64::NAN, |h| h.mean * 1e3);
        println!(
            "{:8} explained variance {:.2} % (10 comps), {:.3} % (16); held-out vertex error {:.3} mm (10), {:.3} mm (16), {:.3} mm ({}); joint error {:.2} mm mean, {:.2} mm max",
            r.gender.as_str(),
            at(10),
            at(16),
            err(10),
            err(16),
            err(settings.components),
            settings.components,
            r.joint_error_mean * 1e3,
            r.joint_error_max * 1e3
        );
        let h = &r.correctives.held_out;
        println!(
            "{:8} held-out error vs DQBS: plain LBS {:.3} mm mean, {:.2} mm max; LBS + correctives {:.3} mm mean, {:.2} mm max",
            r.gender.as_str(),
            h.lbs_mean * 1e3,
            h.lbs_max * 1e3,
            h.corrected_mean * 1e3,
            h.corrected_max * 1e3
        );
    }
    Ok(())
}
