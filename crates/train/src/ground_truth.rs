//! Ground truth for testing SMPL training (thesis Sec 5.4): a known SMPL-layout model with
//! non-trivial pose blend shapes, and multi-pose / multi-shape registrations generated from it with
//! Gaussian vertex noise, together with the β, θ and translation of every registration. Everything is
//! deterministic from a seed.

use bodykit_smpl::kinematics::{from_row_major, Rig};
use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::error::{Result, TrainError};
use crate::pose_sampling::PoseSampler;
use crate::pose_training::mirror::mirror_map;
use crate::registrations::Registrations;
use bodykit_autodiff::random::SplitMix64;
use bodykit_smpl::joints::NUM_JOINTS;

/// How the truth model is derived from a base model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSettings {
    /// Keep about this many vertices (a mirror-symmetric subset), for fast tests; `None` keeps all.
    pub vertices: Option<usize>,
    /// Mean length of the pose-corrective offsets B_P(θ) over all vertices and the calibration poses
    /// (m); the largest offsets, near bending joints, are a few times this.
    pub corrective_mean: f64,
    /// Seed of the pose blend shapes' coefficients and of the calibration poses.
    pub seed: u64,
}

impl Default for TruthSettings {
    fn default() -> Self {
        TruthSettings {
            vertices: None,
            corrective_mean: 0.006,
            seed: 1,
        }
    }
}

/// Registrations generated from a truth model, with what generated them.
#[derive(Debug, Clone)]
pub struct TruthData {
    /// The noisy meshes with their subject ids.
    pub registrations: Registrations,
    /// The same meshes without noise.
    pub clean: Vec<Vec<DVec3>>,
    /// The body of each registration: its subject's β, its pose θ and translation t.
    pub bodies: Vec<BodyParams>,
}

/// How registrations are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DataSettings {
    /// Number of subjects (β ~ N(0, 1) over all of the model's shape coefficients).
    pub subjects: usize,
    /// Registrations per subject.
    pub poses_per_subject: usize,
    /// Scale of the joint angles drawn by [`PoseSampler`] (1 = its full limits; < 1 milder).
    pub pose_scale: f64,
    /// Largest global translation along each axis (m).
    pub max_trans: f64,
    /// Standard deviation of the Gaussian noise added to each vertex coordinate (m).
    pub noise: f64,
    /// Subject ids start here (so held-out sets can use ids disjoint from training sets).
    pub first_subject: u32,
    /// Seed of every draw (shapes, poses, noise); the same settings give the same set.
    pub seed: u64,
}

impl DataSettings {
    /// A multi-pose set (thesis Sec 5.4.1): `subjects` × `poses_per_subject`, full pose ranges,
    /// 1 mm noise.
    pub fn multi_pose(subjects: usize, poses_per_subject: usize, seed: u64) -> Self {
        DataSettings {
            subjects,
            poses_per_subject,
            pose_scale: 1.0,
            max_trans: 0.1,
            noise: 0.001,
            first_subject: 0,
            seed,
        }
    }

    /// A multi-shape set (thesis Sec 5.4.2): one registration per subject in a mild pose, 1 mm noise.
    pub fn multi_shape(subjects: usize, seed: u64) -> Self {
        DataSettings {
            poses_per_subject: 1,
            pose_scale: 0.25,
            ..DataSettings::multi_pose(subjects, 1, seed)
        }
    }
}

/// The truth model: `base` with at most 4 influences per vertex, optionally reduced to a vertex subset,
/// with smooth synthetic pose blend shapes in the Sparse-SMPL pattern (a vertex's correctives are driven
/// only by the joints that influence it, Sec 5.5.2).
pub fn truth_model(base: &Model, settings: &TruthSettings) -> Result<Model> {
    if !(settings.corrective_mean >= 0.0 && settings.corrective_mean.is_finite()) {
        return Err(TrainError::setting(
            "corrective_mean",
            format!("{} is not a length ≥ 0", settings.corrective_mean),
        ));
    }
    check_joints(base)?;
    let mut model = match settings.vertices {
        Some(n) if n < base.num_vertices() => reduce(base, n)?,
        _ => base.clone(),
    };
    model.posedirs = corrective_directions(&model, settings.seed);
    let scale = settings.corrective_mean / mean_corrective(&model, settings.seed)?;
    model.posedirs.iter_mut().for_each(|p| *p *= scale);
    model.source = format!("ground truth from {}", base.source);
    Model::new(model).map_err(|e| TrainError::Model(e.to_string()))
}

/// Draws registrations from `truth` as `settings` asks.
pub fn generate(truth: &Model, settings: &DataSettings) -> Result<TruthData> {
    if !(settings.noise >= 0.0 && settings.noise.is_finite()) {
        return Err(TrainError::setting(
            "noise",
            format!("{} is not a standard deviation ≥ 0", settings.noise),
        ));
    }
    check_joints(truth)?;
    let sampler = PoseSampler {
        scale: settings.pose_scale,
        ..PoseSampler::default()
    };
    let mut rng = SplitMix64::new(settings.seed);
    let mut draws = Vec::new();
    for s in 0..settings.subjects {
        let betas: Betas = (0..truth.num_betas).map(|_| rng.gaussian()).collect();
        for _ in 0..settings.poses_per_subject {
            let pose = sampler.sample(&mut rng);
            let mut offset = || settings.max_trans * (2.0 * rng.uniform() - 1.0);
            let trans = DVec3::new(offset(), offset(), offset());
            let noise_seed = rng.next_u64();
            draws.push((
                settings.first_subject + s as u32,
                BodyParams::new(betas.clone(), pose, trans),
                noise_seed,
            ));
        }
    }
    let (clean, noisy): (Vec<_>, Vec<_>) = draws
        .par_iter()
        .map(|(_, body, noise_seed)| {
            let clean = truth
                .forward(body, Skinning::Lbs)
                .map_err(|e| TrainError::Model(e.to_string()))?
                .vertices;
            let mut rng = SplitMix64::new(*noise_seed);
            let mut noise = || settings.noise * rng.gaussian();
            let noisy = clean
                .iter()
                .map(|p| DVec3::new(p.x + noise(), p.y + noise(), p.z + noise()))
                .collect();
            Ok((clean, noisy))
        })
        .collect::<Result<Vec<(Vec<DVec3>, Vec<DVec3>)>>>()?
        .into_iter()
        .unzip();
    let registrations = Registrations::new(
        noisy,
        draws.iter().map(|d| d.0).collect(),
        truth.num_vertices(),
        format!("ground truth (seed {})", settings.seed),
    )?;
    Ok(TruthData {
        registrations,
        clean,
        bodies: draws.into_iter().map(|d| d.1).collect(),
    })
}

/// The pose sampler draws SMPL's 24 joints.
fn check_joints(model: &Model) -> Result<()> {
    if model.num_joints() == NUM_JOINTS {
        return Ok(());
    }
    Err(TrainError::setting(
        "truth model",
        format!(
            "{} has {} joints; the pose sampler draws SMPL's {NUM_JOINTS}",
            model.source,
            model.num_joints()
        ),
    ))
}

/// Unscaled pose blend shapes: for vertex v, joint k among its influences and rotation element e, the
/// offset w_vk A_ke d_vk, with d_vk the unit direction from joint k to the vertex in the rest pose and
/// A_ke a fixed random 3×3 matrix; smooth over the surface and zero where k has no influence.
fn corrective_directions(model: &Model, seed: u64) -> Vec<f64> {
    let (n, k) = (model.num_vertices(), model.num_joints());
    let npf = model.num_pose_features();
    let mut rng = SplitMix64::new(seed ^ 0x5EED_C0DE);
    let coeffs: Vec<DMat3> = (0..npf)
        .map(|_| from_row_major(&[0.0; 9].map(|_: f64| 2.0 * rng.uniform() - 1.0)))
        .collect();
    let joints = model.regress_joints(&model.v_template);
    let mut posedirs = vec![0.0; 3 * n * npf];
    for v in 0..n {
        for (j, &joint) in joints.iter().enumerate().skip(1) {
            let w = model.weights[v * k + j];
            if w == 0.0 {
                continue;
            }
            let d = model.v_template[v] - joint;
            let d = d / d.length().max(1e-6);
            for e in 0..9 {
                let f = 9 * (j - 1) + e;
                let off = coeffs[f] * d;
                for c in 0..3 {
                    posedirs[(3 * v + c) * npf + f] = w * off[c];
                }
            }
        }
    }
    posedirs
}

/// Mean length of B_P(θ) over all vertices and 32 poses drawn within the full joint limits.
fn mean_corrective(model: &Model, seed: u64) -> Result<f64> {
    let mut rng = SplitMix64::new(seed ^ 0xCA11_B8A7);
    let (n, npf) = (model.num_vertices(), model.num_pose_features());
    let joints = model.regress_joints(&model.v_template);
    let mut total = 0.0;
    const POSES: usize = 32;
    for _ in 0..POSES {
        let pose = PoseSampler::default().sample(&mut rng);
        let feats = Rig::new(model, joints.clone(), &pose).pose_feature();
        for row in model.posedirs.chunks_exact(3 * npf) {
            let len2: f64 = row
                .chunks_exact(npf)
                .map(|r| {
                    r.iter()
                        .zip(&feats)
                        .map(|(a, b)| a * b)
                        .sum::<f64>()
                        .powi(2)
                })
                .sum();
            total += len2.sqrt();
        }
    }
    let mean = total / (POSES * n) as f64;
    if mean > 0.0 {
        Ok(mean)
    } else {
        Err(TrainError::setting(
            "truth model",
            "no vertex is influenced by a non-root joint, so there is no pose corrective to scale",
        ))
    }
}

/// `base` restricted to a mirror-closed subset of about `target` vertices (every s-th left/right pair
/// and midline vertex). The joint regressor's entries move to the nearest kept vertex; the faces become
/// a triangle soup over each vertex's nearest kept neighbours, which only gives edge-based code (the
/// edge objective, weight diffusion) the neighbourhoods it needs.
fn reduce(base: &Model, target: usize) -> Result<Model> {
    let (n, k) = (base.num_vertices(), base.num_joints());
    let mirror = mirror_map(&base.v_template);
    let reps: Vec<usize> = (0..n).filter(|&v| v <= mirror[v] as usize).collect();
    let stride = (2 * reps.len()).div_ceil(target.max(2)).max(1);
    let mut keep: Vec<usize> = reps
        .iter()
        .step_by(stride)
        .flat_map(|&v| [v, mirror[v] as usize])
        .collect();
    keep.sort_unstable();
    keep.dedup();
    let pts: Vec<DVec3> = keep.iter().map(|&v| base.v_template[v]).collect();
    let nearest = |p: DVec3, skip: Option<usize>| -> Vec<(f64, usize)> {
        let mut d: Vec<(f64, usize)> = pts
            .iter()
            .enumerate()
            .filter(|&(i, _)| Some(i) != skip)
            .map(|(i, q)| (q.distance_squared(p), i))
            .collect();
        let m = NEIGHBOURS.min(d.len());
        if m > 0 {
            d.select_nth_unstable_by(m - 1, |a, b| a.0.total_cmp(&b.0));
        }
        d.truncate(m);
        d.sort_by(|a, b| a.0.total_cmp(&b.0));
        d
    };
    let faces: Vec<[u32; 3]> = (0..keep.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            let nb = nearest(pts[i], Some(i));
            (0..nb.len().saturating_sub(1))
                .map(|a| [i as u32, nb[a].1 as u32, nb[a + 1].1 as u32])
                .collect::<Vec<_>>()
        })
        .collect();
    let j_regressor = base
        .j_regressor
        .iter()
        .map(|row| {
            let mut out: Vec<(u32, f64)> = Vec::new();
            for &(v, w) in row {
                let to = nearest(base.v_template[v as usize], None)[0].1 as u32;
                match out.iter_mut().find(|(u, _)| *u == to) {
                    Some(e) => e.1 += w,
                    None => out.push((to, w)),
                }
            }
            out.sort_by_key(|e| e.0);
            out
        })
        .collect();
    let nb = base.num_betas;
    Ok(Model {
        v_template: pts,
        faces,
        shapedirs: keep
            .iter()
            .flat_map(|&v| base.shapedirs[3 * v * nb..3 * (v + 1) * nb].iter().copied())
            .collect(),
        num_betas: nb,
        posedirs: vec![0.0; 3 * keep.len() * base.num_pose_features()],
        j_regressor,
        weights: keep
            .iter()
            .flat_map(|&v| base.weights[v * k..(v + 1) * k].iter().copied())
            .collect(),
        parents: base.parents.clone(),
        joint_names: base.joint_names.clone(),
        gender: base.gender,
        source: base.source.clone(),
        family: Default::default(),
    })
}

/// Neighbours per vertex in a reduced model's triangle soup.
const NEIGHBOURS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    fn small_truth() -> Model {
        let base = bodykit_smpl::builtin::load("default").unwrap().unwrap();
        let settings = TruthSettings {
            vertices: Some(600),
            ..TruthSettings::default()
        };
        truth_model(&base, &settings).unwrap()
    }

    #[test]
    fn truth_model_is_valid_symmetric_and_has_calibrated_correctives() {
        let truth = small_truth();
        let n = truth.num_vertices();
        assert!((500..=700).contains(&n), "{n} vertices");
        let map = mirror_map(&truth.v_template);
        for (v, &m) in map.iter().enumerate() {
            assert_eq!(map[m as usize] as usize, v, "mirror map is an involution");
        }
        let scale = mean_corrective(&truth, 1).unwrap();
        assert!((scale - 0.006).abs() < 1e-9, "calibrated mean {scale}");
        // Sparse-SMPL pattern: correctives only from influencing joints.
        let (k, npf) = (truth.num_joints(), truth.num_pose_features());
        for v in 0..n {
            for j in 1..k {
                let zero = truth.weights[v * k + j] == 0.0;
                let block = (0..3)
                    .flat_map(|c| truth.posedirs[(3 * v + c) * npf + 9 * (j - 1)..][..9].iter());
                assert!(!zero || block.clone().all(|&p| p == 0.0));
            }
        }
    }

    #[test]
    fn generation_is_deterministic_and_noise_has_the_asked_size() {
        let truth = small_truth();
        let settings = DataSettings::multi_pose(3, 4, 7);
        let a = generate(&truth, &settings).unwrap();
        let b = generate(&truth, &settings).unwrap();
        assert_eq!(a.registrations.vertices, b.registrations.vertices);
        assert_eq!(a.registrations.len(), 12);
        assert_eq!(a.registrations.subjects(), vec![0, 1, 2]);
        assert_eq!(a.bodies[0].betas, a.bodies[3].betas);
        assert_ne!(a.bodies[3].betas, a.bodies[4].betas);
        let (mut sum2, mut count) = (0.0, 0.0);
        for (noisy, clean) in a.registrations.vertices.iter().zip(&a.clean) {
            for (p, q) in noisy.iter().zip(clean) {
                for c in 0..3 {
                    sum2 += (p[c] - q[c]).powi(2);
                    count += 1.0;
                }
            }
        }
        let sigma = (sum2 / count).sqrt();
        assert!((sigma - 0.001).abs() < 5e-5, "noise σ {sigma}");
        let clean = truth.forward(&a.bodies[5], Skinning::Lbs).unwrap().vertices;
        assert_eq!(clean, a.clean[5]);
        let shapes = generate(&truth, &DataSettings::multi_shape(5, 3)).unwrap();
        assert_eq!(shapes.registrations.subjects(), vec![0, 1, 2, 3, 4]);
        let largest = |d: &TruthData| {
            (d.bodies.iter())
                .flat_map(|b| &b.pose)
                .fold(0.0f64, |m, x| m.max(x.abs()))
        };
        let (mild, full) = (largest(&shapes), largest(&a));
        assert!(
            mild < 0.5 * full,
            "multi-shape poses are mild: {mild} vs {full}"
        );
    }
}
