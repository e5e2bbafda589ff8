#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! Writing:
//! - `atomic.rs`: [`atomic::write_with`] and [`atomic::write_bytes`], the one writer of every
//!   file (temporary beside the target, fsync, rename; `-` for stdout), and
//!   [`atomic::check_writable`].
//!
//! numpy data:
//! - `array.rs`: [`Array`], [`Csc`] and [`Field`], the values a numpy file holds, and
//!   [`array::decode_array`] for raw numpy bytes.
//! - `npy.rs`: one `.npy` member, its header checked against its size (private).
//! - `npz.rs`: [`npz::read_npz`] and [`npz::parse_npz`] (bounded) and [`npz::NpzWriter`] / [`npz::write_npz`].
//!
//! Errors:
//! - `error.rs`: [`Error`], naming the file and the array.

#![warn(missing_docs)]

pub mod array;
pub mod atomic;
mod error;
mod npy;
pub mod npz;

pub use array::{Array, Csc, Field};
pub use error::Error;
