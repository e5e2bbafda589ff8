#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! Reading:
//! - `file.rs`: [`C3d`], a whole file read from disk or memory and validated.
//! - `header.rs`: [`Header`], the first 512-byte block (pointers, counts, scale, rate).
//! - `parameters.rs`: [`Parameters`], the groups and typed values of the parameter section.
//! - `points.rs`: [`Points`], the decoded trajectories in metres, and their frame range.
//! - `processor.rs`: [`Processor`], Intel, DEC and MIPS byte orders and float formats.
//!
//! Writing:
//! - `writer.rs`: [`write()`] and [`write_bytes`], points as a C3D file.
//!
//! Errors:
//! - `error.rs`: [`C3dError`] (the file and the [`Problem`]) and [`Problem`].

#![warn(missing_docs)]

mod error;
mod file;
mod header;
mod parameters;
mod points;
mod processor;
mod writer;

pub use error::{C3dError, Problem};
pub use file::C3d;
pub use header::{Header, BLOCK};
pub use parameters::{Group, Parameter, Parameters, Value};
pub use points::{metres_per_unit, PointKind, Points, Storage};
pub use processor::Processor;
pub use writer::{write, write_bytes, WriteOptions};
