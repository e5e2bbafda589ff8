//! Many bodies at once, in f32 or f64. Both linear stages are real GEMMs (faer):
//! rest meshes [𝒮 | 𝒫] · [β; R(θ) − R(θ*)] for a block of bodies, and the LBS blend of the
//! joint transforms 𝒲 · G'; then one vectorisable pass applies the blended 3×4 matrices.
//! Rows are stored coordinate-major (x of all vertices, then y, then z) so that pass runs over
//! contiguous arrays. Skeletons (K joints) are computed per body in f64, in parallel.

use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

use crate::dqbs;
use crate::error::SmplError;
use crate::forward::{rel_affines, rel_dual_quats, Skinning};
use crate::influences::Influences;
use crate::kinematics::Rig;
use crate::model::{check_finite, Model};
use crate::real::Real;

/// Bodies per GEMM block: large enough for GEMM efficiency, small enough to stay in cache.
const BLOCK: usize = 64;

/// A model laid out for batched evaluation in scalar type `T`.
#[derive(Debug, Clone)]
pub struct BatchModel<'a, T> {
    model: &'a Model,
    /// T̄ coordinate-major, 3N.
    template: Vec<T>,
    /// [𝒮 | 𝒫], (3N, nb + npf) column-major, rows coordinate-major.
    blend: Vec<T>,
    /// 𝒲, (N, K) column-major.
    weights: Vec<T>,
    /// 𝒲 sparse, for DQBS.
    influences: Influences<T>,
}

/// Posed vertices and joints of B bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchOutput<T> {
    /// (B, N, 3) row-major.
    pub vertices: Vec<T>,
    /// (B, K, 3) row-major.
    pub joints: Vec<T>,
}

impl<'a, T: Real> BatchModel<'a, T> {
    /// Converts and re-lays-out the model's matrices (done once, reused for every batch).
    pub fn new(model: &'a Model) -> Self {
        let n = model.num_vertices();
        let k = model.num_joints();
        let nb = model.num_betas;
        let npf = model.num_pose_features();
        let rows = 3 * n;
        let row_of = |r: usize| (r % 3) * n + r / 3; // vertex-major row 3v+c -> coordinate-major
        let mut template = vec![T::zero_impl(); rows];
        for (r, &x) in model.v_template.as_flattened().iter().enumerate() {
            template[row_of(r)] = T::from_f64(x);
        }
        let cols = nb + npf;
        let mut blend = vec![T::zero_impl(); rows * cols];
        for r in 0..rows {
            let dst = row_of(r);
            for b in 0..nb {
                blend[b * rows + dst] = T::from_f64(model.shapedirs[r * nb + b]);
            }
            for p in 0..npf {
                blend[(nb + p) * rows + dst] = T::from_f64(model.posedirs[r * npf + p]);
            }
        }
        let mut weights = vec![T::zero_impl(); n * k];
        for v in 0..n {
            for j in 0..k {
                weights[j * n + v] = T::from_f64(model.weights[v * k + j]);
            }
        }
        BatchModel {
            model,
            template,
            blend,
            weights,
            influences: Influences::from_dense(&model.weights, k),
        }
    }

    /// Poses B bodies: `betas` (B, nbu) row-major with nbu ≤ num_betas, `poses` (B, 3K), `trans` (B, 3).
    pub fn forward(
        &self,
        betas: &[f64],
        num_betas: usize,
        poses: &[f64],
        trans: &[f64],
        skinning: Skinning,
    ) -> Result<BatchOutput<T>, SmplError> {
        let m = self.model;
        let (n, k) = (m.num_vertices(), m.num_joints());
        let b = trans.len() / 3;
        self.check(betas, num_betas, poses, trans, b)?;
        let mut vertices = vec![T::zero_impl(); b * 3 * n];
        let mut joints = vec![T::zero_impl(); b * 3 * k];
        let mut rest = vec![T::zero_impl(); BLOCK.min(b) * 3 * n];
        let mut blended = vec![T::zero_impl(); BLOCK.min(b) * 12 * n];
        for start in (0..b).step_by(BLOCK) {
            let c = BLOCK.min(b - start);
            let rigs: Vec<Rig> = (start..start + c)
                .into_par_iter()
                .map(|i| {
                    let beta = &betas[i * num_betas..(i + 1) * num_betas];
                    Rig::new(m, m.rest_joints(beta), &poses[i * 3 * k..(i + 1) * 3 * k])
                })
                .collect();
            for (i, rig) in rigs.iter().enumerate() {
                for (j, p) in rig.world_trans.iter().enumerate() {
                    for d in 0..3 {
                        joints[((start + i) * k + j) * 3 + d] =
                            T::from_f64(p[d] + trans[(start + i) * 3 + d]);
                    }
                }
            }
            let rest = &mut rest[..c * 3 * n];
            self.rest_meshes(
                &rigs,
                &betas[start * num_betas..(start + c) * num_betas],
                num_betas,
                rest,
            );
            let out = &mut vertices[start * 3 * n..(start + c) * 3 * n];
            let tr = &trans[start * 3..(start + c) * 3];
            match skinning {
                Skinning::Lbs => self.lbs(&rigs, rest, &mut blended[..c * 12 * n], tr, out),
                Skinning::Dqbs => self.dqbs(&rigs, rest, tr, out),
            }
        }
        Ok(BatchOutput { vertices, joints })
    }

    fn check(
        &self,
        betas: &[f64],
        nbu: usize,
        poses: &[f64],
        trans: &[f64],
        b: usize,
    ) -> Result<(), SmplError> {
        let m = self.model;
        let k = m.num_joints();
        let shape = |key: &str, exp: String, found: String| {
            Err(SmplError::shape("parameters", key, exp, found))
        };
        if !trans.len().is_multiple_of(3) {
            return shape("trans", "(B, 3)".into(), format!("{} values", trans.len()));
        }
        if nbu > m.num_betas || betas.len() != b * nbu {
            return shape(
                "betas",
                format!("({b}, <= {})", m.num_betas),
                format!("{} values of width {nbu}", betas.len()),
            );
        }
        if poses.len() != b * 3 * k {
            return shape(
                "poses",
                format!("({b}, {})", 3 * k),
                format!("{} values", poses.len()),
            );
        }
        check_finite("parameters", "betas", betas.iter())?;
        check_finite("parameters", "poses", poses.iter())?;
        check_finite("parameters", "trans", trans.iter())
    }

    /// Coordinate-major rest meshes of a block: T̄ + [𝒮 | 𝒫][β; f], one GEMM.
    fn rest_meshes(&self, rigs: &[Rig], betas: &[f64], nbu: usize, rest: &mut [T]) {
        let m = self.model;
        let rows = 3 * m.num_vertices();
        let (nb, npf) = (m.num_betas, m.num_pose_features());
        let c = rigs.len();
        let mut coef = vec![T::zero_impl(); (nb + npf) * c];
        for (i, rig) in rigs.iter().enumerate() {
            let col = &mut coef[i * (nb + npf)..(i + 1) * (nb + npf)];
            for (dst, &x) in col[..nbu].iter_mut().zip(&betas[i * nbu..(i + 1) * nbu]) {
                *dst = T::from_f64(x);
            }
            for (dst, x) in col[nb..].iter_mut().zip(rig.pose_feature()) {
                *dst = T::from_f64(x);
            }
        }
        for col in rest.chunks_exact_mut(rows) {
            col.copy_from_slice(&self.template);
        }
        faer::linalg::matmul::matmul(
            MatMut::from_column_major_slice_mut(rest, rows, c),
            Accum::Add,
            MatRef::from_column_major_slice(&self.blend, rows, nb + npf),
            MatRef::from_column_major_slice(&coef, nb + npf, c),
            T::one_impl(),
            Par::rayon(0),
        );
    }

    /// LBS: blended (N, 12c) = 𝒲 · [G'], then per vertex [R|t]·p + trans.
    fn lbs(&self, rigs: &[Rig], rest: &[T], blended: &mut [T], trans: &[f64], out: &mut [T]) {
        let (n, k) = (self.model.num_vertices(), self.model.num_joints());
        let c = rigs.len();
        let mut g = vec![T::zero_impl(); k * 12 * c];
        for (i, rig) in rigs.iter().enumerate() {
            for (j, a) in rel_affines(rig).iter().enumerate() {
                for (e, &x) in a.iter().enumerate() {
                    g[(12 * i + e) * k + j] = T::from_f64(x);
                }
            }
        }
        faer::linalg::matmul::matmul(
            MatMut::from_column_major_slice_mut(blended, n, 12 * c),
            Accum::Replace,
            MatRef::from_column_major_slice(&self.weights, n, k),
            MatRef::from_column_major_slice(&g, k, 12 * c),
            T::one_impl(),
            Par::rayon(0),
        );
        out.par_chunks_mut(3 * n)
            .zip(rest.par_chunks(3 * n))
            .zip(blended.par_chunks(12 * n))
            .zip(trans.par_chunks(3))
            .for_each(|(((out, p), m), t)| {
                apply_blended(n, m, p, [t[0], t[1], t[2]].map(T::from_f64), out)
            });
    }

    /// DQBS per vertex over the sparse influences.
    fn dqbs(&self, rigs: &[Rig], rest: &[T], trans: &[f64], out: &mut [T]) {
        let n = self.model.num_vertices();
        out.par_chunks_mut(3 * n)
            .zip(rest.par_chunks(3 * n))
            .zip(rigs.par_iter())
            .zip(trans.par_chunks(3))
            .for_each(|(((out, p), rig), t)| {
                let dq: Vec<dqbs::DualQuat<T>> = rel_dual_quats(rig)
                    .iter()
                    .map(|q| q.map(T::from_f64))
                    .collect();
                for v in 0..n {
                    let q = dqbs::skin_vertex(
                        self.influences.of(v),
                        &dq,
                        [p[v], p[n + v], p[2 * n + v]],
                    );
                    for d in 0..3 {
                        out[3 * v + d] = q[d] + T::from_f64(t[d]);
                    }
                }
            });
    }
}

/// out[v] = M_v · p_v + t for coordinate-major p (3N) and column-major blended matrices M (N, 12).
fn apply_blended<T: Real>(n: usize, m: &[T], p: &[T], t: [T; 3], out: &mut [T]) {
    let (px, rest) = p.split_at(n);
    let (py, pz) = rest.split_at(n);
    let col = |e: usize| &m[e * n..(e + 1) * n];
    for (d, t) in t.into_iter().enumerate() {
        let (a, b, c, o) = (col(4 * d), col(4 * d + 1), col(4 * d + 2), col(4 * d + 3));
        for v in 0..n {
            out[3 * v + d] = a[v] * px[v] + b[v] * py[v] + c[v] * pz[v] + o[v] + t;
        }
    }
}
