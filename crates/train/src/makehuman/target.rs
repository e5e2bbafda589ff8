//! One shape target (`*.target.gz`): sparse per-vertex offsets `index dx dy dz`.

use super::{read_text, DM_TO_M};
use crate::error::{Result, TrainError};
use glam::DVec3;
use std::path::Path;

/// Sparse vertex offsets in metres.
pub struct Target {
    /// (0-based vertex, displacement in metres) for each vertex the target moves.
    pub offsets: Vec<(u32, DVec3)>,
}

impl Target {
    /// Parses a target file; every index must be below `num_vertices`.
    pub fn parse(path: &Path, num_vertices: usize) -> Result<Target> {
        let text = read_text(path)?;
        let mut offsets = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let bad = |what: String| TrainError::malformed(path, Some(n + 1), what);
            let mut tok = line.split_ascii_whitespace();
            let index: u32 = tok
                .next()
                .and_then(|s| s.parse().ok())
                .filter(|&i: &u32| (i as usize) < num_vertices)
                .ok_or_else(|| {
                    bad(format!(
                        "expected a vertex index < {num_vertices}, found {line:?}"
                    ))
                })?;
            let mut d = DVec3::ZERO;
            for c in d.as_mut() {
                *c = tok
                    .next()
                    .and_then(|s| s.parse::<f64>().ok())
                    .ok_or_else(|| bad(format!("expected `index dx dy dz`, found {line:?}")))?
                    * DM_TO_M;
            }
            offsets.push((index, d));
        }
        Ok(Target { offsets })
    }
}
