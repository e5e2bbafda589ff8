//! Skin weights of a rig (`rigs/standard/weights.*.json.gz`): bone → [(vertex, weight)].

use super::read_json;
use crate::error::{Result, TrainError};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Per-bone vertex weights as stored in the file.
pub struct BoneWeights {
    /// The file the weights were read from, for errors.
    pub path: PathBuf,
    /// Bone name → its (0-based vertex, weight ≥ 0) pairs, as the file lists them.
    pub bones: BTreeMap<String, Vec<(u32, f64)>>,
}

impl BoneWeights {
    /// Reads the gzipped JSON at `path`; errors name it and the bad entry.
    pub fn load(path: &Path) -> Result<BoneWeights> {
        let json = read_json(path)?;
        let bad = |what: String| TrainError::malformed(path, None, what);
        let map = json
            .get("weights")
            .and_then(|w| w.as_object())
            .ok_or_else(|| bad("no object `weights`".into()))?;
        let mut bones = BTreeMap::new();
        for (bone, list) in map {
            let entries = list
                .as_array()
                .ok_or_else(|| bad(format!("weights.{bone} is not a list")))?
                .iter()
                .map(|e| {
                    let pair = e
                        .as_array()
                        .filter(|p| p.len() == 2)
                        .and_then(|p| Some((p[0].as_u64()? as u32, p[1].as_f64()?)));
                    pair.filter(|(_, w)| w.is_finite() && *w >= 0.0)
                        .ok_or_else(|| {
                            bad(format!(
                                "weights.{bone}: entry {e} is not [vertex, weight ≥ 0]"
                            ))
                        })
                })
                .collect::<Result<Vec<_>>>()?;
            bones.insert(bone.clone(), entries);
        }
        Ok(BoneWeights {
            path: path.to_path_buf(),
            bones,
        })
    }
}
