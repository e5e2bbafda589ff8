//! Errors of reading and writing C3D files: the file, and what is wrong with it.

use std::path::Path;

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
