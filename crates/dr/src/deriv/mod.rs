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
use crate::image::Image;
use crate::raster::{PixelClass, RasterBuffers};

/// Pixels per parallel task in the per-pixel loops.
const PAR_PIXELS: usize = 4096;

/// A pixel whose value moves with the corners of a triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingPixel {
    /// Row-major pixel index.
    pub pixel: u32,
    /// The face whose corners move it.
    pub face: u32,
    /// Barycentrics of `face` at the pixel (a background boundary pixel borrows those of the
    /// nearest foreground 4-neighbour).
    pub bary: [f32; 3],
}

/// `∂f/∂(u, v)` of the pixels that move with the geometry; all other pixels have zero gradient.
#[derive(Clone, Debug)]
pub struct ScreenGradient {
    /// Channels per pixel.
    pub channels: usize,
    /// Pixels in the image.
    pub num_pixels: usize,
    /// The moving pixels, ascending.
    pub moving: Vec<MovingPixel>,
    /// `∂f/∂u` per moving pixel and channel (`k * channels + c` for `moving[k]`).
    pub du: Vec<f64>,
    /// `∂f/∂v` per moving pixel and channel.
    pub dv: Vec<f64>,
}

impl ScreenGradient {
    /// Filters `image` with the thesis kernels chosen by `buf`'s pixel classes; background
    /// pixels that are not boundary pixels get zero gradient.
    pub fn new(image: &Image, buf: &RasterBuffers) -> Self {
        let (w, c) = (image.width, image.channels);
        let n = w * image.height;
        let moving_at = |p: usize| -> Option<MovingPixel> {
            let (face, bary) = match buf.class[p] {
                PixelClass::Background => return None,
                _ if buf.tri_id[p] != 0 => (buf.tri_id[p] - 1, buf.bary[p]),
                _ => {
                    let (i, j) = (p % w, p / w);
                    let nbrs = [
                        (i > 0).then(|| p - 1),
                        (i + 1 < w).then(|| p + 1),
                        (j > 0).then(|| p - w),
                        (j + 1 < image.height).then(|| p + w),
                    ];
                    let q = nbrs
                        .into_iter()
                        .flatten()
                        .filter(|&q| buf.tri_id[q] != 0)
                        .min_by(|&a, &b| buf.depth[a].total_cmp(&buf.depth[b]))?;
                    (buf.tri_id[q] - 1, buf.bary[q])
                }
            };
            Some(MovingPixel {
                pixel: p as u32,
                face,
                bary,
            })
        };
        let moving: Vec<MovingPixel> = (0..n)
            .into_par_iter()
            .with_min_len(PAR_PIXELS)
            .filter_map(moving_at)
            .collect();
        let mut du = vec![0.0; moving.len() * c];
        let mut dv = vec![0.0; moving.len() * c];
        du.par_chunks_mut(c)
            .zip(dv.par_chunks_mut(c))
            .zip(&moving)
            .with_min_len(PAR_PIXELS)
            .for_each(|((gu, gv), m)| {
                let p = m.pixel as usize;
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
            num_pixels: n,
            moving,
            du,
            dv,
        }
    }

    /// Corners of moving pixel `k`'s face sorted by vertex index, with their barycentric weights.
    fn corners(&self, faces: &[[u32; 3]], k: usize) -> [(usize, f64); 3] {
        let m = &self.moving[k];
        let f = faces[m.face as usize];
        let mut c = [0, 1, 2].map(|i| (f[i] as usize, m.bary[i] as f64));
        c.sort_unstable_by_key(|e| e.0);
        c
    }

    /// `∂f/∂V` through the projection (eq 4.1): rows `p * C + c`, columns `3v + d`; nine
    /// entries per moving pixel. Faces of rasterised pixels have three distinct vertices
    /// (zero-area triangles are not drawn).
    pub fn wrt_vertices(&self, faces: &[[u32; 3]], proj: &Projection) -> Csr {
        let c = self.channels;
        let pixels = self.moving.iter().map(|m| m.pixel);
        pixel_block_csr(
            self.num_pixels,
            c,
            pixels,
            3 * proj.uv.len(),
            9,
            |k, cols, vals| {
                let (gu, gv) = (&self.du[k * c..][..c], &self.dv[k * c..][..c]);
                for (slot, (v, b)) in self.corners(faces, k).into_iter().enumerate() {
                    let [du_dp, dv_dp] = &proj.duv_dp[v];
                    for d in 0..3 {
                        let (ju, jv) = (-b * du_dp[d], -b * dv_dp[d]);
                        for ch in 0..c {
                            let e = ch * 9 + 3 * slot + d;
                            cols[e] = 3 * v + d;
                            vals[e] = gu[ch] * ju + gv[ch] * jv;
                        }
                    }
                }
            },
        )
    }

    /// `∂f/∂camera` through the projection (eq 4.2): rows `p * C + c`, the 15 columns of
    /// [`crate::camera::CAMERA_PARAM_NAMES`]; `cam_jac[v]` holds `∂(u, v, z)/∂camera` of vertex `v`.
    pub fn wrt_camera(&self, faces: &[[u32; 3]], cam_jac: &[[[f64; NUM_CAMERA_PARAMS]; 3]]) -> Csr {
        let c = self.channels;
        let pixels = self.moving.iter().map(|m| m.pixel);
        let n = NUM_CAMERA_PARAMS;
        pixel_block_csr(self.num_pixels, c, pixels, n, n, |k, cols, vals| {
            cols.iter_mut().enumerate().for_each(|(i, x)| *x = i % n);
            vals.fill(0.0);
            for (v, b) in self.corners(faces, k) {
                let j = &cam_jac[v];
                for ch in 0..c {
                    let (gu, gv) = (self.du[k * c + ch], self.dv[k * c + ch]);
                    for (i, x) in vals[ch * n..(ch + 1) * n].iter_mut().enumerate() {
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
    let covered: Vec<u32> = (0..buf.len() as u32)
        .into_par_iter()
        .with_min_len(PAR_PIXELS)
        .filter(|&p| buf.tri_id[p as usize] != 0)
        .collect();
    let ncols = num_vertices * c;
    pixel_block_csr(
        buf.len(),
        c,
        covered.iter().copied(),
        ncols,
        3,
        |k, cols, vals| {
            let p = covered[k] as usize;
            let (f, b) = (faces[buf.tri_id[p] as usize - 1], buf.bary[p]);
            let mut corners = [0, 1, 2].map(|i| (f[i] as usize, b[i] as f64));
            corners.sort_unstable_by_key(|e| e.0);
            for ch in 0..c {
                let t = tex.map_or(1.0, |t| t[p * c + ch]);
                for (slot, &(v, w)) in corners.iter().enumerate() {
                    (cols[3 * ch + slot], vals[3 * ch + slot]) = (v * c + ch, t * w);
                }
            }
        },
    )
}

/// CSR with `num_pixels * channels` rows (`p * C + c`) where each listed pixel (ascending) has
/// `width` entries in each of its `C` rows and all other rows are empty; `fill(k, cols, vals)`
/// writes the `C × width` entries of the `k`-th listed pixel, channel-major. Parallel over pixels.
fn pixel_block_csr(
    num_pixels: usize,
    channels: usize,
    pixels: impl ExactSizeIterator<Item = u32>,
    ncols: usize,
    width: usize,
    fill: impl Fn(usize, &mut [usize], &mut [f64]) + Sync,
) -> Csr {
    let c = channels;
    let block = width * c;
    let listed = pixels.len();
    let mut indices = vec![0usize; listed * block];
    let mut values = vec![0.0; listed * block];
    indices
        .par_chunks_mut(block)
        .zip(values.par_chunks_mut(block))
        .enumerate()
        .with_min_len(PAR_PIXELS / 8)
        .for_each(|(k, (cols, vals))| fill(k, cols, vals));
    // Rows before the k-th listed pixel's start at offset k · block.
    let mut indptr = vec![0; num_pixels * c + 1];
    let mut next_row = 0;
    for (k, p) in pixels.enumerate() {
        let first = p as usize * c;
        indptr[next_row..=first].fill(k * block);
        for ch in 1..=c {
            indptr[first + ch] = k * block + ch * width;
        }
        next_row = first + c + 1;
    }
    if next_row <= num_pixels * c {
        indptr[next_row..].fill(listed * block);
    }
    Csr {
        nrows: num_pixels * c,
        ncols,
        indptr,
        indices,
        values,
    }
}
