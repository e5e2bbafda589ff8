//! Area-weighted vertex normals and their Jacobian w.r.t. the vertices.
//!
//! `n_v = m_v / |m_v|` with `m_v = Σ_{f ∋ v} (v1 − v0) × (v2 − v0)`; a vertex without area
//! (isolated or only in degenerate faces) gets a zero normal and zero derivatives.

use bodykit_autodiff::sparse::Csr;

use crate::DrError;

/// Unit vertex normals plus what their derivative needs.
#[derive(Clone, Debug)]
pub struct VertexNormals {
    /// Unit normal per vertex (zero where undefined).
    pub normals: Vec<[f64; 3]>,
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

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Cross product `a × b`.
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn corners(v: &[[f64; 3]], face: &[u32; 3]) -> [[f64; 3]; 3] {
    face.map(|i| v[i as usize])
}

/// Vertex normals of the mesh `(v, faces)`.
pub fn vertex_normals(v: &[[f64; 3]], faces: &[[u32; 3]]) -> Result<VertexNormals, DrError> {
    check_faces(faces, v.len())?;
    let mut m = vec![[0.0f64; 3]; v.len()];
    for face in faces {
        let [a, b, c] = corners(v, face);
        let n = cross(sub(b, a), sub(c, a));
        for &i in face {
            for k in 0..3 {
                m[i as usize][k] += n[k];
            }
        }
    }
    let lengths: Vec<f64> = m.iter().map(|x| dot(*x, *x).sqrt()).collect();
    let normals = m
        .iter()
        .zip(&lengths)
        .map(|(x, &l)| if l > 0.0 { x.map(|c| c / l) } else { [0.0; 3] })
        .collect();
    Ok(VertexNormals { normals, lengths })
}

impl VertexNormals {
    /// Triplets `(v, 3k + d, ∂(g_v · n_v)/∂V_kd)` of the `N × 3N` matrix whose row `v` is the
    /// derivative of the scalar `g_v · n_v` w.r.t. all vertices: how a per-vertex quantity with
    /// gradient `g_v = ∂s_v/∂n_v` changes through the normals.
    pub fn pullback(
        &self,
        v: &[[f64; 3]],
        faces: &[[u32; 3]],
        g: &[[f64; 3]],
    ) -> Vec<(usize, usize, f64)> {
        // w_v = ∂(g·n)/∂m = (I − n nᵀ) g / |m|
        let w: Vec<[f64; 3]> = (0..v.len())
            .map(|i| {
                let (n, l) = (self.normals[i], self.lengths[i]);
                if l == 0.0 {
                    return [0.0; 3];
                }
                let gn = dot(g[i], n);
                std::array::from_fn(|k| (g[i][k] - gn * n[k]) / l)
            })
            .collect();
        let mut out = Vec::with_capacity(faces.len() * 27);
        for face in faces {
            let [a, b, c] = corners(v, face);
            let (e1, e2) = (sub(b, a), sub(c, a));
            for &row in face {
                let wr = w[row as usize];
                // w · (e1 × e2): ∂/∂b = e2 × w, ∂/∂c = w × e1, ∂/∂a = −(both)
                let db = cross(e2, wr);
                let dc = cross(wr, e1);
                let da = [-db[0] - dc[0], -db[1] - dc[1], -db[2] - dc[2]];
                for (&col, d) in face.iter().zip([da, db, dc]) {
                    for (k, &dk) in d.iter().enumerate() {
                        out.push((row as usize, 3 * col as usize + k, dk));
                    }
                }
            }
        }
        out
    }

    /// The full `3N × 3N` Jacobian `∂n/∂V` (row `3v + k` is normal component k of vertex v).
    pub fn jacobian(&self, v: &[[f64; 3]], faces: &[[u32; 3]]) -> Result<Csr, DrError> {
        let n = v.len();
        let mut trip = Vec::new();
        for k in 0..3 {
            let mut g = vec![[0.0; 3]; n];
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
