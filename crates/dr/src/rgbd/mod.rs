//! Body shape from colour + depth images (thesis Sec 4.6.1, issue #9).
//!
//! - [`synth`]: synthetic Kinect-like captures of known bodies (the benchmark data).

pub mod synth;
