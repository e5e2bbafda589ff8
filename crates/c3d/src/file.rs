//! A whole C3D file read and validated: processor, header, parameters and points.

use std::path::Path;

use crate::header::{self, Header, BLOCK};
use crate::parameters::Parameters;
use crate::points::{self, Points};
use crate::{C3dError, Problem, Processor};

/// A read C3D file: its header, all parameters and the decoded points.
#[derive(Clone, Debug, PartialEq)]
pub struct C3d {
    /// The processor format the file is stored in (from its parameter section).
    pub processor: Processor,
    /// The header block.
    pub header: Header,
    /// Every group and parameter, including those the reader does not use.
    pub parameters: Parameters,
    /// The decoded 3D points.
    pub points: Points,
    /// What was read with a repair, one line each (e.g. a label that is not UTF-8, decoded
    /// lossily); empty for a clean file.
    pub warnings: Vec<String>,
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
        let mut warnings = Vec::new();
        let points = points::read_points(file, &header, &parameters, processor, &mut warnings)?;
        Ok(C3d {
            processor,
            header,
            parameters,
            points,
            warnings,
        })
    }
}
