//! The body model as MoSh sees it: rest-pose vertices `S(β, θ₀, γ₀)` (θ₀ = 0, γ₀ = 0) and
//! posed vertices with Jacobians, evaluated only on the few vertices the markers touch.

use bodykit_smpl::{Betas, BodyParams, JacobianModel, Model, SmplError};
use glam::DVec3;

/// Positions of selected vertices in one pose and the dense Jacobian of their coordinates
/// (`3·n` rows) w.r.t. `[β (nb) | pose (3K) | trans (3)]`.
#[derive(Clone, Debug)]
pub struct PosedVertices {
    /// Selected vertex positions, in the order asked for.
    pub positions: Vec<DVec3>,
    /// Row-major `(3n, ncols)`.
    pub jacobian: Vec<f64>,
    /// `nb + 3K + 3`.
    pub ncols: usize,
}

impl PosedVertices {
    /// Jacobian row of coordinate `c` of the `slot`-th selected vertex.
    pub fn row(&self, slot: usize, c: usize) -> &[f64] {
        let r = 3 * slot + c;
        &self.jacobian[r * self.ncols..(r + 1) * self.ncols]
    }
}

/// A model plus what MoSh evaluates it with: the mesh adjacency (faces around each vertex)
/// and the joint regressor prepared once, not on every posed-vertex evaluation. It is not an
/// evaluator of its own: [`Body::posed`] is [`JacobianModel`]'s, in the `(positions, rows)`
/// form MoSh's energies read.
#[derive(Debug)]
pub struct Body<'m> {
    /// The body model.
    pub model: &'m Model,
    /// For each vertex, the faces that use it.
    pub vertex_faces: Vec<Vec<usize>>,
    /// The model with its joint regressor prepared.
    posing: JacobianModel<'m>,
}

impl<'m> Body<'m> {
    /// Wraps `model`, building vertex→face adjacency.
    pub fn new(model: &'m Model) -> Self {
        let mut vertex_faces = vec![Vec::new(); model.num_vertices()];
        for (f, face) in model.faces.iter().enumerate() {
            for &v in face {
                vertex_faces[v as usize].push(f);
            }
        }
        Body {
            model,
            vertex_faces,
            posing: JacobianModel::new(model),
        }
    }

    /// Number of shape coefficients.
    pub fn num_betas(&self) -> usize {
        self.model.num_betas
    }

    /// Number of pose parameters, `3K`.
    pub fn num_pose(&self) -> usize {
        3 * self.model.num_joints()
    }

    /// Rest-pose vertex `v` for shape `betas` (θ = 0 makes the pose blend shapes vanish).
    pub fn rest_vertex(&self, betas: &Betas, v: u32) -> DVec3 {
        self.model.shaped_vertex(betas, v as usize)
    }

    /// `∂(rest vertex v)_c / ∂β`: a row of the shape blend shapes.
    pub fn rest_row(&self, v: u32, c: usize) -> &[f64] {
        let nb = self.model.num_betas;
        let r = 3 * v as usize + c;
        &self.model.shapedirs[r * nb..(r + 1) * nb]
    }

    /// All faces sharing a vertex with `face` (including itself), sorted and deduplicated.
    pub fn face_neighbourhood(&self, face: usize) -> Vec<usize> {
        let mut out: Vec<usize> = self.model.faces[face]
            .iter()
            .flat_map(|&v| self.vertex_faces[v as usize].iter().copied())
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Faces around vertex `v` as index triples.
    pub fn ring(&self, v: u32) -> Vec<[u32; 3]> {
        self.vertex_faces[v as usize]
            .iter()
            .map(|&f| self.model.faces[f])
            .collect()
    }

    /// Posed positions of vertices `vids`, with their Jacobian when `jacobian` is set (else
    /// `PosedVertices::jacobian` is empty).
    pub fn posed(
        &self,
        body: &BodyParams,
        vids: &[u32],
        jacobian: bool,
    ) -> Result<PosedVertices, SmplError> {
        let ncols = self.num_betas() + self.num_pose() + 3;
        if !jacobian {
            return Ok(PosedVertices {
                positions: self.posing.posed_vertices(body, vids)?,
                jacobian: Vec::new(),
                ncols,
            });
        }
        let (out, jacobian) = self.posing.forward_jacobian(body, Some(vids))?;
        Ok(PosedVertices {
            positions: out.vertices,
            jacobian,
            ncols,
        })
    }
}
