//! `bodykit train`: `default-model` rebuilds the embedded default models from the MakeHuman
//! assets, `smpl` trains a model from registrations (thesis Sec 5.4), `eval` measures model and
//! pose generalisation (Sec 5.5.1). Ctrl-C stops at the next step; outputs are written only once
//! everything is computed, each atomically, so an interrupted run leaves the previous files
//! untouched.

use std::path::Path;

use anyhow::Context;
use bodykit_smpl::Model;
use bodykit_train::{Registrations, TrainError};

use super::stage_bars::StageBars;

mod default_model;
mod eval;
mod smpl;

#[derive(clap::Subcommand)]
pub enum Command {
    /// Build the default female, male and neutral models (deterministic for a given seed).
    DefaultModel(default_model::Args),
    /// Train a model from registrations: pose parameters on --multipose, then the shape space
    /// (pose normalisation + PCA) on --multishape.
    Smpl(smpl::Args),
    /// Model and pose generalisation of MODEL on registrations (mean vertex error against the
    /// number of shape coefficients).
    Eval(eval::Args),
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::DefaultModel(args) => default_model::run(args),
        Command::Smpl(args) => smpl::run(args),
        Command::Eval(args) => eval::run(args),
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
