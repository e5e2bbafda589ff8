//! Binary little-endian PLY: float32 vertex positions and `uchar`-counted `int` triangle lists,
//! the layout MeshLab, Blender and Open3D read.

use std::path::Path;

use glam::DVec3;

use super::{check_faces, check_vertices, ExportError};
use bodykit_io::atomic::write_with;

/// Writes a triangle mesh to `path` as binary PLY, atomically.
pub fn write(path: &Path, vertices: &[DVec3], faces: &[[u32; 3]]) -> Result<(), ExportError> {
    check_vertices(vertices)?;
    check_faces(vertices.len(), faces)?;
    if i32::try_from(vertices.len()).is_err() {
        return Err(ExportError::input(
            "vertices",
            format!("{} vertices do not fit PLY's int indices", vertices.len()),
        ));
    }
    write_with(path, |out| {
        write!(
            out,
            "ply\nformat binary_little_endian 1.0\ncomment bodykit\n\
             element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
             element face {}\nproperty list uchar int vertex_indices\nend_header\n",
            vertices.len(),
            faces.len()
        )?;
        for v in vertices {
            for x in [v.x, v.y, v.z] {
                out.write_all(&(x as f32).to_le_bytes())?;
            }
        }
        for face in faces {
            out.write_all(&[3u8])?;
            for &i in face {
                out.write_all(&(i as i32).to_le_bytes())?;
            }
        }
        Ok(())
    })?;
    Ok(())
}
