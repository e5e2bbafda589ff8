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
    /// Show a marker layout on a body model (table, moshpp JSON, front/back PNG).
    #[command(subcommand)]
    Markers(cmd::markers::Command),
    /// Train body models.
    #[command(subcommand)]
    Train(cmd::train::Command),
    /// Fit body shape, pose and soft tissue to labelled mocap markers (MoSh).
    Mosh(cmd::mosh::Args),
    /// MoSh a whole archive: one shape per subject, resumable, locally or on Slurm.
    #[command(subcommand)]
    Batch(cmd::batch::Command),
    /// Measure MoSh's shape, pose and marker errors on synthetic captures of known bodies.
    MoshSynthetic(cmd::mosh_synthetic::Args),
    /// Pose a MoSh result with soft tissue exaggerated or retargeted to another character.
    Animate(cmd::animate::Args),
    /// Greedy marker-set selection: RMSE of estimated shapes against marker count (CSV, PNG).
    MarkerSelection(cmd::marker_selection::Args),
    /// Estimate MoSh's Gaussian pose prior from poses fitted to C3D files.
    PosePrior(cmd::pose_prior::Args),
    /// Fit body models to sensor data (`fit rgbd`: colour + depth images).
    #[command(subcommand)]
    Fit(cmd::fit::Command),
    /// Body measurements (cm) of a parameter file's body as JSON.
    Measure(cmd::measure::Args),
    /// Synthetic Kinect-like RGB-D captures of known bodies, and the evaluation of fits to them.
    RgbdSynthetic(cmd::rgbd_synthetic::Args),
}

/// A closed stdout (`bodykit model info | head -1`) ends the program by SIGPIPE, quietly and
/// with the conventional status, as coreutils do; Rust ignores SIGPIPE, so `println!` would
/// panic instead. Commands write their files before they print, so nothing is lost.
fn end_quietly_on_closed_stdout() {
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition, first thing in `main`, before any
    // thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> anyhow::Result<()> {
    end_quietly_on_closed_stdout();
    bodykit_dr::gpu::quiet_headless_vulkan();
    match Cli::parse().command {
        Command::Demo(args) => cmd::demo::run(args),
        Command::Model(command) => cmd::model::run(command),
        Command::Forward(args) => cmd::forward::run(args),
        Command::Export(args) => cmd::export::run(args),
        Command::Render(args) => cmd::render::run(args),
        Command::C3d(command) => cmd::c3d::run(command),
        Command::Markers(command) => cmd::markers::run(command),
        Command::Train(command) => cmd::train::run(command),
        Command::Mosh(args) => cmd::mosh::run(args),
        Command::Batch(command) => cmd::batch::run(command),
        Command::MoshSynthetic(args) => cmd::mosh_synthetic::run(args),
        Command::Animate(args) => cmd::animate::run(args),
        Command::MarkerSelection(args) => cmd::marker_selection::run(args),
        Command::PosePrior(args) => cmd::pose_prior::run(args),
        Command::Fit(command) => cmd::fit::run(command),
        Command::Measure(args) => cmd::measure::run(args),
        Command::RgbdSynthetic(args) => cmd::rgbd_synthetic::run(args),
    }
}
