//! One module per subcommand; each has `Args` (or `Command`) and `run`.

pub mod animate;
pub mod batch;
pub mod c3d;
pub mod demo;
pub mod export;
pub mod fit;
pub mod forward;
pub mod marker_selection;
pub mod markers;
pub mod measure;
pub mod model;
pub mod mosh;
pub mod mosh_synthetic;
pub mod pose_prior;
pub mod render;
pub mod rgbd_synthetic;
pub mod stage_bars;
pub mod train;

use std::path::Path;

/// Checks that every given output can be written (folder exists and takes a file, no
/// non-regular file in the way) before a command starts its long work.
pub fn check_outputs<'a>(paths: impl IntoIterator<Item = Option<&'a Path>>) -> anyhow::Result<()> {
    Ok(bodykit_io::atomic::check_outputs(
        paths.into_iter().flatten(),
    )?)
}
