#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! Observations:
//! - `images.rs`: [`Capture`], the validated views (colour PNGs, 16-bit millimetre depth PNGs),
//!   the background depth shot and the cameras ([`bodykit_dr::camera::RgbdCameras`], `CAM.json`).
//! - `points.rs`: depth pixels to world points, the floor plane of the background.
//!
//! The fit:
//! - `nearest.rs`: nearest-vertex queries of the point-to-surface depth term.
//! - `energy.rs`: the geometry residuals (depth, colour, floor, priors; Eqs 4.3–4.6).
//! - `appearance.rs`: albedo and light at fixed geometry (Eqs 4.4, 4.7).
//! - `fit.rs`: [`fit()`], the coarse-to-fine alternation, and [`FitResult`], its output file.
//! - `panels.rs`: the Fig 4-9 panels.
//!
//! The benchmark:
//! - `synth.rs`: synthetic Kinect-like captures of known bodies.
//! - `benchmark.rs`: a folder of them and the [`benchmark::evaluate`] of fits to them.
//!
//! - `error.rs`: [`RgbdError`], the error of every fallible call.
//!
//! Views of a body:
//! - `render.rs`: [`render::render_first_body`], the grey and depth PNGs of `bodykit render`.

#![warn(missing_docs)]

pub mod appearance;
pub mod benchmark;
pub mod energy;
mod error;
pub mod fit;
pub mod images;
pub mod nearest;
pub mod panels;
pub mod points;
pub mod render;
pub mod synth;

pub use error::RgbdError;
pub use fit::{fit, FitOptions, FitResult};
pub use images::Capture;
