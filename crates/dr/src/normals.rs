//! Area-weighted vertex normals and their Jacobian w.r.t. the vertices.
//!
//! `n_v = m_v / |m_v|` with `m_v = Σ_{f ∋ v} (v1 − v0) × (v2 − v0)`; a vertex without area
//! (isolated or only in degenerate faces) gets a zero normal and zero derivatives.

use bodykit_autodiff::sparse::Csr;
use glam::DVec3;

use crate::DrError;

/// Unit vertex normals plus what their derivative needs.
#[derive(Clone, Debug)]
pub struct VertexNormals {
    /// Unit normal per vertex (zero where undefined).
    pub normals: Vec<DVec3>,
    /// `|m_v|` per vertex, the length of the summed face cross products.
    lengths: Vec<f64>,
}

/// Checks that every face index is below `num_vertices`.
pub fn check_faces(faces: &[[u32; 3]], num_vertices: usize) -> Result<(), DrError> {
    for (f, face) in faces.iter().enumerate() {
        if let Some(&bad) = face.iter().find(|&&i| i as usize >= num_vertices) {
            return Err(DrError::invalid(
                "faces",
                format!("face {f} references vertex {bad} but there are {num_vertices} vertices"),
            ));
        }
    }
    Ok(())
}

fn corners(v: &[DVec3], face: &[u32; 3]) -> [DVec3; 3] {
    face.map(|i| v[i as usize])
}

/// Vertex normals of the mesh `(v, faces)`.
pub fn vertex_normals(v: &[DVec3], faces: &[[u32; 3]]) -> Result<VertexNormals, DrError> {
    check_faces(faces, v.len())?;
    let mut m = vec![DVec3::ZERO; v.len()];
    for face in faces {
        let [a, b, c] = corners(v, face);
        let n = (b - a).cross(c - a);
        for &i in face {
            m[i as usize] += n;
        }
    }
    let lengths: Vec<f64> = m.iter().map(|x| x.length()).collect();
    let normals = m
        .iter()
        .zip(&lengths)
        .map(|(&x, &l)| if l > 0.0 { x / l } else { DVec3::ZERO })
        .collect();
    Ok(VertexNormals { normals, lengths })
}

impl VertexNormals {
    /// Triplets `(v, 3k + d, ∂(g_v · n_v)/∂V_kd)` of the `N × 3N` matrix whose row `v` is the
    /// derivative of the scalar `g_v · n_v` w.r.t. all vertices: how a per-vertex quantity with
    /// gradient `g_v = ∂s_v/∂n_v` changes through the normals.
    pub fn pullback(
        &self,
        v: &[DVec3],
        faces: &[[u32; 3]],
        g: &[DVec3],
    ) -> Vec<(usize, usize, f64)> {
        // w_v = ∂(g·n)/∂m = (I − n nᵀ) g / |m|
        let w: Vec<DVec3> = (0..v.len())
            .map(|i| {
                let (n, l) = (self.normals[i], self.lengths[i]);
                if l == 0.0 {
                    return DVec3::ZERO;
                }
                (g[i] - g[i].dot(n) * n) / l
            })
            .collect();
        let mut out = Vec::with_capacity(faces.len() * 27);
        for face in faces {
            let [a, b, c] = corners(v, face);
            let (e1, e2) = (b - a, c - a);
            for &row in face {
                let wr = w[row as usize];
                // w · (e1 × e2): ∂/∂b = e2 × w, ∂/∂c = w × e1, ∂/∂a = −(both)
                let db = e2.cross(wr);
                let dc = wr.cross(e1);
                let da = -db - dc;
                for (&col, d) in face.iter().zip([da, db, dc]) {
                    for k in 0..3 {
                        out.push((row as usize, 3 * col as usize + k, d[k]));
                    }
                }
            }
        }
        out
    }

    /// The full `3N × 3N` Jacobian `∂n/∂V` (row `3v + k` is normal component k of vertex v).
    pub fn jacobian(&self, v: &[DVec3], faces: &[[u32; 3]]) -> Result<Csr, DrError> {
        let n = v.len();
        let mut trip = Vec::new();
        for k in 0..3 {
            let mut g = vec![DVec3::ZERO; n];
            g.iter_mut().for_each(|x| x[k] = 1.0);
            trip.extend(
                self.pullback(v, faces, &g)
                    .into_iter()
                    .map(|(r, c, x)| (3 * r + k, c, x)),
            );
        }
        Ok(Csr::from_triplets(3 * n, 3 * n, &trip)?)
    }
}
