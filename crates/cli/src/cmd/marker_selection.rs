//! `bodykit marker-selection`: greedy marker-set selection (thesis Sec 3.7, Fig 3-4) on
//! registrations of random default-model bodies, RMSE against marker count as CSV and PNG.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use bodykit_io::atomic::write_bytes;
use bodykit_mosh::body::Body;
use bodykit_mosh::prior::PosePrior;
use bodykit_mosh::selection::{self, SelectionStep};
use bodykit_mosh::synth;
use bodykit_smpl::Model;
use indicatif::{ProgressBar, ProgressStyle};

use bodykit_mosh::markerset_default::layout_on;

/// Rank the markers of a layout by how much shape accuracy each adds (greedy elimination).
#[derive(clap::Args)]
pub struct Args {
    /// Candidate markers: a set placed on the model (cmu41, ext67) or a moshpp JSON layout.
    #[arg(long, default_value = "ext67")]
    pub candidates: String,
    /// Body model.
    #[arg(long, default_value = "default")]
    pub model: String,
    /// Random subjects in the registration set.
    #[arg(long, default_value_t = 3)]
    pub subjects: usize,
    /// Random poses per subject.
    #[arg(long, default_value_t = 3)]
    pub poses: usize,
    /// Gaussian noise (metres) on every registered vertex coordinate.
    #[arg(long, default_value_t = 0.002)]
    pub noise: f64,
    /// Stop when this many markers are left.
    #[arg(long, default_value_t = 5)]
    pub min: usize,
    /// Seed of the registrations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// CSV: markers left, label removed, RMSE (mm).
    #[arg(short, long)]
    pub output: PathBuf,
    /// PNG: RMSE (mm, log scale) against the number of markers.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::check_outputs([Some(args.output.as_path()), args.png.as_deref()])?;
    let model =
        Model::load(&args.model).with_context(|| format!("loading model {}", args.model))?;
    let name = &args.candidates;
    let layout = layout_on(&model, name)?;
    layout.check_vertices(model.num_vertices())?;
    let candidates: Vec<(String, u32)> = layout
        .markers()
        .into_iter()
        .map(|m| (m.label, m.vertex))
        .collect();
    let prior = PosePrior::for_joints(model.num_joints());
    let regs = synth::registrations(
        &model,
        &prior,
        args.subjects,
        args.poses,
        args.noise,
        args.seed,
    )?;
    let body = Body::new(&model);
    let bar = ProgressBar::new((candidates.len().saturating_sub(args.min) + 1) as u64);
    bar.set_style(ProgressStyle::with_template(
        "{msg} [{bar:40}] {pos}/{len} {elapsed}",
    )?);
    bar.set_message(format!(
        "eliminating from {} {name} markers",
        candidates.len()
    ));
    let steps = selection::greedy_elimination(&body, &prior, &candidates, &regs, args.min, |s| {
        bar.inc(1);
        let line = format!(
            "{:>3} markers, RMSE {:6.2} mm{}",
            s.count,
            1e3 * s.rmse,
            s.removed
                .as_deref()
                .map_or(String::new(), |l| format!(" (removed {l})"))
        );
        // A hidden bar (no terminal) drops `println`; logs still get every step.
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
    })?;
    bar.finish_and_clear();
    write_bytes(&args.output, csv(&steps).as_bytes())?;
    if let Some(path) = &args.png {
        let n = candidates.len();
        let mut mm = vec![f64::NAN; n + 1];
        for s in &steps {
            mm[s.count] = 1e3 * s.rmse;
        }
        let red = [0.78, 0.16, 0.16];
        bodykit_train::chart::log_lines(&[(red, mm)], 1.0, 1000.0, (640, 400)).save_png(path)?;
    }
    eprintln!(
        "{}: {} steps; the last {} markers kept: {}",
        args.output.display(),
        steps.len(),
        args.min,
        remaining(&candidates, &steps).join(", ")
    );
    Ok(())
}

/// `markers,removed,rmse_mm` rows, full set first.
fn csv(steps: &[SelectionStep]) -> String {
    let mut out = String::from("markers,removed,rmse_mm\n");
    for s in steps {
        let _ = writeln!(
            out,
            "{},{},{:.4}",
            s.count,
            s.removed.as_deref().unwrap_or(""),
            1e3 * s.rmse
        );
    }
    out
}

/// Labels never removed.
fn remaining(candidates: &[(String, u32)], steps: &[SelectionStep]) -> Vec<String> {
    candidates
        .iter()
        .map(|(l, _)| l.clone())
        .filter(|l| !steps.iter().any(|s| s.removed.as_ref() == Some(l)))
        .collect()
}
