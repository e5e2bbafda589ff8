//! A subject's rest joints Ĵ_i and all its poses [θ_j | t_j] solved together, template fixed.
//! Alternating the two converges very slowly: a wrong joint centre is almost compensated by slightly
//! wrong rotations, and back. Jointly it is a bundle-adjustment problem: each registration's 75 pose
//! parameters couple only to the 3K joint coordinates, so Levenberg–Marquardt eliminates the pose
//! blocks (Schur complement) and solves a 3K × 3K system per iteration.

use bodykit_smpl::kinematics::Rig;
use bodykit_smpl::model::regress;
use bodykit_smpl::points::flat;
use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef, Side};
use glam::DVec3;

use super::energy::squared_distance;
use super::mirror::reflect;
use super::posing::{joint_differences, Skin};
use super::subject::Priors;
use crate::error::{Result, TrainError};

/// One registration of the subject and its [θ | t], updated in place.
pub struct Registration<'a> {
    /// The registration V_j, N vertices.
    pub target: &'a [DVec3],
    /// Its `[θ_j | t_j]`, 3K + 3 values, replaced by the solve's.
    pub params: &'a mut Vec<f64>,
}

/// Runs `iterations` LM iterations on Σ_j ‖y_j − V_j‖² + λ_J ‖𝒥_I T̂ − Ĵ‖² + λ_Y λ_U ‖Ĵ − U(Ĵ)‖².
pub fn solve(
    skin: &Skin,
    template: &[DVec3],
    joints: &mut [DVec3],
    registrations: &mut [Registration],
    priors: &Priors,
    iterations: usize,
) -> Result<()> {
    let layout = skin.layout;
    let k = layout.num_joints();
    let (nj, np) = (3 * k, 3 * k + 3);
    let regressed = regress(priors.initial_regressor, template);
    let subtree = skin.subtree_weights();
    let mut mu = 1e-4;
    let mut jac = Vec::new();
    let current = registrations
        .iter()
        .map(|reg| (reg.target, reg.params.as_slice()));
    let mut cost = total_cost(skin, template, joints, current, &regressed, priors);
    for _ in 0..iterations {
        let mut s = Mat::<f64>::zeros(nj, nj);
        let mut rhs = Mat::<f64>::zeros(nj, 1);
        let mut blocks = Vec::with_capacity(registrations.len());
        for reg in registrations.iter() {
            let (pose, t) = split(reg.params);
            let y = skin.pose_jacobian(template, joints, pose, t, &mut jac);
            let e: Vec<DVec3> = y.iter().zip(reg.target).map(|(a, b)| *a - *b).collect();
            let e = flat(&e);
            let jj = joint_jacobian(skin, &subtree, joints, pose);
            let rows = e.len();
            let jt = MatRef::from_row_major_slice(&jac, rows, np);
            let jjm = MatRef::from_row_major_slice(&jj, rows, nj);
            let em = MatRef::from_column_major_slice(e, rows, 1);
            let mut arr = jt.transpose() * jt;
            (0..np).for_each(|i| arr[(i, i)] += mu * (1.0 + arr[(i, i)]));
            let arj = jt.transpose() * jjm;
            let gr = jt.transpose() * em;
            s += jjm.transpose() * jjm;
            rhs += jjm.transpose() * em;
            let llt = arr
                .llt(Side::Lower)
                .map_err(|e| numerical(format!("{e:?}")))?;
            let inv_arj = llt.solve(&arj);
            let inv_gr = llt.solve(&gr);
            s -= arj.transpose() * &inv_arj;
            rhs -= arj.transpose() * &inv_gr;
            blocks.push((inv_arj, inv_gr));
        }
        add_joint_priors(&mut s, &mut rhs, 0, joints, &regressed, priors);
        (0..nj).for_each(|i| s[(i, i)] += mu * (1.0 + s[(i, i)]));
        let d_joints = s
            .llt(Side::Lower)
            .map_err(|e| numerical(format!("{e:?}")))?
            .solve(&rhs);
        let step_joints: Vec<DVec3> = (0..k)
            .map(|m| {
                let d = |c: usize| d_joints[(3 * m + c, 0)];
                joints[m] - DVec3::new(d(0), d(1), d(2))
            })
            .collect();
        let stepped: Vec<Vec<f64>> = registrations
            .iter()
            .zip(&blocks)
            .map(|(reg, (inv_arj, inv_gr))| {
                let d = inv_gr - inv_arj * &d_joints;
                reg.params
                    .iter()
                    .enumerate()
                    .map(|(i, x)| x - d[(i, 0)])
                    .collect()
            })
            .collect();
        let trial = registrations
            .iter()
            .zip(&stepped)
            .map(|(reg, p)| (reg.target, p.as_slice()));
        let new_cost = total_cost(skin, template, &step_joints, trial, &regressed, priors);
        if new_cost < cost {
            joints.copy_from_slice(&step_joints);
            for (reg, p) in registrations.iter_mut().zip(stepped) {
                *reg.params = p;
            }
            let done = (cost - new_cost) < 1e-9 * cost;
            cost = new_cost;
            mu = (mu / 3.0).max(1e-9);
            if done {
                break;
            }
        } else {
            mu *= 4.0;
        }
    }
    Ok(())
}

/// Adds the joint priors λ_J ‖Ĵ − 𝒥_I T̂‖² (`regressed` = 𝒥_I T̂, held fixed) and
/// λ_Y λ_U ‖Ĵ − U(Ĵ)‖² as Gauss–Newton terms: Hessian into `h`, gradient into `g`, for joints whose
/// coordinates start at row `offset`.
pub fn add_joint_priors(
    h: &mut Mat<f64>,
    g: &mut Mat<f64>,
    offset: usize,
    joints: &[DVec3],
    regressed: &[DVec3],
    priors: &Priors,
) {
    let (lj, ly) = (priors.lambda_j, priors.lambda_y * priors.lambda_u);
    for (m, j) in joints.iter().enumerate() {
        let u = priors.joint_mirror[m] as usize;
        for (c, sign) in [-1.0, 1.0, 1.0].into_iter().enumerate() {
            let (a, b) = (offset + 3 * m + c, offset + 3 * u + c);
            h[(a, a)] += lj;
            g[(a, 0)] += lj * (j[c] - regressed[m][c]);
            // Row: j_m,c − sign · j_u,c.
            let r = j[c] - sign * joints[u][c];
            h[(a, a)] += ly;
            h[(b, b)] += ly * sign * sign;
            h[(a, b)] -= ly * sign;
            h[(b, a)] -= ly * sign;
            g[(a, 0)] += ly * r;
            g[(b, 0)] -= ly * sign * r;
        }
    }
}

/// ∂y/∂Ĵ at a fixed pose, (3N, 3K) row-major: ∂y_v/∂j_m = s_vm (R_parent(m) − R_m) (see `subject`).
fn joint_jacobian(
    skin: &Skin,
    subtree: &[Vec<(usize, f64)>],
    joints: &[DVec3],
    pose: &[f64],
) -> Vec<f64> {
    let layout = skin.layout;
    let k = layout.num_joints();
    let rig = Rig::new(layout, joints.to_vec(), pose);
    let d = joint_differences(layout, &rig);
    let nj = 3 * k;
    let mut out = vec![0.0; 3 * subtree.len() * nj];
    for (v, s) in subtree.iter().enumerate() {
        for &(m, w) in s {
            for r in 0..3 {
                for c in 0..3 {
                    out[(3 * v + r) * nj + 3 * m + c] = w * d[m].col(c)[r];
                }
            }
        }
    }
    out
}

/// The minimised energy for the registrations' (target, [θ | t]).
fn total_cost<'a>(
    skin: &Skin,
    template: &[DVec3],
    joints: &[DVec3],
    registrations: impl Iterator<Item = (&'a [DVec3], &'a [f64])>,
    regressed: &[DVec3],
    priors: &Priors,
) -> f64 {
    let data: f64 = registrations
        .map(|(target, params)| {
            let (pose, t) = split(params);
            let y = skin.pose(template, joints, pose, t).vertices;
            squared_distance(&y, target)
        })
        .sum();
    let mut prior = 0.0;
    for (m, j) in joints.iter().enumerate() {
        let u = joints[priors.joint_mirror[m] as usize];
        prior += priors.lambda_j * j.distance_squared(regressed[m]);
        prior += priors.lambda_y * priors.lambda_u * j.distance_squared(reflect(u));
    }
    data + prior
}

fn split(x: &[f64]) -> (&[f64], DVec3) {
    let k3 = x.len() - 3;
    (&x[..k3], DVec3::from_slice(&x[k3..]))
}

fn numerical(what: String) -> TrainError {
    TrainError::Numerical {
        stage: "subject joints and poses",
        what,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground_truth::{generate, truth_model, DataSettings, TruthSettings};
    use crate::pose_training::mirror::mirror_map;
    use bodykit_smpl::influences::Influences;
    use bodykit_smpl::BodyParams;

    #[test]
    fn recovers_perturbed_joints_and_poses_from_noise_free_data() {
        let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let settings = TruthSettings {
            vertices: Some(300),
            ..TruthSettings::default()
        };
        let truth = truth_model(&base, &settings).unwrap();
        let data_settings = DataSettings {
            noise: 0.0,
            ..DataSettings::multi_pose(1, 6, 4)
        };
        let data = generate(&truth, &data_settings).unwrap();
        let k = truth.num_joints();
        let inf = Influences::from_dense(&truth.weights, k);
        let skin = Skin {
            layout: &truth,
            influences: &inf,
            posedirs: &truth.posedirs,
        };
        let zero = vec![0.0; 3 * k];
        let shaped = truth
            .forward(
                &BodyParams::new(data.bodies[0].betas.clone(), zero.to_vec(), DVec3::ZERO),
                Default::default(),
            )
            .unwrap();
        let mut joints: Vec<DVec3> = shaped
            .joints
            .iter()
            .enumerate()
            .map(|(m, j)| *j + DVec3::new(0.01 * (m as f64).sin(), 0.01, -0.01))
            .collect();
        let mut params: Vec<Vec<f64>> = (0..6)
            .map(|r| {
                let mut x: Vec<f64> = data.bodies[r].pose.iter().map(|a| a + 0.02).collect();
                x.extend_from_slice(data.bodies[r].trans.as_ref());
                x
            })
            .collect();
        let mut regs: Vec<Registration> = params
            .iter_mut()
            .zip(&data.clean)
            .map(|(p, t)| Registration {
                target: t,
                params: p,
            })
            .collect();
        let priors = Priors {
            vertex_mirror: &mirror_map(&truth.v_template),
            joint_mirror: &mirror_map(&shaped.joints),
            initial_regressor: &truth.j_regressor,
            lambda_y: 0.0,
            lambda_u: 0.0,
            lambda_j: 1e-9,
        };
        solve(
            &skin,
            &shaped.rest_vertices,
            &mut joints,
            &mut regs,
            &priors,
            30,
        )
        .unwrap();
        let worst = joints
            .iter()
            .zip(&shaped.joints)
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0, f64::max);
        // From 1–1.4 cm off to well under a millimetre (weakly observed leaf joints converge last).
        assert!(worst < 1e-3, "joint error {worst} m");
    }
}
