//! Builds bodykit's default female, male and gender-neutral models from the MakeHuman assets:
//! sample adult macro parameters, PCA the bodies into T̄ and 𝒮, fit 𝒥 by NNLS, merge the rig's skin
//! weights into the SMPL tree. Rest pose: the asset's A-pose (no re-posing, so no skinning artefacts
//! are baked into the template; SMPL's zero pose is therefore an A-pose here, arms ~45° down with the
//! elbows bent and the forearms pointing forwards, wrists ~0.2 m in front of the pelvis, as the base
//! mesh is modelled). Pose blend shapes: learned correctives that make LBS reproduce DQBS
//! (`correctives`), Sparse SMPL.

use crate::correctives;
use crate::error::{Result, TrainError};
use crate::makehuman::Assets;
use crate::pca::{HeldOutError, Pca, TargetSpan};
use crate::regressor::{self, RegressorSettings};
use crate::sampling::Ranges;
use crate::shape_family::ShapeFamily;
use crate::skeleton;
use bodykit_autodiff::random::SplitMix64;
use bodykit_smpl::joints::{NAMES, NUM_JOINTS, PARENTS};
use bodykit_smpl::{Gender, Model};
use faer::Mat;
use std::ops::ControlFlow;
use std::path::Path;

/// What to sample and fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Seed of the parameter sampler; the same seed and settings rebuild the same models.
    pub seed: u64,
    /// Training bodies per gender (the neutral model uses both genders' bodies).
    pub samples: usize,
    /// Held-out bodies per gender for the error reports.
    pub held_out: usize,
    /// Shape components |β| stored in each model.
    pub components: usize,
    /// Training bodies the joint regressor is fitted on (the first ones of the training set).
    pub regressor_samples: usize,
    /// Skin-weight influences kept per vertex.
    pub max_influences: usize,
    /// How 𝒥's candidate vertices are chosen and its NNLS fit regularised.
    pub regressor: RegressorSettings,
    /// Pose correctives: bodies, poses and λ_P.
    pub correctives: correctives::Settings,
    /// MakeHuman macro-parameter ranges of the female population.
    pub female: Ranges,
    /// The same for the male population.
    pub male: Ranges,
}

impl Default for Settings {
    /// The settings of the committed models.
    fn default() -> Self {
        Settings {
            seed: 20170501,
            samples: 10_000,
            held_out: 500,
            components: 20,
            regressor_samples: 300,
            max_influences: 4,
            regressor: RegressorSettings::default(),
            correctives: correctives::Settings::default(),
            female: Ranges::female(),
            male: Ranges::male(),
        }
    }
}

impl Settings {
    /// Checks the settings against each other; errors name the setting.
    pub fn validate(&self) -> Result<()> {
        if self.samples <= self.components {
            return Err(TrainError::setting(
                "samples",
                format!(
                    "{} samples per gender must exceed the {} components",
                    self.samples, self.components
                ),
            ));
        }
        if self.held_out == 0 {
            return Err(TrainError::setting(
                "held_out",
                "need at least one held-out sample",
            ));
        }
        if self.regressor_samples == 0 || self.regressor_samples > self.samples {
            return Err(TrainError::setting(
                "regressor_samples",
                format!(
                    "{} must be within 1..={} (the training samples)",
                    self.regressor_samples, self.samples
                ),
            ));
        }
        if !(1..=NUM_JOINTS).contains(&self.max_influences) {
            return Err(TrainError::setting(
                "max_influences",
                format!("{} is not within 1..={NUM_JOINTS}", self.max_influences),
            ));
        }
        self.correctives.validate()?;
        self.female.validate()?;
        self.male.validate()
    }
}

/// Accuracy numbers of one built model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelReport {
    /// The model's gender (neutral: trained on both populations).
    pub gender: Gender,
    /// Sampled bodies the shape space was trained on.
    pub training_samples: usize,
    /// Held-out bodies the errors are measured on.
    pub held_out_samples: usize,
    /// Training explained variance with k = 0..=K components.
    pub explained: Vec<f64>,
    /// Held-out vertex errors with k = 0..=K components.
    pub held_out: Vec<HeldOutError>,
    /// Held-out joint error of 𝒥 applied to the true held-out bodies (m), mean over all joints
    /// and bodies.
    pub joint_error_mean: f64,
    /// The largest held-out joint error (m).
    pub joint_error_max: f64,
    /// The same per joint (SMPL order): (mean, max) over the held-out bodies (m).
    pub joint_errors: Vec<(f64, f64)>,
    /// Non-zero entries of 𝒥.
    pub regressor_nnz: usize,
    /// Plain LBS and LBS + pose correctives against DQBS targets.
    pub correctives: correctives::Report,
}

/// The three default models with their reports.
pub struct DefaultModels {
    /// Trained on female bodies.
    pub female: Model,
    /// Trained on male bodies.
    pub male: Model,
    /// Trained on both populations.
    pub neutral: Model,
    /// Female, male, neutral.
    pub reports: [ModelReport; 3],
}

/// Progress callback: (stage, done, total). Returning `ControlFlow::Break(())` stops the build at
/// its next step with [`TrainError::Interrupted`]; nothing is returned half built.
pub type Progress<'a> = &'a (dyn Fn(&str, usize, usize) -> ControlFlow<()> + Sync);

/// Reports a step and turns a requested stop into an error.
fn report_step(progress: Progress, stage: &str, done: usize, total: usize) -> Result<()> {
    match progress(stage, done, total) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(TrainError::Interrupted),
    }
}

/// Builds the models from the assets in `makehuman` (the folder `scripts/deps` fetches into `.cache/makehuman`).
pub fn build(makehuman: &Path, settings: &Settings, progress: Progress) -> Result<DefaultModels> {
    settings.validate()?;
    let (f, m) = (settings.female, settings.male);
    let assets = Assets::load(
        makehuman,
        |fac| f.can_weight(fac) || m.can_weight(fac),
        &|d, t| progress("loading targets", d, t),
    )?;
    report_step(progress, "building shape family", 0, 1)?;
    let family = ShapeFamily::new(&assets)?;
    let span = TargetSpan::new(&family);
    let n = family.num_vertices;
    let skin = skeleton::merge_weights(&assets.weights, n, settings.max_influences)?;
    let faces = assets.mesh.body_triangles();

    let mut rng = SplitMix64::new(settings.seed);
    let mut draw = |r: &Ranges| {
        (
            r.sample(settings.samples, &mut rng),
            r.sample(settings.held_out, &mut rng),
        )
    };
    let (f_train, f_test) = draw(&f);
    let (m_train, m_test) = draw(&m);
    let both = |a: &[_], b: &[_]| [a, b].concat();
    let (n_train, n_test) = (both(&f_train, &m_train), both(&f_test, &m_test));

    let parts = [
        (Gender::Female, "default-female", f_train, f_test),
        (Gender::Male, "default-male", m_train, m_test),
        (Gender::Neutral, "default", n_train, n_test),
    ];
    let mut models = Vec::new();
    let mut reports = Vec::new();
    for (gender, name, train, test) in parts {
        let stage = format!("fitting {name}");
        report_step(progress, &stage, 0, 4)?;
        let w_train = family.weights(&train);
        let w_test = family.weights(&test);
        let pca = Pca::fit(&family, &span, &w_train, settings.components)?;
        // The regressor sees a spread of both genders for the neutral model: every k-th training body.
        let step = (train.len() / settings.regressor_samples).max(1);
        let w_reg = Mat::from_fn(
            settings.regressor_samples.min(train.len()),
            w_train.ncols(),
            |r, t| w_train[(r * step, t)],
        );
        report_step(progress, &stage, 1, 4)?;
        let j_regressor = regressor::fit(&family, &w_reg, &skin, &settings.regressor)?;
        report_step(progress, &stage, 2, 4)?;
        let per_joint = joint_errors(&family, &j_regressor, &w_test);
        let model = Model {
            v_template: bodykit_smpl::points::from_flat(&pca.mean),
            faces: faces.clone(),
            shapedirs: pca.shapedirs(),
            num_betas: settings.components,
            posedirs: vec![0.0; 3 * n * 9 * (NUM_JOINTS - 1)],
            j_regressor,
            weights: skin.clone(),
            parents: PARENTS.to_vec(),
            joint_names: NAMES.iter().map(|s| s.to_string()).collect(),
            gender,
            source: name.to_string(),
            family: Default::default(),
        };
        let mut model = Model::new(model).map_err(|e| TrainError::Model(e.to_string()))?;
        report_step(progress, &stage, 3, 4)?;
        let (posedirs, corrective_report) = correctives::train(&model, &settings.correctives)?;
        model.posedirs = posedirs;
        reports.push(ModelReport {
            gender,
            training_samples: train.len(),
            held_out_samples: test.len(),
            explained: (0..=settings.components)
                .map(|k| pca.explained_variance(k))
                .collect(),
            held_out: pca.held_out_errors(&w_test),
            joint_error_mean: per_joint.iter().map(|e| e.0).sum::<f64>() / NUM_JOINTS as f64,
            joint_error_max: per_joint.iter().map(|e| e.1).fold(0.0, f64::max),
            joint_errors: per_joint,
            regressor_nnz: model.j_regressor.iter().map(Vec::len).sum(),
            correctives: corrective_report,
        });
        models.push(model);
        report_step(progress, &stage, 4, 4)?;
    }
    let [female, male, neutral]: [Model; 3] = models
        .try_into()
        .unwrap_or_else(|_| unreachable!("three models built"));
    let reports: [ModelReport; 3] = reports
        .try_into()
        .unwrap_or_else(|_| unreachable!("three reports built"));
    Ok(DefaultModels {
        female,
        male,
        neutral,
        reports,
    })
}

/// Per joint, mean and max Euclidean error of the regressed joints of bodies `w` against their
/// joint-cube centres, in chunks so that no more than 64 bodies are expanded at a time.
fn joint_errors(
    family: &ShapeFamily,
    j_regressor: &[Vec<(u32, f64)>],
    w: &Mat<f64>,
) -> Vec<(f64, f64)> {
    let mut errors = vec![(0.0, 0.0f64); NUM_JOINTS];
    for start in (0..w.nrows()).step_by(64) {
        let rows = (w.nrows() - start).min(64);
        let chunk = Mat::from_fn(rows, w.ncols(), |i, t| w[(start + i, t)]);
        let predicted = regressor::apply(j_regressor, &family.vertices(&chunk));
        let truth = family.joints(&chunk);
        for i in 0..rows {
            for (j, (sum, max)) in errors.iter_mut().enumerate() {
                let e = (0..3)
                    .map(|c| (predicted[(i, 3 * j + c)] - truth[(i, 3 * j + c)]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                *sum += e;
                *max = max.max(e);
            }
        }
    }
    let n = w.nrows().max(1) as f64;
    errors.into_iter().map(|(s, m)| (s / n, m)).collect()
}
