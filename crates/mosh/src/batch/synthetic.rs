//! A synthetic AMASS-style archive, `<root>/synthetic/<subject>/<trial>.c3d`: each subject a
//! known random body (CMU 41 markers on the default model), each of its trials a different
//! stretch of that body's motion, so that a batch's per-subject stage I has one true shape to
//! find in every trial.

use std::path::{Path, PathBuf};

use bodykit_c3d::{Points, WriteOptions};
use bodykit_smpl::Model;

use crate::batch::record::io_error;
use crate::energy::Placement;
use crate::markerset_default;
use crate::prior::PosePrior;
use crate::synth::{self, SynthOptions};
use crate::MoshError;

/// Frame rate of the captures.
const FPS: f64 = 120.0;

/// Writes `subjects` subjects of `trials` trials of `frames` frames each under `root`; returns
/// the C3D files written.
pub fn write_archive(
    root: &Path,
    subjects: usize,
    trials: usize,
    frames: usize,
) -> Result<Vec<PathBuf>, MoshError> {
    let model = Model::load("default")?;
    let layout = markerset_default::place(&model)?;
    let (labels, placements) = Placement::from_layout(&layout);
    let prior = PosePrior::for_joints(model.num_joints());
    let mut written = Vec::new();
    for s in 0..subjects {
        let opts = SynthOptions {
            num_frames: trials * frames,
            fps: FPS,
            seed: s as u64 + 1,
            ..SynthOptions::default()
        };
        let motion = synth::generate(&model, &labels, &placements, &prior, &opts)?;
        let dir = root.join("synthetic").join(format!("subject{:02}", s + 1));
        std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
        for (t, chunk) in motion.data.frames.chunks(frames).enumerate() {
            let positions = (chunk.iter())
                .flat_map(|f| f.iter().map(|m| m.map_or([f64::NAN; 3], |p| p.to_array())))
                .collect();
            let points = Points::markers(labels.clone(), FPS, positions);
            let path = dir.join(format!("trial{:02}.c3d", t + 1));
            bodykit_c3d::write(&path, &points, &WriteOptions::default())?;
            written.push(path);
        }
    }
    Ok(written)
}
