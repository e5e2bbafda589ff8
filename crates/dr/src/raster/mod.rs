//! Rasterisation of projected triangles into per-pixel buffers (triangle id, perspective-correct
//! barycentrics, depth) plus the occlusion-boundary classification of thesis Sec 4.4.3.
//!
//! Conventions shared by [`CpuRasterizer`] and [`GpuRasterizer`]:
//! - pixel (i, j) (column i, row j, row-major storage `j * width + i`) is centred at (u, v) = (i, j)
//!   (OpenCV); a pixel is covered by a triangle when its centre is inside, with the top-left fill rule
//!   (y points down) deciding centres exactly on an edge;
//! - both windings are drawn (no culling); the nearest camera depth wins, the earlier face on exact ties;
//! - triangles with zero projected area are skipped;
//! - faces using a vertex with z ≤ [`NEAR`] are rejected with [`DrError::BehindCamera`] (no clipping).

pub mod boundary;
mod choice;
mod cpu;
mod gpu;
pub mod meshes;

pub use choice::Choice;
pub use cpu::CpuRasterizer;
pub use gpu::GpuRasterizer;

use glam::Vec3;

use crate::DrError;

/// Near plane: every vertex used by a face must have camera depth z > `NEAR`.
pub const NEAR: f32 = 1e-3;

/// Largest accepted image side (the GPU may impose a smaller one, reported as [`DrError::ImageSize`]).
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// Largest accepted image area, 8192²: the raster buffers take about 24 bytes a pixel, so this
/// bounds one frame's buffers at 1.6 GB.
pub const MAX_IMAGE_PIXELS: u64 = 8192 * 8192;

/// Checks an image size against [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`].
pub fn check_image_size(width: u32, height: u32) -> Result<(), DrError> {
    let sides = (1..=MAX_IMAGE_SIDE).contains(&width) && (1..=MAX_IMAGE_SIDE).contains(&height);
    if !sides || width as u64 * height as u64 > MAX_IMAGE_PIXELS {
        return Err(DrError::ImageSize {
            width,
            height,
            max: MAX_IMAGE_SIDE,
        });
    }
    Ok(())
}

/// [`RasterBuffers::blocked`] bit: the left neighbour (i − 1, j) must not be used by a derivative filter.
pub const BLOCKED_LEFT: u8 = 1;
/// [`RasterBuffers::blocked`] bit: the right neighbour (i + 1, j) must not be used.
pub const BLOCKED_RIGHT: u8 = 2;
/// [`RasterBuffers::blocked`] bit: the upper neighbour (i, j − 1) must not be used.
pub const BLOCKED_UP: u8 = 4;
/// [`RasterBuffers::blocked`] bit: the lower neighbour (i, j + 1) must not be used.
pub const BLOCKED_DOWN: u8 = 8;

/// Projected triangles to rasterise.
///
/// Vertices are already projected: x, y in pixels (pixel (i, j) is centred at (u, v) = (i, j)),
/// z = camera-space depth (> 0 in front). Perspective-correct barycentrics use 1/z.
#[derive(Clone, Copy, Debug)]
pub struct RasterInput<'a> {
    /// Projected vertices: pixel x, y and camera-space depth z.
    pub verts: &'a [Vec3],
    /// Triangles as vertex indices.
    pub faces: &'a [[u32; 3]],
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl RasterInput<'_> {
    /// Checks the image size, that every vertex is finite, every face index exists and every vertex used
    /// by a face lies in front of the near plane.
    pub fn validate(&self) -> Result<(), DrError> {
        check_image_size(self.width, self.height)?;
        if let Some(vertex) = self.verts.iter().position(|v| !v.is_finite()) {
            return Err(DrError::NonFiniteVertex {
                vertex,
                value: self.verts[vertex],
            });
        }
        let num_vertices = self.verts.len();
        for (face, f) in self.faces.iter().enumerate() {
            for (corner, &vertex) in f.iter().enumerate() {
                let Some(v) = self.verts.get(vertex as usize) else {
                    return Err(DrError::FaceIndex {
                        face,
                        corner,
                        vertex,
                        num_vertices,
                    });
                };
                if v[2] <= NEAR {
                    return Err(DrError::BehindCamera {
                        face,
                        vertex,
                        z: v[2],
                        near: NEAR,
                    });
                }
            }
        }
        Ok(())
    }
}

/// Margin in pixels around the faces' bounding box that holds every boundary pixel and every pixel
/// with a boundary neighbour (see [`RasterInput::active_region`]).
const REGION_MARGIN: f32 = 2.0;

/// A rectangle of pixels: columns `x0..x1`, rows `y0..y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelRect {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

impl PixelRect {
    /// Number of columns.
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    /// Number of rows.
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    /// Whether pixel (column `i`, row `j`) lies inside.
    pub fn contains(&self, i: u32, j: u32) -> bool {
        (self.x0..self.x1).contains(&i) && (self.y0..self.y1).contains(&j)
    }
}

impl RasterInput<'_> {
    /// The pixels outside of which everything is plain background (not covered, not a boundary
    /// pixel, no boundary neighbour): the bounding box of the faces' vertices grown by
    /// `REGION_MARGIN`, clipped to the image (empty without faces). Per-pixel passes skip the rest.
    pub fn active_region(&self) -> PixelRect {
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for &v in self.faces.iter().flatten() {
            let p = self.verts[v as usize];
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let range = |d: usize, n: u32| {
            if lo[d] > hi[d] {
                return (0, 0);
            }
            let a = (lo[d].floor() - REGION_MARGIN).clamp(0.0, n as f32) as u32;
            let b = (hi[d].floor() + REGION_MARGIN + 1.0).clamp(0.0, n as f32) as u32;
            (a, b.max(a))
        };
        let ((x0, x1), (y0, y1)) = (range(0, self.width), range(1, self.height));
        PixelRect { x0, y0, x1, y1 }
    }
}

/// The `BLOCKED_*` bits of pixel (i, j) whose neighbours lie outside a `width` × `height` image.
pub(crate) fn border_blocked(i: u32, j: u32, width: u32, height: u32) -> u8 {
    let bit = |on: bool, bit: u8| if on { bit } else { 0 };
    bit(i == 0, BLOCKED_LEFT)
        | bit(i + 1 == width, BLOCKED_RIGHT)
        | bit(j == 0, BLOCKED_UP)
        | bit(j + 1 == height, BLOCKED_DOWN)
}

/// How a pixel is treated when differentiating intensity w.r.t. image coordinates (Sec 4.4.3).
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PixelClass {
    /// No geometry and no occlusion boundary.
    Background = 0,
    /// Geometry, no occlusion boundary: ½[−1, 0, 1] filters, one-sided next to a boundary.
    Interior = 1,
    /// One occlusion boundary: ½[−1, 0, 1] across it.
    InteriorBoundary = 2,
    /// More than one occlusion boundary: treated like [`PixelClass::InteriorBoundary`].
    ManyBoundary = 3,
}

impl PixelClass {
    /// Decodes the `u8` stored by the GPU path (values above 3 read as `ManyBoundary`).
    pub(crate) fn from_bits(bits: u32) -> Self {
        match bits {
            0 => PixelClass::Background,
            1 => PixelClass::Interior,
            2 => PixelClass::InteriorBoundary,
            _ => PixelClass::ManyBoundary,
        }
    }
}

/// Per-pixel rasteriser output, row-major (`j * width + i`).
#[derive(Clone, Debug, PartialEq)]
pub struct RasterBuffers {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// 0 = background, else face index + 1.
    pub tri_id: Vec<u32>,
    /// Perspective-correct barycentrics of the face's corners, summing to 1 (zeros on background).
    pub bary: Vec<[f32; 3]>,
    /// Camera-space z (`f32::INFINITY` on background).
    pub depth: Vec<f32>,
    /// 1 where the pixel is an occlusion-boundary pixel (see [`boundary`]).
    pub boundary: Vec<u8>,
    /// Pixel class (Sec 4.4.3).
    pub class: Vec<PixelClass>,
    /// `BLOCKED_*` bits: which 4-neighbours a derivative filter at this pixel must not use. A neighbour
    /// outside the image is always blocked; on a non-boundary pixel a boundary neighbour is blocked too
    /// (the thesis' one-sided filters); boundary pixels filter across the boundary, so only the image
    /// border blocks them. [`RasterBuffers::derivative_kernels`] turns the bits into filter weights.
    pub blocked: Vec<u8>,
}

impl RasterBuffers {
    /// Buffers of a `width` × `height` image showing only background.
    pub fn background(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        RasterBuffers {
            width,
            height,
            tri_id: vec![0; n],
            bary: vec![[0.0; 3]; n],
            depth: vec![f32::INFINITY; n],
            boundary: vec![0; n],
            class: vec![PixelClass::Background; n],
            blocked: vec![0; n],
        }
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.tri_id.len()
    }

    /// True for an image without pixels (never produced by a rasteriser).
    pub fn is_empty(&self) -> bool {
        self.tri_id.is_empty()
    }

    /// Row-major index of pixel (column `i`, row `j`).
    pub fn index(&self, i: u32, j: u32) -> usize {
        j as usize * self.width as usize + i as usize
    }

    /// Face index visible at pixel `p`, if any.
    pub fn face(&self, p: usize) -> Option<usize> {
        self.tri_id[p].checked_sub(1).map(|f| f as usize)
    }

    /// Filter weights for ∂I/∂u and ∂I/∂v at pixel `p` from its [`RasterBuffers::blocked`] bits:
    /// `(h, v)` with `∂I/∂u ≈ h[0]·I(i−1, j) + h[1]·I(i, j) + h[2]·I(i+1, j)` and likewise v over rows
    /// j−1, j, j+1: ½[−1, 0, 1], one-sided [0, −1, 1] / [−1, 1, 0], or zeros when both sides are blocked.
    pub fn derivative_kernels(&self, p: usize) -> ([f32; 3], [f32; 3]) {
        let bits = self.blocked[p];
        let kernel = |lo: u8, hi: u8| match (bits & lo != 0, bits & hi != 0) {
            (false, false) => [-0.5, 0.0, 0.5],
            (true, false) => [0.0, -1.0, 1.0],
            (false, true) => [-1.0, 1.0, 0.0],
            (true, true) => [0.0; 3],
        };
        (
            kernel(BLOCKED_LEFT, BLOCKED_RIGHT),
            kernel(BLOCKED_UP, BLOCKED_DOWN),
        )
    }
}

/// Something that turns projected triangles into [`RasterBuffers`].
pub trait Rasterizer {
    /// Rasterises `input`: per pixel the nearest triangle, its barycentrics and depth.
    fn rasterize(&self, input: &RasterInput) -> Result<RasterBuffers, DrError>;
}

/// The faster rasteriser here: the GPU one on a hardware adapter, else the CPU one (on a
/// software adapter such as lavapipe the CPU rasteriser is 1.4–5× faster, see
/// `crates/dr/BENCHMARKS.md`). Returns the choice and its name for reports.
pub fn best_available() -> (Box<dyn Rasterizer + Send + Sync>, String) {
    match crate::gpu::GpuContext::new() {
        Ok(ctx) if ctx.adapter_info.device_type != wgpu::DeviceType::Cpu => {
            let name = format!("GPU ({})", ctx.adapter_info.name);
            match GpuRasterizer::with_context(std::sync::Arc::new(ctx)) {
                Ok(g) => (Box::new(g), name),
                Err(_) => (Box::new(CpuRasterizer::default()), "CPU".into()),
            }
        }
        Ok(ctx) => (
            Box::new(CpuRasterizer::default()),
            format!("CPU (the adapter {} is software)", ctx.adapter_info.name),
        ),
        Err(_) => (
            Box::new(CpuRasterizer::default()),
            "CPU (no GPU adapter)".into(),
        ),
    }
}
