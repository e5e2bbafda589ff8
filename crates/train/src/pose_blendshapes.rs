//! The P-step of pose training (thesis Sec 5.4.1, eq 5.14 with W fixed): pose blend shapes 𝒫
//! minimising E_D + λ_P ‖𝒫‖²_F. Under LBS a posed vertex is A_v(θ)(t_v + P_v f(θ)) + b_v(θ)
//! (eqs 5.12, 5.13; A_v = Σ_k w_vk R_k, b_v = Σ_k w_vk t_k, f = R(θ) − R(θ*)), linear in the
//! vertex's rows P_v, so 𝒫 is one small ridge least-squares solve per vertex.

use crate::error::{Result, TrainError};
use bodykit_smpl::kinematics::Rig;
use bodykit_smpl::Model;
use glam::{DAffine3, DVec3};
use rayon::prelude::*;

/// One posed training mesh with its subject's rest template T̂ (without pose blend shapes) and
/// rest joints Ĵ, its pose θ and translation.
#[derive(Clone, Copy, Debug)]
pub struct PoseSample<'a> {
    /// T̂, N vertices.
    pub template: &'a [DVec3],
    /// Ĵ, K joints.
    pub joints: &'a [DVec3],
    /// θ, 3K axis-angle values.
    pub pose: &'a [f64],
    /// Translation t (m).
    pub trans: DVec3,
    /// The registration V, N vertices.
    pub target: &'a [DVec3],
}

/// Which joints' rotations may drive a vertex's pose blend shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// All 23 non-root joints (SMPL-LBS).
    Dense,
    /// Only the non-root joints with a non-zero blend weight at the vertex (Sparse SMPL, Sec 5.5.2).
    Influences,
}

/// Regularisation and sparsity of the solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// λ_P of eq 5.14 (the thesis uses 25), on ‖𝒫‖²_F against E_D summed over all samples (m²).
    pub lambda: f64,
    /// Which joints may drive each vertex's blend shapes.
    pub support: Support,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            lambda: 25.0,
            support: Support::Influences,
        }
    }
}

/// Per-sample skinning state: G'_k and the pose feature f(θ).
struct Posed {
    affines: Vec<DAffine3>,
    features: Vec<f64>,
}

/// Solves for 𝒫 with the blend weights and kinematic tree of `model` (its own posedirs are
/// ignored). Returns 𝒫 in `Model::posedirs` layout, (3N, 9(K−1)) row-major; entries outside a
/// vertex's support are zero.
pub fn solve(model: &Model, samples: &[PoseSample], settings: &Settings) -> Result<Vec<f64>> {
    check(model, samples, settings)?;
    let (n, k) = (model.num_vertices(), model.num_joints());
    let npf = model.num_pose_features();
    let posed: Vec<Posed> = samples
        .par_iter()
        .map(|s| {
            let rig = Rig::new(model, s.joints.to_vec(), s.pose);
            let affines = (0..k).map(|j| rig.rel_transform(j)).collect();
            Posed {
                affines,
                features: rig.pose_feature(),
            }
        })
        .collect();
    let mut posedirs = vec![0.0; 3 * n * npf];
    posedirs
        .par_chunks_mut(3 * npf)
        .enumerate()
        .try_for_each_init(Scratch::default, |scratch, (v, rows)| {
            let weights = &model.weights[v * k..(v + 1) * k];
            scratch.support.clear();
            scratch
                .support
                .extend((1..k).filter(|&j| match settings.support {
                    Support::Dense => true,
                    Support::Influences => weights[j] != 0.0,
                }));
            solve_vertex(v, weights, samples, &posed, settings.lambda, scratch)?;
            let m = 9 * scratch.support.len();
            for (c, row) in rows.chunks_exact_mut(npf).enumerate() {
                for (b, &j) in scratch.support.iter().enumerate() {
                    row[9 * (j - 1)..9 * j].copy_from_slice(&scratch.x[c * m + 9 * b..][..9]);
                }
            }
            Ok::<(), TrainError>(())
        })?;
    Ok(posedirs)
}

/// Buffers reused across the vertices one rayon worker solves.
#[derive(Default)]
struct Scratch {
    /// Non-root joints driving the vertex.
    support: Vec<usize>,
    /// The vertex's pose features for one sample, 9·|support|.
    f: Vec<f64>,
    /// Upper triangle of Σ_s (AᵀA)_q f fᵀ, interleaved: `[(i·M + j)·6 + q]`, q over the six
    /// entries of the symmetric 3×3 AᵀA.
    gram: Vec<f64>,
    /// Normal matrix (3M)², row-major, Cholesky-factored in place.
    normal: Vec<f64>,
    /// Right-hand side, then the solution x = vec(P_v), `[c·M + i]`.
    x: Vec<f64>,
}

/// Entries (c, c') of a symmetric 3×3 matrix, upper triangle, in the order of `Scratch::gram`.
const SYM: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// Builds and solves vertex `v`'s normal equations Σ_s (A_sᵀA_s ⊗ f_s f_sᵀ) + λI against
/// Σ_s A_sᵀ d_s ⊗ f_s, with d_s = V_s,v − trans − A_s t_v − b_s; the solution lands in `scratch.x`.
fn solve_vertex(
    v: usize,
    weights: &[f64],
    samples: &[PoseSample],
    posed: &[Posed],
    lambda: f64,
    scratch: &mut Scratch,
) -> Result<()> {
    let m = 9 * scratch.support.len();
    let dim = 3 * m;
    scratch.x.clear();
    scratch.x.resize(dim, 0.0);
    if m == 0 {
        return Ok(());
    }
    scratch.gram.clear();
    scratch.gram.resize(m * m * 6, 0.0);
    scratch.f.resize(m, 0.0);
    for (s, p) in samples.iter().zip(posed) {
        let mut a = DAffine3::ZERO;
        for (j, &w) in weights.iter().enumerate() {
            if w != 0.0 {
                a.matrix3 += w * p.affines[j].matrix3;
                a.translation += w * p.affines[j].translation;
            }
        }
        let d = s.target[v] - s.trans - a.transform_point3(s.template[v]);
        // AᵀA and Aᵀd, A = the 3×3 part of a.
        let col = |c: usize| a.matrix3.col(c);
        let ata = SYM.map(|(c, e)| col(c).dot(col(e)));
        let atd = [0, 1, 2].map(|c| col(c).dot(d));
        for (b, &j) in scratch.support.iter().enumerate() {
            scratch.f[9 * b..9 * b + 9].copy_from_slice(&p.features[9 * (j - 1)..9 * j]);
        }
        let f = &scratch.f;
        for i in 0..m {
            let fi = f[i];
            for (c, &h) in atd.iter().enumerate() {
                scratch.x[c * m + i] += h * fi;
            }
            let row = &mut scratch.gram[i * m * 6..(i + 1) * m * 6];
            for j in i..m {
                let ff = fi * f[j];
                let g = &mut row[j * 6..j * 6 + 6];
                for q in 0..6 {
                    g[q] += ata[q] * ff;
                }
            }
        }
    }
    // Assemble the full symmetric normal matrix: block (c, c') holds gram_q over (i, j).
    scratch.normal.clear();
    scratch.normal.resize(dim * dim, 0.0);
    for (q, &(c, e)) in SYM.iter().enumerate() {
        for i in 0..m {
            for j in i..m {
                let g = scratch.gram[(i * m + j) * 6 + q];
                for (r0, c0) in [(c, e), (e, c)] {
                    scratch.normal[(r0 * m + i) * dim + c0 * m + j] = g;
                    scratch.normal[(r0 * m + j) * dim + c0 * m + i] = g;
                }
            }
        }
    }
    for i in 0..dim {
        scratch.normal[i * dim + i] += lambda;
    }
    cholesky_solve(&mut scratch.normal, &mut scratch.x, dim).ok_or_else(|| TrainError::Numerical {
        stage: "pose blend shapes",
        what: format!("normal equations of vertex {v} are singular; raise lambda or add samples"),
    })
}

/// Solves the SPD system `a` x = `b` (a row-major dim², overwritten by its Cholesky factor; b
/// becomes x). None when `a` is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], dim: usize) -> Option<()> {
    for j in 0..dim {
        let mut d = a[j * dim + j];
        for k in 0..j {
            d -= a[j * dim + k] * a[j * dim + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return None;
        }
        let d = d.sqrt();
        a[j * dim + j] = d;
        for i in j + 1..dim {
            let mut s = a[i * dim + j];
            for k in 0..j {
                s -= a[i * dim + k] * a[j * dim + k];
            }
            a[i * dim + j] = s / d;
        }
    }
    for i in 0..dim {
        let s = b[i] - (0..i).map(|k| a[i * dim + k] * b[k]).sum::<f64>();
        b[i] = s / a[i * dim + i];
    }
    for i in (0..dim).rev() {
        let s = b[i] - (i + 1..dim).map(|k| a[k * dim + i] * b[k]).sum::<f64>();
        b[i] = s / a[i * dim + i];
    }
    Some(())
}

/// Checks sample sizes and values against the model; errors name the sample and the field.
fn check(model: &Model, samples: &[PoseSample], settings: &Settings) -> Result<()> {
    if !(settings.lambda >= 0.0 && settings.lambda.is_finite()) {
        return Err(TrainError::setting(
            "lambda",
            format!("{} must be finite and ≥ 0", settings.lambda),
        ));
    }
    if samples.is_empty() {
        return Err(TrainError::setting(
            "samples",
            "need at least one pose sample",
        ));
    }
    let (n, k) = (model.num_vertices(), model.num_joints());
    for (i, s) in samples.iter().enumerate() {
        let sizes = [
            ("template", s.template.len(), n),
            ("joints", s.joints.len(), k),
            ("pose", s.pose.len(), 3 * k),
            ("target", s.target.len(), n),
        ];
        for (field, found, expected) in sizes {
            if found != expected {
                return Err(TrainError::setting(
                    "samples",
                    format!("sample {i}: `{field}` has {found} entries, expected {expected}"),
                ));
            }
        }
        let finite = s
            .template
            .iter()
            .chain(s.joints)
            .chain(s.target)
            .chain([&s.trans])
            .all(|p| p.is_finite())
            && s.pose.iter().all(|x| x.is_finite());
        if !finite {
            return Err(TrainError::setting(
                "samples",
                format!("sample {i} holds a non-finite value"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose_sampling::euler_xyz_to_axis_angle;
    use bodykit_autodiff::random::SplitMix64;
    use bodykit_smpl::BodyParams;
    use bodykit_smpl::{Gender, Skinning};

    /// A 4-joint chain (root, 1, 2 under 1, 3 under root) with 8 vertices, each blended from up
    /// to three joints, and random pose blend shapes `truth` on each vertex's influences.
    fn toy(rng: &mut SplitMix64) -> Model {
        let (n, k) = (8, 4);
        let mut u = || rng.uniform() - 0.5;
        let v_template: Vec<DVec3> = (0..n)
            .map(|i| DVec3::new(u(), 0.2 * i as f64, u()))
            .collect();
        let mut weights = vec![0.0; n * k];
        for v in 0..n {
            let row = &mut weights[v * k..(v + 1) * k];
            for j in [v % k, (v + 1) % k, (v + 3) % k]
                .into_iter()
                .take(1 + v % 3)
            {
                row[j] += 0.2 + u().abs();
            }
            let sum: f64 = row.iter().sum();
            row.iter_mut().for_each(|w| *w /= sum);
        }
        let mut posedirs = vec![0.0; 3 * n * 9 * (k - 1)];
        for v in 0..n {
            for c in 0..3 {
                for j in 1..k {
                    if weights[v * k + j] != 0.0 {
                        for e in 0..9 {
                            posedirs[(3 * v + c) * 27 + 9 * (j - 1) + e] = 0.1 * u();
                        }
                    }
                }
            }
        }
        Model::new(Model {
            v_template,
            faces: vec![],
            shapedirs: vec![],
            num_betas: 0,
            posedirs,
            j_regressor: (0..k).map(|j| vec![(2 * j as u32, 1.0)]).collect(),
            weights,
            parents: vec![None, Some(0), Some(1), Some(0)],
            joint_names: (0..k).map(|j| format!("j{j}")).collect(),
            gender: Gender::Neutral,
            source: "toy".into(),
            family: Default::default(),
        })
        .unwrap()
    }

    type Subject = (Vec<DVec3>, Vec<DVec3>);

    /// The translation of every sample.
    const TRANS: DVec3 = DVec3::new(0.1, 0.0, -0.2);

    /// Training data of `model`: `subjects` rest templates (the template moved per subject) ×
    /// `poses` random poses, posed by LBS with the model's own pose blend shapes.
    struct Data {
        /// Per subject: rest template and rest joints.
        templates: Vec<Subject>,
        poses: Vec<(usize, Vec<f64>, Vec<DVec3>)>,
    }

    fn data(model: &Model, subjects: usize, poses: usize, rng: &mut SplitMix64) -> Data {
        let mut templates = Vec::new();
        let mut posed = Vec::new();
        for i in 0..subjects {
            let mut m = model.clone();
            for p in bodykit_smpl::points::flat_mut(&mut m.v_template) {
                *p += 0.05 * (rng.uniform() - 0.5);
            }
            for _ in 0..poses {
                let pose: Vec<f64> = (0..m.num_joints())
                    .flat_map(|_| {
                        euler_xyz_to_axis_angle([(); 3].map(|_| 2.0 * rng.uniform() - 1.0))
                    })
                    .collect();
                let out = m
                    .forward(&BodyParams::new([], pose.to_vec(), TRANS), Skinning::Lbs)
                    .unwrap();
                posed.push((i, pose, out.vertices));
            }
            templates.push((m.v_template.clone(), m.rest_joints(&Default::default())));
        }
        Data {
            templates,
            poses: posed,
        }
    }

    fn samples(d: &Data) -> Vec<PoseSample<'_>> {
        d.poses
            .iter()
            .map(|(i, pose, target)| PoseSample {
                template: &d.templates[*i].0,
                joints: &d.templates[*i].1,
                pose,
                trans: TRANS,
                target,
            })
            .collect()
    }

    /// E_D + λ‖𝒫‖² of `posedirs` on the samples, evaluated with the model's own forward pass.
    fn energy(model: &Model, s: &[PoseSample], posedirs: &[f64], lambda: f64) -> f64 {
        let mut e = lambda * posedirs.iter().map(|x| x * x).sum::<f64>();
        for x in s {
            let mut m = model.clone();
            m.v_template = x.template.to_vec();
            m.posedirs = posedirs.to_vec();
            let out = m
                .forward(
                    &BodyParams::new([], x.pose.to_vec(), x.trans),
                    Skinning::Lbs,
                )
                .unwrap();
            e += out
                .vertices
                .iter()
                .zip(x.target)
                .map(|(a, b)| a.distance_squared(*b))
                .sum::<f64>();
        }
        e
    }

    #[test]
    fn recovers_known_blend_shapes_from_noiseless_data() {
        let mut rng = SplitMix64::new(5);
        let model = toy(&mut rng);
        let d = data(&model, 3, 20, &mut rng);
        for support in [Support::Influences, Support::Dense] {
            let p = solve(
                &model,
                &samples(&d),
                &Settings {
                    lambda: 0.0,
                    support,
                },
            )
            .unwrap();
            let err = p
                .iter()
                .zip(&model.posedirs)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-9, "{support:?}: max error {err}");
        }
    }

    #[test]
    fn ridge_solution_is_a_stationary_point_of_the_energy() {
        let mut rng = SplitMix64::new(9);
        let model = toy(&mut rng);
        let d = data(&model, 2, 6, &mut rng);
        let s = samples(&d);
        let lambda = 0.5;
        let p = solve(
            &model,
            &s,
            &Settings {
                lambda,
                support: Support::Influences,
            },
        )
        .unwrap();
        let zero = vec![0.0; p.len()];
        let h = 1e-5;
        let mut checked = 0;
        for i in (0..p.len())
            .filter(|&i| model.posedirs[i] != 0.0)
            .step_by(7)
        {
            let grad = |base: &[f64]| {
                let (mut a, mut b) = (base.to_vec(), base.to_vec());
                a[i] += h;
                b[i] -= h;
                (energy(&model, &s, &a, lambda) - energy(&model, &s, &b, lambda)) / (2.0 * h)
            };
            let (at_solution, at_zero) = (grad(&p), grad(&zero));
            assert!(at_zero.abs() > 1e-3, "entry {i} has a gradient at 0");
            assert!(
                at_solution.abs() < 1e-6 * at_zero.abs().max(1.0),
                "entry {i}: gradient {at_solution} at the solution (vs {at_zero} at 0)"
            );
            checked += 1;
        }
        assert!(checked > 5);
        // Sparse SMPL: nothing outside the vertices' influences.
        for (i, (&x, &t)) in p.iter().zip(&model.posedirs).enumerate() {
            assert!(t != 0.0 || x == 0.0, "entry {i} outside the support is {x}");
        }
    }

    #[test]
    fn bad_samples_are_refused_with_the_field_named() {
        let mut rng = SplitMix64::new(2);
        let model = toy(&mut rng);
        let d = data(&model, 1, 2, &mut rng);
        let mut s = samples(&d);
        let short = &d.poses[0].2[..3];
        s[1].target = short;
        let err = solve(&model, &s, &Settings::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("sample 1") && err.contains("target"), "{err}");
        assert!(solve(&model, &[], &Settings::default()).is_err());
    }
}
