//! `bodykit train default-model`: the embedded default models rebuilt from the MakeHuman assets
//! ([`bodykit_train::build`]).

use std::path::PathBuf;

use bodykit_train::outputs::DefaultModelFiles;
use bodykit_train::Settings;

use super::{finish, StageBars};

#[derive(clap::Args)]
pub struct Args {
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

pub fn run(args: Args) -> anyhow::Result<()> {
    let settings = Settings {
        seed: args.seed,
        samples: args.samples,
        held_out: args.held_out,
        components: args.components,
        regressor_samples: args.regressor_samples,
        ..Settings::default()
    };
    let files = DefaultModelFiles::new(&args.output, args.reports.as_deref());
    files.check()?;
    let bars = StageBars::new()?;
    let progress = |stage: &str, done: usize, total: usize| bars.report(stage, done, total);
    let started = std::time::Instant::now();
    let from = format!(
        "building the default models from {}",
        args.makehuman.display()
    );
    let built = finish(
        &bars,
        bodykit_train::build(&args.makehuman, &settings, &progress),
        &from,
    )?;
    println!("built 3 models in {:.1} s", started.elapsed().as_secs_f64());
    files.write(&built)?;
    for (model, path) in [&built.neutral, &built.female, &built.male]
        .iter()
        .zip(&files.models)
    {
        let size = std::fs::metadata(path)?.len();
        println!(
            "wrote {} ({:.2} MiB, {} betas)",
            path.display(),
            size as f64 / (1 << 20) as f64,
            model.num_betas
        );
    }
    let reports: Vec<String> = files
        .reports
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    println!("wrote {}", reports.join(", "));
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
