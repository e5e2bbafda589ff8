#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! Training SMPL from registrations (Sec 5.4):
//! - `registrations.rs`: [`Registrations`], meshes of one topology tagged by subject (folder or
//!   `.npz`); `mesh_file.rs` one OBJ/PLY file's vertices in file order.
//! - `pose_training/`: [`pose_training::train`], 𝒲, 𝒫, 𝒥 and each subject's T̂_i, Ĵ_i from
//!   multi-pose data (Eq 5.14; its `mod.rs` maps the steps, one file each).
//! - `pose_blendshapes.rs`: the P-step, 𝒫 by one ridge solve per vertex (dense or Sparse SMPL).
//! - `regressor.rs`, `nnls.rs`: 𝒥 as non-negative, sum-to-one vertex weights fitted by NNLS.
//! - `shape_training.rs`: pose normalisation of multi-shape data, then PCA into T̄, 𝒮 (Sec 5.4.2).
//! - `pca.rs`: PCA of bodies, in the span of the MakeHuman targets or of explicit samples.
//! - `smpl_training.rs`: [`smpl_training::train`], both stages end to end.
//! - `fit.rs`: a model fitted to one registration (β, θ, t; or θ by the edge objective, Eq 5.15).
//! - `evaluation.rs`: [`evaluation::evaluate`], model and pose generalisation (Sec 5.5.1).
//! - `ground_truth.rs`: a known model with pose blend shapes and registrations drawn from it.
//!
//! The embedded default models, from the CC0 MakeHuman assets:
//! - `makehuman/`: [`makehuman::Assets`], the base mesh, vertex groups, skin weights and macro
//!   targets with MakeHuman's weighting of them (`macros.rs`).
//! - `sampling.rs`: random adult macro parameters; `shape_family.rs` the bodies they span.
//! - `skeleton.rs`: SMPL's 24 joints on the MakeHuman mesh and rig.
//! - `pose_sampling.rs`: random poses within per-joint limits.
//! - `correctives.rs`: pose blend shapes that make LBS reproduce DQBS (Sparse SMPL).
//! - `default_model.rs`: [`build`], the female, male and neutral models and their reports.
//!
//! Outputs:
//! - `outputs.rs`: the jobs' files, checked before the work and written atomically after it.
//! - `report.rs`, `chart.rs`: the build's CSVs and figures (Fig 5-9, error charts, heat maps).
//! - `error.rs`: [`TrainError`], naming the file or setting at fault.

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
