//! Many bodies at once, in f32 or f64, LBS or DQBS.
//!
//! Skeletons come first, per body in f64 and in parallel, with the joints J(β) from the regressor
//! pre-applied to T̄ and 𝒮. The mesh is then cut into chunks of `CHUNK` vertices, one rayon task
//! each: a task forms its chunk's rest meshes T̄ + [𝒮 | 𝒫] · [β; R(θ) − R(θ*)] for a block of
//! bodies as one GEMM (faer), and skins them over each vertex's sparse influences while they are
//! still in cache; LBS runs across bodies, 8 per SIMD group, since all bodies share a
//! vertex's influences. So the blend shapes are read from memory once per call, and nothing is
//! allocated per vertex or per body block.
//!
//! Parameters come as (B, …) row-major arrays, the layout of numpy, AMASS files and
//! [`Params`](crate::Params), rather than as B [`BodyParams`](crate::BodyParams): a batch
//! then costs no per-body allocation or copy.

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
    /// Bodies in groups of [`LANES`] (the last one padded with zeros): element e of [R | t]
    /// (row-major 3×4) of joint k, body `LANES·g + l` at `[((g·K + k)·12 + e)·LANES + l]`, so
    /// the LBS kernel blends a vertex's influences for a whole group with contiguous loads.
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
                let mut g = vec![T::zero_impl(); 12 * k * b.next_multiple_of(LANES)];
                for (i, rig) in rigs.iter().enumerate() {
                    for (j, a) in rel_affines(rig).iter().enumerate() {
                        for e in 0..12 {
                            let (r, c) = (e / 4, e % 4);
                            let x = if c < 3 {
                                a.matrix3.row(r)[c]
                            } else {
                                a.translation[r]
                            };
                            g[(((i / LANES) * k + j) * 12 + e) * LANES + i % LANES] =
                                T::from_f64(x);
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
        let mut trans_t = vec![T::zero_impl(); 3 * b.next_multiple_of(LANES)];
        for (i, t) in trans.chunks_exact(3).enumerate() {
            for d in 0..3 {
                trans_t[lane_index(i, d, 3)] = T::from_f64(t[d]);
            }
        }
        let task = Task {
            coef: &coef,
            transforms: &transforms,
            trans: &trans_t,
        };
        pieces.into_par_iter().enumerate().for_each_init(
            || {
                let bodies = BODIES.min(b);
                [bodies, bodies.next_multiple_of(LANES)]
                    .map(|w| vec![T::zero_impl(); 3 * CHUNK * w])
            },
            |[products, rest], (c, mut outs)| self.chunk(c, &task, products, rest, &mut outs),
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
    fn chunk(
        &self,
        c: usize,
        task: &Task<T>,
        products: &mut [T],
        rest: &mut [T],
        outs: &mut [&mut [T]],
    ) {
        let m = self.model;
        let (n, k) = (m.num_vertices(), m.num_joints());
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
            // products: (rows, nbody) column-major, the GEMM's efficient orientation at any
            // batch size (rows, not bodies, along its long dimension).
            let products = &mut products[..rows * nbody];
            faer::linalg::matmul::matmul(
                MatMut::from_column_major_slice_mut(products, rows, nbody),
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
            // rest: the same regrouped row-major, rows padded to whole body groups, so a vertex
            // coordinate's bodies are contiguous (a copy of 1/cols of the GEMM's work).
            let width = nbody.next_multiple_of(LANES);
            let rest = &mut rest[..rows * width];
            for (r, dst) in rest.chunks_exact_mut(width).enumerate() {
                for (i, d) in dst[..nbody].iter_mut().enumerate() {
                    *d = products[i * rows + r];
                }
            }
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
                    num_joints: k,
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
                                o[d] = q[d] + task.trans[lane_index(body, d, 3)];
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
    /// Translations, coordinate c of body i at [`lane_index`]`(i, c, 3)`.
    trans: &'a [T],
}

/// Index of item `c` (of `items` per body) of body `i` when bodies are stored in groups of
/// [`LANES`], lanes innermost.
#[inline(always)]
fn lane_index(i: usize, c: usize, items: usize) -> usize {
    ((i / LANES) * items + c) * LANES + i % LANES
}

/// One chunk's blend-shape offsets for one block of bodies.
#[derive(Clone, Copy)]
struct Block<'a, T> {
    /// T̄ of the chunk, coordinate-major.
    template: &'a [T],
    /// 𝒮β + 𝒫f, (3·len, nbody) row-major with rows padded to a multiple of [`LANES`], rows as
    /// in `template`.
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
        let width = self.rest.len() / (3 * self.len);
        [0, 1, 2]
            .map(|c| self.template[c * self.len + v] + self.rest[(c * self.len + v) * width + i])
    }
}

/// LBS of one chunk for a block of bodies: per vertex, the blended matrix Σ_s w_s G'_{j_s}
/// over its influence slots, applied to the rest position, for [`LANES`] bodies per SIMD
/// group (lanes past the last body are computed and dropped).
struct LbsChunk<'a, 'b, 'c, T> {
    /// Per vertex `slots` (joint, weight) pairs, vertex-major.
    joints: &'a [u32],
    weights: &'a [T],
    /// G'_k of all bodies, as in [`Transforms::Lbs`].
    g: &'a [T],
    num_joints: usize,
    block: Block<'a, T>,
    /// Posed vertices of each body, (len, 3).
    outs: &'b mut [&'c mut [T]],
}

impl<T: Real> WithSimd for LbsChunk<'_, '_, '_, T> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(mut self, _: S) {
        // Body group outermost: its transforms (12K·LANES values) stay in L1 over the chunk.
        for i in (0..self.outs.len()).step_by(LANES) {
            for v in 0..self.block.len {
                self.skin(v, i);
            }
        }
    }
}

impl<T: Real> LbsChunk<'_, '_, '_, T> {
    /// Skins vertex `v` of the block's bodies `i..i + LANES`.
    #[inline(always)]
    fn skin(&mut self, v: usize, i: usize) {
        let Block {
            template,
            rest,
            len,
            first,
            trans,
        } = self.block;
        let width = rest.len() / (3 * len);
        let slots = self.joints.len() / len;
        let group = (first + i) / LANES;
        let g = &self.g[group * self.num_joints * 12 * LANES..][..self.num_joints * 12 * LANES];
        let mut m = [[T::zero_impl(); LANES]; 12];
        for (&j, &w) in self.joints[slots * v..][..slots]
            .iter()
            .zip(&self.weights[slots * v..][..slots])
        {
            let gj = &g[12 * LANES * j as usize..][..12 * LANES];
            for (me, ge) in m.iter_mut().zip(gj.chunks_exact(LANES)) {
                for l in 0..LANES {
                    me[l] = w.mul_add(ge[l], me[l]);
                }
            }
        }
        // Closures would not inherit the SIMD target features here, so plain loops.
        let t = &trans[group * 3 * LANES..][..3 * LANES];
        let mut o = [[T::zero_impl(); LANES]; 3];
        for (r, or) in o.iter_mut().enumerate() {
            let mt = &m[4 * r + 3];
            for l in 0..LANES {
                or[l] = t[r * LANES + l] + mt[l];
            }
            for c in 0..3 {
                let row = &rest[(c * len + v) * width + i..][..LANES];
                let (t0, mc) = (template[c * len + v], &m[4 * r + c]);
                for l in 0..LANES {
                    or[l] = mc[l].mul_add(row[l] + t0, or[l]);
                }
            }
        }
        let valid = LANES.min(self.outs.len() - i);
        for (l, out) in self.outs[i..i + valid].iter_mut().enumerate() {
            let dst = &mut out[3 * v..3 * v + 3];
            for r in 0..3 {
                dst[r] = o[r][l];
            }
        }
    }
}
