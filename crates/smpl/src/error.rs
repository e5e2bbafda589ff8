//! The one error type of this crate: every variant names where the bad data came from.

use std::path::PathBuf;

/// Errors from loading, validating or evaluating a body model.
#[derive(Debug, thiserror::Error)]
pub enum SmplError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A field has the wrong shape or length.
    #[error("{file}: `{key}` has shape {found}, expected {expected}")]
    Shape {
        file: String,
        key: String,
        expected: String,
        found: String,
    },
    /// A field has an unusable value (non-finite number, bad index, bad dtype...).
    #[error("{file}: `{key}`: {message}")]
    Value {
        file: String,
        key: String,
        message: String,
    },
    /// The file is not a well-formed pickle/npz/npy.
    #[error("{file}: corrupt or unsupported file: {message}")]
    Format { file: String, message: String },
    /// Reading an npz or writing a file failed (bodykit-io names the file and the array).
    #[error(transparent)]
    File(#[from] bodykit_io::Error),
    /// The model name is neither a readable file nor a built-in model.
    #[error("unknown model `{0}` (not a .pkl/.npz file or a built-in name)")]
    UnknownModel(String),
}

impl SmplError {
    /// Shorthand for [`SmplError::Shape`].
    pub fn shape(
        file: impl Into<String>,
        key: impl Into<String>,
        expected: impl std::fmt::Display,
        found: impl std::fmt::Display,
    ) -> Self {
        SmplError::Shape {
            file: file.into(),
            key: key.into(),
            expected: expected.to_string(),
            found: found.to_string(),
        }
    }

    /// Shorthand for [`SmplError::Value`].
    pub fn value(
        file: impl Into<String>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SmplError::Value {
            file: file.into(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// Shorthand for [`SmplError::Format`].
    pub fn format(file: impl Into<String>, message: impl Into<String>) -> Self {
        SmplError::Format {
            file: file.into(),
            message: message.into(),
        }
    }
}
