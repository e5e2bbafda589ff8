//! Shared by the CPU rasteriser tests: one rasterisation of a mesh with the reference rasteriser.

use bodykit_dr::{CpuRasterizer, RasterBuffers, RasterInput, Rasterizer};
use glam::Vec3;

/// Rasterises `verts` (pixel x, y and depth) and `faces` on a `width × height` image.
pub fn raster(verts: &[Vec3], faces: &[[u32; 3]], width: u32, height: u32) -> RasterBuffers {
    CpuRasterizer::default()
        .rasterize(&RasterInput {
            verts,
            faces,
            width,
            height,
        })
        .unwrap()
}
