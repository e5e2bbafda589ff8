//! Derivatives of a rendered image (thesis Sec 4.4): `∂f/∂U` by image-space filtering, chained
//! to vertices (`∂f/∂V = ∂f/∂U ∂U/∂V`, eq 4.1) and camera (eq 4.2), plus `∂f/∂A` and
//! `∂f/∂texture` from the rasterised barycentrics.
//!
//! Moving corner `k` of the triangle under a pixel by `δ` changes the pixel like moving the pixel
//! by `−b_k δ` (exact for affine interpolation), so `∂f/∂U_k = −b_k ∇f`, with `∇f` from the
//! filters of [`RasterBuffers::derivative_kernels`]: ½[−1, 0, 1] inside a surface, one-sided
//! next to an occlusion boundary, zero between two, ½[−1, 0, 1] across a boundary pixel.

use bodykit_autodiff::sparse::Csr;
use rayon::prelude::*;

use crate::camera::{Projection, NUM_CAMERA_PARAMS};
use crate::image_ops::Image;
use crate::raster::{PixelClass, RasterBuffers};

/// No triangle moves this pixel.
const NO_OWNER: u32 = u32::MAX;

/// `∂f/∂(u, v)` of every pixel and the triangle whose corners carry it.
#[derive(Clone, Debug)]
pub struct ScreenGradient {
    /// Channels per pixel.
    pub channels: usize,
    /// Face whose corners move pixel `p` (`u32::MAX`: none, e.g. plain background).
    pub owner: Vec<u32>,
    /// Barycentrics of the owner face at `p` (a background boundary pixel borrows those of the
    /// nearest foreground 4-neighbour).
    pub bary: Vec<[f32; 3]>,
    /// `∂f/∂u` per pixel and channel (`p * channels + c`).
    pub du: Vec<f64>,
    /// `∂f/∂v` per pixel and channel.
    pub dv: Vec<f64>,
}

impl ScreenGradient {
    /// Filters `image` with the thesis kernels chosen by `buf`'s pixel classes; background
    /// pixels that are not boundary pixels get zero gradient.
    pub fn new(image: &Image, buf: &RasterBuffers) -> Self {
        let (w, c) = (image.width, image.channels);
        let n = w * image.height;
        let owner_of = |p: usize| -> (u32, [f32; 3]) {
            match buf.class[p] {
                PixelClass::Background => (NO_OWNER, [0.0; 3]),
                _ if buf.tri_id[p] != 0 => (buf.tri_id[p] - 1, buf.bary[p]),
                _ => {
                    let (i, j) = (p % w, p / w);
                    let nbrs = [
                        (i > 0).then(|| p - 1),
                        (i + 1 < w).then(|| p + 1),
                        (j > 0).then(|| p - w),
                        (j + 1 < image.height).then(|| p + w),
                    ];
                    nbrs.into_iter()
                        .flatten()
                        .filter(|&q| buf.tri_id[q] != 0)
                        .min_by(|&a, &b| buf.depth[a].total_cmp(&buf.depth[b]))
                        .map_or((NO_OWNER, [0.0; 3]), |q| (buf.tri_id[q] - 1, buf.bary[q]))
                }
            }
        };
        let (owner, bary): (Vec<u32>, Vec<[f32; 3]>) = (0..n).into_par_iter().map(owner_of).unzip();
        let mut du = vec![0.0; n * c];
        let mut dv = vec![0.0; n * c];
        du.par_chunks_mut(c)
            .zip(dv.par_chunks_mut(c))
            .enumerate()
            .for_each(|(p, (gu, gv))| {
                if owner[p] == NO_OWNER {
                    return;
                }
                let (kh, kv) = buf.derivative_kernels(p);
                let at = |q: usize, ch: usize| image.data[q * c + ch];
                for ch in 0..c {
                    let mut s = kh[1] as f64 * at(p, ch);
                    if kh[0] != 0.0 {
                        s += kh[0] as f64 * at(p - 1, ch);
                    }
                    if kh[2] != 0.0 {
                        s += kh[2] as f64 * at(p + 1, ch);
                    }
                    gu[ch] = s;
                    let mut s = kv[1] as f64 * at(p, ch);
                    if kv[0] != 0.0 {
                        s += kv[0] as f64 * at(p - w, ch);
                    }
                    if kv[2] != 0.0 {
                        s += kv[2] as f64 * at(p + w, ch);
                    }
                    gv[ch] = s;
                }
            });
        ScreenGradient {
            channels: c,
            owner,
            bary,
            du,
            dv,
        }
    }

    /// Pixels with an owner, in order.
    fn active(&self) -> Vec<u32> {
        (0..self.owner.len() as u32)
            .filter(|&p| self.owner[p as usize] != NO_OWNER)
            .collect()
    }

    /// CSR whose row `p * C + c` holds `width` entries for each active pixel `p` (none for
    /// the others); `fill(p, cols, vals)` writes one pixel's `C` rows (`cols` shared, `vals`
    /// `C × width`). Parallel over pixels.
    fn build(
        &self,
        ncols: usize,
        width: usize,
        fill: impl Fn(usize, &mut [usize], &mut [f64]) + Sync,
    ) -> Csr {
        let c = self.channels;
        let active = self.active();
        let block = width * c;
        let mut indices = vec![0usize; active.len() * block];
        let mut values = vec![0.0; active.len() * block];
        indices
            .par_chunks_mut(block)
            .zip(values.par_chunks_mut(block))
            .zip(&active)
            .for_each(|((ix, vs), &p)| {
                fill(p as usize, &mut ix[..width], vs);
                for ch in 1..c {
                    let (first, rest) = ix.split_at_mut(width * ch);
                    rest[..width].copy_from_slice(&first[..width]);
                }
            });
        let mut indptr = Vec::with_capacity(self.owner.len() * c + 1);
        indptr.push(0);
        let mut nnz = 0;
        for &o in &self.owner {
            let add = if o == NO_OWNER { 0 } else { width };
            for _ in 0..c {
                nnz += add;
                indptr.push(nnz);
            }
        }
        Csr {
            nrows: self.owner.len() * c,
            ncols,
            indptr,
            indices,
            values,
        }
    }

    /// Owner corners sorted by vertex index, with their barycentric weights.
    fn corners(&self, faces: &[[u32; 3]], p: usize) -> [(usize, f64); 3] {
        let f = faces[self.owner[p] as usize];
        let b = self.bary[p];
        let mut k = [
            (f[0] as usize, b[0] as f64),
            (f[1] as usize, b[1] as f64),
            (f[2] as usize, b[2] as f64),
        ];
        k.sort_unstable_by_key(|e| e.0);
        k
    }

    /// `∂f/∂V` through the projection (eq 4.1): rows `p * C + c`, columns `3v + d`; nine
    /// entries per moving pixel. Faces of rasterised pixels have three distinct vertices
    /// (zero-area triangles are not drawn).
    pub fn wrt_vertices(&self, faces: &[[u32; 3]], proj: &Projection) -> Csr {
        let c = self.channels;
        self.build(3 * proj.uv.len(), 9, |p, cols, vals| {
            let k = self.corners(faces, p);
            for (slot, &(v, b)) in k.iter().enumerate() {
                let j = &proj.duv_dp[v];
                for d in 0..3 {
                    cols[3 * slot + d] = 3 * v + d;
                    for ch in 0..c {
                        let (gu, gv) = (self.du[p * c + ch], self.dv[p * c + ch]);
                        vals[ch * 9 + 3 * slot + d] = -b * (gu * j[0][d] + gv * j[1][d]);
                    }
                }
            }
        })
    }

    /// `∂f/∂camera` through the projection (eq 4.2): rows `p * C + c`, the 15 columns of
    /// [`crate::camera::CAMERA_PARAM_NAMES`]; `cam_jac[v]` holds `∂(u, v, z)/∂camera` of vertex `v`.
    pub fn wrt_camera(&self, faces: &[[u32; 3]], cam_jac: &[[[f64; NUM_CAMERA_PARAMS]; 3]]) -> Csr {
        let c = self.channels;
        self.build(NUM_CAMERA_PARAMS, NUM_CAMERA_PARAMS, |p, cols, vals| {
            cols.iter_mut().enumerate().for_each(|(i, x)| *x = i);
            vals.fill(0.0);
            for (v, b) in self.corners(faces, p) {
                let j = &cam_jac[v];
                for ch in 0..c {
                    let (gu, gv) = (self.du[p * c + ch], self.dv[p * c + ch]);
                    for (i, x) in vals[ch * NUM_CAMERA_PARAMS..(ch + 1) * NUM_CAMERA_PARAMS]
                        .iter_mut()
                        .enumerate()
                    {
                        *x -= b * (gu * j[0][i] + gv * j[1][i]);
                    }
                }
            }
        })
    }
}

/// `∂f/∂A` for `f = T ⊙ Σ_k b_k A_k` (Sec 4.4.1): rows `p * C + c`, columns `v * C + c`, the
/// barycentric weight times the texture value `tex[p * C + c]` (1 without texture). Only
/// pixels showing geometry depend on `A`.
pub fn wrt_attributes(
    buf: &RasterBuffers,
    faces: &[[u32; 3]],
    channels: usize,
    num_vertices: usize,
    tex: Option<&[f64]>,
) -> Csr {
    let c = channels;
    let mut indptr = Vec::with_capacity(buf.len() * c + 1);
    indptr.push(0);
    let (mut indices, mut values) = (Vec::new(), Vec::new());
    for p in 0..buf.len() {
        if let Some(f) = buf.face(p) {
            let b = buf.bary[p];
            let mut k = [
                (faces[f][0], b[0]),
                (faces[f][1], b[1]),
                (faces[f][2], b[2]),
            ];
            k.sort_unstable_by_key(|e| e.0);
            for ch in 0..c {
                let t = tex.map_or(1.0, |t| t[p * c + ch]);
                for &(v, w) in &k {
                    indices.push(v as usize * c + ch);
                    values.push(t * w as f64);
                }
                indptr.push(indices.len());
            }
        } else {
            indptr.extend(std::iter::repeat_n(indices.len(), c));
        }
    }
    Csr {
        nrows: buf.len() * c,
        ncols: num_vertices * c,
        indptr,
        indices,
        values,
    }
}
