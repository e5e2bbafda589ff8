//! Typed errors of the training crate: each names the file or setting at fault.

use std::path::PathBuf;

/// Everything that can go wrong while loading assets or building a model.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// An asset file could not be opened or read (missing, unreadable, not gzip).
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file (an asset, a registration or a mesh).
        path: PathBuf,
        /// What the operating system or the gzip decoder reported.
        #[source]
        source: std::io::Error,
    },
    /// An asset file was read but its content is not what FORMAT.md describes.
    #[error("malformed {path}{}: {what}", line.map(|l| format!(" line {l}")).unwrap_or_default())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// The 1-based line, for line-oriented files (OBJ, targets).
        line: Option<usize>,
        /// What is wrong there.
        what: String,
    },
    /// A build setting is out of range or inconsistent with another one.
    #[error("invalid setting `{setting}`: {what}")]
    Setting {
        /// The setting's name, e.g. `correctives.lambda`.
        setting: &'static str,
        /// Why its value is refused.
        what: String,
    },
    /// A numerical step failed (PCA eigen-decomposition, NNLS solve).
    #[error("numerical failure in {stage}: {what}")]
    Numerical {
        /// The step that failed, e.g. `joint regressor`.
        stage: &'static str,
        /// How it failed.
        what: String,
    },
    /// The progress callback asked the build to stop.
    #[error("interrupted")]
    Interrupted,
    /// An npz could not be read or a file could not be written (bodykit-io names it).
    #[error(transparent)]
    File(#[from] bodykit_io::Error),
    /// The assembled model failed bodykit-smpl's validation or encoding.
    #[error("model: {0}")]
    Model(String),
    /// A report figure could not be drawn or written (bodykit-dr says why).
    #[error(transparent)]
    Render(#[from] bodykit_dr::DrError),
    /// A model could not be encoded or written (bodykit-smpl names the file).
    #[error(transparent)]
    Output(#[from] bodykit_smpl::SmplError),
}

impl TrainError {
    pub(crate) fn malformed(
        path: impl Into<PathBuf>,
        line: Option<usize>,
        what: impl Into<String>,
    ) -> Self {
        TrainError::Malformed {
            path: path.into(),
            line,
            what: what.into(),
        }
    }

    pub(crate) fn setting(setting: &'static str, what: impl Into<String>) -> Self {
        TrainError::Setting {
            setting,
            what: what.into(),
        }
    }
}

/// The result of every fallible function of this crate.
pub type Result<T> = std::result::Result<T, TrainError>;
