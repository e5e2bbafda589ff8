//! Points are glam vectors (`DVec3` in f64); these are their flat views, x y z per point, for
//! the BLAS-style and file-format code that reads coordinates as one slice.

use glam::DVec3;

/// The coordinates of `points`, 3 per point (no copy: `DVec3` is three packed f64).
pub fn flat(points: &[DVec3]) -> &[f64] {
    bytemuck::cast_slice(points)
}

/// Mutable [`flat`].
pub fn flat_mut(points: &mut [DVec3]) -> &mut [f64] {
    bytemuck::cast_slice_mut(points)
}

/// Points from flat coordinates, 3 per point (a trailing partial point is dropped).
pub fn from_flat(coords: &[f64]) -> Vec<DVec3> {
    coords.chunks_exact(3).map(DVec3::from_slice).collect()
}
