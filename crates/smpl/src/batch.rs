//! Many bodies at once, in f32 or f64, LBS or DQBS.
//!
//! Skeletons come first, per body in f64 and in parallel, with the joints J(β) from the regressor
//! pre-applied to T̄ and 𝒮. The mesh is then cut into chunks of [`CHUNK`] vertices, one rayon task
//! each: a task forms its chunk's rest meshes T̄ + [𝒮 | 𝒫] · [β; R(θ) − R(θ*)] for a block of
//! bodies as one GEMM (faer), and skins them over each vertex's sparse influences while they are
//! still in cache. So the blend shapes are read from memory once per call, and nothing is
//! allocated per vertex or per body block.

use faer::traits::pulp::{Arch, Simd, WithSimd};
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

use crate::dqbs::{self, DualQuat};
use crate::error::SmplError;
use crate::forward::{rel_affines, rel_dual_quats, Skinning};
use crate::influences::Influences;
use crate::kinematics::{JointRegressor, Rig};
use crate::model::{check_finite, Model};
use crate::real::Real;

/// Vertices per task: the chunk's blend-shape rows (3·CHUNK × 217 f32 ≈ 330 KiB for SMPL) and
/// its rest meshes for a body block stay in L2.
const CHUNK: usize = 128;
/// Bodies per GEMM: wide enough for GEMM efficiency.
const BODIES: usize = 128;
/// Bodies per SIMD group of the LBS kernel (bodies share a vertex's influences, so the blend
/// runs across bodies with no gathers).
const LANES: usize = 8;

/// A model laid out for batched evaluation in scalar type `T`.
#[derive(Debug, Clone)]
pub struct BatchModel<'a, T> {
    model: &'a Model,
    /// T̄ chunk by chunk, coordinate-major within a chunk (x of its vertices, then y, then z).
    template: Vec<T>,
    /// [𝒮 | 𝒫] chunk by chunk: each chunk a (3·len, nb + npf) column-major block, rows as in
    /// `template`.
    blend: Vec<T>,
    /// The nonzero blend weights of each vertex, for DQBS.
    influences: Influences<T>,
    /// The same weights in `slots` fixed (joint, weight) slots per vertex, for LBS; empty
    /// slots have weight 0.
    slot_joints: Vec<u32>,
    slot_weights: Vec<T>,
    slots: usize,
    /// J(β) = 𝒥T̄ + (𝒥𝒮)β.
    joints: JointRegressor,
}

/// Posed vertices and joints of B bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchOutput<T> {
    /// (B, N, 3) row-major.
    pub vertices: Vec<T>,
    /// (B, K, 3) row-major.
    pub joints: Vec<T>,
}

/// Per-body joint transforms G'_k in the form the skinning needs.
enum Transforms<T> {
    /// Element e of [R | t] (row-major 3×4) of joint k, body i at `[(12k + e)·B + i]`: bodies
    /// are contiguous, so the LBS kernel blends a vertex's influences for [`LANES`] bodies at once.
    Lbs(Vec<T>),
    /// (B, K).
    Dqbs(Vec<DualQuat<T>>),
}

impl<'a, T: Real> BatchModel<'a, T> {
    /// Converts and re-lays-out the model's matrices (done once, reused for every batch).
    pub fn new(model: &'a Model) -> Self {
        let n = model.num_vertices();
        let (nb, npf) = (model.num_betas, model.num_pose_features());
        let cols = nb + npf;
        let mut template = vec![T::zero_impl(); 3 * n];
        let mut blend = vec![T::zero_impl(); 3 * n * cols];
        for v0 in (0..n).step_by(CHUNK) {
            let len = CHUNK.min(n - v0);
            let block = &mut blend[3 * v0 * cols..][..3 * len * cols];
            for v in 0..len {
                for c in 0..3 {
                    let (src, dst) = (3 * (v0 + v) + c, c * len + v);
                    template[3 * v0 + dst] = T::from_f64(model.v_template[v0 + v][c]);
                    for b in 0..nb {
                        block[b * 3 * len + dst] = T::from_f64(model.shapedirs[src * nb + b]);
                    }
                    for p in 0..npf {
                        block[(nb + p) * 3 * len + dst] =
                            T::from_f64(model.posedirs[src * npf + p]);
                    }
                }
            }
        }
        let influences = Influences::from_dense(&model.weights, model.num_joints());
        let slots = (0..n).map(|v| influences.of(v).len()).max().unwrap_or(0);
        let mut slot_joints = vec![0; slots * n];
        let mut slot_weights = vec![T::zero_impl(); slots * n];
        for v in 0..n {
            for (s, &(j, w)) in influences.of(v).iter().enumerate() {
                slot_joints[slots * v + s] = j;
                slot_weights[slots * v + s] = w;
            }
        }
        BatchModel {
            model,
            template,
            blend,
            influences,
            slot_joints,
            slot_weights,
            slots,
            joints: JointRegressor::new(model),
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
        let mut out = BatchOutput {
            vertices: Vec::new(),
            joints: Vec::new(),
        };
        self.forward_into(betas, num_betas, poses, trans, skinning, &mut out)?;
        Ok(out)
    }

    /// [`forward`](Self::forward) into `out`, whose buffers are resized and reused (no page
    /// faults on a repeated call of the same size).
    pub fn forward_into(
        &self,
        betas: &[f64],
        num_betas: usize,
        poses: &[f64],
        trans: &[f64],
        skinning: Skinning,
        out: &mut BatchOutput<T>,
    ) -> Result<(), SmplError> {
        let m = self.model;
        let (n, k) = (m.num_vertices(), m.num_joints());
        let b = trans.len() / 3;
        self.check(betas, num_betas, poses, trans, b)?;
        out.vertices.resize(b * 3 * n, T::zero_impl());
        out.joints.resize(b * 3 * k, T::zero_impl());
        if b == 0 || n == 0 {
            return Ok(());
        }
        let rigs: Vec<Rig> = (0..b)
            .into_par_iter()
            .map(|i| {
                let beta = &betas[i * num_betas..(i + 1) * num_betas];
                Rig::new(
                    m,
                    self.joints.joints(beta),
                    &poses[i * 3 * k..(i + 1) * 3 * k],
                )
            })
            .collect();
        for ((joints, rig), t) in out
            .joints
            .chunks_exact_mut(3 * k)
            .zip(&rigs)
            .zip(trans.chunks(3))
        {
            for (dst, p) in joints.chunks_exact_mut(3).zip(&rig.world_trans) {
                for d in 0..3 {
                    dst[d] = T::from_f64(p[d] + t[d]);
                }
            }
        }
        let coef = self.coefficients(&rigs, betas, num_betas);
        let transforms = match skinning {
            Skinning::Lbs => {
                let mut g = vec![T::zero_impl(); 12 * k * b];
                for (i, rig) in rigs.iter().enumerate() {
                    for (j, a) in rel_affines(rig).iter().enumerate() {
                        for (e, &x) in a.iter().enumerate() {
                            g[(12 * j + e) * b + i] = T::from_f64(x);
                        }
                    }
                }
                Transforms::Lbs(g)
            }
            Skinning::Dqbs => Transforms::Dqbs(
                rigs.par_iter()
                    .flat_map_iter(|rig| {
                        rel_dual_quats(rig).into_iter().map(|q| q.map(T::from_f64))
                    })
                    .collect(),
            ),
        };
        // pieces[c][i]: body i's vertices of chunk c, so each task owns its output disjointly.
        let mut pieces: Vec<Vec<&mut [T]>> = (0..n.div_ceil(CHUNK))
            .map(|_| Vec::with_capacity(b))
            .collect();
        for body in out.vertices.chunks_exact_mut(3 * n) {
            for (c, piece) in body.chunks_mut(3 * CHUNK).enumerate() {
                pieces[c].push(piece);
            }
        }
        let mut trans_t = vec![T::zero_impl(); 3 * b];
        for (i, t) in trans.chunks_exact(3).enumerate() {
            for d in 0..3 {
                trans_t[d * b + i] = T::from_f64(t[d]);
            }
        }
        let task = Task {
            coef: &coef,
            transforms: &transforms,
            trans: &trans_t,
        };
        pieces.into_par_iter().enumerate().for_each_init(
            || vec![T::zero_impl(); 3 * CHUNK * BODIES.min(b)],
            |rest, (c, mut outs)| self.chunk(c, &task, rest, &mut outs),
        );
        Ok(())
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

    /// Blend coefficients [β; R(θ) − R(θ*)] of every body, (nb + npf, B) column-major.
    fn coefficients(&self, rigs: &[Rig], betas: &[f64], nbu: usize) -> Vec<T> {
        let cols = self.model.num_betas + self.model.num_pose_features();
        let mut coef = vec![T::zero_impl(); cols * rigs.len()];
        coef.par_chunks_exact_mut(cols)
            .zip(rigs)
            .enumerate()
            .for_each(|(i, (col, rig))| {
                let (beta, feat) = col.split_at_mut(self.model.num_betas);
                for (dst, &x) in beta.iter_mut().zip(&betas[i * nbu..(i + 1) * nbu]) {
                    *dst = T::from_f64(x);
                }
                for (dst, x) in feat.iter_mut().zip(rig.pose_feature()) {
                    *dst = T::from_f64(x);
                }
            });
        coef
    }

    /// Rest meshes and skinning of vertex chunk `c` for all bodies, `BODIES` at a time.
    fn chunk(&self, c: usize, task: &Task<T>, rest: &mut [T], outs: &mut [&mut [T]]) {
        let m = self.model;
        let (n, k) = (m.num_vertices(), m.num_joints());
        let b = task.trans.len() / 3;
        let cols = m.num_betas + m.num_pose_features();
        let v0 = c * CHUNK;
        let len = CHUNK.min(n - v0);
        let rows = 3 * len;
        let blend = MatRef::from_column_major_slice(
            &self.blend[3 * v0 * cols..][..rows * cols],
            rows,
            cols,
        );
        let template = &self.template[3 * v0..][..rows];
        for (blk, outs) in outs.chunks_mut(BODIES).enumerate() {
            let first = blk * BODIES;
            let nbody = outs.len();
            // rest: (rows, nbody) row-major, so a vertex coordinate's bodies are contiguous.
            let rest = &mut rest[..rows * nbody];
            faer::linalg::matmul::matmul(
                MatMut::from_row_major_slice_mut(rest, rows, nbody),
                Accum::Replace,
                blend,
                MatRef::from_column_major_slice(
                    &task.coef[first * cols..][..cols * nbody],
                    cols,
                    nbody,
                ),
                T::one_impl(),
                Par::Seq,
            );
            let block = Block {
                template,
                rest,
                len,
                first,
                trans: task.trans,
            };
            match task.transforms {
                Transforms::Lbs(g) => Arch::new().dispatch(LbsChunk {
                    joints: &self.slot_joints[self.slots * v0..][..self.slots * len],
                    weights: &self.slot_weights[self.slots * v0..][..self.slots * len],
                    g,
                    block,
                    outs,
                }),
                Transforms::Dqbs(dq) => {
                    for (i, out) in outs.iter_mut().enumerate() {
                        let body = first + i;
                        let dq = &dq[body * k..(body + 1) * k];
                        for (v, o) in out.chunks_exact_mut(3).enumerate() {
                            let p = block.rest_position(v, i);
                            let q = dqbs::skin_vertex(self.influences.of(v0 + v), dq, p);
                            for d in 0..3 {
                                o[d] = q[d] + task.trans[d * b + body];
                            }
                        }
                    }
                }
            }
        }
    }
}

/// What every chunk task reads.
struct Task<'a, T> {
    coef: &'a [T],
    transforms: &'a Transforms<T>,
    /// Translations, (3, B): coordinate-major, bodies contiguous.
    trans: &'a [T],
}

/// One chunk's blend-shape offsets for one block of bodies.
#[derive(Clone, Copy)]
struct Block<'a, T> {
    /// T̄ of the chunk, coordinate-major.
    template: &'a [T],
    /// 𝒮β + 𝒫f, (3·len, nbody) row-major, rows as in `template`.
    rest: &'a [T],
    len: usize,
    /// Index of the block's first body.
    first: usize,
    trans: &'a [T],
}

impl<T: Real> Block<'_, T> {
    /// Rest position of vertex `v` of the block's body `i`.
    #[inline(always)]
    fn rest_position(&self, v: usize, i: usize) -> [T; 3] {
        let nbody = self.rest.len() / (3 * self.len);
        [0, 1, 2].map(|c| self.template[c * self.len + v] + self.rest[(c * self.len + v) * nbody + i])
    }
}

/// LBS of one chunk for a block of bodies: per vertex, the blended matrix Σ_s w_s G'_{j_s}
/// over its influence slots, applied to the rest position, for [`LANES`] bodies per SIMD
/// group (the leftover bodies one at a time).
struct LbsChunk<'a, 'b, 'c, T> {
    /// Per vertex `slots` (joint, weight) pairs, vertex-major.
    joints: &'a [u32],
    weights: &'a [T],
    /// G'_k of all bodies, as in [`Transforms::Lbs`].
    g: &'a [T],
    block: Block<'a, T>,
    /// Posed vertices of each body, (len, 3).
    outs: &'b mut [&'c mut [T]],
}

impl<T: Real> WithSimd for LbsChunk<'_, '_, '_, T> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(mut self, _: S) {
        let nbody = self.outs.len();
        let full = nbody - nbody % LANES;
        // Body group outermost: its transforms (12K·LANES values) stay in L1 over the chunk.
        for i in (0..full).step_by(LANES) {
            for v in 0..self.block.len {
                self.skin::<LANES>(v, i);
            }
        }
        for i in full..nbody {
            for v in 0..self.block.len {
                self.skin::<1>(v, i);
            }
        }
    }
}

impl<T: Real> LbsChunk<'_, '_, '_, T> {
    /// Skins vertex `v` of the block's bodies `i..i + W`.
    #[inline(always)]
    fn skin<const W: usize>(&mut self, v: usize, i: usize) {
        let Block {
            template,
            rest,
            len,
            first,
            trans,
        } = self.block;
        let b = trans.len() / 3;
        let nbody = self.outs.len();
        let slots = self.joints.len() / len;
        let mut m = [[T::zero_impl(); W]; 12];
        for (&j, &w) in self.joints[slots * v..][..slots]
            .iter()
            .zip(&self.weights[slots * v..][..slots])
        {
            let gj = &self.g[12 * j as usize * b + first + i..];
            for (e, me) in m.iter_mut().enumerate() {
                let ge = &gj[e * b..][..W];
                for l in 0..W {
                    me[l] = w.mul_add(ge[l], me[l]);
                }
            }
        }
        // Closures would not inherit the SIMD target features here, so plain loops.
        let mut o = [[T::zero_impl(); W]; 3];
        for (r, or) in o.iter_mut().enumerate() {
            let (t, mt) = (&trans[r * b + first + i..][..W], &m[4 * r + 3]);
            for l in 0..W {
                or[l] = t[l] + mt[l];
            }
            for c in 0..3 {
                let row = &rest[(c * len + v) * nbody + i..][..W];
                let (t0, mc) = (template[c * len + v], &m[4 * r + c]);
                for l in 0..W {
                    or[l] = mc[l].mul_add(row[l] + t0, or[l]);
                }
            }
        }
        for (l, out) in self.outs[i..i + W].iter_mut().enumerate() {
            let dst = &mut out[3 * v..3 * v + 3];
            for r in 0..3 {
                dst[r] = o[r][l];
            }
        }
    }
}
