//! A motion to export: one subject's shape and a sequence of poses and root translations.

use glam::DVec3;

use super::ExportError;
use crate::Betas;

/// One subject (`betas`) moving through `T` frames sampled at `fps`.
#[derive(Debug, Clone, Copy)]
pub struct Motion<'a> {
    /// Shape coefficients β of the subject (at most the model's `num_betas`).
    pub betas: &'a Betas,
    /// Poses, `T × 3K` row-major axis-angle, root first.
    pub poses: &'a [f64],
    /// Root translations, `T` of them (metres).
    pub trans: &'a [DVec3],
    /// Frames per second of the sequence.
    pub fps: f64,
}

impl Motion<'_> {
    /// Number of frames `T`.
    pub fn num_frames(&self) -> usize {
        self.trans.len()
    }

    /// The axis-angle pose of frame `t` (3K values).
    pub fn pose(&self, t: usize, num_joints: usize) -> &[f64] {
        &self.poses[3 * num_joints * t..3 * num_joints * (t + 1)]
    }

    /// Checks the sizes against a model of `num_joints` joints and that every value is finite.
    pub fn validate(&self, num_joints: usize) -> Result<(), ExportError> {
        let frames = self.num_frames();
        if frames == 0 {
            return Err(ExportError::input("trans", "the motion has no frames"));
        }
        if self.poses.len() != frames * 3 * num_joints {
            return Err(ExportError::input(
                "poses",
                format!(
                    "expected {frames} frames × {} values = {}, found {}",
                    3 * num_joints,
                    frames * 3 * num_joints,
                    self.poses.len()
                ),
            ));
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(ExportError::input(
                "fps",
                format!("expected a positive frame rate, found {}", self.fps),
            ));
        }
        let fields: [(&str, &mut dyn Iterator<Item = &f64>); 3] = [
            ("betas", &mut self.betas.iter()),
            ("poses", &mut self.poses.iter()),
            ("trans", &mut crate::points::flat(self.trans).iter()),
        ];
        for (field, values) in fields {
            if let Some((i, x)) = values.enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(ExportError::input(field, format!("value {i} is {x}")));
            }
        }
        Ok(())
    }
}
