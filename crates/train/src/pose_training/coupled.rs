//! The coupled step of pose training: 𝒲, every subject's rest template T̂_i and joints Ĵ_i moved
//! together by Levenberg–Marquardt on Eq 5.14, with poses, translations and 𝒫 fixed. Alternating
//! them converges very slowly, because a blend-weight error is almost absorbed by shifted templates
//! and joints, and back.
//!
//! A vertex's unknowns (its weights on their current support, Σ w = 1 kept by the basis
//! e_a − e_last, and its position in each template) meet the other vertices' only through the
//! joints, so they are eliminated vertex by vertex (Schur complement) and one dense system over all
//! subjects' joints is solved per iteration; the template priors enter as in [`TemplatePrior`].

use bodykit_smpl::influences::Influences;
use bodykit_smpl::kinematics::{row_major, Rig};
use bodykit_smpl::model::regress;
use bodykit_smpl::Model;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use super::energy::{energies, Observed, State};
use super::posing::{joint_differences, transform, Skin};
use super::skeleton::add_joint_priors;
use super::subject::Priors;
use super::template_prior::TemplatePrior;
use crate::error::{Result, TrainError};

/// What the step holds fixed besides the poses.
pub struct Setup<'a> {
    /// Model whose `parents` define the kinematic tree.
    pub layout: &'a Model,
    /// 𝒫, (3N, 9(K−1)) row-major, fixed in this step.
    pub posedirs: &'a [f64],
    /// 𝒲_I, dense (N, K): the target of E_W.
    pub initial_weights: &'a [f64],
    /// The mirror maps, 𝒥_I and λ_Y, λ_U, λ_J of E_Y and E_J.
    pub priors: &'a Priors<'a>,
    /// λ_P of E_P (𝒫 is fixed here, so λ_P E_P only shifts the returned total energy).
    pub lambda_p: f64,
    /// λ_W of E_W = ‖𝒲 − 𝒲_I‖²_F.
    pub lambda_w: f64,
}

/// The unknowns, updated in place: dense (N, K) 𝒲, T̂_i and Ĵ_i.
pub struct Unknowns<'a> {
    /// 𝒲, dense (N, K) row-major, rows summing to 1.
    pub weights: &'a mut [f64],
    /// T̂_i per subject, N vertices each.
    pub templates: &'a mut [Vec<DVec3>],
    /// Ĵ_i per subject, K joints each.
    pub joints: &'a mut [Vec<DVec3>],
}

/// Runs up to `iterations` Levenberg–Marquardt iterations; returns the final total energy.
/// `progress(done, iterations)` is called before each; returning false stops with
/// [`TrainError::Interrupted`], `x` left at the last accepted step.
pub fn solve(
    setup: &Setup,
    registrations: &[Observed],
    x: &mut Unknowns,
    iterations: usize,
    progress: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<f64> {
    let layout = setup.layout;
    let k = layout.num_joints();
    let energy = |w: &[f64], t: &[Vec<DVec3>], j: &[Vec<DVec3>]| {
        let state = State {
            layout,
            weights: w,
            initial_weights: setup.initial_weights,
            posedirs: setup.posedirs,
            templates: t,
            joints: j,
        };
        energies(
            &state,
            registrations,
            setup.priors,
            setup.lambda_p,
            setup.lambda_w,
        )
        .total
    };
    let coupling = Coupling::new(setup);
    let mut cost = energy(x.weights, x.templates, x.joints);
    let mut mu = 1e-4;
    for it in 0..iterations {
        if !progress(it, iterations) {
            return Err(TrainError::Interrupted);
        }
        let step = coupling.step(registrations, x, mu)?;
        let mut weights = x.weights.to_vec();
        let mut templates = x.templates.to_vec();
        let mut joints = x.joints.to_vec();
        step.apply(k, &mut weights, &mut templates, &mut joints);
        let trial = energy(&weights, &templates, &joints);
        if trial < cost {
            x.weights.copy_from_slice(&weights);
            x.templates.clone_from_slice(&templates);
            x.joints.clone_from_slice(&joints);
            let done = cost - trial < 1e-9 * cost;
            cost = trial;
            mu = (mu / 3.0).max(1e-9);
            if done {
                break;
            }
        } else {
            mu *= 4.0;
        }
    }
    Ok(cost)
}

/// The step's fixed structure.
struct Coupling<'a> {
    setup: &'a Setup<'a>,
    prior: TemplatePrior<'a>,
}

/// One registration's skeleton at its pose, with D_m = R_parent(m) − R_m.
struct Frame {
    rig: Rig,
    feats: Vec<f64>,
    d: Vec<DMat3>,
    trans: DVec3,
    subject: usize,
}

/// What every vertex's elimination reads at the current state.
struct Linearisation<'a> {
    registrations: &'a [Observed<'a>],
    frames: Vec<Frame>,
    /// 𝒲 as sparse rows with 𝒫: pose-corrected rest vertices.
    skin: Skin<'a>,
    /// s_vm of each vertex (see [`Skin::subtree_weights`]).
    subtree: Vec<Vec<(usize, f64)>>,
    /// (𝒥_I T̂_i)_m − ĵ_im per subject.
    residual_j: Vec<Vec<DVec3>>,
}

/// A vertex after elimination: what back-substitution needs.
struct Eliminated {
    /// Joints this vertex couples to (local joint index l ↦ joint).
    joints: Vec<usize>,
    /// Joints of its weight support.
    support: Vec<usize>,
    /// The eliminated template position in each subject.
    subjects: Vec<Position>,
    /// A_uu'⁻¹, C_uj' per subject, g_u'.
    auu_inv: Vec<f64>,
    cuj: Vec<Vec<f64>>,
    gu: Vec<f64>,
}

/// One template position's block: A_tt⁻¹, its couplings A_tu (3 × nu) and C_tj (3 × 3L), g_t.
struct Position {
    ainv: DMat3,
    atu: Vec<f64>,
    ctj: Vec<f64>,
    gt: DVec3,
}

/// A vertex's share of a step: its weight support, δu and δt per subject.
struct VertexStep {
    support: Vec<usize>,
    du: Vec<f64>,
    dt: Vec<DVec3>,
}

/// A Levenberg–Marquardt step of all unknowns.
struct Step {
    vertices: Vec<VertexStep>,
    joints: Vec<f64>,
}

impl Step {
    fn apply(
        &self,
        k: usize,
        weights: &mut [f64],
        templates: &mut [Vec<DVec3>],
        joints: &mut [Vec<DVec3>],
    ) {
        for (v, VertexStep { support, du, dt }) in self.vertices.iter().enumerate() {
            let row = &mut weights[v * k..(v + 1) * k];
            if let Some((&last, rest)) = support.split_last() {
                for (&j, &d) in rest.iter().zip(du) {
                    row[j] += d;
                }
                row[last] -= du.iter().sum::<f64>();
                let old: Vec<f64> = support.iter().map(|&j| row[j]).collect();
                support.iter().for_each(|&j| row[j] = row[j].max(0.0));
                let sum: f64 = support.iter().map(|&j| row[j]).sum();
                if sum > 0.0 {
                    support.iter().for_each(|&j| row[j] /= sum);
                } else {
                    support.iter().zip(old).for_each(|(&j, o)| row[j] = o);
                }
            }
            for (t, d) in templates.iter_mut().zip(dt) {
                t[v] += *d;
            }
        }
        for (i, j) in joints.iter_mut().enumerate() {
            for (m, p) in j.iter_mut().enumerate() {
                *p += DVec3::from_slice(&self.joints[i * 3 * k + 3 * m..]);
            }
        }
    }
}

impl<'a> Coupling<'a> {
    fn new(setup: &'a Setup<'a>) -> Self {
        Coupling {
            setup,
            prior: TemplatePrior::new(setup.priors),
        }
    }

    /// Builds and solves the damped Gauss–Newton system at `x`.
    fn step(&self, registrations: &[Observed], x: &Unknowns, mu: f64) -> Result<Step> {
        let layout = self.setup.layout;
        let (n, k) = (layout.num_vertices(), layout.num_joints());
        let subjects = x.templates.len();
        let nj = 3 * k * subjects;
        let frames: Vec<Frame> = registrations
            .par_iter()
            .map(|r| {
                let k3 = r.params.len() - 3;
                let rig = Rig::new(layout, x.joints[r.subject].clone(), &r.params[..k3]);
                Frame {
                    d: joint_differences(layout, &rig),
                    feats: rig.pose_feature(),
                    rig,
                    trans: DVec3::from_slice(&r.params[k3..]),
                    subject: r.subject,
                }
            })
            .collect();
        let regressed: Vec<Vec<DVec3>> = x
            .templates
            .iter()
            .map(|t| regress(self.setup.priors.initial_regressor, t))
            .collect();
        let residual_j = regressed
            .iter()
            .zip(x.joints.iter())
            .map(|(r, j)| r.iter().zip(j).map(|(r, j)| *r - *j).collect())
            .collect();
        let influences = Influences::from_dense(x.weights, k);
        let skin = Skin {
            layout,
            influences: &influences,
            posedirs: self.setup.posedirs,
        };
        let lin = Linearisation {
            registrations,
            frames,
            subtree: skin.subtree_weights(),
            skin,
            residual_j,
        };
        let chunk = n.div_ceil(2 * rayon::current_num_threads().max(1)).max(1);
        let parts: Vec<(Vec<Eliminated>, Mat<f64>, Vec<f64>)> = (0..n)
            .collect::<Vec<_>>()
            .par_chunks(chunk)
            .map(|vs| {
                let mut h = Mat::<f64>::zeros(nj, nj);
                let mut g = vec![0.0; nj];
                let out = vs
                    .iter()
                    .map(|&v| self.eliminate(v, &lin, x, mu, &mut h, &mut g))
                    .collect();
                (out, h, g)
            })
            .collect();
        let mut h = Mat::<f64>::zeros(nj, nj);
        let mut g = Mat::<f64>::zeros(nj, 1);
        let mut eliminated = Vec::with_capacity(n);
        for (out, hp, gp) in parts {
            h += &hp;
            gp.iter().enumerate().for_each(|(i, &x)| g[(i, 0)] += x);
            eliminated.extend(out);
        }
        for (i, (r, j)) in regressed.iter().zip(x.joints.iter()).enumerate() {
            add_joint_priors(&mut h, &mut g, 3 * k * i, j, r, self.setup.priors);
        }
        (0..nj).for_each(|i| h[(i, i)] += mu);
        let dj = h
            .llt(Side::Lower)
            .map_err(|e| numerical(format!("{e:?}")))?
            .solve(&g);
        let joints: Vec<f64> = (0..nj).map(|i| -dj[(i, 0)]).collect();
        let vertices = eliminated
            .into_par_iter()
            .map(|e| e.back_substitute(k, &joints))
            .collect();
        Ok(Step { vertices, joints })
    }

    /// Accumulates vertex `v`'s normal equations, eliminates its unknowns and adds their Schur
    /// complement (and the joint-joint data terms) to `h`, `g`.
    fn eliminate(
        &self,
        v: usize,
        lin: &Linearisation,
        x: &Unknowns,
        mu: f64,
        h: &mut Mat<f64>,
        g: &mut [f64],
    ) -> Eliminated {
        let setup = self.setup;
        let k = setup.layout.num_joints();
        let subjects = x.templates.len();
        let row = &x.weights[v * k..(v + 1) * k];
        let support: Vec<usize> = lin
            .skin
            .influences
            .of(v)
            .iter()
            .map(|e| e.0 as usize)
            .collect();
        let nu = support.len().saturating_sub(1);
        // The joints that move the vertex (s_vm > 0) and those E_J ties it to.
        let moving = &lin.subtree[v];
        let mut joints: Vec<usize> = moving.iter().map(|e| e.0).collect();
        for m in self.prior.regressor_joints(v) {
            if !joints.contains(&m) {
                joints.push(m);
            }
        }
        let local = |m: usize| joints.iter().position(|&j| j == m).unwrap_or(0);
        let nl = 3 * joints.len();
        // Row-major 3×3 blocks, for the flat kernels below.
        let mut att = vec![[0.0; 9]; subjects];
        let mut atu = vec![vec![0.0; 3 * nu]; subjects];
        let mut ctj = vec![vec![0.0; 3 * nl]; subjects];
        let mut gt = vec![DVec3::ZERO; subjects];
        let mut hjj = vec![vec![0.0; nl * nl]; subjects];
        let mut gj = vec![vec![0.0; nl]; subjects];
        let mut cuj = vec![vec![0.0; nu * nl]; subjects];
        let mut auu = vec![0.0; nu * nu];
        let mut gu = vec![0.0; nu];
        let (mut ju, mut jj) = (vec![0.0; 3 * nu], vec![0.0; 3 * nl]);
        let mut q: Vec<DVec3> = Vec::with_capacity(support.len());
        for (r, f) in lin.registrations.iter().zip(&lin.frames) {
            let i = f.subject;
            let p = lin.skin.corrected(&x.templates[i], v, &f.feats);
            q.clear();
            q.extend(support.iter().map(|&j| transform(&f.rig, j, p)));
            let mut m3 = DMat3::ZERO;
            let mut e = f.trans;
            for (&j, qj) in support.iter().zip(&q) {
                let w = row[j];
                e += w * *qj;
                m3 += w * f.rig.world_rot[j];
            }
            e -= r.target[v];
            let e = e.as_ref();
            if let Some(ql) = q.last() {
                for a in 0..nu {
                    (0..3).for_each(|c| ju[c * nu + a] = q[a][c] - ql[c]);
                }
            }
            jj.iter_mut().for_each(|z| *z = 0.0);
            for &(m, s) in moving {
                let l = local(m);
                for c in 0..3 {
                    for b in 0..3 {
                        jj[c * nl + 3 * l + b] = s * f.d[m].col(b)[c];
                    }
                }
            }
            let mt = &row_major(&m3);
            add_at_b(&mut att[i], 1.0, mt, 3, mt, 3);
            add_at_b(&mut atu[i], 1.0, mt, 3, &ju, nu);
            add_at_b(&mut ctj[i], 1.0, mt, 3, &jj, nl);
            add_at_b(gt[i].as_mut(), 1.0, mt, 3, e, 1);
            add_at_b(&mut auu, 1.0, &ju, nu, &ju, nu);
            add_at_b(&mut gu, 1.0, &ju, nu, e, 1);
            add_at_b(&mut cuj[i], 1.0, &ju, nu, &jj, nl);
            add_at_b(&mut hjj[i], 1.0, &jj, nl, &jj, nl);
            add_at_b(&mut gj[i], 1.0, &jj, nl, e, 1);
        }
        for i in 0..subjects {
            let prior = self.prior.at(v, &x.templates[i], &lin.residual_j[i]);
            for c in 0..3 {
                att[i][4 * c] += prior.diag[c];
            }
            gt[i] += prior.grad;
            for (m, coef) in prior.joints {
                let l = local(m);
                (0..3).for_each(|c| ctj[i][c * nl + 3 * l + c] += coef);
            }
        }
        // E_W on the support, in the basis e_a − e_last.
        if let Some(&last) = support.last() {
            let dl = row[last] - setup.initial_weights[v * k + last];
            for a in 0..nu {
                let da = row[support[a]] - setup.initial_weights[v * k + support[a]];
                gu[a] += setup.lambda_w * (da - dl);
                for b in 0..nu {
                    auu[a * nu + b] += setup.lambda_w * if a == b { 2.0 } else { 1.0 };
                }
            }
        }
        for a in 0..nu {
            auu[a * nu + a] += mu * (1.0 + auu[a * nu + a]);
        }
        // Eliminate each template position, then the weights.
        let mut parts = Vec::with_capacity(subjects);
        for i in 0..subjects {
            let mut a = att[i];
            (0..3).for_each(|c| a[4 * c] += mu * (1.0 + a[4 * c]));
            let ai = inverse(&a, 3);
            let x_u = mul(&ai, 3, 3, &atu[i], nu);
            let y_j = mul(&ai, 3, 3, &ctj[i], nl);
            let z_g = mul(&ai, 3, 3, gt[i].as_ref(), 1);
            add_at_b(&mut auu, -1.0, &atu[i], nu, &x_u, nu);
            add_at_b(&mut cuj[i], -1.0, &atu[i], nu, &y_j, nl);
            add_at_b(&mut gu, -1.0, &atu[i], nu, &z_g, 1);
            add_at_b(&mut hjj[i], -1.0, &ctj[i], nl, &y_j, nl);
            add_at_b(&mut gj[i], -1.0, &ctj[i], nl, &z_g, 1);
            parts.push(Position {
                ainv: DMat3::from_cols_slice(&ai).transpose(),
                atu: std::mem::take(&mut atu[i]),
                ctj: std::mem::take(&mut ctj[i]),
                gt: gt[i],
            });
        }
        let auu_inv = inverse(&auu, nu);
        let global = |i: usize, l: usize| 3 * k * i + 3 * joints[l / 3] + l % 3;
        let e: Vec<Vec<f64>> = cuj.iter().map(|c| mul(&auu_inv, nu, nu, c, nl)).collect();
        let eg = mul(&auu_inv, nu, nu, &gu, 1);
        for i in 0..subjects {
            for a in 0..nl {
                let ga = global(i, a);
                g[ga] += gj[i][a] - (0..nu).map(|z| cuj[i][z * nl + a] * eg[z]).sum::<f64>();
                for b in 0..nl {
                    h[(ga, global(i, b))] += hjj[i][a * nl + b];
                }
            }
            for jx in 0..subjects {
                for a in 0..nl {
                    let ga = global(i, a);
                    for b in 0..nl {
                        let s: f64 = (0..nu)
                            .map(|z| cuj[i][z * nl + a] * e[jx][z * nl + b])
                            .sum();
                        h[(ga, global(jx, b))] -= s;
                    }
                }
            }
        }
        Eliminated {
            joints,
            support,
            subjects: parts,
            auu_inv,
            cuj,
            gu,
        }
    }
}

impl Eliminated {
    /// The vertex's step (support, δu, δt per subject) given the joints' step `dj`.
    fn back_substitute(self, k: usize, dj: &[f64]) -> VertexStep {
        let nu = self.gu.len();
        let nl = 3 * self.joints.len();
        let local_dj = |i: usize| -> Vec<f64> {
            (0..nl)
                .map(|l| dj[3 * k * i + 3 * self.joints[l / 3] + l % 3])
                .collect()
        };
        let mut rhs = self.gu.clone();
        for (i, c) in self.cuj.iter().enumerate() {
            let d = local_dj(i);
            for (a, r) in rhs.iter_mut().enumerate() {
                *r += (0..nl).map(|l| c[a * nl + l] * d[l]).sum::<f64>();
            }
        }
        let du: Vec<f64> = mul(&self.auu_inv, nu, nu, &rhs, 1)
            .into_iter()
            .map(|z| -z)
            .collect();
        let dt = self
            .subjects
            .iter()
            .enumerate()
            .map(|(i, Position { ainv, atu, ctj, gt })| {
                let d = local_dj(i);
                let r = |c: usize| {
                    gt[c]
                        + (0..nu).map(|a| atu[c * nu + a] * du[a]).sum::<f64>()
                        + (0..nl).map(|l| ctj[c * nl + l] * d[l]).sum::<f64>()
                };
                -(*ainv * DVec3::new(r(0), r(1), r(2)))
            })
            .collect();
        VertexStep {
            support: self.support,
            du,
            dt,
        }
    }
}

/// acc (p × q) += sign · aᵀ b for a (r × p) and b (r × q), all row-major with the same r.
fn add_at_b(acc: &mut [f64], sign: f64, a: &[f64], p: usize, b: &[f64], q: usize) {
    let rows = a.len().checked_div(p).unwrap_or(0);
    for r in 0..rows {
        for i in 0..p {
            let x = sign * a[r * p + i];
            if x == 0.0 {
                continue;
            }
            for j in 0..q {
                acc[i * q + j] += x * b[r * q + j];
            }
        }
    }
}

/// a (r × c) times b (c × q), row-major.
fn mul(a: &[f64], r: usize, c: usize, b: &[f64], q: usize) -> Vec<f64> {
    let mut out = vec![0.0; r * q];
    for i in 0..r {
        for z in 0..c {
            let x = a[i * c + z];
            for j in 0..q {
                out[i * q + j] += x * b[z * q + j];
            }
        }
    }
    out
}

/// The inverse of a small symmetric positive definite (n × n) row-major matrix.
fn inverse(a: &[f64], n: usize) -> Vec<f64> {
    if n == 0 {
        return Vec::new();
    }
    let m = Mat::from_fn(n, n, |r, c| a[r * n + c]);
    let inv = match m.llt(Side::Lower) {
        Ok(llt) => llt.solve(Mat::<f64>::identity(n, n)),
        Err(_) => Mat::zeros(n, n),
    };
    (0..n * n).map(|z| inv[(z / n, z % n)]).collect()
}

fn numerical(what: String) -> TrainError {
    TrainError::Numerical {
        stage: "coupled weights, templates and joints",
        what,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ground_truth::{generate, truth_model, DataSettings, TruthSettings};
    use crate::pose_training::mirror::mirror_map;
    use bodykit_smpl::BodyParams;

    #[test]
    fn recovers_weights_templates_and_joints_from_noise_free_data() {
        let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let settings = TruthSettings {
            vertices: Some(300),
            ..TruthSettings::default()
        };
        let truth = truth_model(&base, &settings).unwrap();
        let k = truth.num_joints();
        let data = generate(
            &truth,
            &DataSettings {
                noise: 0.0,
                ..DataSettings::multi_pose(2, 6, 7)
            },
        )
        .unwrap();
        let zero = vec![0.0; 3 * k];
        let rest: Vec<_> = [0, 6]
            .iter()
            .map(|&r| {
                truth
                    .forward(
                        &BodyParams::new(data.bodies[r].betas.clone(), zero.to_vec(), DVec3::ZERO),
                        Default::default(),
                    )
                    .unwrap()
            })
            .collect();
        // Start: weights moved on their support, templates 5 mm and joints 1 cm off.
        let mut weights = truth.weights.clone();
        for (v, row) in weights.chunks_exact_mut(k).enumerate() {
            row.iter_mut()
                .enumerate()
                .filter(|(_, w)| **w > 0.0)
                .for_each(|(j, w)| *w *= 1.0 + 0.3 * ((v * 7 + j) as f64).sin());
            let sum: f64 = row.iter().sum();
            row.iter_mut().for_each(|w| *w /= sum);
        }
        let mut templates: Vec<Vec<DVec3>> = rest
            .iter()
            .map(|b| {
                b.rest_vertices
                    .iter()
                    .enumerate()
                    .map(|(v, &p)| p + DVec3::splat(0.005 * (v as f64 * 1.3).cos()))
                    .collect()
            })
            .collect();
        let mut joints: Vec<Vec<DVec3>> = rest
            .iter()
            .map(|b| {
                b.joints
                    .iter()
                    .map(|&j| j + DVec3::new(0.01, -0.01, 0.0))
                    .collect()
            })
            .collect();
        let params: Vec<Vec<f64>> = (0..12)
            .map(|r| {
                [
                    data.bodies[r].pose.as_slice(),
                    data.bodies[r].trans.as_ref(),
                ]
                .concat()
            })
            .collect();
        let observed: Vec<Observed> = (0..12)
            .map(|r| Observed {
                target: &data.clean[r],
                subject: r / 6,
                params: &params[r],
            })
            .collect();
        let priors = Priors {
            vertex_mirror: &mirror_map(&truth.v_template),
            joint_mirror: &mirror_map(&rest[0].joints),
            initial_regressor: &truth.j_regressor,
            lambda_y: 0.0,
            lambda_u: 0.0,
            lambda_j: 1e-9,
        };
        let setup = Setup {
            layout: &truth,
            posedirs: &truth.posedirs,
            initial_weights: &truth.weights,
            priors: &priors,
            lambda_p: 0.0,
            lambda_w: 0.0,
        };
        let mut x = Unknowns {
            weights: &mut weights,
            templates: &mut templates,
            joints: &mut joints,
        };
        let cost = solve(&setup, &observed, &mut x, 30, &mut |_, _| true).unwrap();
        let worst = |a: &[DVec3], b: &[DVec3]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| (*p - *q).abs().max_element())
                .fold(0.0, f64::max)
        };
        let w_err = weights
            .iter()
            .zip(&truth.weights)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let t_err = (0..2).map(|i| worst(&templates[i], &rest[i].rest_vertices));
        let j_err = (0..2).map(|i| worst(&joints[i], &rest[i].joints));
        let (t_err, j_err) = (t_err.fold(0.0, f64::max), j_err.fold(0.0, f64::max));
        // From 30 % weight, 5 mm template and 1 cm joint errors towards the truth.
        // Measured: energy 1.3e-8, weights 1.0e-3, templates 22 µm, joints 2 µm; the largest weight
        // errors are on joints that barely move against each other in six poses.
        assert!(cost < 1e-7, "energy {cost}");
        assert!(
            w_err < 3e-3 && t_err < 5e-5 && j_err < 1e-5,
            "weights {w_err}, templates {t_err} m, joints {j_err} m"
        );
    }
}
