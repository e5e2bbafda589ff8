//! The MoSh objective (Eqs 3.3–3.10) as least-squares residuals with sparse Jacobians.
//!
//! Distances enter in centimetres and each term ω contributes residuals `√λ_ω · (…)`, so the
//! solvers' cost ½‖r‖² is half of Eq 3.9. Shape coefficients are taken to be unit-variance PCA
//! coefficients (μ_β = 0, Σ_β = I, as in SMPL files), so `E_β = ‖β‖²`.
//!
//! [`ShapeProblem`] is stage I (latent markers, β, poses and translations of a few frames);
//! [`PoseProblem`](crate::pose_energy::PoseProblem) is stage II (one frame's pose and translation,
//! optionally soft tissue β_t).

use bodykit_autodiff::{AutodiffError, Csr, LeastSquares};
use bodykit_smpl::{Betas, BodyParams};
use glam::DVec3;

use crate::body::{Body, PosedVertices};
use crate::latent::{self, VertexGrad};
use crate::prior::PosePrior;
use crate::surface;

/// Metres to centimetres: the unit of every distance residual.
pub const CM: f64 = 100.0;

/// Observed markers of one frame, `None` where missing.
pub type Frame = Vec<Option<DVec3>>;

/// The λ weights of Eq 3.9 plus λ_Δ of Eq 3.10.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// λ_D, data (1/cm²).
    pub data: f64,
    /// λ_S, surface distance (1/cm²).
    pub surface: f64,
    /// λ_I, initial placement (1/cm²).
    pub init: f64,
    /// λ_β, shape prior.
    pub shape: f64,
    /// λ_θ, pose prior.
    pub pose: f64,
    /// λ_u, velocity constancy.
    pub velocity: f64,
    /// λ_Δ, soft-tissue deviation.
    pub soft_tissue: f64,
}

impl Weights {
    /// Stage I weights (Sec 3.6).
    pub const STAGE1: Weights = Weights {
        data: 0.75,
        surface: 100.0,
        init: 0.25,
        shape: 1.0,
        pose: 0.25,
        velocity: 0.0,
        soft_tissue: 0.0,
    };

    /// Stage II weights (Sec 3.6, "Pose" and "Pose and Soft Tissue Motion").
    pub const STAGE2: Weights = Weights {
        data: 0.75,
        surface: 0.0,
        init: 0.0,
        shape: 0.0,
        pose: 1.0,
        velocity: 6.25,
        soft_tissue: 0.25,
    };

    /// The regularisers {λ_θ, λ_β, λ_I} multiplied by `factor` (the graduated schedule).
    pub fn regularised(self, factor: f64) -> Weights {
        Weights {
            pose: self.pose * factor,
            shape: self.shape * factor,
            init: self.init * factor,
            ..self
        }
    }
}

/// Where a marker is defined on the template: vertex `h(i)` and skin distance `d_i` (Eq 3.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Template vertex the marker sits over.
    pub vertex: u32,
    /// Distance of the marker centre from the skin (metres).
    pub distance: f64,
}

impl Placement {
    /// The labels and placements of every marker of `layout`, in layout order.
    pub fn from_layout(layout: &crate::markers::MarkerLayout) -> (Vec<String>, Vec<Placement>) {
        layout
            .markers()
            .into_iter()
            .map(|m| {
                let placement = Placement {
                    vertex: m.vertex,
                    distance: m.distance_from_skin,
                };
                (m.label, placement)
            })
            .unzip()
    }
}

/// The distinct vertices of the markers' triangles and, per marker, the slots of its corners.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerTriangles {
    /// Vertex ids to evaluate the body model on.
    pub vertices: Vec<u32>,
    /// For each marker, positions of its triangle's corners within `vertices`.
    pub slots: Vec<[usize; 3]>,
}

impl MarkerTriangles {
    /// Collects the corners of `faces` (one face per marker).
    pub fn new(body: &Body, faces: &[usize]) -> Self {
        let mut vertices: Vec<u32> = faces.iter().flat_map(|&f| body.model.faces[f]).collect();
        vertices.sort_unstable();
        vertices.dedup();
        let slot = |v: u32| vertices.binary_search(&v).expect("corner collected above");
        let slots = faces
            .iter()
            .map(|&f| body.model.faces[f].map(slot))
            .collect();
        MarkerTriangles { vertices, slots }
    }

    /// Corners of marker `i`'s triangle in a posed evaluation.
    pub fn corners(&self, posed: &PosedVertices, i: usize) -> [DVec3; 3] {
        self.slots[i].map(|s| posed.positions[s])
    }
}

/// Adds `Σ_kj d[k][j] ⊗ row(k, j)[cols]` to the 3×n row-major block `dst`.
pub(crate) fn chain_corners<'r>(
    dst: &mut [f64],
    d: &VertexGrad<DVec3>,
    row: impl Fn(usize, usize) -> &'r [f64],
) {
    let n = dst.len() / 3;
    for (k, dk) in d.iter().enumerate() {
        for (j, g) in dk.iter().enumerate() {
            let r = row(k, j);
            for c in 0..3 {
                let gc = g[c];
                if gc != 0.0 {
                    for (o, v) in dst[c * n..(c + 1) * n].iter_mut().zip(r) {
                        *o += gc * v;
                    }
                }
            }
        }
    }
}

/// Pushes the 3×n block `block·scale` at (`row0`, `col0`).
pub(crate) fn push_block(
    out: &mut Vec<(usize, usize, f64)>,
    row0: usize,
    col0: usize,
    block: &[f64],
    scale: f64,
) {
    let n = block.len() / 3;
    for (k, &v) in block.iter().enumerate() {
        if v != 0.0 {
            out.push((row0 + k / n, col0 + k % n, scale * v));
        }
    }
}

/// Pushes a 3-vector residual scaled by `scale`.
pub(crate) fn push3(r: &mut Vec<f64>, v: DVec3, scale: f64) {
    r.extend_from_slice((v * scale).as_ref());
}

/// Parameter layout of [`ShapeProblem`]: `[β | m̃ (3M) | (pose 3K, trans 3) per frame]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeLayout {
    /// |β|.
    pub num_betas: usize,
    /// Number of markers M.
    pub num_markers: usize,
    /// `3K`.
    pub num_pose: usize,
    /// Number of frames.
    pub num_frames: usize,
}

impl ShapeLayout {
    /// Offset of latent marker `i`.
    pub fn latent(&self, i: usize) -> usize {
        self.num_betas + 3 * i
    }
    /// Offset of frame `f`'s pose; its translation follows at `+ num_pose`.
    pub fn frame(&self, f: usize) -> usize {
        self.num_betas + 3 * self.num_markers + f * (self.num_pose + 3)
    }
    /// Total number of parameters.
    pub fn len(&self) -> usize {
        self.frame(self.num_frames)
    }
    /// Whether there are no parameters at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Stage I: Eqs 3.3–3.7 over a set of frames, with the markers' triangles fixed for the solve
/// (re-estimated between solves by [`nearest_faces`]).
pub struct ShapeProblem<'a> {
    body: &'a Body<'a>,
    placements: &'a [Placement],
    frames: &'a [Frame],
    marker_weights: &'a [f64],
    prior: &'a PosePrior,
    weights: Weights,
    faces: Vec<usize>,
    candidates: Vec<Vec<usize>>,
    triangles: MarkerTriangles,
    rings: Vec<Vec<[u32; 3]>>,
    layout: ShapeLayout,
}

impl<'a> ShapeProblem<'a> {
    /// A stage-I problem; `faces[i]` is marker `i`'s current nearest triangle and
    /// `marker_weights[i]` scales its data residuals (robust down-weighting; 1 = full).
    pub fn new(
        body: &'a Body<'a>,
        placements: &'a [Placement],
        frames: &'a [Frame],
        marker_weights: &'a [f64],
        prior: &'a PosePrior,
        weights: Weights,
        faces: Vec<usize>,
    ) -> Self {
        let candidates = faces.iter().map(|&f| body.face_neighbourhood(f)).collect();
        let triangles = MarkerTriangles::new(body, &faces);
        let rings = placements.iter().map(|p| body.ring(p.vertex)).collect();
        let layout = ShapeLayout {
            num_betas: body.num_betas(),
            num_markers: placements.len(),
            num_pose: body.num_pose(),
            num_frames: frames.len(),
        };
        ShapeProblem {
            body,
            placements,
            frames,
            marker_weights,
            prior,
            weights,
            faces,
            candidates,
            triangles,
            rings,
            layout,
        }
    }

    /// The parameter layout.
    pub fn layout(&self) -> ShapeLayout {
        self.layout
    }

    /// Number of observed marker samples over all frames.
    fn num_observed(&self) -> usize {
        self.frames.iter().flatten().filter(|o| o.is_some()).count()
    }
}

impl LeastSquares for ShapeProblem<'_> {
    fn num_params(&self) -> usize {
        self.layout.len()
    }

    fn num_residuals(&self) -> usize {
        let m = self.placements.len();
        3 * self.num_observed()
            + 4 * m
            + self.layout.num_betas
            + self.frames.len() * self.prior.dim()
    }

    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let lay = self.layout;
        let nb = lay.num_betas;
        let np = lay.num_pose;
        let betas = Betas::from(&x[..nb]);
        let body = self.body;
        let rest = |v: u32| body.rest_vertex(&betas, v);
        let latent = |i: usize| DVec3::from_slice(&x[lay.latent(i)..lay.latent(i) + 3]);
        let mut r = Vec::with_capacity(self.num_residuals());
        let mut trip = Vec::new();
        let mut block_b = vec![0.0; 3 * nb];
        let mut block_f = vec![0.0; 3 * (np + 3)];

        // E_D, Eq 3.3.
        let sd = self.weights.data.sqrt() * CM;
        for (f, frame) in self.frames.iter().enumerate() {
            let off = lay.frame(f);
            let trans = DVec3::from_slice(&x[off + np..off + np + 3]);
            let at = BodyParams::new(betas.clone(), x[off..off + np].to_vec(), trans);
            let posed = body
                .posed(&at, &self.triangles.vertices, jacobian)
                .map_err(|e| AutodiffError::invalid("mosh stage I body model", e))?;
            for (i, obs) in frame.iter().enumerate() {
                let Some(obs) = obs else { continue };
                let s = sd * self.marker_weights[i];
                let tri = self.body.model.faces[self.faces[i]];
                let t =
                    latent::transfer(tri.map(rest), self.triangles.corners(&posed, i), latent(i));
                let row0 = r.len();
                push3(&mut r, t.position - *obs, s);
                if jacobian {
                    let slots = self.triangles.slots[i];
                    block_b.fill(0.0);
                    chain_corners(&mut block_b, &t.d_rest, |k, j| body.rest_row(tri[k], j));
                    chain_corners(&mut block_b, &t.d_posed, |k, j| {
                        &posed.row(slots[k], j)[..nb]
                    });
                    push_block(&mut trip, row0, 0, &block_b, s);
                    block_f.fill(0.0);
                    chain_corners(&mut block_f, &t.d_posed, |k, j| {
                        &posed.row(slots[k], j)[nb..]
                    });
                    push_block(&mut trip, row0, off, &block_f, s);
                    let dl = t.d_latent.transpose().to_cols_array();
                    push_block(&mut trip, row0, lay.latent(i), &dl, s);
                }
            }
        }

        // E_S, Eq 3.4: signed distance of the latent marker to the latent-pose surface.
        let ss = self.weights.surface.sqrt() * CM;
        for (i, p) in self.placements.iter().enumerate() {
            let m = latent(i);
            let (face, _) = latent::nearest_face(
                &rest,
                &self.body.model.faces,
                self.candidates[i].iter().copied(),
                m,
            )
            .expect("a face neighbourhood contains its face");
            let tri = self.body.model.faces[face];
            let d = surface::signed_distance(m, tri.map(rest));
            let row = r.len();
            r.push(ss * (d.value - p.distance));
            if jacobian {
                for c in 0..3 {
                    trip.push((row, lay.latent(i) + c, ss * d.d_point[c]));
                }
                for (k, &v) in tri.iter().enumerate() {
                    for c in 0..3 {
                        let g = d.d_corners[k][c];
                        for (b, s) in body.rest_row(v, c).iter().enumerate() {
                            trip.push((row, b, ss * g * s));
                        }
                    }
                }
            }
        }

        // E_I, Eq 3.5: m̃_i - v_i(β), v_i = S_h(i) + d_i N_h(i) (Eq 3.1).
        let si = self.weights.init.sqrt() * CM;
        for (i, p) in self.placements.iter().enumerate() {
            let (normal, dn) = latent::vertex_normal(&rest, &self.rings[i]);
            let v = rest(p.vertex) + normal * p.distance;
            let row0 = r.len();
            push3(&mut r, latent(i) - v, si);
            if jacobian {
                for c in 0..3 {
                    trip.push((row0 + c, lay.latent(i) + c, si));
                }
                block_b.fill(0.0);
                for c in 0..3 {
                    for (o, s) in block_b[c * nb..(c + 1) * nb]
                        .iter_mut()
                        .zip(body.rest_row(p.vertex, c))
                    {
                        *o -= s;
                    }
                }
                for (vid, g) in &dn {
                    for (j, gj) in g.iter().enumerate() {
                        for c in 0..3 {
                            let w = -p.distance * gj[c];
                            for (o, s) in block_b[c * nb..(c + 1) * nb]
                                .iter_mut()
                                .zip(body.rest_row(*vid, j))
                            {
                                *o += w * s;
                            }
                        }
                    }
                }
                push_block(&mut trip, row0, 0, &block_b, si);
            }
        }

        // E_β, Eq 3.6.
        let sb = self.weights.shape.sqrt();
        for (b, &beta) in betas.iter().enumerate() {
            if jacobian {
                trip.push((r.len(), b, sb));
            }
            r.push(sb * beta);
        }

        // E_θ, Eq 3.7.
        let st = self.weights.pose.sqrt();
        for f in 0..self.frames.len() {
            let off = lay.frame(f);
            if jacobian {
                self.prior.jacobian(st, r.len(), off, &mut trip);
            }
            self.prior.residuals(&x[off..off + np], st, &mut r);
        }

        let jac = if jacobian {
            Some(Csr::from_triplets(r.len(), lay.len(), &trip)?)
        } else {
            None
        };
        Ok((r, jac))
    }
}

/// For each latent marker, the nearest face of the latent-pose mesh (all faces searched).
pub fn nearest_faces(body: &Body, betas: &Betas, latent: &[DVec3]) -> Vec<usize> {
    let rest: Vec<DVec3> = (0..body.model.num_vertices() as u32)
        .map(|v| body.rest_vertex(betas, v))
        .collect();
    let lookup = |v: u32| rest[v as usize];
    latent
        .iter()
        .map(|&m| {
            latent::nearest_face(&lookup, &body.model.faces, 0..body.model.faces.len(), m)
                .map_or(0, |(f, _)| f)
        })
        .collect()
}
