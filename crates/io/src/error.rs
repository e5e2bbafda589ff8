//! The one error type of this crate: every variant names the file, and the array where one is
//! at fault.

use std::path::PathBuf;

/// Errors from reading an `.npz` or writing any file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read or written (`path` is `-` for stdout).
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a well-formed npz/npy, or an array in it is not.
    #[error("{file}: corrupt or unsupported file: {message}")]
    Format {
        /// The file.
        file: String,
        /// What is wrong, naming the array where one is at fault.
        message: String,
    },
    /// An array has an unusable value (unsupported dtype, size that does not add up).
    #[error("{file}: `{key}`: {message}")]
    Value {
        /// The file.
        file: String,
        /// The array.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A required array is absent.
    #[error("{file}: missing key `{key}`")]
    MissingKey {
        /// The file.
        file: String,
        /// The array looked for.
        key: String,
    },
    /// An entry is not of the kind asked for (text where a numeric array was expected).
    #[error("{file}: `{key}` has shape {found}, expected {expected}")]
    Shape {
        /// The file.
        file: String,
        /// The array.
        key: String,
        /// What was asked for.
        expected: String,
        /// What the file holds.
        found: String,
    },
}

impl Error {
    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// Shorthand for [`Error::Format`].
    pub(crate) fn format(file: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Format {
            file: file.into(),
            message: message.into(),
        }
    }
}
