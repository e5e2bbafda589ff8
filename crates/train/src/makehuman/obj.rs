//! The hm08 base mesh (`3dobjs/base.obj.gz`): vertex positions and the quads of the `body` group.

use super::{read_text, DM_TO_M};
use crate::error::{Result, TrainError};
use glam::DVec3;
use std::path::Path;

/// Base-mesh vertices (all groups, metres) and the body group's quads.
pub struct BaseMesh {
    /// Every vertex of the file in order, metres (body, helpers, eyes...).
    pub vertices: Vec<DVec3>,
    /// Quads of the `body` group, 0-based vertex indices, in file order (counter-clockwise seen from outside).
    pub body_quads: Vec<[u32; 4]>,
}

impl BaseMesh {
    /// Reads the gzipped OBJ at `path`; errors name it and the line.
    pub fn parse(path: &Path) -> Result<BaseMesh> {
        let text = read_text(path)?;
        let bad = |line: usize, what: String| TrainError::malformed(path, Some(line + 1), what);
        let mut vertices = Vec::new();
        let mut body_quads = Vec::new();
        let mut in_body = false;
        for (n, line) in text.lines().enumerate() {
            let mut tok = line.split_ascii_whitespace();
            match tok.next() {
                Some("v") => {
                    let mut p = DVec3::ZERO;
                    for c in p.as_mut() {
                        let s = tok
                            .next()
                            .ok_or_else(|| bad(n, "vertex with fewer than 3 coordinates".into()))?;
                        *c = s
                            .parse::<f64>()
                            .map_err(|e| bad(n, format!("vertex coordinate {s:?}: {e}")))?
                            * DM_TO_M;
                    }
                    vertices.push(p);
                }
                Some("g") => in_body = tok.next() == Some("body"),
                Some("f") if in_body => {
                    let idx: Vec<u32> = tok
                        .map(|t| {
                            let v = t.split('/').next().unwrap_or("");
                            match v.parse::<u32>() {
                                Ok(i) if i >= 1 => Ok(i - 1),
                                _ => Err(bad(
                                    n,
                                    format!("face index {t:?} is not a positive integer"),
                                )),
                            }
                        })
                        .collect::<Result<_>>()?;
                    let quad: [u32; 4] = idx.try_into().map_err(|v: Vec<u32>| {
                        bad(n, format!("body face has {} corners, expected 4", v.len()))
                    })?;
                    body_quads.push(quad);
                }
                _ => {}
            }
        }
        if body_quads.is_empty() {
            return Err(TrainError::malformed(
                path,
                None,
                "no faces in group `body`",
            ));
        }
        if let Some(&i) = body_quads
            .iter()
            .flatten()
            .find(|&&i| i as usize >= vertices.len())
        {
            return Err(TrainError::malformed(
                path,
                None,
                format!("face index {i} ≥ vertex count {}", vertices.len()),
            ));
        }
        Ok(BaseMesh {
            vertices,
            body_quads,
        })
    }

    /// Number of body vertices: the body group is the contiguous prefix 0..=max index of its quads.
    pub fn body_vertex_count(&self) -> usize {
        self.body_quads
            .iter()
            .flatten()
            .map(|&i| i as usize + 1)
            .max()
            .unwrap_or(0)
    }

    /// The body quads split into two counter-clockwise triangles each.
    pub fn body_triangles(&self) -> Vec<[u32; 3]> {
        self.body_quads
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .collect()
    }
}
