//! Pose-parameter training of SMPL (thesis Sec 5.4.1, 5.4.3; Sparse SMPL Sec 5.5.2): from multi-pose
//! registrations, learn the blend weights 𝒲, the pose blend shapes 𝒫 and the joint regressor 𝒥.
//!
//! [`train`] minimises Eq 5.14, E_D + λ_Y E_Y + λ_J E_J + λ_P E_P + E_W, by alternating
//! - poses θ_j and translations, initialised by the edge objective (Eq 5.15) on the average
//!   template ([`pose_fit`]) and then solved together with the subject's joints ([`skeleton`]);
//! - per-subject rest templates T̂_i and joints Ĵ_i with symmetry E_Y and the pull E_J towards the
//!   initial regressor 𝒥_I: [`subject`], each then rigidly aligned to the template ([`gauge`]);
//! - 𝒲, T̂_i and Ĵ_i together, poses fixed ([`coupled`]): the alternation alone converges slowly
//!   because weight errors are almost absorbed by the templates and joints;
//! - the global 𝒲 (≤ 4 influences, regularised to 𝒲_I diffused from a part segmentation):
//!   [`weights`], and 𝒫 (ridge λ_P, dense or Sparse SMPL): [`crate::pose_blendshapes`];
//!
//! then fits 𝒥 to {T̂_i, Ĵ_i} by NNLS ([`joint_regressor`]). Shape (T̄, 𝒮) is trained separately from
//! multi-shape data; [`Trained::model`] combines the two.

pub mod coupled;
pub mod energy;
pub mod gauge;
pub mod initial;
pub mod joint_regressor;
pub mod mirror;
pub mod pose_fit;
pub mod posing;
pub mod skeleton;
pub mod subject;
pub mod template_prior;
pub mod weights;

use bodykit_smpl::influences::Influences;
use bodykit_smpl::kinematics::Rig;
use bodykit_smpl::model::regress;
use bodykit_smpl::Model;
use glam::DVec3;
use rayon::prelude::*;

use crate::error::{Result, TrainError};
use crate::pose_blendshapes::{self, PoseSample, Support};
use crate::registrations::Registrations;
pub use energy::Energies;
use joint_regressor::RegressorSettings;
use pose_fit::Rest;
use posing::Skin;

/// Weights and iteration counts of the training; the defaults are the thesis' (λ_Y = λ_U = λ_J =
/// 100, λ_P = 25, E_W with weight 1). The regularisers do not grow with the data, so small training
/// sets are regularised relatively more strongly than the thesis' 1786 registrations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Most alternation rounds (subjects, poses, coupled step, 𝒲, 𝒫).
    pub rounds: usize,
    /// Training stops after a round that lowers the total energy by less than this fraction.
    pub tolerance: f64,
    /// Dogleg iterations of each initial pose solve and Levenberg–Marquardt iterations of each
    /// subject's joints-and-poses solve.
    pub pose_iterations: usize,
    /// λ_Y of E_Y, the symmetry of templates and joints (100).
    pub lambda_y: f64,
    /// λ_U inside E_Y: the joints' symmetry relative to the templates' (100).
    pub lambda_u: f64,
    /// λ_J of E_J = Σ_i ‖𝒥_I T̂_i − Ĵ_i‖² (100).
    pub lambda_j: f64,
    /// λ_P of E_P = ‖𝒫‖²_F (25).
    pub lambda_p: f64,
    /// λ_W of E_W = ‖𝒲 − 𝒲_I‖²_F (1: Eq 5.14 adds E_W unweighted).
    pub lambda_w: f64,
    /// Levenberg–Marquardt iterations per round of the coupled 𝒲, T̂, Ĵ step ([`coupled`]).
    pub coupled_iterations: usize,
    /// Alternations of the 𝒲- and 𝒫-steps per round.
    pub weight_iterations: usize,
    /// Sparse SMPL: a vertex's pose blend shapes driven only by the joints of its blend weights.
    pub sparse: bool,
    /// Most joints influencing a vertex.
    pub max_influences: usize,
    /// Joints a vertex may be bound to: the largest of its diffused segmentation weights.
    pub candidate_joints: usize,
    /// Length (m) over which the segmentation is diffused into 𝒲_I: (length / mean edge)² rounds
    /// of neighbour averaging, so the initial blend width does not depend on the mesh resolution.
    pub diffusion_length: f64,
    /// How 𝒥 is regressed from the trained T̂_i, Ĵ_i (candidates, NNLS regularisation).
    pub regressor: RegressorSettings,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rounds: 30,
            tolerance: 1e-3,
            pose_iterations: 20,
            lambda_y: 100.0,
            lambda_u: 100.0,
            lambda_j: 100.0,
            lambda_p: 25.0,
            lambda_w: 1.0,
            weight_iterations: 1,
            coupled_iterations: 5,
            sparse: false,
            max_influences: 4,
            candidate_joints: 8,
            // 10 rounds on the default model's 10.5 mm edges.
            diffusion_length: 0.033,
            regressor: RegressorSettings::default(),
        }
    }
}

impl Options {
    fn validate(&self) -> Result<()> {
        let non_negative = [
            ("lambda_y", self.lambda_y),
            ("lambda_u", self.lambda_u),
            ("lambda_j", self.lambda_j),
            ("lambda_p", self.lambda_p),
            ("lambda_w", self.lambda_w),
            ("diffusion_length", self.diffusion_length),
            ("tolerance", self.tolerance),
        ];
        for (name, l) in non_negative {
            if !(l >= 0.0 && l.is_finite()) {
                return Err(TrainError::setting(
                    name,
                    format!("{l} is not a finite number ≥ 0"),
                ));
            }
        }
        if self.max_influences == 0 || self.candidate_joints < self.max_influences {
            return Err(TrainError::setting(
                "max_influences",
                format!(
                    "need 1 ≤ max_influences ({}) ≤ candidate_joints ({})",
                    self.max_influences, self.candidate_joints
                ),
            ));
        }
        Ok(())
    }
}

/// The step being reported to the progress callback.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Edge-objective pose initialisation, per registration.
    InitialPoses,
    /// Rest templates and joints, per subject.
    Subjects,
    /// Joints and poses together, per subject.
    Poses,
    /// Blend weights, templates and joints together.
    Coupled,
    /// Blend weights.
    Weights,
    /// Pose blend shapes.
    BlendShapes,
    /// The joint regressor.
    JointRegressor,
}

impl Stage {
    /// A short human-readable name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::InitialPoses => "initial poses (edge objective)",
            Stage::Subjects => "subject templates and joints",
            Stage::Poses => "subject joints and poses",
            Stage::Coupled => "blend weights, templates and joints",
            Stage::Weights => "blend weights",
            Stage::BlendShapes => "pose blend shapes",
            Stage::JointRegressor => "joint regressor",
        }
    }
}

/// What pose training learns, and the per-subject and per-registration estimates behind it.
#[derive(Debug, Clone)]
pub struct Trained {
    /// 𝒲, (N, K) row-major.
    pub weights: Vec<f64>,
    /// 𝒫, (3N, 9(K−1)) row-major.
    pub posedirs: Vec<f64>,
    /// 𝒥, K sparse rows.
    pub j_regressor: Vec<Vec<(u32, f64)>>,
    /// 𝒲_I, dense (N, K): the starting point E_W pulls towards.
    pub initial_weights: Vec<f64>,
    /// 𝒥_I, K sparse rows: the initial regressor E_J pulls the joints towards.
    pub initial_regressor: Vec<Vec<(u32, f64)>>,
    /// Subject ids, ascending; `templates[i]`, `joints[i]` belong to `subjects[i]`.
    pub subjects: Vec<u32>,
    /// T̂_i, N vertices each.
    pub templates: Vec<Vec<DVec3>>,
    /// Ĵ_i, K joints each.
    pub joints: Vec<Vec<DVec3>>,
    /// θ_j (3K) of each registration.
    pub poses: Vec<Vec<f64>>,
    /// t_j of each registration (m).
    pub trans: Vec<DVec3>,
    /// Eq 5.14's terms after each round.
    pub energies: Vec<Energies>,
}

impl Trained {
    /// A full model: T̄, 𝒮, faces and tree of `shape` with the learned 𝒲, 𝒫 and 𝒥.
    pub fn model(&self, shape: &Model) -> Result<Model> {
        let model = Model {
            weights: self.weights.clone(),
            posedirs: self.posedirs.clone(),
            j_regressor: self.j_regressor.clone(),
            source: format!("{} with trained pose parameters", shape.source),
            ..shape.clone()
        };
        Model::new(model).map_err(|e| TrainError::Model(e.to_string()))
    }

    /// The model shape training poses (Eq 5.15): the mean subject template T̂_μ with the learned
    /// 𝒲, 𝒫 and 𝒥, on `template`'s topology and tree.
    pub fn mean_subject_model(&self, template: &Model) -> Result<Model> {
        let mean = crate::shape_training::mean_shape(self.templates.iter().map(Vec::as_slice));
        self.model(&Model {
            v_template: mean,
            ..template.clone()
        })
    }
}

/// Progress callback: (stage, done, total); returning false stops training with
/// [`TrainError::Interrupted`].
pub type Progress<'a> = &'a mut dyn FnMut(Stage, usize, usize) -> bool;

/// Trains 𝒲, 𝒫 and 𝒥 on multi-pose `data` (the template's topology) starting from `template`: its
/// mesh, tree and the argmax segmentation of its weights give 𝒲_I and 𝒥_I; its own 𝒫 and 𝒥 are not used.
pub fn train(
    template: &Model,
    data: &Registrations,
    options: &Options,
    progress: Progress,
) -> Result<Trained> {
    options.validate()?;
    let (n, k) = (template.num_vertices(), template.num_joints());
    data.require_vertices(n)?;
    let edges = initial::edges(template);
    let parts = initial::segmentation(template);
    let steps = initial::diffusion_steps(&template.v_template, &edges, options.diffusion_length);
    let diffused = initial::diffused_weights(&parts, k, &edges, steps);
    let initial_weights = initial::truncate(&diffused, k, options.max_influences);
    let candidates: Vec<Vec<usize>> = initial::truncate(&diffused, k, options.candidate_joints)
        .chunks_exact(k)
        .map(|row| (0..k).filter(|&j| row[j] > 0.0).collect())
        .collect();
    let initial_regressor = initial::ring_regressor(template, &parts, &edges);
    let regress = |t: &[DVec3]| regress(&initial_regressor, t);
    let vertex_mirror = mirror::mirror_map(&template.v_template);
    let joint_mirror = mirror::mirror_map(&regress(&template.v_template));

    let subjects = data.subjects();
    let subject_of: Vec<usize> = data
        .subject
        .iter()
        .map(|s| subjects.binary_search(s).unwrap_or(0))
        .collect();
    let mut weights = initial_weights.clone();
    let mut posedirs = vec![0.0; 3 * n * template.num_pose_features()];
    let mut templates = vec![template.v_template.clone(); subjects.len()];
    let mut joints = vec![regress(&template.v_template); subjects.len()];

    let influences = Influences::from_dense(&weights, k);
    let skin = Skin {
        layout: template,
        influences: &influences,
        posedirs: &posedirs,
    };
    let mean = Rest {
        template: &template.v_template,
        joints: &joints[0],
    };
    let mut params = in_chunks(Stage::InitialPoses, data.len(), progress, |r| {
        pose_fit::initialise(
            &skin,
            mean,
            &data.vertices[r],
            &edges,
            options.pose_iterations,
        )
        .map_err(|e| numerical("initial poses", e))
    })?;

    let priors = subject::Priors {
        vertex_mirror: &vertex_mirror,
        joint_mirror: &joint_mirror,
        initial_regressor: &initial_regressor,
        lambda_y: options.lambda_y,
        lambda_u: options.lambda_u,
        lambda_j: options.lambda_j,
    };
    let mut energies = Vec::with_capacity(options.rounds);
    for _ in 0..options.rounds {
        let influences = Influences::from_dense(&weights, k);
        let skin = Skin {
            layout: template,
            influences: &influences,
            posedirs: &posedirs,
        };
        let solved = in_chunks(Stage::Subjects, subjects.len(), progress, |i| {
            let obs: Vec<subject::Observation> = (0..data.len())
                .filter(|&r| subject_of[r] == i)
                .map(|r| subject::Observation {
                    target: &data.vertices[r],
                    pose: &params[r][..3 * k],
                    trans: split_trans(&params[r]),
                })
                .collect();
            subject::solve(&skin, &obs, &priors)
        })?;
        (templates, joints) = solved.into_iter().unzip();
        for (i, (t, j)) in templates.iter_mut().zip(&mut joints).enumerate() {
            let mut own: Vec<&mut Vec<f64>> = params
                .iter_mut()
                .zip(&subject_of)
                .filter(|(_, &s)| s == i)
                .map(|(x, _)| x)
                .collect();
            gauge::align(&template.v_template, t, j, &mut own);
        }

        let solved = in_chunks(Stage::Poses, subjects.len(), progress, |i| {
            let mut joints = joints[i].clone();
            let mut own: Vec<Vec<f64>> = (0..data.len())
                .filter(|&r| subject_of[r] == i)
                .map(|r| params[r].clone())
                .collect();
            let mut regs: Vec<skeleton::Registration> = own
                .iter_mut()
                .zip((0..data.len()).filter(|&r| subject_of[r] == i))
                .map(|(p, r)| skeleton::Registration {
                    target: &data.vertices[r],
                    params: p,
                })
                .collect();
            skeleton::solve(
                &skin,
                &templates[i],
                &mut joints,
                &mut regs,
                &priors,
                options.pose_iterations,
            )?;
            Ok((joints, own))
        })?;
        for (i, (j, own)) in solved.into_iter().enumerate() {
            joints[i] = j;
            for (r, p) in (0..data.len()).filter(|&r| subject_of[r] == i).zip(own) {
                params[r] = p;
            }
        }

        // The poses are final for this round.
        let observed = observed(data, &subject_of, &params);
        if options.coupled_iterations > 0 {
            let setup = coupled::Setup {
                layout: template,
                posedirs: &posedirs,
                initial_weights: &initial_weights,
                priors: &priors,
                lambda_p: options.lambda_p,
                lambda_w: options.lambda_w,
            };
            let mut unknowns = coupled::Unknowns {
                weights: &mut weights,
                templates: &mut templates,
                joints: &mut joints,
            };
            let mut step = |done: usize, total: usize| progress(Stage::Coupled, done, total);
            coupled::solve(
                &setup,
                &observed,
                &mut unknowns,
                options.coupled_iterations,
                &mut step,
            )?;
        }
        let rigs: Vec<Rig> = (0..data.len())
            .into_par_iter()
            .map(|r| Rig::new(template, joints[subject_of[r]].clone(), &params[r][..3 * k]))
            .collect();
        let samples: Vec<weights::Sample> = (0..data.len())
            .map(|r| weights::Sample {
                target: &data.vertices[r],
                template: &templates[subject_of[r]],
                rig: &rigs[r],
                trans: split_trans(&params[r]),
            })
            .collect();
        let setup = weights::Setup {
            initial: &initial_weights,
            candidates: &candidates,
            lambda_w: options.lambda_w,
            max_influences: options.max_influences,
        };
        let pose_samples: Vec<PoseSample> = (0..data.len())
            .map(|r| PoseSample {
                template: &templates[subject_of[r]],
                joints: &joints[subject_of[r]],
                pose: &params[r][..3 * k],
                trans: split_trans(&params[r]),
                target: &data.vertices[r],
            })
            .collect();
        let settings = pose_blendshapes::Settings {
            lambda: options.lambda_p,
            support: if options.sparse {
                Support::Influences
            } else {
                Support::Dense
            },
        };
        // LBS weight errors are, to first order, pose correctives, so 𝒲 and 𝒫 are alternated several
        // times against the same poses and templates.
        for step in 0..options.weight_iterations {
            report(progress, Stage::Weights, step, options.weight_iterations)?;
            let with_p = Skin {
                layout: template,
                influences: &influences,
                posedirs: &posedirs,
            };
            weights = weights::solve(&with_p, &samples, &setup)?;
            let skinned = Model {
                weights: weights.clone(),
                ..template.clone()
            };
            report(
                progress,
                Stage::BlendShapes,
                step,
                options.weight_iterations,
            )?;
            posedirs = pose_blendshapes::solve(&skinned, &pose_samples, &settings)?;
        }

        let state = energy::State {
            layout: template,
            weights: &weights,
            initial_weights: &initial_weights,
            posedirs: &posedirs,
            templates: &templates,
            joints: &joints,
        };
        let now = energy::energies(
            &state,
            &observed,
            &priors,
            options.lambda_p,
            options.lambda_w,
        );
        let converged = energies
            .last()
            .is_some_and(|e: &Energies| e.total - now.total < options.tolerance * e.total);
        energies.push(now);
        if converged {
            break;
        }
    }

    report(progress, Stage::JointRegressor, 0, 1)?;
    let j_regressor = joint_regressor::fit(
        &templates,
        &joints,
        &weights,
        &template.parents,
        &options.regressor,
    )?;
    report(progress, Stage::JointRegressor, 1, 1)?;
    Ok(Trained {
        weights,
        posedirs,
        j_regressor,
        initial_weights,
        initial_regressor,
        subjects,
        templates,
        joints,
        trans: params.iter().map(|x| split_trans(x)).collect(),
        poses: params
            .into_iter()
            .map(|mut x| {
                x.truncate(3 * k);
                x
            })
            .collect(),
        energies,
    })
}

/// Runs `f` on `0..total` in parallel, in chunks so that progress is reported (and an interruption
/// honoured) between them.
fn in_chunks<T: Send>(
    stage: Stage,
    total: usize,
    progress: Progress,
    f: impl Fn(usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let chunk = 4 * rayon::current_num_threads().max(1);
    let mut out = Vec::with_capacity(total);
    report(progress, stage, 0, total)?;
    for start in (0..total).step_by(chunk) {
        let end = (start + chunk).min(total);
        out.extend(
            (start..end)
                .into_par_iter()
                .map(&f)
                .collect::<Result<Vec<T>>>()?,
        );
        report(progress, stage, end, total)?;
    }
    Ok(out)
}

fn report(progress: Progress, stage: Stage, done: usize, total: usize) -> Result<()> {
    if progress(stage, done, total) {
        Ok(())
    } else {
        Err(TrainError::Interrupted)
    }
}

/// Each registration with its subject index and current [θ | t].
fn observed<'a>(
    data: &'a Registrations,
    subject_of: &[usize],
    params: &'a [Vec<f64>],
) -> Vec<energy::Observed<'a>> {
    (0..data.len())
        .map(|r| energy::Observed {
            target: &data.vertices[r],
            subject: subject_of[r],
            params: &params[r],
        })
        .collect()
}

/// The translation at the end of a [θ | t] parameter vector.
fn split_trans(x: &[f64]) -> DVec3 {
    DVec3::from_slice(&x[x.len() - 3..])
}

fn numerical(stage: &'static str, e: bodykit_autodiff::AutodiffError) -> TrainError {
    TrainError::Numerical {
        stage,
        what: e.to_string(),
    }
}
