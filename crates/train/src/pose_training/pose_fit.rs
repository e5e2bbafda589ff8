//! The initial poses of pose training (thesis Sec 5.4.3): θ_j from the edge objective (Eq 5.15) on an
//! average template, which needs no subject shape, as a dense Gauss–Newton problem in 3K parameters
//! solved by Powell's dogleg; then the translation that matches the centroids.

use bodykit_autodiff::{dogleg, AutodiffError, Csr, DenseNormal, DoglegOptions, LeastSquares};

use super::posing::Skin;
use bodykit_smpl::kinematics::axis_angle;
use bodykit_smpl::rigid::procrustes;
use glam::DVec3;

/// A rest body: template (N) and rest joints (K).
#[derive(Clone, Copy)]
pub struct Rest<'a> {
    /// Rest vertices, N.
    pub template: &'a [DVec3],
    /// Rest joints, K.
    pub joints: &'a [DVec3],
}

/// Σ_e ‖(y_a − y_b)(θ) − (V_a − V_b)‖² over the mesh edges e = (a, b), parameters θ (Eq 5.15).
struct EdgeObjective<'a> {
    skin: &'a Skin<'a>,
    rest: Rest<'a>,
    target: &'a [DVec3],
    edges: &'a [[u32; 2]],
}

impl EdgeObjective<'_> {
    fn residuals(&self, pose: &[f64], jac: Option<&mut Vec<f64>>) -> Vec<f64> {
        let (Rest { template, joints }, skin) = (self.rest, self.skin);
        let k3 = pose.len();
        let mut vj = Vec::new();
        let y = match jac {
            Some(_) => skin.pose_jacobian(template, joints, pose, DVec3::ZERO, &mut vj),
            None => skin.pose(template, joints, pose, DVec3::ZERO).vertices,
        };
        let (v, t) = (&y, self.target);
        let r = self
            .edges
            .iter()
            .flat_map(|&[a, b]| {
                let (a, b) = (a as usize, b as usize);
                (0..3).map(move |c| (v[a][c] - v[b][c]) - (t[a][c] - t[b][c]))
            })
            .collect();
        if let Some(j) = jac {
            let nc = k3 + 3;
            j.clear();
            j.reserve(3 * self.edges.len() * k3);
            for &[a, b] in self.edges {
                for c in 0..3 {
                    let ra = &vj[(3 * a as usize + c) * nc..][..k3];
                    let rb = &vj[(3 * b as usize + c) * nc..][..k3];
                    j.extend(ra.iter().zip(rb).map(|(p, q)| p - q));
                }
            }
        }
        r
    }
}

impl LeastSquares for EdgeObjective<'_> {
    fn num_params(&self) -> usize {
        3 * self.skin.layout.num_joints()
    }
    fn num_residuals(&self) -> usize {
        3 * self.edges.len()
    }
    fn evaluate(
        &self,
        x: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
        if !jacobian {
            return Ok((self.residuals(x, None), None));
        }
        let mut j = Vec::new();
        let r = self.residuals(x, Some(&mut j));
        let csr = Csr::from_dense(r.len(), self.num_params(), &j)?;
        Ok((r, Some(csr)))
    }
    fn normal_equations(&self, x: &[f64]) -> Result<DenseNormal, AutodiffError> {
        let mut j = Vec::new();
        let r = self.residuals(x, Some(&mut j));
        DenseNormal::from_dense(&r, self.num_params(), &j)
    }
}

/// Dogleg with `iterations` steps at most, stopping early on a relative cost decrease below 1e-6.
fn options(iterations: usize) -> DoglegOptions {
    DoglegOptions {
        max_iter: iterations,
        e_3: 1e-6,
        ..DoglegOptions::default()
    }
}

/// Initial [θ | t] of `target` without its subject's shape (Sec 5.4.3): the root orientation from the
/// rigid Procrustes alignment of the rest template, the pose from the edge objective (Eq 5.15) on
/// `rest`, and the translation that matches the centroids.
pub fn initialise(
    skin: &Skin,
    rest: Rest,
    target: &[DVec3],
    edges: &[[u32; 2]],
    iterations: usize,
) -> Result<Vec<f64>, AutodiffError> {
    let k3 = 3 * skin.layout.num_joints();
    let mut pose = vec![0.0; k3];
    axis_angle(&procrustes(rest.template, target)).write_to_slice(&mut pose[..3]);
    let problem = EdgeObjective {
        skin,
        rest,
        target,
        edges,
    };
    let mut x = dogleg(&problem, &pose, &options(iterations))?.x;
    let posed = skin
        .pose(rest.template, rest.joints, &x, DVec3::ZERO)
        .vertices;
    let n = target.len().max(1) as f64;
    let t = target
        .iter()
        .zip(&posed)
        .map(|(a, b)| *a - *b)
        .sum::<DVec3>()
        / n;
    x.extend([t.x, t.y, t.z]);
    Ok(x)
}
