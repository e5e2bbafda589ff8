//! Albedo and light with the geometry fixed: the half of the alternation with tens of thousands
//! of unknowns. Per-vertex log albedo (3N) and the SH coefficients 1–8 (coefficient 0 is held,
//! fixing the albedo/light scale ambiguity) are fitted to every interior body pixel of every
//! view (`E_C`, Eq 4.4) plus the log-albedo smoothness over mesh edges (`E_Q`, Eq 4.7) and a
//! weak ridge for vertices no view sees. The visibility is rasterised once; each evaluation is
//! then a sparse Jacobian of 11 entries per pixel channel, solved by dogleg on its sparse JᵀJ.

use std::collections::BTreeSet;

use bodykit_autodiff::solve::{dogleg, DoglegOptions, SolveReport};
use bodykit_autodiff::{AutodiffError, Csr, LeastSquares, LinearSolver};

use crate::energy::Appearances;
use crate::error::RgbdError;
use bodykit_dr::camera::Camera;
use bodykit_dr::image::Image;
use bodykit_dr::light::sh_basis;
use bodykit_dr::normals::vertex_normals;
use bodykit_dr::raster::CpuRasterizer;
use bodykit_dr::render::{Attributes, Renderer};

/// Weights of the appearance problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AppearanceWeights {
    /// Colour noise, intensity units.
    pub sigma_color: f64,
    /// Weight of a log-albedo difference over an edge.
    pub smooth: f64,
    /// Weight of the ridge pulling log albedo towards log 0.5.
    pub ridge: f64,
}

impl Default for AppearanceWeights {
    fn default() -> Self {
        AppearanceWeights {
            sigma_color: 0.05,
            smooth: 2.0,
            ridge: 0.01,
        }
    }
}

/// One observed interior pixel: its view, the visible face's vertices and barycentrics, colour.
#[derive(Clone, Copy, Debug)]
struct Sample {
    view: usize,
    verts: [u32; 3],
    bary: [f64; 3],
    color: [f64; 3],
}

/// The appearance least-squares problem; unknowns `[log albedo (3N) | sh₁…sh₈]`.
pub struct AppearanceProblem {
    n: usize,
    samples: Vec<Sample>,
    /// SH basis of each vertex's normal, per view.
    basis: Vec<Vec<[f64; 9]>>,
    edges: Vec<[u32; 2]>,
    sh0: f64,
    weights: AppearanceWeights,
}

/// Number of free SH coefficients.
const FREE_SH: usize = 8;

impl AppearanceProblem {
    /// Rasterises `verts[i]` (view `i`'s posed body) in `cameras[i]` and collects the interior
    /// body pixels of `colors[i]`; `sh0` is the held SH coefficient 0.
    pub fn new(
        faces: &[[u32; 3]],
        verts: &[Vec<glam::DVec3>],
        cameras: &[Camera],
        colors: &[Image],
        sh0: f64,
        weights: AppearanceWeights,
    ) -> Result<Self, RgbdError> {
        let n = verts.first().map_or(0, Vec::len);
        let renderer = Renderer::new(faces.to_vec(), Box::new(CpuRasterizer::default()));
        let mut samples = Vec::new();
        let mut basis = Vec::new();
        for (view, ((v, cam), img)) in verts.iter().zip(cameras).zip(colors).enumerate() {
            let frame = renderer.render(cam, v, Attributes::Silhouette)?;
            let buf = &frame.buffers;
            for p in 0..buf.len() {
                let Some(f) = buf.face(p) else { continue };
                if buf.boundary[p] != 0 {
                    continue;
                }
                let b = buf.bary[p];
                samples.push(Sample {
                    view,
                    verts: faces[f],
                    bary: b.map(f64::from),
                    color: std::array::from_fn(|c| img.data[p * 3 + c]),
                });
            }
            let normals = vertex_normals(v, faces)?;
            basis.push(normals.normals.iter().map(|&nv| sh_basis(nv).0).collect());
        }
        let edges: BTreeSet<[u32; 2]> = faces
            .iter()
            .flat_map(|f| [[f[0], f[1]], [f[1], f[2]], [f[2], f[0]]])
            .map(|[a, b]| [a.min(b), a.max(b)])
            .collect();
        Ok(AppearanceProblem {
            n,
            samples,
            basis,
            edges: edges.into_iter().collect(),
            sh0,
            weights,
        })
    }

    /// Unknowns of `a`.
    pub fn params_of(&self, a: &Appearances) -> Vec<f64> {
        a.albedo
            .iter()
            .flat_map(|c| c.map(|v| v.max(1e-4).ln()))
            .chain(a.sh[1..].iter().copied())
            .collect()
    }

    /// Appearances of unknowns `x`.
    pub fn appearances(&self, x: &[f64]) -> Appearances {
        let mut sh = [self.sh0; 9];
        sh[1..].copy_from_slice(&x[3 * self.n..]);
        Appearances {
            albedo: x[..3 * self.n]
                .chunks_exact(3)
                .map(|c| [c[0].exp(), c[1].exp(), c[2].exp()])
                .collect(),
            sh,
        }
    }

    /// Number of observed pixels.
    pub fn num_samples(&self) -> usize {
        self.samples.len()
    }
}

impl LeastSquares for AppearanceProblem {
    fn num_params(&self) -> usize {
        3 * self.n + FREE_SH
    }

    fn num_residuals(&self) -> usize {
        3 * (self.samples.len() + self.edges.len() + self.n)
    }

    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let (n, w) = (self.n, self.weights);
        let mut sh = [self.sh0; 9];
        sh[1..].copy_from_slice(&x[3 * n..]);
        let shading: Vec<Vec<f64>> = self
            .basis
            .iter()
            .map(|b| b.iter().map(|y| dot9(y, &sh)).collect())
            .collect();
        let mut r = Vec::with_capacity(self.num_residuals());
        let mut trip = Vec::with_capacity(if jacobian {
            3 * self.samples.len() * (3 + FREE_SH) + 6 * self.edges.len() + 3 * n
        } else {
            0
        });
        let ic = 1.0 / w.sigma_color;
        for s in &self.samples {
            for c in 0..3 {
                let row = r.len();
                let mut value = 0.0;
                let mut dsh = [0.0; FREE_SH];
                for k in 0..3 {
                    let v = s.verts[k] as usize;
                    let a = x[3 * v + c].exp();
                    let term = s.bary[k] * a;
                    value += term * shading[s.view][v];
                    if jacobian {
                        trip.push((row, 3 * v + c, ic * term * shading[s.view][v]));
                        for (d, y) in dsh.iter_mut().zip(&self.basis[s.view][v][1..]) {
                            *d += term * y;
                        }
                    }
                }
                if jacobian {
                    trip.extend((0..FREE_SH).map(|j| (row, 3 * n + j, ic * dsh[j])));
                }
                r.push(ic * (value - s.color[c]));
            }
        }
        for e in &self.edges {
            let (a, b) = (e[0] as usize, e[1] as usize);
            for c in 0..3 {
                let row = r.len();
                r.push(w.smooth * (x[3 * a + c] - x[3 * b + c]));
                if jacobian {
                    trip.push((row, 3 * a + c, w.smooth));
                    trip.push((row, 3 * b + c, -w.smooth));
                }
            }
        }
        let mid = 0.5f64.ln();
        for (i, xi) in x[..3 * n].iter().enumerate() {
            let row = r.len();
            r.push(w.ridge * (xi - mid));
            if jacobian {
                trip.push((row, i, w.ridge));
            }
        }
        let j = if jacobian {
            Some(Csr::from_triplets(r.len(), self.num_params(), &trip)?)
        } else {
            None
        };
        Ok((r, j))
    }
}

fn dot9(a: &[f64; 9], b: &[f64; 9]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Fits albedo and SH coefficients 1–8 from `start` (its coefficient 0 is held) by dogleg on
/// the sparse normal equations.
pub fn solve_appearance(
    problem: &AppearanceProblem,
    start: &Appearances,
    max_iter: usize,
) -> Result<(Appearances, SolveReport), RgbdError> {
    let x0 = problem.params_of(start);
    let report = dogleg(
        problem,
        &x0,
        &DoglegOptions {
            max_iter,
            e_3: 1e-4,
            linear_solver: LinearSolver::SparseCholesky,
            ..Default::default()
        },
    )?;
    Ok((problem.appearances(&report.x), report))
}
