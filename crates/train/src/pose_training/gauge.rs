//! The rigid gauge of the per-subject unknowns. Moving a subject's rest template and joints rigidly,
//! (T̂, Ĵ) ↦ (QT̂ + c, QĴ + c), while every registration's root rotation becomes R_0 Qᵀ, the other
//! joints' axis-angles Qω and the translation absorbs the root's move, leaves every LBS-posed vertex
//! unchanged (up to the pose correctives, whose features change). E_D cannot fix it, so after each
//! subject step the subject is aligned to the reference template by Procrustes and its poses follow.

use bodykit_smpl::kinematics::{axis_angle, mat_mul, mat_vec, rodrigues, transpose, Mat3};
use faer::Mat;

/// Moves `template` and `joints` onto `reference` rigidly (rotation about the centroids) and rewrites the
/// subject's `[θ | t]` parameter vectors so the posed bodies stay where they were.
pub fn align(
    reference: &[[f64; 3]],
    template: &mut [[f64; 3]],
    joints: &mut [[f64; 3]],
    params: &mut [&mut Vec<f64>],
) {
    let q = procrustes(template, reference);
    let (from, to) = (centroid(template), centroid(reference));
    let map = |p: [f64; 3]| -> [f64; 3] {
        let r = mat_vec(&q, [p[0] - from[0], p[1] - from[1], p[2] - from[2]]);
        [r[0] + to[0], r[1] + to[1], r[2] + to[2]]
    };
    let old_root = joints[0];
    template.iter_mut().for_each(|p| *p = map(*p));
    joints.iter_mut().for_each(|p| *p = map(*p));
    let qt = transpose(&q);
    for x in params.iter_mut() {
        let k3 = x.len() - 3;
        let root = mat_mul(&rodrigues([x[0], x[1], x[2]]), &qt);
        x[..3].copy_from_slice(&axis_angle(&root));
        for w in x[3..k3].chunks_exact_mut(3) {
            let r = mat_vec(&q, [w[0], w[1], w[2]]);
            w.copy_from_slice(&r);
        }
        (0..3).for_each(|c| x[k3 + c] += old_root[c] - joints[0][c]);
    }
}

fn centroid(p: &[[f64; 3]]) -> [f64; 3] {
    let n = p.len().max(1) as f64;
    core::array::from_fn(|c| p.iter().map(|q| q[c]).sum::<f64>() / n)
}

/// The rotation R minimising Σ ‖R(a − ā) − (b − b̄)‖² (Kabsch).
pub fn procrustes(a: &[[f64; 3]], b: &[[f64; 3]]) -> Mat3 {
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
    let vu = Mat::from_fn(3, 3, |r, c| {
        (0..3).map(|i| v[(r, i)] * u[(c, i)]).sum::<f64>()
    });
    let det = vu[(0, 0)] * (vu[(1, 1)] * vu[(2, 2)] - vu[(1, 2)] * vu[(2, 1)])
        - vu[(0, 1)] * (vu[(1, 0)] * vu[(2, 2)] - vu[(1, 2)] * vu[(2, 0)])
        + vu[(0, 2)] * (vu[(1, 0)] * vu[(2, 1)] - vu[(1, 1)] * vu[(2, 0)]);
    let d = [1.0, 1.0, det.signum()];
    core::array::from_fn(|r| {
        core::array::from_fn(|c| (0..3).map(|i| v[(r, i)] * d[i] * u[(c, i)]).sum::<f64>())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_map_inverts_rodrigues() {
        for w in [
            [0.0, 0.0, 0.0],
            [0.3, -0.2, 0.1],
            [0.0, 3.1, 0.0],
            [1.2, 0.4, -2.0],
        ] {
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

    #[test]
    fn alignment_leaves_posed_bodies_unchanged_without_correctives() {
        use crate::pose_training::posing::Skin;
        use bodykit_smpl::influences::Influences;
        let model = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let inf = Influences::from_dense(&model.weights, model.num_joints());
        // The alignment rotates the rest frame, which pose correctives do not commute with.
        let no_correctives = vec![0.0; model.posedirs.len()];
        let skin = Skin {
            layout: &model,
            influences: &inf,
            posedirs: &no_correctives,
        };
        // A subject: the template tilted and moved.
        let tilt = rodrigues([0.2, -0.1, 0.05]);
        let mut template: Vec<[f64; 3]> = model
            .v_template
            .iter()
            .map(|&p| {
                let q = mat_vec(&tilt, p);
                [q[0] + 0.03, q[1] - 0.05, q[2]]
            })
            .collect();
        let mut joints = model.regress_joints(&template);
        let mut x: Vec<f64> = (0..72).map(|i| 0.2 * (i as f64 * 0.7).sin()).collect();
        x.extend([0.1, 0.2, -0.3]);
        let before = skin.pose(&template, &joints, &x[..72], [x[72], x[73], x[74]]);
        align(&model.v_template, &mut template, &mut joints, &mut [&mut x]);
        let after = skin.pose(&template, &joints, &x[..72], [x[72], x[73], x[74]]);
        for (a, b) in before.vertices.iter().zip(&after.vertices) {
            (0..3).for_each(|c| assert!((a[c] - b[c]).abs() < 1e-9));
        }
        for (a, b) in template.iter().zip(&model.v_template) {
            (0..3).for_each(|c| assert!((a[c] - b[c]).abs() < 1e-9));
        }
    }
}
