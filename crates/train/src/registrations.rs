//! Registrations: meshes in one template's topology (thesis Sec 5.4), each tagged with the
//! subject it shows, the training data of pose and shape training. On disk (the `REG` argument of
//! `bodykit train`): a folder of OBJ/PLY files, one subfolder per subject, or an `.npz` with
//! `vertices` (R, N, 3) in metres and `subject` (R,) integer ids.

use std::path::{Path, PathBuf};

use bodykit_io::npz::Compression;
use bodykit_smpl::points::{flat, from_flat};
use glam::DVec3;

use crate::error::{Result, TrainError};

/// `R` registered meshes of `N` vertices each, in metres, with a subject id per mesh.
#[derive(Debug, Clone)]
pub struct Registrations {
    /// Vertex positions, one `Vec` of `N` points per registration.
    pub vertices: Vec<Vec<DVec3>>,
    /// The subject of each registration (same length as `vertices`).
    pub subject: Vec<u32>,
    /// The file or folder they came from, named in errors.
    pub source: PathBuf,
}

impl Registrations {
    /// Checks that every mesh has `num_vertices` finite vertices and every mesh has a subject.
    pub fn new(
        vertices: Vec<Vec<DVec3>>,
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
            if let Some(v) = mesh.iter().position(|p| !p.is_finite()) {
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

    /// The indices of the registrations of `subject`, in order.
    pub fn of_subject(&self, subject: u32) -> Vec<usize> {
        (0..self.len())
            .filter(|&r| self.subject[r] == subject)
            .collect()
    }

    /// Errors unless there are more than `components` subjects (PCA of `S` shapes gives at most
    /// `S − 1` directions), naming the source.
    pub fn require_subjects(&self, components: usize) -> Result<()> {
        let s = self.subjects().len();
        if s <= components {
            return Err(TrainError::malformed(
                &self.source,
                None,
                format!("{s} subjects cannot give {components} shape components (need more subjects than components)"),
            ));
        }
        Ok(())
    }

    /// Fails unless there are registrations and every one has `n` vertices (the model's).
    pub fn require_vertices(&self, n: usize) -> Result<()> {
        if self.is_empty() {
            return Err(TrainError::malformed(
                &self.source,
                None,
                "no registrations",
            ));
        }
        match self.vertices.iter().position(|m| m.len() != n) {
            Some(r) => Err(TrainError::malformed(
                &self.source,
                None,
                format!(
                    "registration {r} has {} vertices, the model has {n}",
                    self.vertices[r].len()
                ),
            )),
            None => Ok(()),
        }
    }

    /// Loads `path`: an `.npz` file, or a folder of meshes (see [`Registrations::load_folder`]).
    /// Every mesh must have `num_vertices` finite vertices.
    pub fn load(path: &Path, num_vertices: usize) -> Result<Self> {
        if path.is_dir() {
            Self::load_folder(path, num_vertices)
        } else {
            Self::load_npz(path, num_vertices)
        }
    }

    /// Loads a folder: each subfolder is a subject and holds its `.obj`/`.ply` registrations
    /// (a mesh directly in the folder is a subject of its own, named by its file stem). Subject
    /// ids number the names in sorted order from 0, and a subject's meshes are read in sorted
    /// order, so the same folder always gives the same registrations.
    pub fn load_folder(dir: &Path, num_vertices: usize) -> Result<Self> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| TrainError::Io { path, source }
        };
        let is_mesh = |p: &Path| {
            p.extension().is_some_and(|e| {
                let e = e.to_string_lossy().to_ascii_lowercase();
                e == "obj" || e == "ply"
            })
        };
        let sorted = |dir: &Path| -> Result<Vec<PathBuf>> {
            let mut paths = std::fs::read_dir(dir)
                .map_err(io(dir))?
                .map(|e| e.map(|e| e.path()))
                .collect::<std::io::Result<Vec<_>>>()
                .map_err(io(dir))?;
            paths.sort();
            Ok(paths)
        };
        // (subject name, mesh files)
        let mut subjects: Vec<(String, Vec<PathBuf>)> = Vec::new();
        for path in sorted(dir)? {
            let name = |p: &Path, stem: bool| {
                let s = if stem { p.file_stem() } else { p.file_name() };
                s.map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            };
            if path.is_dir() {
                let files: Vec<PathBuf> =
                    sorted(&path)?.into_iter().filter(|p| is_mesh(p)).collect();
                if !files.is_empty() {
                    subjects.push((name(&path, false), files));
                }
            } else if is_mesh(&path) {
                subjects.push((name(&path, true), vec![path]));
            }
        }
        subjects.sort_by(|a, b| a.0.cmp(&b.0));
        if subjects.is_empty() {
            return Err(TrainError::malformed(
                dir,
                None,
                "no .obj or .ply registrations in the folder or its subfolders",
            ));
        }
        let (mut vertices, mut subject) = (Vec::new(), Vec::new());
        for (id, (_, files)) in subjects.iter().enumerate() {
            for file in files {
                let mesh = crate::mesh_file::read_vertices(file)?;
                check_mesh(file, None, &mesh, num_vertices)?;
                vertices.push(mesh);
                subject.push(id as u32);
            }
        }
        Self::new(vertices, subject, num_vertices, dir)
    }

    /// Loads an `.npz` with `vertices` (R, N, 3) and `subject` (R,) non-negative integers.
    pub fn load_npz(path: &Path, num_vertices: usize) -> Result<Self> {
        let bad = |what: String| TrainError::malformed(path, None, what);
        let fields = bodykit_io::npz::read_npz(path).map_err(|e| bad(e.to_string()))?;
        let file = path.display().to_string();
        let array = |key: &str| bodykit_io::npz::expect_array(&fields, &file, key);
        let (verts, ids) = (array("vertices")?, array("subject")?);
        let [r, n, 3] = verts.shape[..] else {
            return Err(bad(format!(
                "`vertices` should be (R, N, 3), found {}",
                verts.shape_str()
            )));
        };
        if ids.shape != [r] {
            return Err(bad(format!(
                "`subject` should be ({r},) for {r} registrations, found {}",
                ids.shape_str()
            )));
        }
        let subject = ids
            .data
            .iter()
            .enumerate()
            .map(|(i, &s)| {
                if s >= 0.0 && s <= u32::MAX as f64 && s.fract() == 0.0 {
                    Ok(s as u32)
                } else {
                    Err(bad(format!(
                        "`subject[{i}]` is {s}, expected a non-negative integer"
                    )))
                }
            })
            .collect::<Result<Vec<u32>>>()?;
        let vertices: Vec<Vec<DVec3>> = (0..r)
            .map(|i| from_flat(&verts.data[3 * n * i..3 * n * (i + 1)]))
            .collect();
        for (i, mesh) in vertices.iter().enumerate() {
            check_mesh(path, Some(i), mesh, num_vertices)?;
        }
        Self::new(vertices, subject, num_vertices, path)
    }

    /// Writes the registrations as an `.npz` (`vertices` f64 (R, N, 3), `subject` i64 (R,)),
    /// atomically.
    pub fn save_npz(&self, path: &Path) -> Result<()> {
        let (r, n) = (
            self.len() as u64,
            self.vertices.first().map_or(0, Vec::len) as u64,
        );
        let subject: Vec<i64> = self.subject.iter().map(|&s| s as i64).collect();
        Ok(bodykit_io::npz::write_npz(
            path,
            Compression::Deflated,
            |npz| {
                let vertices: Vec<f64> = self
                    .vertices
                    .iter()
                    .flat_map(|m| flat(m))
                    .copied()
                    .collect();
                npz.array("vertices", &[r, n, 3], &vertices)?;
                npz.array("subject", &[r], &subject)
            },
        )?)
    }
}

/// Checks one mesh's vertex count and finiteness; errors name `file` (and the registration index
/// inside it, for an npz).
fn check_mesh(file: &Path, index: Option<usize>, mesh: &[DVec3], n: usize) -> Result<()> {
    let which = index
        .map(|i| format!("registration {i}: "))
        .unwrap_or_default();
    if mesh.len() != n {
        return Err(TrainError::malformed(
            file,
            None,
            format!("{which}{} vertices, the template has {n}", mesh.len()),
        ));
    }
    if let Some(v) = mesh.iter().position(|p| !p.is_finite()) {
        return Err(TrainError::malformed(
            file,
            None,
            format!("{which}vertex {v} is not finite"),
        ));
    }
    Ok(())
}
