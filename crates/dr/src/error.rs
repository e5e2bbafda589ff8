//! Errors of the differentiable renderer: bad input is reported, never a panic or a lost device.

use thiserror::Error;

/// Everything that can go wrong in `bodykit-dr`.
#[derive(Debug, Error)]
pub enum DrError {
    /// No wgpu adapter (GPU or software driver) could be opened.
    #[error(
        "no GPU adapter found (Vulkan, Metal or DX12); on a machine without a GPU install Mesa's \
         software Vulkan driver lavapipe: `apt-get install -y mesa-vulkan-drivers`"
    )]
    NoAdapter,
    /// The adapter exists but the device or a GPU operation failed.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// Image width or height is zero or above the supported maximum, or the image has more
    /// than [`crate::raster::MAX_IMAGE_PIXELS`] pixels.
    #[error(
        "image size {width}x{height} is invalid: each side must be in 1..={max} and the image \
         at most {} pixels",
        crate::raster::MAX_IMAGE_PIXELS
    )]
    ImageSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// The largest side accepted.
        max: u32,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} is not finite: {value:?}")]
    NonFiniteVertex {
        /// Index of the vertex.
        vertex: usize,
        /// Its coordinates.
        value: glam::Vec3,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} corner {corner} refers to vertex {vertex}, but there are only {num_vertices} vertices")]
    FaceIndex {
        /// Index of the face.
        face: usize,
        /// Its corner (0, 1 or 2).
        corner: usize,
        /// The vertex index it holds.
        vertex: u32,
        /// Number of vertices there are.
        num_vertices: usize,
    },
    /// A vertex used by a face lies on or behind the near plane (the rasteriser rejects, it does not clip).
    #[error(
        "vertex {vertex} (face {face}) has camera-space depth z = {z}, expected z > near plane {near}; \
         vertices behind the camera are rejected, not clipped"
    )]
    BehindCamera {
        /// Index of the face.
        face: usize,
        /// The vertex behind the near plane.
        vertex: u32,
        /// Its camera-space depth.
        z: f32,
        /// The near plane's depth.
        near: f32,
    },
    /// The input exceeds a size limit of the device.
    #[error("{what}: {found} exceeds the limit {limit}")]
    TooLarge {
        /// What is too large.
        what: &'static str,
        /// Its size.
        found: u64,
        /// The device's limit.
        limit: u64,
    },
    /// A sparse-matrix operation of the autodiff crate failed (shape mismatch in a chain rule).
    #[error(transparent)]
    Autodiff(#[from] bodykit_autodiff::AutodiffError),
    /// A file could not be written (bodykit-io names it).
    #[error(transparent)]
    File(#[from] bodykit_io::Error),
    /// Any other invalid input: `context` names the argument, `detail` says expected vs found.
    #[error("invalid {context}: {detail}")]
    Invalid {
        /// The argument or value at fault.
        context: String,
        /// Expected against found.
        detail: String,
    },
}

impl DrError {
    /// Shorthand for [`DrError::Invalid`].
    pub fn invalid(context: &str, detail: impl Into<String>) -> Self {
        DrError::Invalid {
            context: context.to_string(),
            detail: detail.into(),
        }
    }
}
