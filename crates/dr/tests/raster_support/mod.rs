//! Shared by the CPU rasteriser tests: one rasterisation of a mesh with the reference rasteriser.

use bodykit_dr::{CpuRasterizer, RasterBuffers, RasterInput, Rasterizer};

/// Rasterises `verts` (pixel x, y and depth) and `faces` on a `width × height` image.
pub fn raster(verts: &[[f32; 3]], faces: &[[u32; 3]], width: u32, height: u32) -> RasterBuffers {
    CpuRasterizer::default()
        .rasterize(&RasterInput {
            verts,
            faces,
            width,
            height,
        })
        .unwrap()
}
