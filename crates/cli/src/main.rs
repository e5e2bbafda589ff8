//! The `bodykit` command-line tool: one subcommand per module in `cmd/`.

mod cmd;

use clap::{Parser, Subcommand};

/// Statistical human body models: SMPL, MoSh and OpenDR in Rust.
#[derive(Parser)]
#[command(name = "bodykit", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main pipeline on the embedded default model and say what it did.
    Demo(cmd::demo::Args),
    /// Inspect or convert body model files.
    #[command(subcommand)]
    Model(cmd::model::Command),
    /// Pose a body model: vertices and joints for each frame of a parameter file.
    Forward(cmd::forward::Args),
    /// Export posed or animated bodies as glTF/GLB, OBJ or PLY.
    Export(cmd::export::Args),
    /// Render a body with the differentiable renderer to PNG.
    Render(cmd::render::Args),
    /// Read and convert C3D motion-capture files.
    #[command(subcommand)]
    C3d(cmd::c3d::Command),
    /// Train body models.
    #[command(subcommand)]
    Train(cmd::train::Command),
    /// Fit body shape, pose and soft tissue to labelled mocap markers (MoSh).
    Mosh(cmd::mosh::Args),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Demo(args) => cmd::demo::run(args),
        Command::Model(command) => cmd::model::run(command),
        Command::Forward(args) => cmd::forward::run(args),
        Command::Export(args) => cmd::export::run(args),
        Command::Render(args) => cmd::render::run(args),
        Command::C3d(command) => cmd::c3d::run(command),
        Command::Train(command) => cmd::train::run(command),
        Command::Mosh(args) => cmd::mosh::run(args),
    }
}
