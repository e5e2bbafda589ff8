//! CPU reference rasteriser: f64 edge functions evaluated in a canonical vertex order (so faces sharing
//! an edge never both cover a pixel), top-left fill rule, perspective-correct barycentrics; row bands
//! are rasterised in parallel, faces in input order within a band (the earlier face wins depth ties).
//! The edge table of the boundary pass is kept while the faces stay the same.

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::{RasterBuffers, RasterInput, Rasterizer};
use crate::boundary::{classify_cpu, EdgeTable};
use crate::DrError;

/// Rows per parallel band.
const BAND_ROWS: usize = 16;

/// Faces and the edge table built from them.
type CachedEdges = Option<(Vec<[u32; 3]>, Arc<EdgeTable>)>;

/// Reference rasteriser on the CPU (see [`crate::raster`] for the conventions).
#[derive(Default)]
pub struct CpuRasterizer {
    /// The faces last rasterised and their edge table.
    edges: Mutex<CachedEdges>,
}

impl CpuRasterizer {
    /// The edge table of `faces`, rebuilt only when they differ from the last call's.
    fn edge_table(&self, faces: &[[u32; 3]]) -> Arc<EdgeTable> {
        let mut cache = self.edges.lock().unwrap_or_else(|e| e.into_inner());
        match cache.as_ref() {
            Some((f, table)) if f.as_slice() == faces => table.clone(),
            _ => {
                let table = Arc::new(EdgeTable::new(faces));
                *cache = Some((faces.to_vec(), table.clone()));
                table
            }
        }
    }
}

impl Rasterizer for CpuRasterizer {
    fn rasterize(&self, input: &RasterInput) -> Result<RasterBuffers, DrError> {
        input.validate()?;
        let (w, h) = (input.width as usize, input.height as usize);
        let setups: Vec<Setup> = (0..input.faces.len())
            .into_par_iter()
            .filter_map(|f| Setup::new(input, f))
            .collect();

        let mut buf = RasterBuffers::background(input.width, input.height);
        let mut inv_depth = vec![0f32; w * h];
        buf.tri_id
            .par_chunks_mut(BAND_ROWS * w)
            .zip(buf.bary.par_chunks_mut(BAND_ROWS * w))
            .zip(buf.depth.par_chunks_mut(BAND_ROWS * w))
            .zip(inv_depth.par_chunks_mut(BAND_ROWS * w))
            .enumerate()
            .for_each(|(band, (((tri, bary), depth), inv))| {
                let rows = (band * BAND_ROWS) as i32..((band * BAND_ROWS + tri.len() / w) as i32);
                for s in &setups {
                    let (j0, j1) = (s.rows.0.max(rows.start), s.rows.1.min(rows.end - 1));
                    for j in j0..=j1 {
                        for i in s.cols.0..=s.cols.1 {
                            let Some((b, inv_z)) = s.sample(i, j) else {
                                continue;
                            };
                            let p = (j - rows.start) as usize * w + i as usize;
                            if inv_z > inv[p] {
                                inv[p] = inv_z;
                                tri[p] = s.face + 1;
                                bary[p] = b;
                                depth[p] = 1.0 / inv_z;
                            }
                        }
                    }
                }
            });
        classify_cpu(&mut buf, input, &self.edge_table(input.faces));
        Ok(buf)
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

    fn eval(&self, x: [f64; 2]) -> f64 {
        self.sign * (self.d[0] * (x[1] - self.a[1]) - self.d[1] * (x[0] - self.a[0]))
    }

    fn covers(&self, e: f64) -> bool {
        e > 0.0 || (e == 0.0 && self.top_left)
    }
}

/// A non-degenerate face ready to sample, corners reordered to positive area.
struct Setup {
    face: u32,
    /// Original corner index of each reordered corner.
    corner: [usize; 3],
    /// 1/z of each reordered corner.
    inv_z: [f64; 3],
    /// Edge k is opposite reordered corner k.
    edges: [Edge; 3],
    area: f64,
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
            let lo = p
                .iter()
                .map(|q| q[c])
                .fold(f64::INFINITY, f64::min)
                .ceil()
                .max(0.0);
            let hi = p
                .iter()
                .map(|q| q[c])
                .fold(f64::NEG_INFINITY, f64::max)
                .floor();
            (lo.min(n as f64) as i32, hi.min(n as f64 - 1.0) as i32)
        };
        Some(Setup {
            face: face as u32,
            corner,
            inv_z: corner.map(|k| 1.0 / v[k][2] as f64),
            edges,
            area: area.abs(),
            cols: range(0, input.width),
            rows: range(1, input.height),
        })
    }

    /// Barycentrics (original corner order) and 1/z at the centre of pixel (i, j), if covered.
    fn sample(&self, i: i32, j: i32) -> Option<([f32; 3], f32)> {
        let x = [i as f64, j as f64];
        let e = [0, 1, 2].map(|k| self.edges[k].eval(x));
        if !(0..3).all(|k| self.edges[k].covers(e[k])) {
            return None;
        }
        let w = [0, 1, 2].map(|k| e[k] / self.area * self.inv_z[k]);
        let inv_z = w[0] + w[1] + w[2];
        let mut b = [0f32; 3];
        for k in 0..3 {
            b[self.corner[k]] = (w[k] / inv_z) as f32;
        }
        Some((b, inv_z as f32))
    }
}
