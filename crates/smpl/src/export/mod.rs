//! Writing bodies to files: OBJ and binary PLY for single meshes, glTF 2.0 / GLB for a
//! skinned, animated subject (rest mesh, skeleton, pose correctives as sparse morph targets),
//! turned +Y up from the motion's world; [`write_params`] picks among them for a parameter file.
//!
//! Every writer is atomic (a temporary file beside the target, then a rename) and checks its
//! input first: bad indices or non-finite values are errors, never panics or partial files.

mod accessors;
mod error;
mod glb;
pub mod gltf;
mod motion;
pub mod obj;
pub mod params_file;
pub mod ply;
pub mod pose_targets;
pub mod skin;
pub mod up;

pub use error::ExportError;
pub use gltf::{GltfDocument, GltfOptions};
pub use motion::Motion;
pub use params_file::{write_params, Exported, ParamsExport};
pub use up::{Axis, Up};

use std::path::Path;

use glam::DVec3;

/// Checks that every face of a mesh with `num_vertices` vertices indexes an existing vertex.
fn check_faces(num_vertices: usize, faces: &[[u32; 3]]) -> Result<(), ExportError> {
    match faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&i| i as usize >= num_vertices))
    {
        Some((face, f)) => Err(ExportError::Input {
            field: "faces".into(),
            message: format!("face {face} = {f:?} indexes past the {num_vertices} vertices"),
        }),
        None => Ok(()),
    }
}

/// Checks that every vertex coordinate is finite (NaN/inf cannot be stored meaningfully).
fn check_vertices(vertices: &[DVec3]) -> Result<(), ExportError> {
    match vertices.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(ExportError::Input {
            field: "vertices".into(),
            message: format!("vertex {i} = {} is not finite", vertices[i]),
        }),
        None => Ok(()),
    }
}

/// Writes one static mesh (posed or rest) in the format named by the extension of `path`:
/// `.obj`, `.ply`, `.glb` or `.gltf` (the latter with a `.bin` beside it).
pub fn write_mesh(path: &Path, vertices: &[DVec3], faces: &[[u32; 3]]) -> Result<(), ExportError> {
    match extension(path).as_str() {
        "obj" => obj::write(path, vertices, faces),
        "ply" => ply::write(path, vertices, faces),
        "glb" | "gltf" => GltfDocument::static_mesh(vertices, faces, Axis::Y)?.write(path),
        _ => Err(ExportError::UnknownFormat(path.to_path_buf())),
    }
}

/// Lower-case file extension of `path` ("" when there is none).
fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}
