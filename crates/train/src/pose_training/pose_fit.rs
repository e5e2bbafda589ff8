//! The per-registration step (a) of pose training: θ_j and translation t_j minimising the vertex data
//! term with the subject's T̂, Ĵ and the global 𝒲, 𝒫 fixed, and their initialisation by the edge
//! objective (thesis Eq 5.15, Sec 5.4.3) on an average template, which needs no subject shape.
//! Both are dense Gauss–Newton problems (3K + 3 or 3K parameters) solved by Powell's dogleg.

use bodykit_autodiff::{dogleg, AutodiffError, Csr, DenseNormal, DoglegOptions, LeastSquares};
use bodykit_smpl::kinematics::Mat3;
use faer::Mat;

use super::posing::Skin;

/// A rest body: template (N) and rest joints (K).
#[derive(Clone, Copy)]
pub struct Rest<'a> {
    pub template: &'a [[f64; 3]],
    pub joints: &'a [[f64; 3]],
}

/// Σ_v ‖y_v(θ, t) − V_v‖² over parameters [θ | t].
struct VertexObjective<'a> {
    skin: &'a Skin<'a>,
    rest: Rest<'a>,
    target: &'a [[f64; 3]],
}

/// Σ_e ‖(y_a − y_b)(θ) − (V_a − V_b)‖² over the mesh edges e = (a, b), parameters θ (Eq 5.15).
struct EdgeObjective<'a> {
    skin: &'a Skin<'a>,
    rest: Rest<'a>,
    target: &'a [[f64; 3]],
    edges: &'a [[u32; 2]],
}

fn split(x: &[f64]) -> (&[f64], [f64; 3]) {
    let k3 = x.len() - 3;
    (&x[..k3], [x[k3], x[k3 + 1], x[k3 + 2]])
}

impl VertexObjective<'_> {
    fn residuals(&self, x: &[f64], jac: Option<&mut Vec<f64>>) -> Vec<f64> {
        let (pose, t) = split(x);
        let (Rest { template, joints }, skin) = (self.rest, self.skin);
        let y = match jac {
            Some(j) => skin.pose_jacobian(template, joints, pose, t, j),
            None => skin.pose(template, joints, pose, t).vertices,
        };
        y.iter()
            .zip(self.target)
            .flat_map(|(a, b)| (0..3).map(move |c| a[c] - b[c]))
            .collect()
    }
}

impl LeastSquares for VertexObjective<'_> {
    fn num_params(&self) -> usize {
        3 * self.skin.layout.num_joints() + 3
    }
    fn num_residuals(&self) -> usize {
        3 * self.target.len()
    }
    fn evaluate(&self, x: &[f64], jacobian: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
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

impl EdgeObjective<'_> {
    fn residuals(&self, pose: &[f64], jac: Option<&mut Vec<f64>>) -> Vec<f64> {
        let (Rest { template, joints }, skin) = (self.rest, self.skin);
        let k3 = pose.len();
        let mut vj = Vec::new();
        let y = match jac {
            Some(_) => skin.pose_jacobian(template, joints, pose, [0.0; 3], &mut vj),
            None => skin.pose(template, joints, pose, [0.0; 3]).vertices,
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
    fn evaluate(&self, x: &[f64], jacobian: bool) -> Result<(Vec<f64>, Option<Csr>), AutodiffError> {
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

/// Dogleg with `iterations` steps at most, stopping early on a relative cost decrease below 1e-10.
fn options(iterations: usize) -> DoglegOptions {
    DoglegOptions {
        max_iter: iterations,
        e_3: 1e-10,
        ..DoglegOptions::default()
    }
}

/// Refines pose `x0` = [θ | t] of `target` on the rest body; returns [θ | t] and ½‖r‖².
pub fn fit(
    skin: &Skin,
    rest: Rest,
    target: &[[f64; 3]],
    x0: &[f64],
    iterations: usize,
) -> Result<(Vec<f64>, f64), AutodiffError> {
    let problem = VertexObjective { skin, rest, target };
    let report = dogleg(&problem, x0, &options(iterations))?;
    Ok((report.x, report.final_cost))
}

/// Initial [θ | t] of `target` without its subject's shape (Sec 5.4.3): the root orientation from the
/// rigid Procrustes alignment of the rest template, the pose from the edge objective (Eq 5.15) on
/// `rest`, and the translation that matches the centroids.
pub fn initialise(
    skin: &Skin,
    rest: Rest,
    target: &[[f64; 3]],
    edges: &[[u32; 2]],
    iterations: usize,
) -> Result<Vec<f64>, AutodiffError> {
    let k3 = 3 * skin.layout.num_joints();
    let mut pose = vec![0.0; k3];
    pose[..3].copy_from_slice(&axis_angle(&procrustes(rest.template, target)));
    let problem = EdgeObjective {
        skin,
        rest,
        target,
        edges,
    };
    let mut x = dogleg(&problem, &pose, &options(iterations))?.x;
    let posed = skin.pose(rest.template, rest.joints, &x, [0.0; 3]).vertices;
    let n = target.len().max(1) as f64;
    let t: [f64; 3] = core::array::from_fn(|c| {
        target.iter().zip(&posed).map(|(a, b)| a[c] - b[c]).sum::<f64>() / n
    });
    x.extend(t);
    Ok(x)
}

/// The rotation R minimising Σ ‖R(a − ā) − (b − b̄)‖² (Kabsch).
fn procrustes(a: &[[f64; 3]], b: &[[f64; 3]]) -> Mat3 {
    let n = a.len().max(1) as f64;
    let mean = |p: &[[f64; 3]]| -> [f64; 3] {
        core::array::from_fn(|c| p.iter().map(|q| q[c]).sum::<f64>() / n)
    };
    let (ma, mb) = (mean(a), mean(b));
    let h = Mat::from_fn(3, 3, |r, c| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p[r] - ma[r]) * (q[c] - mb[c]))
            .sum::<f64>()
    });
    let Ok(svd) = h.thin_svd() else {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    };
    let (u, v) = (svd.U(), svd.V());
    // R = V diag(1, 1, d) Uᵀ with d = det(V Uᵀ), so R is a proper rotation.
    let vu = Mat::from_fn(3, 3, |r, c| (0..3).map(|i| v[(r, i)] * u[(c, i)]).sum::<f64>());
    let det = vu[(0, 0)] * (vu[(1, 1)] * vu[(2, 2)] - vu[(1, 2)] * vu[(2, 1)])
        - vu[(0, 1)] * (vu[(1, 0)] * vu[(2, 2)] - vu[(1, 2)] * vu[(2, 0)])
        + vu[(0, 2)] * (vu[(1, 0)] * vu[(2, 1)] - vu[(1, 1)] * vu[(2, 0)]);
    let d = [1.0, 1.0, det.signum()];
    core::array::from_fn(|r| {
        core::array::from_fn(|c| (0..3).map(|i| v[(r, i)] * d[i] * u[(c, i)]).sum::<f64>())
    })
}

/// The axis-angle vector of a rotation matrix (log map), angle in [0, π].
fn axis_angle(r: &Mat3) -> [f64; 3] {
    let cos = ((r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0).clamp(-1.0, 1.0);
    let angle = cos.acos();
    let s = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    if angle < 1e-6 {
        return s.map(|x| 0.5 * x);
    }
    if angle < std::f64::consts::PI - 1e-3 {
        let f = angle / (2.0 * angle.sin());
        return s.map(|x| f * x);
    }
    // Near π: the axis from the largest diagonal entry of (R + I)/2 = a aᵀ.
    let i = (0..3)
        .max_by(|&a, &b| r[a][a].total_cmp(&r[b][b]))
        .unwrap_or(0);
    let mut axis = [0.0; 3];
    axis[i] = ((r[i][i] + 1.0) / 2.0).max(0.0).sqrt();
    for j in (0..3).filter(|&j| j != i) {
        axis[j] = (r[i][j] + r[j][i]) / (4.0 * axis[i]);
    }
    let sign = if (0..3).map(|c| axis[c] * s[c]).sum::<f64>() < 0.0 {
        -1.0
    } else {
        1.0
    };
    axis.map(|a| sign * angle * a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bodykit_smpl::kinematics::rodrigues;

    #[test]
    fn log_map_inverts_rodrigues() {
        for w in [[0.0, 0.0, 0.0], [0.3, -0.2, 0.1], [0.0, 3.1, 0.0], [1.2, 0.4, -2.0]] {
            let back = axis_angle(&rodrigues(w));
            for c in 0..3 {
                assert!((back[c] - w[c]).abs() < 1e-6, "{w:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn procrustes_recovers_a_rotation() {
        let a: Vec<[f64; 3]> = (0..20)
            .map(|i| {
                let t = i as f64;
                [t.sin(), (1.3 * t).cos(), 0.1 * t]
            })
            .collect();
        let r = rodrigues([0.2, 0.7, -0.3]);
        let b: Vec<[f64; 3]> = a
            .iter()
            .map(|&p| {
                let q = bodykit_smpl::kinematics::mat_vec(&r, p);
                [q[0] + 1.0, q[1], q[2] - 2.0]
            })
            .collect();
        let est = procrustes(&a, &b);
        for i in 0..3 {
            for j in 0..3 {
                assert!((est[i][j] - r[i][j]).abs() < 1e-9);
            }
        }
    }
}
