//! bodykit-train: training body models (thesis Sec 5.4). Builds the embedded default models from
//! the CC0 MakeHuman assets: macro-parameter sampling, NNLS joint regressor, PCA shape space.

#![warn(missing_docs)]

pub mod chart;
pub mod correctives;
pub mod default_model;
pub mod error;
pub mod evaluation;
pub mod fit;
pub mod ground_truth;
pub mod makehuman;
pub mod mesh_file;
pub mod nnls;
pub mod outputs;
pub mod pca;
pub mod pose_blendshapes;
pub mod pose_sampling;
pub mod pose_training;
pub mod registrations;
pub mod regressor;
pub mod report;
pub mod sampling;
pub mod shape_family;
pub mod shape_training;
pub mod skeleton;
pub mod smpl_training;

pub use default_model::{build, DefaultModels, ModelReport, Settings};
pub use error::{Result, TrainError};
pub use registrations::Registrations;
