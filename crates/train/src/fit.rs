//! Fitting a model to one registration (thesis Secs 5.4.2, 5.5.1): shape β (the first k
//! coefficients), pose θ and translation t by squared vertex distances, and the pose alone by
//! squared edge differences (Eq 5.15), which ignores translation and tolerates an unknown shape.
//!
//! Both are Levenberg–Marquardt over the analytic LBS Jacobian of `bodykit_smpl`. Their normal
//! equations are formed with one GEMM over the 3N × n vertex Jacobian J: JᵀJ for vertices, and
//! Jᵀ L J with the mesh's graph Laplacian L = DᵀD for the edges (D the edge-difference
//! operator), so the 3E edge rows are never stored.

use std::sync::Mutex;

use bodykit_autodiff::{
    levenberg_marquardt, AutodiffError, Csr, DenseNormal, LeastSquares, LinearSolver, LmOptions,
};
use bodykit_smpl::points::flat;
use bodykit_smpl::rigid::centroid;
use bodykit_smpl::{BodyParams, JacobianModel, Model, Skinning};
use faer::MatRef;
use glam::DVec3;

use crate::error::{Result, TrainError};

/// Posed LBS vertices of `model` at `body`.
pub fn posed(model: &Model, body: &BodyParams) -> Result<Vec<DVec3>> {
    Ok(model
        .forward(body, Skinning::Lbs)
        .map_err(|e| TrainError::Model(e.to_string()))?
        .vertices)
}

/// The mesh's undirected edges (each once, `a < b`) and, for each vertex, its neighbours: the
/// incidence structure of the edge objective.
#[derive(Clone, Debug)]
pub struct Edges {
    /// Each undirected edge `[a, b]` once, `a < b`, sorted.
    pub edges: Vec<[u32; 2]>,
    /// Neighbours of each vertex (so (L x)_v = deg(v) x_v − Σ_neighbours x_u).
    neighbours: Vec<Vec<u32>>,
}

impl Edges {
    /// The edges of triangles `faces` over `num_vertices` vertices.
    pub fn new(faces: &[[u32; 3]], num_vertices: usize) -> Edges {
        let mut edges: Vec<[u32; 2]> = faces
            .iter()
            .flat_map(|f| [[f[0], f[1]], [f[1], f[2]], [f[2], f[0]]])
            .map(|[a, b]| [a.min(b), a.max(b)])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let mut neighbours = vec![Vec::new(); num_vertices];
        for &[a, b] in &edges {
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
        Edges { edges, neighbours }
    }

    /// Edge differences x_b − x_a of per-vertex 3-vectors, 3E values.
    fn differences(&self, x: &[DVec3]) -> Vec<f64> {
        let d: Vec<DVec3> = self
            .edges
            .iter()
            .map(|&[a, b]| x[b as usize] - x[a as usize])
            .collect();
        flat(&d).to_vec()
    }

    /// L applied to the rows of a 3N × `w` row-major matrix (each vertex owns 3 rows).
    fn laplacian_rows(&self, x: &[f64], w: usize) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        let row = |v: usize| &x[3 * w * v..3 * w * (v + 1)];
        for (v, (dst, nb)) in out
            .chunks_exact_mut(3 * w)
            .zip(&self.neighbours)
            .enumerate()
        {
            let deg = nb.len() as f64;
            for (d, &s) in dst.iter_mut().zip(row(v)) {
                *d = deg * s;
            }
            for &u in nb {
                for (d, &s) in dst.iter_mut().zip(row(u as usize)) {
                    *d -= s;
                }
            }
        }
        out
    }
}

/// What is compared: vertices (3N residuals) or edges (3E residuals, Eq 5.15).
#[derive(Clone, Copy, Debug)]
enum Residuals<'e> {
    Vertices,
    Edges(&'e Edges),
}

/// One fitting problem. Parameters x = [β (free betas) | θ (3K) | t (3, vertices only)]; with
/// `fixed_betas` the shape is a constant and x starts at θ.
struct FitProblem<'a> {
    model: JacobianModel<'a>,
    target: &'a [DVec3],
    /// Free shape coefficients (0 when the shape is fixed).
    free_betas: usize,
    fixed_betas: &'a [f64],
    residuals: Residuals<'a>,
    /// The 3N × (nb + 3K + 3) Jacobian buffer, reused between linearisations.
    jac: Mutex<Vec<f64>>,
}

impl FitProblem<'_> {
    fn num_joints(&self) -> usize {
        self.model.model().num_joints()
    }

    /// (betas, pose, trans) of x.
    /// The body at parameters `x`: the free or fixed shape, the pose and, for vertex
    /// residuals, the translation.
    fn body(&self, x: &[f64]) -> BodyParams {
        let (betas, rest) = if self.free_betas > 0 {
            x.split_at(self.free_betas)
        } else {
            (self.fixed_betas, x)
        };
        let (pose, t) = rest.split_at(3 * self.num_joints());
        let trans = match self.residuals {
            Residuals::Vertices => DVec3::from_slice(t),
            Residuals::Edges(_) => DVec3::ZERO,
        };
        BodyParams::new(betas, pose.to_vec(), trans)
    }

    /// Columns of the model Jacobian that are parameters here: (first, count).
    fn columns(&self, nb: usize) -> (usize, usize) {
        let first = if self.free_betas > 0 { 0 } else { nb };
        let last =
            nb + 3 * self.num_joints() + matches!(self.residuals, Residuals::Vertices) as usize * 3;
        (first, last - first)
    }

    /// Model minus target per vertex.
    fn vertex_residuals(&self, posed: &[DVec3]) -> Vec<DVec3> {
        posed
            .iter()
            .zip(self.target)
            .map(|(p, v)| *p - *v)
            .collect()
    }

    /// Linearises at x: (per-vertex residuals, model Jacobian, its total width) with `jac` filled.
    fn linearise(
        &self,
        x: &[f64],
        jac: &mut Vec<f64>,
    ) -> std::result::Result<Vec<DVec3>, AutodiffError> {
        let out = self
            .model
            .forward_jacobian_into(&self.body(x), None, jac)
            .map_err(|e| AutodiffError::invalid("fit", e))?;
        Ok(self.vertex_residuals(&out.vertices))
    }
}

impl LeastSquares for FitProblem<'_> {
    fn num_params(&self) -> usize {
        let (_, n) = self.columns(if self.free_betas > 0 {
            self.free_betas
        } else {
            self.fixed_betas.len()
        });
        n
    }

    fn num_residuals(&self) -> usize {
        match self.residuals {
            Residuals::Vertices => 3 * self.target.len(),
            Residuals::Edges(e) => 3 * e.edges.len(),
        }
    }

    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> std::result::Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        if jacobian {
            // Explicit rows (for checks; the solver uses `normal_equations`).
            let mut jac = Vec::new();
            let d = self.linearise(x, &mut jac)?;
            let nb = self.body(x).betas.len();
            let width = nb + 3 * self.num_joints() + 3;
            let (first, n) = self.columns(nb);
            let row = |i: usize| &jac[i * width + first..i * width + first + n];
            let (r, rows): (Vec<f64>, Vec<f64>) = match self.residuals {
                Residuals::Vertices => (
                    flat(&d).to_vec(),
                    (0..3 * self.target.len()).flat_map(row).copied().collect(),
                ),
                Residuals::Edges(e) => (
                    e.differences(&d),
                    e.edges
                        .iter()
                        .flat_map(|&[a, b]| {
                            (0..3).flat_map(move |c| {
                                let (ra, rb) = (row(3 * a as usize + c), row(3 * b as usize + c));
                                ra.iter().zip(rb).map(|(p, q)| q - p)
                            })
                        })
                        .collect(),
                ),
            };
            let csr = Csr::from_dense(r.len(), n, &rows)?;
            return Ok((r, Some(csr)));
        }
        let posed = self
            .model
            .model()
            .forward(&self.body(x), Skinning::Lbs)
            .map_err(|e| AutodiffError::invalid("fit", e))?
            .vertices;
        let d = self.vertex_residuals(&posed);
        Ok(match self.residuals {
            Residuals::Vertices => (flat(&d).to_vec(), None),
            Residuals::Edges(e) => (e.differences(&d), None),
        })
    }

    fn normal_equations(&self, x: &[f64]) -> std::result::Result<DenseNormal, AutodiffError> {
        let mut jac = self.jac.lock().unwrap_or_else(|e| e.into_inner());
        let d = self.linearise(x, &mut jac)?;
        let nb = self.body(x).betas.len();
        let width = nb + 3 * self.num_joints() + 3;
        let (first, n) = self.columns(nb);
        let rows = 3 * self.target.len();
        let j = MatRef::from_row_major_slice(&jac, rows, width).subcols(first, n);
        let d = flat(&d);
        // Weighted residuals and Jacobian: identity for vertices, L for edges.
        let (jtj, jtr, cost) = match self.residuals {
            Residuals::Vertices => {
                let r = MatRef::from_column_major_slice(d, rows, 1);
                (
                    j.transpose() * j,
                    j.transpose() * r,
                    0.5 * d.iter().map(|v| v * v).sum::<f64>(),
                )
            }
            Residuals::Edges(e) => {
                let lj = e.laplacian_rows(&jac, width);
                let lj = MatRef::from_row_major_slice(&lj, rows, width).subcols(first, n);
                let ld = e.laplacian_rows(d, 1);
                let cost = 0.5 * d.iter().zip(&ld).map(|(a, b)| a * b).sum::<f64>();
                let lr = MatRef::from_column_major_slice(&ld, rows, 1);
                (j.transpose() * lj, j.transpose() * lr, cost)
            }
        };
        Ok(DenseNormal {
            n,
            jtj: (0..n * n).map(|i| jtj[(i / n, i % n)]).collect(),
            jtr: (0..n).map(|i| jtr[(i, 0)]).collect(),
            cost,
        })
    }
}

/// Solver settings of the fits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Levenberg–Marquardt iterations per fit.
    pub max_iter: usize,
    /// Stop when an accepted step lowers the cost by a smaller fraction than this.
    pub relative_decrease: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_iter: 50,
            relative_decrease: 1e-9,
        }
    }
}

/// Solves `problem` from x0 and returns the best x.
fn solve(problem: &FitProblem, x0: &[f64], opts: &FitOptions) -> Result<Vec<f64>> {
    let lm = LmOptions {
        max_iter: opts.max_iter,
        e_3: opts.relative_decrease,
        linear_solver: LinearSolver::DenseCholesky,
        ..LmOptions::default()
    };
    levenberg_marquardt(problem, x0, &lm)
        .map(|r| r.x)
        .map_err(|e| TrainError::Numerical {
            stage: "registration fit",
            what: e.to_string(),
        })
}

fn check_target(model: &Model, target: &[DVec3]) -> Result<()> {
    if target.len() != model.num_vertices() {
        return Err(TrainError::setting(
            "registration",
            format!(
                "{} vertices, the model has {}",
                target.len(),
                model.num_vertices()
            ),
        ));
    }
    Ok(())
}

/// Eq 5.15: the pose θ (3K) whose LBS edges, at shape `betas`, best match the registration's
/// edges, from `pose0`.
pub fn fit_pose_to_edges(
    model: &Model,
    edges: &Edges,
    betas: &[f64],
    target: &[DVec3],
    pose0: &[f64],
    opts: &FitOptions,
) -> Result<Vec<f64>> {
    check_target(model, target)?;
    let problem = FitProblem {
        model: JacobianModel::new(model),
        target,
        free_betas: 0,
        fixed_betas: betas,
        residuals: Residuals::Edges(edges),
        jac: Mutex::new(Vec::new()),
    };
    solve(&problem, pose0, opts)
}

/// Fits the first `num_betas` shape coefficients, pose and translation to the registration by
/// squared vertex distances, from `init` (its betas padded or cut to `num_betas`).
pub fn fit_vertices(
    model: &Model,
    num_betas: usize,
    target: &[DVec3],
    init: &BodyParams,
    opts: &FitOptions,
) -> Result<BodyParams> {
    check_target(model, target)?;
    if num_betas > model.num_betas {
        return Err(TrainError::setting(
            "components",
            format!(
                "{num_betas} exceeds the model's {} shape components",
                model.num_betas
            ),
        ));
    }
    if num_betas == 0 {
        return fit_pose_vertices(model, &[], target, init, opts);
    }
    let mut x0: Vec<f64> = (0..num_betas)
        .map(|b| init.betas.get(b).copied().unwrap_or(0.0))
        .collect();
    x0.extend(&init.pose);
    x0.extend_from_slice(init.trans.as_ref());
    let problem = FitProblem {
        model: JacobianModel::new(model),
        target,
        free_betas: num_betas,
        fixed_betas: &[],
        residuals: Residuals::Vertices,
        jac: Mutex::new(Vec::new()),
    };
    let x = solve(&problem, &x0, opts)?;
    Ok(BodyParams::from_vector(&x, num_betas))
}

/// Fits pose and translation with the shape fixed at `betas`, from `init`'s pose and translation.
pub fn fit_pose_vertices(
    model: &Model,
    betas: &[f64],
    target: &[DVec3],
    init: &BodyParams,
    opts: &FitOptions,
) -> Result<BodyParams> {
    check_target(model, target)?;
    let k3 = 3 * model.num_joints();
    let mut x0 = init.pose.clone();
    x0.extend_from_slice(init.trans.as_ref());
    let problem = FitProblem {
        model: JacobianModel::new(model),
        target,
        free_betas: 0,
        fixed_betas: betas,
        residuals: Residuals::Vertices,
        jac: Mutex::new(Vec::new()),
    };
    let x = solve(&problem, &x0, opts)?;
    Ok(BodyParams::new(
        betas,
        x[..k3].to_vec(),
        DVec3::from_slice(&x[k3..]),
    ))
}

/// A starting point for a vertex fit: pose from the edges (Eq 5.15, at shape `betas`), then the
/// translation that matches the centroids.
pub fn initial_fit(
    model: &Model,
    edges: &Edges,
    betas: &[f64],
    target: &[DVec3],
    opts: &FitOptions,
) -> Result<BodyParams> {
    let pose0 = vec![0.0; 3 * model.num_joints()];
    let pose = fit_pose_to_edges(model, edges, betas, target, &pose0, opts)?;
    centred(model, BodyParams::new(betas, pose, DVec3::ZERO), target)
}

/// `body` with the translation that puts the posed body's centroid on `target`'s.
pub fn centred(model: &Model, mut body: BodyParams, target: &[DVec3]) -> Result<BodyParams> {
    body.trans = DVec3::ZERO;
    body.trans = centroid(target) - centroid(&posed(model, &body)?);
    Ok(body)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The GEMM normal equations (JᵀJ, and Jᵀ L J for edges) equal those summed from the explicit
    /// residual rows.
    #[test]
    fn normal_equations_match_the_explicit_rows() {
        let model = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let k3 = 3 * model.num_joints();
        let pose: Vec<f64> = (0..k3).map(|i| 0.2 * ((i as f64) * 1.7).sin()).collect();
        let betas = [0.5, -1.0, 0.3];
        let target = model
            .forward(
                &BodyParams::new([1.0].to_vec(), pose.to_vec(), DVec3::new(0.1, 0.0, 0.0)),
                Skinning::Lbs,
            )
            .unwrap()
            .vertices;
        let edges = Edges::new(&model.faces, model.num_vertices());
        let mut x = betas.to_vec();
        x.extend(pose.iter().map(|p| p * 0.5));
        x.extend([0.0, 0.05, 0.0]);
        let cases: [(usize, &[f64], Residuals, &[f64]); 3] = [
            (3, &[], Residuals::Vertices, &x),
            (0, &betas, Residuals::Vertices, &x[3..]),
            (0, &betas, Residuals::Edges(&edges), &x[3..3 + k3]),
        ];
        for (free_betas, fixed_betas, residuals, x) in cases {
            let problem = FitProblem {
                model: JacobianModel::new(&model),
                target: &target,
                free_betas,
                fixed_betas,
                residuals,
                jac: Mutex::new(Vec::new()),
            };
            assert_eq!(problem.num_params(), x.len());
            let fast = problem.normal_equations(x).unwrap();
            let (r, j) = problem.evaluate(x, true).unwrap();
            let slow = DenseNormal::from_jacobian(&r, &j.unwrap()).unwrap();
            let (r_only, _) = problem.evaluate(x, false).unwrap();
            assert_eq!(r.len(), problem.num_residuals());
            let scale = slow.jtj.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (a, b) in fast.jtj.iter().zip(&slow.jtj) {
                assert!((a - b).abs() <= 1e-9 * scale, "{residuals:?}: {a} vs {b}");
            }
            for (a, b) in fast.jtr.iter().zip(&slow.jtr) {
                assert!((a - b).abs() <= 1e-9 * scale.sqrt(), "{a} vs {b}");
            }
            assert!((fast.cost - slow.cost).abs() <= 1e-10 * slow.cost);
            let c: f64 = 0.5 * r_only.iter().map(|v| v * v).sum::<f64>();
            assert!((c - slow.cost).abs() <= 1e-10 * slow.cost);
        }
    }
}
