//! Body shape from colour + depth images (thesis Sec 4.6.1): a body model, SH light, per-vertex
//! albedo and the colour–depth camera offset fitted to Kinect-like captures of a person in two
//! or more views plus a background depth shot.
//!
//! - [`camera_file`]: `CAM.json`, the depth and colour cameras;
//! - [`images`]: the validated capture (colour PNGs, 16-bit millimetre depth PNGs);
//! - [`points`]: depth pixels to world points, the floor plane of the background;
//! - [`nearest`]: nearest-vertex queries of the point-to-surface depth term;
//! - [`energy`]: the geometry residuals (depth, colour, floor, priors; Eqs 4.3–4.6);
//! - [`appearance`]: albedo and light at fixed geometry (Eqs 4.4, 4.7);
//! - [`fit`](mod@fit): the coarse-to-fine alternation and its output file;
//! - [`panels`]: the Fig 4-9 panels;
//! - [`synth`]: synthetic Kinect-like captures of known bodies (the benchmark data).

pub mod appearance;
pub mod camera_file;
pub mod energy;
pub mod fit;
pub mod images;
pub mod nearest;
pub mod panels;
pub mod points;
pub mod synth;

pub use camera_file::RgbdCameras;
pub use fit::{fit, FitOptions, FitResult};
pub use images::Capture;
