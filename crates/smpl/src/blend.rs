//! Rest-pose blend shapes T_P = T̄ + 𝒮β + 𝒫(R(θ) − R(θ*)) (eqs 5.6, 5.8, 5.9), as one GEMM
//! over many bodies, or as dot products for a few selected vertices.

use faer::{Accum, MatMut, MatRef, Par};
use glam::DVec3;

use crate::real::Real;

/// Borrowed or converted model matrices in the scalar type of the computation.
#[derive(Debug, Clone, Copy)]
pub struct BlendData<'a, T> {
    /// T̄ flattened, 3N.
    pub template: &'a [T],
    /// 𝒮, (3N, nb) row-major.
    pub shapedirs: &'a [T],
    /// 𝒫, (3N, npf) row-major.
    pub posedirs: &'a [T],
    /// nb, the columns of 𝒮 (shape coefficients the model has).
    pub num_betas: usize,
    /// npf = 9(K−1), the columns of 𝒫 (entries of R(θ) − R(θ*)).
    pub num_pose_features: usize,
}

impl<T: Real> BlendData<'_, T> {
    /// Rest meshes of `b` bodies: `out` (3N, b) column-major — each body's mesh contiguous.
    /// `betas` (nb, b) column-major (may have fewer than nb rows: missing ones are 0), `feats` (npf, b).
    pub fn rest_gemm(&self, betas: &[T], nbeta_used: usize, feats: &[T], out: &mut [T], par: Par) {
        let rows = self.template.len();
        let b = out.len() / rows.max(1);
        for col in out.chunks_exact_mut(rows) {
            col.copy_from_slice(self.template);
        }
        let mut dst = MatMut::from_column_major_slice_mut(out, rows, b);
        if nbeta_used > 0 {
            let s = MatRef::from_row_major_slice_with_stride(
                self.shapedirs,
                rows,
                nbeta_used,
                self.num_betas,
            );
            let beta = MatRef::from_column_major_slice(betas, nbeta_used, b);
            faer::linalg::matmul::matmul(dst.as_mut(), Accum::Add, s, beta, T::one_impl(), par);
        }
        if self.num_pose_features > 0 {
            let p = MatRef::from_row_major_slice(self.posedirs, rows, self.num_pose_features);
            let f = MatRef::from_column_major_slice(feats, self.num_pose_features, b);
            faer::linalg::matmul::matmul(dst, Accum::Add, p, f, T::one_impl(), par);
        }
    }
}

impl BlendData<'_, f64> {
    /// Rest position of one vertex `v` of one body.
    pub fn rest_vertex(&self, v: usize, betas: &[f64], feats: &[f64]) -> DVec3 {
        let coord = |c: usize| {
            let row = 3 * v + c;
            let s = &self.shapedirs[row * self.num_betas..][..betas.len()];
            let q = &self.posedirs[row * self.num_pose_features..][..self.num_pose_features];
            self.template[row] + dot(s, betas) + dot(q, feats)
        };
        DVec3::new(coord(0), coord(1), coord(2))
    }
}

/// Dot product with 8 independent partial sums: a single running sum is one long chain of
/// dependent multiply-adds, which for the 207 pose features is latency-bound and never
/// vectorised.
pub(crate) fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    let mut acc = [T::zero_impl(); 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail = ac
        .remainder()
        .iter()
        .zip(bc.remainder())
        .fold(T::zero_impl(), |s, (&x, &y)| s + x * y);
    for (x, y) in ac.zip(bc) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    acc.iter().fold(tail, |s, &v| s + v)
}
