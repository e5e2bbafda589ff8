#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! Input:
//! - `markers/`: [`markers::MarkerLayout`], moshpp's JSON layouts (`layout.rs`), and matching a
//!   C3D file's labels to them (`matching.rs`: prefixes, aliases, ignored points).
//! - `markerset_catalog.rs`: the built-in sets (CMU-41, MoSh's 67, Plug-in Gait, ISB, OpenSim),
//!   each label on a named landmark; `markerset_default.rs` the landmarks placed on the model.
//! - `layout_choice.rs`: the built-in layout matching a capture's labels best.
//! - `attach.rs`: markers a layout lacks attached to the body fitted with the rest; non-body ones
//!   left out.
//! - `input.rs`: [`input::Input`], a C3D capture's markers in layout order, held-out ones apart.
//!
//! The method (Secs 3.4–3.6):
//! - `body.rs`: [`body::Body`], the model evaluated only at the vertices the markers touch.
//! - `latent.rs`, `surface.rs`: latent markers in their triangle's frame (Eqs 3.1, 3.2), and the
//!   signed point-to-surface distance r(x, S) of Eq 3.4, each with its Jacobian.
//! - `energy.rs`: the objective (Eqs 3.3–3.10) as sparse residuals, stage I's
//!   [`energy::ShapeProblem`]; `pose_energy.rs`: [`pose_energy::PoseProblem`], stage II's, one frame at a time.
//! - `prior.rs`: [`prior::PosePrior`], the Gaussian pose prior of Eq 3.7 (embedded in `data/`).
//! - `robust.rs`: mislabelled or moved markers down-weighted, a Cauchy loss per frame.
//! - `stage1.rs`: [`stage1::fit_shape`], shape β and latent markers on a few frames.
//! - `stage2.rs`: [`stage2::Tracker`], pose and translation per frame (and soft tissue β_t).
//! - `pipeline.rs`: [`pipeline::run`], both stages on labelled marker data, held-out errors.
//!
//! Jobs and outputs:
//! - `gender.rs`: [`gender::GenderClassifier`], gender from shape (Sec 3.8.3).
//! - `job.rs`: [`job::Job`], one `bodykit mosh` run: C3D in, model by gender, files out.
//! - `batch/`: whole archives, `bodykit batch`: per-subject stage I, resumable trials, Slurm.
//! - `output.rs`: the AMASS-style result `.npz` and the report JSON; `marker_npz.rs` a capture's
//!   markers as `.npz`.
//! - `preview.rs`, `fit_preview.rs`: orthographic previews of bodies and markers (Fig 3-10).
//! - `retarget.rs`: soft-tissue exaggeration and retargeting to a character (Sec 3.9).
//!
//! Evaluation:
//! - `synth.rs`: synthetic captures of known bodies; `benchmark.rs` MoSh's errors on them.
//! - `selection.rs`: greedy marker-set selection (Sec 3.7, Eqs 3.11–3.13).
//! - `demo.rs`: `bodykit demo`, a synthetic C3D file MoSh'd end to end.
//! - `error.rs`: [`MoshError`].

#![warn(missing_docs)]

pub mod attach;
pub mod batch;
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
pub mod layout_choice;
pub mod marker_npz;
pub mod markers;
pub mod markerset_catalog;
pub mod markerset_default;
pub mod output;
pub mod pipeline;
pub mod pose_energy;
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
