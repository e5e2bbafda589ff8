//! The rigid gauge of the per-subject unknowns. Moving a subject's rest template and joints rigidly,
//! (T̂, Ĵ) ↦ (QT̂ + c, QĴ + c), while every registration's root rotation becomes R_0 Qᵀ, the other
//! joints' axis-angles Qω and the translation absorbs the root's move, leaves every LBS-posed vertex
//! unchanged (up to the pose correctives, whose features change). E_D cannot fix it, so after each
//! subject step the subject is aligned to the reference template by Procrustes and its poses follow.

use bodykit_smpl::kinematics::{axis_angle, rodrigues};
use bodykit_smpl::rigid::{centroid, procrustes};
use glam::DVec3;

/// Moves `template` and `joints` onto `reference` rigidly (rotation about the centroids) and rewrites the
/// subject's `[θ | t]` parameter vectors so the posed bodies stay where they were.
pub fn align(
    reference: &[DVec3],
    template: &mut [DVec3],
    joints: &mut [DVec3],
    params: &mut [&mut Vec<f64>],
) {
    let q = procrustes(template, reference);
    let (from, to) = (centroid(template), centroid(reference));
    let map = |p: DVec3| q * (p - from) + to;
    let old_root = joints[0];
    template.iter_mut().for_each(|p| *p = map(*p));
    joints.iter_mut().for_each(|p| *p = map(*p));
    let qt = q.transpose();
    for x in params.iter_mut() {
        let k3 = x.len() - 3;
        let root = rodrigues(DVec3::from_slice(&x[..3])) * qt;
        axis_angle(&root).write_to_slice(&mut x[..3]);
        for w in x[3..k3].chunks_exact_mut(3) {
            (q * DVec3::from_slice(w)).write_to_slice(w);
        }
        let t = DVec3::from_slice(&x[k3..]) + (old_root - joints[0]);
        t.write_to_slice(&mut x[k3..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_map_inverts_rodrigues() {
        for w in [
            DVec3::ZERO,
            DVec3::new(0.3, -0.2, 0.1),
            DVec3::new(0.0, 3.1, 0.0),
            DVec3::new(1.2, 0.4, -2.0),
        ] {
            let back = axis_angle(&rodrigues(w));
            assert!(back.abs_diff_eq(w, 1e-6), "{w:?} -> {back:?}");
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
        let tilt = rodrigues(DVec3::new(0.2, -0.1, 0.05));
        let mut template: Vec<DVec3> = model
            .v_template
            .iter()
            .map(|&p| tilt * p + DVec3::new(0.03, -0.05, 0.0))
            .collect();
        let mut joints = model.regress_joints(&template);
        let mut x: Vec<f64> = (0..72).map(|i| 0.2 * (i as f64 * 0.7).sin()).collect();
        x.extend([0.1, 0.2, -0.3]);
        let trans = |x: &[f64]| DVec3::from_slice(&x[72..]);
        let before = skin.pose(&template, &joints, &x[..72], trans(&x));
        align(&model.v_template, &mut template, &mut joints, &mut [&mut x]);
        let after = skin.pose(&template, &joints, &x[..72], trans(&x));
        for (a, b) in before.vertices.iter().zip(&after.vertices) {
            assert!(a.abs_diff_eq(*b, 1e-9));
        }
        for (a, b) in template.iter().zip(&model.v_template) {
            assert!(a.abs_diff_eq(*b, 1e-9));
        }
    }
}
