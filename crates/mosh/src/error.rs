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
        /// The layout's built-in name or path.
        layout: String,
        /// Markers the layout has.
        layout_size: usize,
        /// Of those, how many a C3D label matched.
        matched: usize,
        /// The fewest a fit accepts ([`crate::input::MIN_MATCHED`]).
        needed: usize,
        /// The file's first 60 point labels, comma-separated (`none` if it has none).
        seen: String,
    },
    /// No frame has enough observed markers.
    #[error("no usable frames: every frame has fewer than {needed} observed markers")]
    NoUsableFrames {
        /// Observed markers a frame needs.
        needed: usize,
    },
    /// The body model could not be loaded or evaluated (bodykit-smpl names the file and field).
    #[error(transparent)]
    Model(#[from] SmplError),
    /// A C3D file could not be read or written.
    #[error(transparent)]
    C3d(#[from] bodykit_c3d::C3dError),
    /// The GLB could not be built or written.
    #[error(transparent)]
    Export(#[from] bodykit_smpl::export::ExportError),
    /// The least-squares solver failed (shapes, non-finite values).
    #[error(transparent)]
    Solver(#[from] AutodiffError),
    /// A preview could not be drawn or written (bodykit-dr says why).
    #[error(transparent)]
    Render(#[from] bodykit_dr::DrError),
    /// A file could not be written (bodykit-io names it).
    #[error(transparent)]
    File(#[from] bodykit_io::Error),
    /// Creating a folder or building a file in memory failed.
    #[error("{path}: {source}")]
    Io {
        /// The folder or file (`npz` for an in-memory archive).
        path: String,
        /// What the operating system reported.
        source: std::io::Error,
    },
}
