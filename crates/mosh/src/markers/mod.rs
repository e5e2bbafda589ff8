//! Marker layouts (moshpp JSON) and matching C3D point labels to them.
//!
//! A [`MarkerLayout`] says, per marker label, which body-model vertex the marker sits on and
//! how far off the skin it is (per [`MarkerSet`]). Load one by built-in name or path:
//!
//! ```
//! use bodykit_mosh::markers::{match_labels, IgnoreReason, MarkerLayout};
//!
//! let layout = MarkerLayout::load("cmu41-smpl").unwrap();
//! let m = layout.marker("LFHD").unwrap();
//! assert_eq!((m.vertex, m.distance_from_skin), (0, 0.0095));
//!
//! // C3D labels: subject prefixes are stripped, aliases applied (RBAK → RBAC), unlabelled
//! // and computed points ignored with a reason.
//! let labels = ["Male:LFHD", "Male:RBAK", "*12", "LHipAngles", "WAND"];
//! let matched = match_labels(&layout, &labels);
//! assert_eq!(matched.matched, vec![(0, "LFHD".to_string()), (1, "RBAC".to_string())]);
//! assert_eq!(matched.ignored[0].reason, IgnoreReason::Unlabelled);
//! assert_eq!(matched.ignored[1].reason, IgnoreReason::Computed("angle"));
//! assert_eq!(matched.ignored[2].reason, IgnoreReason::NotInLayout);
//! assert_eq!(matched.missing.len(), 39);
//! ```
//!
//! With a read C3D file, [`match_points`] also ignores the points the file itself lists as
//! model outputs (POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS, REACTIONS).

mod layout;
mod matching;

pub use layout::{LayoutMarker, MarkerLayout, MarkerSet, BUILTIN_LAYOUTS, MAX_MARKER_OFFSET};
pub use matching::{
    match_labels, match_points, strip_prefix, IgnoreReason, Ignored, LabelMatch, ALIASES,
};

/// Why a marker layout could not be loaded, validated or saved.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// The name is neither an existing file nor a built-in layout.
    #[error(
        "{name}: no such marker layout file, and not a built-in layout (built-ins: {builtins})"
    )]
    NotFound {
        /// The name or path asked for.
        name: String,
        /// The built-in names ([`BUILTIN_LAYOUTS`]), comma-separated.
        builtins: String,
    },
    /// The layout file could not be read.
    #[error("{source_name}: {source}")]
    Io {
        /// The layout's path.
        source_name: String,
        /// What the operating system reported.
        source: std::io::Error,
    },
    /// The layout file could not be written.
    #[error(transparent)]
    Write(#[from] bodykit_io::Error),
    /// The text is not moshpp's JSON layout.
    #[error(
        "{source_name}: not a moshpp marker layout (expected {{\"markersets\": [...]}}): {source}"
    )]
    Json {
        /// The layout's built-in name or path.
        source_name: String,
        /// What serde_json could not parse, with line and column.
        source: serde_json::Error,
    },
    /// A set's skin offset or marker radius is negative, non-finite or above [`MAX_MARKER_OFFSET`].
    #[error(
        "{source_name}: markerset {set}: {field} must be a length in 0..=0.1 m (MAX_MARKER_OFFSET), \
         found {found}"
    )]
    BadLength {
        /// The layout's built-in name or path.
        source_name: String,
        /// Index of the set in `markersets`.
        set: usize,
        /// `distance_from_skin` or `marker_radius`.
        field: &'static str,
        /// The value, metres.
        found: f64,
    },
    /// One label is in two sets, so its vertex and offset are ambiguous.
    #[error("{source_name}: marker {label:?} appears in markerset {first} and markerset {second}")]
    DuplicateLabel {
        /// The layout's built-in name or path.
        source_name: String,
        /// The marker label.
        label: String,
        /// Index of the first set holding it.
        first: usize,
        /// Index of the second.
        second: usize,
    },
    /// No set holds any marker.
    #[error("{source_name}: the layout has no markers")]
    Empty {
        /// The layout's built-in name or path.
        source_name: String,
    },
    /// A marker's vertex id is not a vertex of the body model it is used with.
    #[error(
        "marker {label:?} sits on vertex {vertex}, but the body model has {num_vertices} vertices"
    )]
    VertexOutOfRange {
        /// The marker label.
        label: String,
        /// Its vertex id in the layout.
        vertex: u32,
        /// Vertices of the body model.
        num_vertices: usize,
    },
}
