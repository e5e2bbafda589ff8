//! The body model as an autodiff [`Node`]: x = [β | θ | t] ↦ posed vertex positions, with the
//! analytic LBS Jacobian, so fitting code composes it with any other residual.

use bodykit_autodiff::{AutodiffError, Csr, Node};

use crate::body_params::BodyParams;
use crate::error::SmplError;
use crate::jacobian::JacobianModel;
use crate::model::Model;
use crate::points::flat;

/// `[betas (num_betas) | pose (3K) | trans (3)]` ↦ xyz of the chosen vertices (all if `None`).
#[derive(Debug, Clone)]
pub struct BodyNode<'a> {
    model: &'a Model,
    /// The model with its joint regressor prepared once, for the Jacobians.
    jacobian: JacobianModel<'a>,
    num_betas: usize,
    vertices: Option<Vec<u32>>,
}

impl<'a> BodyNode<'a> {
    /// A node over the first `num_betas` shape components and the given vertex subset.
    pub fn new(
        model: &'a Model,
        num_betas: usize,
        vertices: Option<Vec<u32>>,
    ) -> Result<Self, SmplError> {
        if num_betas > model.num_betas {
            return Err(SmplError::shape(
                &model.source,
                "betas",
                format!("at most {}", model.num_betas),
                num_betas,
            ));
        }
        let n = model.num_vertices();
        if let Some(&bad) = vertices.iter().flatten().find(|&&v| v as usize >= n) {
            return Err(SmplError::value(
                &model.source,
                "vertices",
                format!("index {bad} >= {n}"),
            ));
        }
        Ok(BodyNode {
            model,
            jacobian: JacobianModel::new(model),
            num_betas,
            vertices,
        })
    }

    /// The body at x = [β | θ | t].
    fn body(&self, x: &[f64]) -> Result<BodyParams, AutodiffError> {
        if x.len() != self.input_len() {
            return Err(AutodiffError::shape(
                "BodyNode input",
                self.input_len(),
                x.len(),
            ));
        }
        Ok(BodyParams::from_vector(x, self.num_betas))
    }
}

impl Node for BodyNode<'_> {
    fn input_len(&self) -> usize {
        self.num_betas + 3 * self.model.num_joints() + 3
    }

    fn output_len(&self) -> usize {
        3 * self
            .vertices
            .as_ref()
            .map_or(self.model.num_vertices(), Vec::len)
    }

    fn eval(&self, x: &[f64], jacobian: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        let body = self.body(x)?;
        let to_ad = |e: SmplError| AutodiffError::invalid("BodyNode", e);
        let sel = self.vertices.as_deref();
        if jacobian {
            let (out, jac) = self.jacobian.forward_jacobian(&body, sel).map_err(to_ad)?;
            let y = flat(&out.vertices).to_vec();
            let csr = Csr::from_dense(y.len(), self.input_len(), &jac)?;
            Ok((y, Some(csr)))
        } else {
            let verts = match sel {
                Some(s) => self.jacobian.posed_vertices(&body, s).map_err(to_ad)?,
                None => {
                    self.model
                        .forward(&body, crate::Skinning::Lbs)
                        .map_err(to_ad)?
                        .vertices
                }
            };
            Ok((flat(&verts).to_vec(), None))
        }
    }
}
