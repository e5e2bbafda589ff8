//! `bodykit train default-model`: rebuild the embedded default models from the MakeHuman assets.
//! Ctrl-C stops the build at its next step; outputs are written only once all models are built,
//! each atomically, so an interrupted run leaves the previous files untouched.

use anyhow::Context;
use bodykit_train::{report, Settings, TrainError};
use indicatif::{ProgressBar, ProgressStyle};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Build the default female, male and neutral models (deterministic for a given seed).
    DefaultModel(DefaultModelArgs),
}

#[derive(clap::Args)]
pub struct DefaultModelArgs {
    /// The MakeHuman asset folder (shared/makehuman).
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
    }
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
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    let bar: Mutex<Option<(String, ProgressBar)>> = Mutex::new(None);
    let progress = |stage: &str, done: usize, total: usize| {
        if stop.load(Ordering::SeqCst) {
            return ControlFlow::Break(());
        }
        let mut bar = bar.lock().unwrap_or_else(|e| e.into_inner());
        if bar.as_ref().is_none_or(|(s, _)| s != stage) {
            if let Some((_, b)) = bar.take() {
                b.finish();
            }
            let b = ProgressBar::new(total as u64).with_message(stage.to_string());
            b.set_style(
                ProgressStyle::with_template("{msg:24} [{bar:40}] {pos}/{len} {elapsed}")
                    .unwrap_or(ProgressStyle::default_bar()),
            );
            *bar = Some((stage.to_string(), b));
        }
        if let Some((_, b)) = bar.as_ref() {
            b.set_position(done as u64);
        }
        ControlFlow::Continue(())
    };
    let started = std::time::Instant::now();
    let built = bodykit_train::build(&args.makehuman, &settings, &progress);
    if let Some((_, b)) = bar.lock().unwrap_or_else(|e| e.into_inner()).take() {
        b.abandon();
    }
    let built = match built {
        Err(TrainError::Interrupted) => {
            anyhow::bail!("interrupted: nothing written")
        }
        other => other.with_context(|| {
            format!(
                "building the default models from {}",
                args.makehuman.display()
            )
        })?,
    };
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
