//! One module per subcommand; each has `Args` (or `Command`) and `run`.

pub mod c3d;
pub mod demo;
pub mod export;
pub mod forward;
pub mod model;
pub mod mosh;
pub mod render;
pub mod train;
