//! Soft-tissue exaggeration and retargeting (thesis Sec 3.9). Soft-tissue motion lives in the
//! per-frame shape deviations β_t, so exaggerating it multiplies β_t by a factor (3.9.1), and
//! retargeting to a character of the model's topology recentres the shape space on the
//! character's mesh, then applies the motion's poses, translations and β_t to it (3.9.2).

use bodykit_smpl::{Betas, Model};
use glam::DVec3;

use crate::MoshError;

/// The shape of one frame: `betas + factor · betas_t` (intrinsic shape plus scaled soft tissue;
/// `betas` may be all zeros to keep only the soft tissue, as retargeting does).
pub fn frame_betas(betas: &[f64], betas_t: Option<&[f64]>, factor: f64) -> Betas {
    match betas_t {
        Some(bt) => betas.iter().zip(bt).map(|(b, d)| b + factor * d).collect(),
        None => Betas::from(betas),
    }
}

/// `model` with its mean shape T̄ replaced by `character` (same vertex count and order). The
/// joints follow from the joint regressor applied to the character; shape and pose blend
/// shapes and skin weights are kept, so β_t deform the character as they deformed the actor.
pub fn recentred(model: &Model, character: &[DVec3], source: &str) -> Result<Model, MoshError> {
    if character.len() != model.num_vertices() {
        return Err(MoshError::Input(format!(
            "{source}: character mesh has {} vertices, model {} has {}; retargeting needs the \
             model's topology",
            character.len(),
            model.source,
            model.num_vertices()
        )));
    }
    if let Some(i) = character.iter().position(|p| !p.is_finite()) {
        return Err(MoshError::Input(format!(
            "{source}: vertex {i} is not finite"
        )));
    }
    let mut out = model.clone();
    out.v_template = character.to_vec();
    out.source = format!("{} recentred on {source}", model.source);
    Ok(Model::new(out)?)
}
