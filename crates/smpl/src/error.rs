//! The one error type of this crate: every variant names where the bad data came from.

use std::path::PathBuf;

/// Errors from loading, validating or evaluating a body model.
#[derive(Debug, thiserror::Error)]
pub enum SmplError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },
    /// A field has the wrong shape or length.
    #[error("{file}: `{key}` has shape {found}, expected {expected}")]
    Shape {
        /// Where the data came from: a file, a built-in model or an argument (`parameters`).
        file: String,
        /// The field, e.g. `v_template`.
        key: String,
        /// The shape it must have, e.g. `(6890, 3)`.
        expected: String,
        /// The shape it has.
        found: String,
    },
    /// A field has an unusable value (non-finite number, bad index, bad dtype...).
    #[error("{file}: `{key}`: {message}")]
    Value {
        /// Where the data came from: a file, a built-in model or an argument (`mesh`).
        file: String,
        /// The field holding the value.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// The file is not a well-formed pickle/npz/npy.
    #[error("{file}: corrupt or unsupported file: {message}")]
    Format {
        /// The file as named by the caller.
        file: String,
        /// What could not be parsed.
        message: String,
    },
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
