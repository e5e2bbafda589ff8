//! [`RgbdError`]: why a capture could not be read, fitted, generated, rendered or evaluated.

use bodykit_autodiff::AutodiffError;
use bodykit_dr::DrError;
use bodykit_smpl::SmplError;

/// The error of every fallible call of this crate.
#[derive(Debug, thiserror::Error)]
pub enum RgbdError {
    /// An input is unusable: a capture's image or camera, a fit or truth file, or an option.
    #[error("invalid {context}: {detail}")]
    Invalid {
        /// The file, parameter or value at fault.
        context: String,
        /// Expected against found.
        detail: String,
    },
    /// The parameter file (named) holds no body.
    #[error("{0}: no bodies in the parameter file")]
    NoBodies(String),
    /// The body model rejected the parameters.
    #[error("body model: {0}")]
    Model(#[from] SmplError),
    /// The renderer failed (no GPU adapter, an image size it cannot draw, …).
    #[error(transparent)]
    Render(#[from] DrError),
    /// The solver failed.
    #[error(transparent)]
    Solve(#[from] AutodiffError),
    /// Reading or writing a file failed (bodykit-io names it).
    #[error(transparent)]
    File(#[from] bodykit_io::Error),
}

impl RgbdError {
    /// Shorthand for [`RgbdError::Invalid`].
    pub fn invalid(context: &str, detail: impl Into<String>) -> Self {
        RgbdError::Invalid {
            context: context.to_string(),
            detail: detail.into(),
        }
    }
}
