//! One module per subcommand; each has `Args` (or `Command`) and `run`.

pub mod animate;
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
