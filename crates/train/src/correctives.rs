//! Learned pose correctives of the default models (thesis Sec 5.3, the approach of Kavan et al.):
//! shapes β ~ N(0, I) in random poses within joint limits, posed by dual-quaternion skinning
//! (rigid blends, volume preserving) as targets; SMPL-LBS pose blend shapes 𝒫 trained on them with
//! the model's weights fixed, so that LBS + B_P reproduces the DQBS deformation. Sparse SMPL
//! support (Sec 5.5.2), so the blend shapes stay small enough to embed.

use crate::error::{Result, TrainError};
use crate::pose_blendshapes::{self, PoseSample, Support};
use crate::pose_sampling::PoseSampler;
use bodykit_autodiff::random::SplitMix64;
use bodykit_smpl::{Betas, BodyParams, Model, Skinning};
use glam::DVec3;
use half::f16;
use rayon::prelude::*;

/// What to sample and how strongly to regularise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Seed of the shape and pose draws (the held-out bodies use a stream derived from it).
    pub seed: u64,
    /// Training shapes, each in `poses` poses.
    pub shapes: usize,
    /// Poses per training shape, drawn by `sampler`.
    pub poses: usize,
    /// Held-out shapes, each in `held_out_poses` fresh poses, for the report.
    pub held_out_shapes: usize,
    /// Fresh poses per held-out shape.
    pub held_out_poses: usize,
    /// λ_P on ‖𝒫‖²_F against the squared error summed over all training meshes (m²). The
    /// thesis' 25 is for noisy scans; on these noiseless targets 0.1 gives the lower held-out error
    /// (0.20 vs 0.41 mm mean, 10 × 60 bodies).
    pub lambda: f64,
    /// The per-joint limits poses are drawn within.
    pub sampler: PoseSampler,
}

impl Default for Settings {
    /// The settings of the committed models.
    fn default() -> Self {
        Settings {
            seed: 20150801,
            shapes: 10,
            poses: 60,
            held_out_shapes: 4,
            held_out_poses: 10,
            lambda: 0.1,
            sampler: PoseSampler::default(),
        }
    }
}

impl Settings {
    /// Checks the counts and λ; errors name the setting.
    pub fn validate(&self) -> Result<()> {
        let counts = [
            ("correctives.shapes", self.shapes),
            ("correctives.poses", self.poses),
            ("correctives.held_out_shapes", self.held_out_shapes),
            ("correctives.held_out_poses", self.held_out_poses),
        ];
        for (name, n) in counts {
            if n == 0 {
                return Err(TrainError::setting(name, "must be at least 1"));
            }
        }
        if !(self.lambda.is_finite() && self.lambda >= 0.0) {
            return Err(TrainError::setting(
                "correctives.lambda",
                format!("{} must be finite and ≥ 0", self.lambda),
            ));
        }
        Ok(())
    }
}

/// Vertex errors against the DQBS targets of one set of posed bodies (m).
#[derive(Clone, Debug, PartialEq)]
pub struct Errors {
    /// Posed bodies compared.
    pub bodies: usize,
    /// Mean vertex error of plain LBS (no pose blend shapes), over all vertices and bodies.
    pub lbs_mean: f64,
    /// The largest vertex error of plain LBS.
    pub lbs_max: f64,
    /// Mean vertex error of LBS + the learned correctives (as stored, f16).
    pub corrected_mean: f64,
    /// The largest vertex error with the correctives.
    pub corrected_max: f64,
    /// Per vertex, mean over the bodies: (plain LBS, LBS + correctives).
    pub per_vertex: Vec<(f64, f64)>,
}

/// Training and held-out errors of one model's correctives.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Errors on the bodies the correctives were trained on.
    pub train: Errors,
    /// Errors on the held-out bodies.
    pub held_out: Errors,
    /// Vertices with pose blend shapes (those blended from ≥ 2 joints).
    pub vertices: usize,
    /// Nonzero 9-element joint blocks of 𝒫 over those vertices (non-root joints only).
    pub blocks: usize,
}

/// One sampled shape: β, its rest mesh T̄ + B_S(β) and rest joints J(β).
struct Shape {
    betas: Betas,
    rest: Vec<DVec3>,
    joints: Vec<DVec3>,
}

/// One shape in one pose and its DQBS-posed vertices.
struct Posed {
    shape: usize,
    pose: Vec<f64>,
    target: Vec<DVec3>,
}

/// A set of sampled shapes and their posed bodies.
struct Bodies {
    shapes: Vec<Shape>,
    posed: Vec<Posed>,
}

impl Bodies {
    /// `shapes` random β, each in `poses` random poses, posed by DQBS (model without correctives).
    fn sample(
        model: &Model,
        shapes: usize,
        poses: usize,
        sampler: &PoseSampler,
        rng: &mut SplitMix64,
    ) -> Result<Bodies> {
        let nb = model.num_betas;
        let betas: Vec<Betas> = (0..shapes)
            .map(|_| (0..nb).map(|_| rng.gaussian()).collect())
            .collect();
        let pose_sets: Vec<Vec<Vec<f64>>> = (0..shapes)
            .map(|_| sampler.sample_many(poses, rng))
            .collect();
        let shapes = betas
            .into_par_iter()
            .map(|b| {
                let rest = model.forward(&BodyParams::shaped(model, b.clone()), Skinning::Lbs)?;
                Ok(Shape {
                    joints: model.rest_joints(&b),
                    rest: rest.rest_vertices,
                    betas: b,
                })
            })
            .collect::<std::result::Result<Vec<_>, bodykit_smpl::SmplError>>()
            .map_err(model_error)?;
        let jobs: Vec<(usize, Vec<f64>)> = pose_sets
            .into_iter()
            .enumerate()
            .flat_map(|(i, ps)| ps.into_iter().map(move |p| (i, p)))
            .collect();
        let posed = jobs
            .into_par_iter()
            .map(|(i, pose)| {
                let body = BodyParams::new(shapes[i].betas.clone(), pose, DVec3::ZERO);
                let out = model.forward(&body, Skinning::Dqbs)?;
                let pose = body.pose;
                Ok(Posed {
                    shape: i,
                    pose,
                    target: out.vertices,
                })
            })
            .collect::<std::result::Result<Vec<_>, bodykit_smpl::SmplError>>()
            .map_err(model_error)?;
        Ok(Bodies { shapes, posed })
    }

    fn samples(&self) -> Vec<PoseSample<'_>> {
        self.posed
            .iter()
            .map(|p| PoseSample {
                template: &self.shapes[p.shape].rest,
                joints: &self.shapes[p.shape].joints,
                pose: &p.pose,
                trans: DVec3::ZERO,
                target: &p.target,
            })
            .collect()
    }

    /// Errors of `plain` (zero 𝒫) and `corrected` LBS against the DQBS targets.
    fn errors(&self, plain: &Model, corrected: &Model) -> Result<Errors> {
        let n = plain.num_vertices();
        let per_body = self
            .posed
            .par_iter()
            .map(|p| {
                let body = BodyParams::new(
                    self.shapes[p.shape].betas.clone(),
                    p.pose.clone(),
                    DVec3::ZERO,
                );
                let a = plain.forward(&body, Skinning::Lbs)?;
                let b = corrected.forward(&body, Skinning::Lbs)?;
                Ok(p.target
                    .iter()
                    .zip(a.vertices.iter().zip(&b.vertices))
                    .map(|(t, (p, q))| (t.distance(*p), t.distance(*q)))
                    .collect::<Vec<_>>())
            })
            .collect::<std::result::Result<Vec<_>, bodykit_smpl::SmplError>>()
            .map_err(model_error)?;
        let bodies = per_body.len();
        let mut per_vertex = vec![(0.0, 0.0); n];
        let (mut lbs_max, mut corrected_max) = (0.0f64, 0.0f64);
        for body in &per_body {
            for (acc, &(p, q)) in per_vertex.iter_mut().zip(body) {
                acc.0 += p / bodies as f64;
                acc.1 += q / bodies as f64;
                lbs_max = lbs_max.max(p);
                corrected_max = corrected_max.max(q);
            }
        }
        Ok(Errors {
            bodies,
            lbs_mean: per_vertex.iter().map(|e| e.0).sum::<f64>() / n as f64,
            lbs_max,
            corrected_mean: per_vertex.iter().map(|e| e.1).sum::<f64>() / n as f64,
            corrected_max,
            per_vertex,
        })
    }
}

/// Trains the correctives of `model` (its own posedirs are ignored) and returns them in
/// `Model::posedirs` layout, rounded to f16 as the compact format stores them, with the report.
/// Vertices driven by a single joint are rigid under LBS and DQBS alike: their rows stay zero.
pub fn train(model: &Model, settings: &Settings) -> Result<(Vec<f64>, Report)> {
    settings.validate()?;
    let mut plain = model.clone();
    plain.posedirs.iter_mut().for_each(|x| *x = 0.0);
    let s = settings;
    // Separate streams, so the held-out bodies do not change with the training set's size.
    let mut rng = SplitMix64::new(s.seed);
    let train = Bodies::sample(&plain, s.shapes, s.poses, &s.sampler, &mut rng)?;
    let mut rng = SplitMix64::new(s.seed ^ HELD_OUT_STREAM);
    let test = Bodies::sample(
        &plain,
        s.held_out_shapes,
        s.held_out_poses,
        &s.sampler,
        &mut rng,
    )?;
    let mut posedirs = pose_blendshapes::solve(
        &plain,
        &train.samples(),
        &pose_blendshapes::Settings {
            lambda: s.lambda,
            support: Support::Influences,
        },
    )?;
    let k = model.num_joints();
    let npf = model.num_pose_features();
    let (mut vertices, mut blocks) = (0, 0);
    for (rows, w) in posedirs
        .chunks_exact_mut(3 * npf)
        .zip(model.weights.chunks_exact(k))
    {
        let influences = w.iter().filter(|&&x| x != 0.0).count();
        if influences < 2 {
            rows.iter_mut().for_each(|x| *x = 0.0);
        } else {
            vertices += 1;
            blocks += w[1..].iter().filter(|&&x| x != 0.0).count();
            rows.iter_mut()
                .for_each(|x| *x = f16::from_f64(*x).to_f64());
        }
    }
    let mut corrected = plain.clone();
    corrected.posedirs = posedirs.clone();
    let report = Report {
        train: train.errors(&plain, &corrected)?,
        held_out: test.errors(&plain, &corrected)?,
        vertices,
        blocks,
    };
    Ok((posedirs, report))
}

/// Mixed into the seed for the held-out bodies' generator.
const HELD_OUT_STREAM: u64 = 0x5E_ED0F_4E1D_0075;

fn model_error(e: bodykit_smpl::SmplError) -> TrainError {
    TrainError::Model(e.to_string())
}
