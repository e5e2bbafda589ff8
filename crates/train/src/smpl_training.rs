//! Training SMPL from registrations end to end (thesis Sec 5.4): the pose parameters 𝒲, 𝒫, 𝒥
//! and subject templates T̂_i on the multi-pose set, then the shape space (pose normalisation
//! + PCA) on the multi-shape set, starting from the mean subject's model.

use bodykit_smpl::Model;

use crate::default_model::Progress;
use crate::pose_training;
use crate::shape_training::{self, ShapeOptions, ShapeTrained};
use crate::{Registrations, Result};

/// Both stages' results; `shape.model` is the trained model.
pub struct SmplTrained {
    /// Pose training: 𝒲, 𝒫, 𝒥, the subjects' templates and the energy per round.
    pub pose: pose_training::Trained,
    /// Shape training: the model with its shape space, and the explained variance.
    pub shape: ShapeTrained,
}

/// Trains a model of `template`'s topology and tree on `multipose`, then `multishape`.
pub fn train(
    template: &Model,
    multipose: &Registrations,
    multishape: &Registrations,
    pose: &pose_training::Options,
    shape: &ShapeOptions,
    progress: Progress,
) -> Result<SmplTrained> {
    multishape.require_subjects(shape.components)?;
    let mut pose_progress = |stage: pose_training::Stage, done: usize, total: usize| {
        progress(stage.name(), done, total).is_continue()
    };
    let posed = pose_training::train(template, multipose, pose, &mut pose_progress)?;
    let pose_model = posed.mean_subject_model(template)?;
    let shaped = shape_training::train(&pose_model, multishape, shape, progress)?;
    Ok(SmplTrained {
        pose: posed,
        shape: shaped,
    })
}
