//! Sparse per-vertex blend weights: the nonzero (joint, weight) pairs of each row of 𝒲.

use crate::real::Real;

/// CSR view of 𝒲: vertex `v` is influenced by `entries[offsets[v]..offsets[v+1]]`.
#[derive(Debug, Clone)]
pub struct Influences<T> {
    /// N + 1 row starts into `entries`, non-decreasing, from 0 to `entries.len()`.
    pub offsets: Vec<usize>,
    /// The nonzero (joint, weight) pairs of all rows, vertex by vertex.
    pub entries: Vec<(u32, T)>,
}

impl<T: Real> Influences<T> {
    /// Collects the nonzero weights of a dense (N, K) row-major matrix.
    pub fn from_dense(weights: &[f64], k: usize) -> Self {
        let mut offsets = Vec::with_capacity(weights.len() / k.max(1) + 1);
        let mut entries = Vec::new();
        offsets.push(0);
        for row in weights.chunks_exact(k) {
            for (j, &w) in row.iter().enumerate() {
                if w != 0.0 {
                    entries.push((j as u32, T::from_f64(w)));
                }
            }
            offsets.push(entries.len());
        }
        Influences { offsets, entries }
    }

    /// The (joint, weight) pairs of vertex `v`.
    #[inline]
    pub fn of(&self, v: usize) -> &[(u32, T)] {
        &self.entries[self.offsets[v]..self.offsets[v + 1]]
    }
}
