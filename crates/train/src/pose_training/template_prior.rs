//! The template priors of Eq 5.14 at one vertex, for the steps that move T̂ by Gauss–Newton.
//! E_Y (symmetry) and E_J (regressor) couple template vertices; they enter with exact gradients and
//! separable upper bounds of their Hessians (‖a − Sb‖² ≤ 2‖a‖² + 2‖b‖², (aᵀx)² ≤ n Σ a_v² x_v²), so
//! each vertex's block stays 3 × 3 and the quadratic model still bounds those terms from above.

use glam::DVec3;

use super::mirror::reflect;
use super::subject::Priors;

/// Which template vertices the priors tie together.
pub struct TemplatePrior<'a> {
    priors: &'a Priors<'a>,
    /// (joint m, 𝒥_I[m, v], row length n_m) of each vertex.
    regressor_of: Vec<Vec<(usize, f64, f64)>>,
    /// The vertices w ≠ v with U(w) = v.
    mirrored_from: Vec<Vec<usize>>,
}

/// One vertex's prior terms: Hessian bound (diagonal), gradient, and its E_J couplings to joints
/// as (joint, ∂²/∂t∂j coefficient, applied per coordinate).
pub struct VertexPrior {
    /// Diagonal of the Hessian bound, per coordinate.
    pub diag: DVec3,
    /// The gradient ∂(λ_Y E_Y + λ_J E_J)/∂t_v.
    pub grad: DVec3,
    /// (joint m, ∂²/∂t_v∂ĵ_m coefficient −λ_J 𝒥_I[m, v]) of each E_J row holding the vertex.
    pub joints: Vec<(usize, f64)>,
}

impl<'a> TemplatePrior<'a> {
    /// Indexes `priors`: for each vertex, its 𝒥_I rows and the vertices mirrored onto it.
    pub fn new(priors: &'a Priors<'a>) -> Self {
        let n = priors.vertex_mirror.len();
        let mut regressor_of = vec![Vec::new(); n];
        for (m, row) in priors.initial_regressor.iter().enumerate() {
            for &(v, a) in row {
                regressor_of[v as usize].push((m, a, row.len() as f64));
            }
        }
        let mut mirrored_from = vec![Vec::new(); n];
        for (w, &u) in priors.vertex_mirror.iter().enumerate() {
            if u as usize != w {
                mirrored_from[u as usize].push(w);
            }
        }
        TemplatePrior {
            priors,
            regressor_of,
            mirrored_from,
        }
    }

    /// The joints whose E_J rows contain vertex `v`.
    pub fn regressor_joints(&self, v: usize) -> impl Iterator<Item = usize> + '_ {
        self.regressor_of[v].iter().map(|e| e.0)
    }

    /// The terms at vertex `v` of `template`; `residual_j[m]` = (𝒥_I T̂)_m − ĵ_m.
    pub fn at(&self, v: usize, template: &[DVec3], residual_j: &[DVec3]) -> VertexPrior {
        let (ly, lj) = (self.priors.lambda_y, self.priors.lambda_j);
        let mut diag = DVec3::ZERO;
        let mut grad = DVec3::ZERO;
        let u = self.priors.vertex_mirror[v] as usize;
        if u == v {
            // Residual (I − S) t = (2x, 0, 0).
            diag.x += 4.0 * ly;
            grad.x += 4.0 * ly * template[v].x;
        }
        let partners = (u != v).then_some(u).into_iter();
        for other in partners.chain(self.mirrored_from[v].iter().copied()) {
            diag += DVec3::splat(2.0 * ly);
            grad += ly * (template[v] - reflect(template[other]));
        }
        let mut joints = Vec::with_capacity(self.regressor_of[v].len());
        for &(m, a, len) in &self.regressor_of[v] {
            diag += DVec3::splat(lj * len * a * a);
            grad += lj * a * residual_j[m];
            joints.push((m, -lj * a));
        }
        VertexPrior { diag, grad, joints }
    }
}
