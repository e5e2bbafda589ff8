//! Wavefront OBJ: `v x y z` lines (shortest round-trip decimal of each f64) and 1-based
//! triangle `f` lines.

use std::path::Path;

use glam::DVec3;

use super::{check_faces, check_vertices, ExportError};
use bodykit_io::atomic::write_with;

/// Writes a triangle mesh to `path` as OBJ, atomically.
pub fn write(path: &Path, vertices: &[DVec3], faces: &[[u32; 3]]) -> Result<(), ExportError> {
    check_vertices(vertices)?;
    check_faces(vertices.len(), faces)?;
    write_with(path, |out| {
        writeln!(
            out,
            "# bodykit: {} vertices, {} faces",
            vertices.len(),
            faces.len()
        )?;
        for DVec3 { x, y, z } in vertices {
            writeln!(out, "v {x} {y} {z}")?;
        }
        for [a, b, c] in faces {
            writeln!(out, "f {} {} {}", a + 1, b + 1, c + 1)?;
        }
        Ok(())
    })?;
    Ok(())
}
