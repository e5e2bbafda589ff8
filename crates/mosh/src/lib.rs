//! bodykit-mosh: marker layouts and MoSh; C3D files are read with `bodykit-c3d`.

pub mod markers;

pub mod benchmark;
pub mod body;
pub mod demo;
pub mod energy;
mod error;
pub mod fit_preview;
pub mod gender;
pub mod input;
pub mod job;
pub mod latent;
pub mod marker_npz;
pub mod markerset_default;
pub mod output;
pub mod pipeline;
mod pose_energy;
pub mod preview;
pub mod prior;
pub mod retarget;
pub mod robust;
pub mod selection;
pub mod stage1;
pub mod stage2;
pub mod surface;
pub mod synth;

pub use error::MoshError;
