//! CPU reference rasteriser: f64 edge functions evaluated in a canonical vertex order (so faces sharing
//! an edge never both cover a pixel), top-left fill rule, perspective-correct barycentrics.
//!
//! Faces are binned into bands of rows that are rasterised in parallel, faces in input order within a
//! band (the earlier face wins depth ties). Each row of a face is scanned only over the span its edges
//! allow (found analytically, then every pixel tested exactly), and only the nearest face's
//! barycentrics are computed, once per pixel. Working memory is kept between calls, and the edge
//! table of the boundary pass while the faces stay the same.

use std::ops::Range;
use std::sync::Mutex;

use rayon::prelude::*;

use super::boundary::{classify_cpu, EdgeTable};
use super::{RasterBuffers, RasterInput, Rasterizer};
use crate::DrError;

/// Rows per parallel band.
const BAND_ROWS: usize = 16;

/// Edges whose screen-space dy is below this (pixels) do not bound a row's span: their root would be
/// too inexact to trust (they are still tested exactly per pixel).
const MIN_SPAN_SLOPE: f64 = 1e-6;

/// Per-call working memory kept between calls (fresh buffers of this size cost more in page
/// faults than the work done in them), and the edge table while the faces stay the same.
#[derive(Default)]
struct Scratch {
    /// The faces last rasterised and their edge table.
    edges: Option<(Vec<[u32; 3]>, EdgeTable)>,
    /// Per face its setup (None: degenerate or off-image).
    setups: Vec<Option<Setup>>,
    /// Per band of [`BAND_ROWS`] rows, the faces overlapping it in face order.
    bands: Vec<Vec<u32>>,
    /// Visible-edge marks of [`classify_cpu`].
    marks: Vec<[u32; 2]>,
}

/// Reference rasteriser on the CPU (see [`crate::raster`] for the conventions). Calls on one
/// rasteriser are serialised (they share its working memory).
#[derive(Default)]
pub struct CpuRasterizer {
    scratch: Mutex<Scratch>,
}

impl Rasterizer for CpuRasterizer {
    fn rasterize(&self, input: &RasterInput) -> Result<RasterBuffers, DrError> {
        input.validate()?;
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let Scratch {
            edges,
            setups,
            bands,
            marks,
        } = &mut *guard;
        let w = input.width as usize;
        setups.resize_with(input.faces.len(), || None);
        setups
            .par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(f, s)| *s = Setup::new(input, f));
        bin_by_band(setups, input.height as usize, bands);

        let mut buf = RasterBuffers::background(input.width, input.height);
        let setups = &*setups;
        buf.tri_id
            .par_chunks_mut(BAND_ROWS * w)
            .zip(buf.bary.par_chunks_mut(BAND_ROWS * w))
            .zip(buf.depth.par_chunks_mut(BAND_ROWS * w))
            .zip(&*bands)
            .enumerate()
            .for_each(|(band, (((tri, bary), depth), members))| {
                let j0 = (band * BAND_ROWS) as i32;
                let rows = j0..j0 + (tri.len() / w) as i32;
                // Nearest face per pixel: `tri` holds its index + 1 and `depth` its 1/z until the
                // final pass below.
                depth.fill(0.0);
                for &f in members {
                    let s = setups[f as usize]
                        .as_ref()
                        .expect("binned faces have setups");
                    s.scan(rows.clone(), |i, j, inv_z| {
                        let p = (j - j0) as usize * w + i as usize;
                        if inv_z > depth[p] {
                            depth[p] = inv_z;
                            tri[p] = f + 1;
                        }
                    });
                }
                for (p, ((t, b), d)) in tri.iter_mut().zip(bary).zip(depth).enumerate() {
                    if *t == 0 {
                        *d = f32::INFINITY;
                        continue;
                    }
                    let s = setups[*t as usize - 1]
                        .as_ref()
                        .expect("drawn faces have setups");
                    *b = s.barycentrics((p % w) as i32, j0 + (p / w) as i32);
                    *d = 1.0 / *d;
                }
            });
        if edges
            .as_ref()
            .is_none_or(|(f, _)| f.as_slice() != input.faces)
        {
            *edges = Some((input.faces.to_vec(), EdgeTable::new(input.faces)));
        }
        let table = &edges.as_ref().expect("just built").1;
        classify_cpu(&mut buf, input, table, marks);
        Ok(buf)
    }
}

/// Fills `bands` (one per [`BAND_ROWS`] rows of a `height`-row image) with the faces whose
/// setups' rows overlap it, in face order.
fn bin_by_band(setups: &[Option<Setup>], height: usize, bands: &mut Vec<Vec<u32>>) {
    bands.resize_with(height.div_ceil(BAND_ROWS), Vec::new);
    bands.truncate(height.div_ceil(BAND_ROWS));
    bands.iter_mut().for_each(Vec::clear);
    for (f, s) in setups.iter().enumerate() {
        let Some(s) = s else { continue };
        let (b0, b1) = (s.rows.0 as usize / BAND_ROWS, s.rows.1 as usize / BAND_ROWS);
        for band in &mut bands[b0..=b1] {
            band.push(f as u32);
        }
    }
}

/// One edge function E(x) = sign · ((b − a) × (x − a)), with (a, b) in canonical order.
struct Edge {
    a: [f64; 2],
    d: [f64; 2],
    sign: f64,
    /// Centres exactly on this edge are covered (top-left rule).
    top_left: bool,
}

impl Edge {
    /// Edge from `p` to `q` of a triangle with positive signed area (clockwise on a y-down screen).
    fn new(p: [f64; 2], q: [f64; 2]) -> Self {
        let top_left = (p[1] == q[1] && q[0] > p[0]) || q[1] < p[1];
        let canonical = (p[1], p[0]) < (q[1], q[0]);
        let (a, b, sign) = if canonical { (p, q, 1.0) } else { (q, p, -1.0) };
        Edge {
            a,
            d: [b[0] - a[0], b[1] - a[1]],
            sign,
            top_left,
        }
    }

    /// The row-constant part of [`Edge::eval`] at row `y`.
    fn row(&self, y: f64) -> f64 {
        self.d[0] * (y - self.a[1])
    }

    /// E at column `x` of the row whose [`Edge::row`] is `r` (the same arithmetic as [`Edge::eval`]).
    fn at(&self, r: f64, x: f64) -> f64 {
        self.sign * (r - self.d[1] * (x - self.a[0]))
    }

    fn eval(&self, x: [f64; 2]) -> f64 {
        self.at(self.row(x[1]), x[0])
    }

    fn covers(&self, e: f64) -> bool {
        e > 0.0 || (e == 0.0 && self.top_left)
    }
}

/// A non-degenerate face ready to sample, corners reordered to positive area.
struct Setup {
    /// Original corner index of each reordered corner.
    corner: [usize; 3],
    /// 1/z of each reordered corner divided by the doubled area: `1/z = Σ_k E_k · inv_z_area[k]`.
    inv_z_area: [f64; 3],
    /// Edge k is opposite reordered corner k.
    edges: [Edge; 3],
    /// Covered pixel range, clipped to the image (inclusive; empty when start > end).
    cols: (i32, i32),
    rows: (i32, i32),
}

impl Setup {
    fn new(input: &RasterInput, face: usize) -> Option<Self> {
        let f = input.faces[face];
        let v = f.map(|k| input.verts[k as usize]);
        let xy = v.map(|p| [p[0] as f64, p[1] as f64]);
        let area = Edge::new(xy[0], xy[1]).eval(xy[2]);
        if area == 0.0 {
            return None;
        }
        let corner = if area > 0.0 { [0, 1, 2] } else { [0, 2, 1] };
        let p = corner.map(|k| xy[k]);
        let edges = [
            Edge::new(p[1], p[2]),
            Edge::new(p[2], p[0]),
            Edge::new(p[0], p[1]),
        ];
        let range = |c: usize, n: u32| {
            let lo = p[0][c].min(p[1][c]).min(p[2][c]).ceil().max(0.0);
            let hi = p[0][c].max(p[1][c]).max(p[2][c]).floor();
            (lo.min(n as f64) as i32, hi.min(n as f64 - 1.0) as i32)
        };
        let (cols, rows) = (range(0, input.width), range(1, input.height));
        if cols.0 > cols.1 || rows.0 > rows.1 {
            return None;
        }
        Some(Setup {
            corner,
            inv_z_area: corner.map(|k| 1.0 / (v[k][2] as f64 * area.abs())),
            edges,
            cols,
            rows,
        })
    }

    /// Calls `hit(i, j, 1/z)` for every covered pixel centre in rows `rows`.
    fn scan(&self, rows: Range<i32>, mut hit: impl FnMut(i32, i32, f32)) {
        let [e0, e1, e2] = &self.edges;
        for j in self.rows.0.max(rows.start)..=self.rows.1.min(rows.end - 1) {
            let y = j as f64;
            let r = [e0.row(y), e1.row(y), e2.row(y)];
            let span = self.span(r);
            for i in span {
                let x = i as f64;
                let e = [e0.at(r[0], x), e1.at(r[1], x), e2.at(r[2], x)];
                if e0.covers(e[0]) && e1.covers(e[1]) && e2.covers(e[2]) {
                    let inv_z = e[0] * self.inv_z_area[0]
                        + e[1] * self.inv_z_area[1]
                        + e[2] * self.inv_z_area[2];
                    hit(i, j, inv_z as f32);
                }
            }
        }
    }

    /// Columns of the row with [`Edge::row`] values `r` that may be covered: the bounding box cut
    /// to one pixel beyond the roots of the edges (E is affine along the row).
    fn span(&self, r: [f64; 3]) -> Range<i32> {
        let (mut lo, mut hi) = (self.cols.0 as f64, self.cols.1 as f64);
        for (e, r) in self.edges.iter().zip(r) {
            // E(x) = sign · (r − dy · (x − a_x)): zero at a_x + r / dy, increasing when sign · dy < 0
            if e.d[1].abs() < MIN_SPAN_SLOPE {
                continue;
            }
            let root = e.a[0] + r / e.d[1];
            if e.sign * e.d[1] < 0.0 {
                lo = lo.max((root - 1.0).ceil());
            } else {
                hi = hi.min((root + 1.0).floor());
            }
        }
        if lo > hi {
            return 0..0;
        }
        lo as i32..hi as i32 + 1
    }

    /// Barycentrics (original corner order) at the centre of pixel (i, j).
    fn barycentrics(&self, i: i32, j: i32) -> [f32; 3] {
        let x = [i as f64, j as f64];
        let w = [0, 1, 2].map(|k| self.edges[k].eval(x) * self.inv_z_area[k]);
        let inv_z = w[0] + w[1] + w[2];
        let mut b = [0f32; 3];
        for k in 0..3 {
            b[self.corner[k]] = (w[k] / inv_z) as f32;
        }
        b
    }
}
