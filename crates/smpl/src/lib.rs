#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! The model:
//! - `model.rs`: [`Model`], the data Φ = {T̄, 𝒲, 𝒮, 𝒥, 𝒫}, kinematic tree and metadata.
//! - `body_params.rs`: [`BodyParams`] (β, θ, t) and [`Betas`], what the evaluators take.
//! - `joints.rs`: [`joints`], SMPL's 24 joints by name, the tree and the left–right mirror.
//! - `family.rs`: [`Family`], what SMPL+H and SMPL-X add (type, expressions, hand PCA,
//!   landmarks, UVs); `family_params.rs`: [`FamilyParams`], smplx's keywords as [`BodyParams`].
//! - `part.rs`: sub-models (the body joints of a larger rig, a subset of vertices).
//! - `builtin.rs`: the embedded `default`, `default-female` and `default-male` models.
//!
//! Evaluation (each kept for a speed or interface the others lack):
//! - `forward.rs`: [`Model::forward`], M(β, θ, t) for one body in f64, LBS or DQBS ([`Skinning`]).
//! - `kinematics.rs`, `blend.rs`, `lbs.rs`, `dqbs.rs`, `influences.rs`: its stages: the skeleton
//!   G_k, blend shapes as one GEMM, the two skinning functions, sparse weights.
//! - `jacobian.rs`: [`JacobianModel`], posed vertices and their analytic Jacobian in [β | θ | t].
//! - `node.rs`: [`BodyNode`], the model as an autodiff node for Chumpy-style graphs.
//! - `batch.rs`: [`BatchModel`], many bodies at once in f32 or f64 ([`Real`], `real.rs`).
//!
//! Files:
//! - `load.rs`: [`Model::load`] / [`Model::save`] by path or built-in name ([`ModelFormat`]).
//! - `pickle/`: the official `.pkl` reader (a pickle machine that executes nothing);
//!   `pickle_write.rs` writes one smplx loads.
//! - `npz.rs`, `layout.rs`: the smplx / AMASS `.npz` layout, and a model from named fields.
//! - `compact.rs`: the compact `.bkm` format of the embedded models.
//! - `params.rs`: [`Params`], per-body parameter files (`betas`, `poses`, `trans`).
//! - `export/`: OBJ, PLY, glTF/GLB (skinned, animated, sparse morph targets), up axes.
//!
//! Geometry and measures:
//! - `points.rs`: flat views of glam point slices; `rigid.rs`: centroids and Kabsch.
//! - `measure.rs`: body measurements of a standing mesh; `metrics.rs`: the benchmarks' errors.
//! - `error.rs`: [`SmplError`], naming the file and field.

#![warn(missing_docs)]

pub mod batch;
pub mod blend;
pub mod body_params;
pub mod builtin;
pub mod compact;
pub mod dqbs;
pub mod error;
pub mod export;
pub mod family;
pub mod family_params;
pub mod forward;
pub mod influences;
pub mod jacobian;
pub mod joints;
pub mod kinematics;
pub mod layout;
pub mod lbs;
mod load;
pub mod measure;
pub mod metrics;
pub mod model;
pub mod node;
pub mod npz;
pub mod params;
mod part;
pub mod pickle;
pub mod pickle_write;
pub mod points;
pub mod real;
pub mod rigid;

pub use batch::{BatchModel, BatchOutput};
pub use body_params::{Betas, BodyParams};
pub use error::SmplError;
pub use family::{Family, ModelType};
pub use family_params::{FamilyParams, HandOptions};
pub use forward::{Output, Skinning};
pub use jacobian::JacobianModel;
pub use load::ModelFormat;
pub use model::{Gender, Model};
pub use node::BodyNode;
pub use params::Params;
pub use real::Real;
