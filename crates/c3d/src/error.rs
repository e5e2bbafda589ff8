//! Errors of reading and writing C3D files: the file, and what is wrong with it.

use std::path::Path;

/// A C3D file that could not be read or written: which file, and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct C3dError {
    /// The file's path as given.
    pub file: String,
    /// Also in the message, hence not an error source (no repetition in error chains).
    pub problem: Problem,
}

impl C3dError {
    /// The error `problem` of the file at `path`.
    pub fn new(path: &Path, problem: Problem) -> C3dError {
        C3dError {
            file: path.display().to_string(),
            problem,
        }
    }
}

/// What is wrong with a C3D file. Offsets and lengths are in bytes from the file's start.
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// The file could not be read or written.
    #[error("{0}")]
    Io(std::io::Error),
    /// Shorter than the 512-byte header.
    #[error("{len} bytes is too short for a C3D file (the header alone is 512 bytes)")]
    TooShort {
        /// The file's length.
        len: usize,
    },
    /// Byte 2 is not the C3D key 0x50.
    #[error("not a C3D file: byte 2 is {found:#04x}, expected 0x50")]
    NotC3d {
        /// The byte found.
        found: u8,
    },
    /// The header's parameter pointer lies past the end of the file.
    #[error("the header puts the parameter section at block {block}, past the end of the {len}-byte file")]
    ParametersPastEnd {
        /// The 1-based block the header names.
        block: u8,
        /// The file's length.
        len: usize,
    },
    /// The parameter section names no known processor.
    #[error("unknown processor type {code} in the parameter section (expected 84 Intel, 85 DEC or 86 MIPS)")]
    UnknownProcessor {
        /// The processor code found.
        code: u8,
    },
    /// A parameter or group record is cut off by the end of the file.
    #[error("the parameter record at byte {offset} runs past the end of the {len}-byte file")]
    ParameterPastEnd {
        /// Where the record starts.
        offset: usize,
        /// The file's length.
        len: usize,
    },
    /// A parameter has a data type other than char, byte, integer or float.
    #[error("parameter {name:?} at byte {offset} has data type {code}, expected -1, 1, 2 or 4")]
    ParameterType {
        /// The parameter's name.
        name: String,
        /// The type code found.
        code: i8,
        /// Where the record starts.
        offset: usize,
    },
    /// POINT:UNITS is no length unit.
    #[error("POINT:UNITS is {units:?}, expected mm, cm, dm or m")]
    Units {
        /// The units as stored.
        units: String,
    },
    /// POINT:SCALE cannot scale integer points.
    #[error("POINT:SCALE is {scale}, expected a finite non-zero number")]
    BadScale {
        /// The scale found.
        scale: f32,
    },
    /// The header's data pointer lies past the end of the file.
    #[error("the data section starts at byte {start}, past the end of the {len}-byte file")]
    DataPastEnd {
        /// Where the data section would start.
        start: usize,
        /// The file's length.
        len: usize,
    },
    /// The data section is too short for even one frame.
    #[error("the file declares {declared} frames of {frame_bytes} bytes, but its data section holds {available} bytes: not one frame")]
    NoFrames {
        /// Frames the file declares.
        declared: usize,
        /// Bytes per frame (points and analog words).
        frame_bytes: usize,
        /// Bytes from the data section's start to the end of the file.
        available: usize,
    },
    /// The header and POINT:USED disagree on the number of points.
    #[error("the header says {header} points per frame, POINT:USED says {used}")]
    PointCount {
        /// The header's point count.
        header: u16,
        /// POINT:USED.
        used: f64,
    },
    /// A valid sample has an infinite or NaN coordinate.
    #[error(
        "point {label:?} has a non-finite coordinate at frame {frame} (sample not marked invalid)"
    )]
    NonFinite {
        /// The point's label.
        label: String,
        /// The frame, 0-based within the file.
        frame: usize,
    },
    /// The points cannot be stored in a C3D file; the message says why.
    #[error("cannot write: {0}")]
    Unwritable(String),
}
