//! Mipmapped textures: box-filtered mip chain, trilinear sampling as explicit taps (so the
//! derivative w.r.t. texel values is the tap weights, Sec 4.3's "future work"), and the mip chain
//! as a linear operator on the base texels.

use bodykit_autodiff::sparse::Csr;

use crate::image::Image;
use crate::DrError;

/// A texture and its mip levels (level 0 = the base image; each further level halves each side,
/// rounding down, by 2×2 box averages, down to 1×1).
#[derive(Clone, Debug)]
pub struct Texture {
    levels: Vec<Image>,
    /// First all-level texel index of each level (texels, not values).
    offsets: Vec<usize>,
}

/// Eight trilinear taps: all-level texel indices and weights (some weights may be zero).
pub type Taps = ([usize; 8], [f64; 8]);

impl Texture {
    /// Builds the mip chain of `base`; errors on an empty image or non-finite texels.
    pub fn new(base: Image) -> Result<Self, DrError> {
        if base.width == 0
            || base.height == 0
            || base.data.len() != base.width * base.height * base.channels
        {
            return Err(DrError::invalid(
                "texture",
                format!(
                    "{}x{}x{} texture with {} values",
                    base.width,
                    base.height,
                    base.channels,
                    base.data.len()
                ),
            ));
        }
        if let Some(i) = base.data.iter().position(|v| !v.is_finite()) {
            return Err(DrError::invalid(
                "texture",
                format!("value {i} is not finite"),
            ));
        }
        let mut levels = vec![base];
        while let Some(prev) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (w, h, c) = (
                (prev.width / 2).max(1),
                (prev.height / 2).max(1),
                prev.channels,
            );
            let mut next = Image::filled(w, h, c, 0.0);
            for y in 0..h {
                for x in 0..w {
                    for ch in 0..c {
                        let mut s = 0.0;
                        for (sx, sy) in box_sources(prev, x, y) {
                            s += prev.data[prev.index(sx, sy, ch)];
                        }
                        let i = next.index(x, y, ch);
                        next.data[i] = s / 4.0;
                    }
                }
            }
            levels.push(next);
        }
        let mut offsets = vec![0];
        for l in &levels {
            offsets.push(offsets.last().unwrap() + l.width * l.height);
        }
        Ok(Texture { levels, offsets })
    }

    /// The base image.
    pub fn base(&self) -> &Image {
        &self.levels[0]
    }

    /// Number of mip levels.
    pub fn num_levels(&self) -> usize {
        self.levels.len()
    }

    /// Channels per texel.
    pub fn channels(&self) -> usize {
        self.levels[0].channels
    }

    /// Total texels over all levels.
    pub fn num_texels_all_levels(&self) -> usize {
        *self.offsets.last().unwrap()
    }

    /// Trilinear taps at texture coordinate `uv` (OBJ/OpenGL convention: u right, v up, both in
    /// [0, 1]; u wraps, v clamps) and level of detail `lod` (log2 texels per pixel).
    pub fn taps(&self, uv: [f64; 2], lod: f64) -> Taps {
        let max = (self.levels.len() - 1) as f64;
        let lod = if lod.is_finite() {
            lod.clamp(0.0, max)
        } else {
            0.0
        };
        let l0 = lod.floor() as usize;
        let (l1, t) = ((l0 + 1).min(self.levels.len() - 1), lod - lod.floor());
        let mut idx = [0usize; 8];
        let mut wts = [0.0; 8];
        for (k, (level, lw)) in [(l0, 1.0 - t), (l1, t)].into_iter().enumerate() {
            let img = &self.levels[level];
            let x = uv[0] * img.width as f64 - 0.5;
            let y = (1.0 - uv[1]) * img.height as f64 - 0.5;
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let wrap = |i: f64| (i as i64).rem_euclid(img.width as i64) as usize;
            let clamp = |j: f64| (j.max(0.0) as usize).min(img.height - 1);
            let corners = [
                (x0, y0, (1.0 - fx) * (1.0 - fy)),
                (x0 + 1.0, y0, fx * (1.0 - fy)),
                (x0, y0 + 1.0, (1.0 - fx) * fy),
                (x0 + 1.0, y0 + 1.0, fx * fy),
            ];
            for (c, (cx, cy, w)) in corners.into_iter().enumerate() {
                idx[4 * k + c] = self.offsets[level] + clamp(cy) * img.width + wrap(cx);
                wts[4 * k + c] = lw * w;
            }
        }
        (idx, wts)
    }

    /// Value of channel `c` at all-level texel index `i`.
    fn texel(&self, i: usize, c: usize) -> f64 {
        let level = self.offsets.partition_point(|&o| o <= i) - 1;
        self.levels[level].data[(i - self.offsets[level]) * self.channels() + c]
    }

    /// Sampled colour for `taps` into `out` (length = channels).
    pub fn sample(&self, (idx, wts): &Taps, out: &mut [f64]) {
        for (c, o) in out.iter_mut().enumerate() {
            *o = idx
                .iter()
                .zip(wts)
                .filter(|(_, &w)| w != 0.0)
                .map(|(&i, w)| w * self.texel(i, c))
                .sum();
        }
    }

    /// The mip chain as a linear map from base values to all-level values (both channel
    /// fastest): the identity stacked on the products of the 2×2 box operators.
    pub fn mip_operator(&self) -> Result<Csr, DrError> {
        let c = self.channels();
        let mut blocks = vec![Csr::identity(self.levels[0].data.len())];
        for pair in self.levels.windows(2) {
            let (prev, next) = (&pair[0], &pair[1]);
            let mut trip = Vec::with_capacity(next.data.len() * 4);
            for y in 0..next.height {
                for x in 0..next.width {
                    for (sx, sy) in box_sources(prev, x, y) {
                        for ch in 0..c {
                            trip.push((next.index(x, y, ch), prev.index(sx, sy, ch), 0.25));
                        }
                    }
                }
            }
            let down = Csr::from_triplets(next.data.len(), prev.data.len(), &trip)?;
            let composed = down.matmul(blocks.last().unwrap())?;
            blocks.push(composed);
        }
        Ok(Csr::vstack(&blocks.iter().collect::<Vec<_>>())?)
    }
}

/// The four texels of `prev` averaged into texel `(x, y)` of the next level (clamped where a
/// side is already 1).
fn box_sources(prev: &Image, x: usize, y: usize) -> [(usize, usize); 4] {
    [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(dx, dy)| {
        (
            (2 * x + dx).min(prev.width - 1),
            (2 * y + dy).min(prev.height - 1),
        )
    })
}
