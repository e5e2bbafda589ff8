//! Errors of the MoSh pipeline.

use bodykit_autodiff::AutodiffError;
use bodykit_smpl::SmplError;

/// Why MoSh could not run or write its results.
#[derive(Debug, thiserror::Error)]
pub enum MoshError {
    /// Inconsistent or unusable input (sizes, NaN, empty ranges); the message says which.
    #[error("{0}")]
    Input(String),
    /// Too few C3D labels matched the marker layout to fit a body.
    #[error(
        "only {matched} of the {layout_size} markers of layout {layout} matched the file's \
         labels (need at least {needed}); labels seen: {seen}"
    )]
    TooFewMarkers {
        layout: String,
        layout_size: usize,
        matched: usize,
        needed: usize,
        seen: String,
    },
    /// No frame has enough observed markers.
    #[error("no usable frames: every frame has fewer than {needed} observed markers")]
    NoUsableFrames { needed: usize },
    #[error(transparent)]
    Model(#[from] SmplError),
    /// A C3D file could not be read or written.
    #[error(transparent)]
    C3d(#[from] bodykit_c3d::C3dError),
    /// The GLB could not be built or written.
    #[error(transparent)]
    Export(#[from] bodykit_smpl::export::ExportError),
    #[error(transparent)]
    Solver(#[from] AutodiffError),
    /// A preview could not be drawn or written (bodykit-dr says why).
    #[error(transparent)]
    Render(#[from] bodykit_dr::DrError),
    /// A file could not be written (bodykit-io names it).
    #[error(transparent)]
    File(#[from] bodykit_io::Error),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}
