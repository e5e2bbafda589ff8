//! Registrations: meshes in one template's topology (thesis Sec 5.4), each tagged with the
//! subject it shows, the training data of pose and shape training.

use std::path::PathBuf;

use crate::error::{Result, TrainError};

/// `R` registered meshes of `N` vertices each, in metres, with a subject id per mesh.
#[derive(Debug, Clone)]
pub struct Registrations {
    /// Vertex positions, one `Vec` of `N` points per registration.
    pub vertices: Vec<Vec<[f64; 3]>>,
    /// The subject of each registration (same length as `vertices`).
    pub subject: Vec<u32>,
    /// The file or folder they came from, named in errors.
    pub source: PathBuf,
}

impl Registrations {
    /// Checks that every mesh has `num_vertices` finite vertices and every mesh has a subject.
    pub fn new(
        vertices: Vec<Vec<[f64; 3]>>,
        subject: Vec<u32>,
        num_vertices: usize,
        source: impl Into<PathBuf>,
    ) -> Result<Self> {
        let source = source.into();
        if subject.len() != vertices.len() {
            return Err(TrainError::malformed(
                &source,
                None,
                format!(
                    "`subject` has {} ids for {} registrations",
                    subject.len(),
                    vertices.len()
                ),
            ));
        }
        for (r, mesh) in vertices.iter().enumerate() {
            if mesh.len() != num_vertices {
                return Err(TrainError::malformed(
                    &source,
                    None,
                    format!(
                        "registration {r} has {} vertices, the template has {num_vertices}",
                        mesh.len()
                    ),
                ));
            }
            if let Some(v) = mesh.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
                return Err(TrainError::malformed(
                    &source,
                    None,
                    format!("registration {r}, vertex {v} is not finite"),
                ));
            }
        }
        Ok(Registrations {
            vertices,
            subject,
            source,
        })
    }

    /// Number of registrations `R`.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Whether there are no registrations.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// The distinct subject ids, ascending.
    pub fn subjects(&self) -> Vec<u32> {
        let mut ids = self.subject.clone();
        ids.sort_unstable();
        ids.dedup();
        ids
    }
}
