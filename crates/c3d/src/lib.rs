//! C3D motion-capture files: reader (Intel, DEC and MIPS processor formats; float and scaled
//! integer points) and a writer for the points section.
//!
//! ```no_run
//! let c3d = bodykit_mosh::c3d::C3d::read("walk.c3d").unwrap();
//! let points = &c3d.points;
//! println!("{} points at {} Hz, {} frames", points.n_points(), points.rate, points.n_frames);
//! // Metres, NaN where the sample is invalid (negative residual).
//! let first = points.frame(0);
//! # let _ = first;
//! ```
//!
//! Everything read from the file is validated before it is used: a bad file gives a
//! [`C3dError`] naming it and what is wrong, never a panic, and no allocation is larger than
//! the file itself justifies. Analog data, rotations and other groups are skipped; their
//! parameters stay available in [`C3d::parameters`].

mod header;
mod parameters;
mod points;
mod processor;
mod writer;

use std::path::Path;

pub use header::{Header, BLOCK};
pub use parameters::{Group, Parameter, Parameters, Value};
pub use points::{metres_per_unit, PointKind, Points, Storage};
pub use processor::Processor;
pub use writer::{write, write_bytes, WriteOptions};

/// A read C3D file: its header, all parameters and the decoded points.
#[derive(Clone, Debug, PartialEq)]
pub struct C3d {
    pub processor: Processor,
    pub header: Header,
    pub parameters: Parameters,
    pub points: Points,
}

impl C3d {
    /// Reads and decodes the file at `path`.
    pub fn read(path: impl AsRef<Path>) -> Result<C3d, C3dError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| C3dError::new(path, Problem::Io(e)))?;
        Self::from_bytes(&bytes).map_err(|problem| C3dError::new(path, problem))
    }

    /// Decodes a C3D file held in memory.
    pub fn from_bytes(file: &[u8]) -> Result<C3d, Problem> {
        if file.len() < BLOCK {
            return Err(Problem::TooShort { len: file.len() });
        }
        if file[1] != header::KEY {
            return Err(Problem::NotC3d { found: file[1] });
        }
        let (parameters, processor) = Parameters::parse(file, file[0])?;
        let header = Header::parse(file, processor);
        let points = points::read_points(file, &header, &parameters, processor)?;
        Ok(C3d {
            processor,
            header,
            parameters,
            points,
        })
    }
}

/// A C3D file that could not be read or written: which file, and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct C3dError {
    pub file: String,
    /// Also in the message, hence not an error source (no repetition in error chains).
    pub problem: Problem,
}

impl C3dError {
    pub fn new(path: &Path, problem: Problem) -> C3dError {
        C3dError {
            file: path.display().to_string(),
            problem,
        }
    }
}

/// What is wrong with a C3D file.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    #[error("{0}")]
    Io(std::io::Error),
    #[error("{len} bytes is too short for a C3D file (the header alone is 512 bytes)")]
    TooShort { len: usize },
    #[error("not a C3D file: byte 2 is {found:#04x}, expected 0x50")]
    NotC3d { found: u8 },
    #[error("the header puts the parameter section at block {block}, past the end of the {len}-byte file")]
    ParametersPastEnd { block: u8, len: usize },
    #[error("unknown processor type {code} in the parameter section (expected 84 Intel, 85 DEC or 86 MIPS)")]
    UnknownProcessor { code: u8 },
    #[error("the parameter record at byte {offset} runs past the end of the {len}-byte file")]
    ParameterPastEnd { offset: usize, len: usize },
    #[error("parameter {name:?} at byte {offset} has data type {code}, expected -1, 1, 2 or 4")]
    ParameterType {
        name: String,
        code: i8,
        offset: usize,
    },
    #[error("{parameter} entry {index} is not UTF-8 text: {bytes:?}")]
    NotUtf8 {
        parameter: String,
        index: usize,
        bytes: Vec<u8>,
    },
    #[error("POINT:UNITS is {units:?}, expected mm, cm, dm or m")]
    Units { units: String },
    #[error("POINT:SCALE is {scale}, expected a finite non-zero number")]
    BadScale { scale: f32 },
    #[error("the data section starts at byte {start}, past the end of the {len}-byte file")]
    DataPastEnd { start: usize, len: usize },
    #[error("the file declares {declared} frames of {frame_bytes} bytes, but its data section holds {available} bytes: not one frame")]
    NoFrames {
        declared: usize,
        frame_bytes: usize,
        available: usize,
    },
    #[error("the header says {header} points per frame, POINT:USED says {used}")]
    PointCount { header: u16, used: f64 },
    #[error(
        "point {label:?} has a non-finite coordinate at frame {frame} (sample not marked invalid)"
    )]
    NonFinite { label: String, frame: usize },
    #[error("cannot write: {0}")]
    Unwritable(String),
}
