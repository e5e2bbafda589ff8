//! The error type of the exporters.

use std::path::PathBuf;

use crate::SmplError;

/// Errors from exporting meshes and animations.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The data to export is unusable (wrong length, out-of-range index, non-finite value...).
    #[error("cannot export `{field}`: {message}")]
    Input {
        /// The argument or array at fault, e.g. `faces`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The output extension names no supported format.
    #[error("{0}: unknown output format (expected .glb, .gltf, .obj or .ply)")]
    UnknownFormat(PathBuf),
    /// The asset does not fit glTF's 32-bit sizes.
    #[error("glTF asset too large: {0} bytes of binary data (GLB holds at most 4 GiB)")]
    TooLarge(usize),
    /// The glTF JSON could not be serialised.
    #[error("glTF JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Evaluating the body model failed.
    #[error(transparent)]
    Model(#[from] SmplError),
    /// Writing the file failed.
    #[error(transparent)]
    Write(#[from] bodykit_io::Error),
    /// A parameter file (named) cannot be exported as asked.
    #[error("{file}: {message}")]
    Params {
        /// The parameter file as named by the caller ([`crate::Params::source`]).
        file: String,
        /// Why it cannot be exported.
        message: String,
    },
    /// The frame asked for is not in the parameter file.
    #[error("frame {frame}: {file} has {frames} frames")]
    FrameRange {
        /// The frame asked for (0-based).
        frame: usize,
        /// The parameter file as named by the caller.
        file: String,
        /// How many frames it holds.
        frames: usize,
    },
    /// The body could not tell its world's up axis: give one.
    #[error("inferring the up axis (give `up`)")]
    UpAxis(#[source] Box<ExportError>),
    /// Building or writing the file `path` failed.
    #[error("writing {}", path.display())]
    Writing {
        /// The output file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: Box<ExportError>,
    },
}

impl ExportError {
    /// Shorthand for [`ExportError::Params`] of the file `params` came from.
    pub(crate) fn params(params: &crate::Params, message: impl Into<String>) -> Self {
        ExportError::Params {
            file: params.source.clone(),
            message: message.into(),
        }
    }

    /// Shorthand for [`ExportError::Writing`].
    pub(crate) fn writing(path: &std::path::Path, source: ExportError) -> Self {
        ExportError::Writing {
            path: path.to_path_buf(),
            source: Box::new(source),
        }
    }

    /// Shorthand for [`ExportError::Input`].
    pub(crate) fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        ExportError::Input {
            field: field.into(),
            message: message.into(),
        }
    }
}
