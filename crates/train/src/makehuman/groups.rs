//! Vertex index ranges per group (`mesh_metadata/basemesh_vertex_groups.json.gz`).

use super::read_json;
use crate::error::{Result, TrainError};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Group name → sorted vertex indices (the file stores inclusive ranges).
pub struct VertexGroups {
    path: PathBuf,
    groups: BTreeMap<String, Vec<u32>>,
}

impl VertexGroups {
    /// Reads the group file at `path`; errors name it and the bad group.
    pub fn load(path: &Path) -> Result<VertexGroups> {
        let json = read_json(path)?;
        let bad = |what: String| TrainError::malformed(path, None, what);
        let obj = json
            .as_object()
            .ok_or_else(|| bad("top level is not an object".into()))?;
        let mut groups = BTreeMap::new();
        for (name, ranges) in obj {
            let mut verts = Vec::new();
            for r in ranges
                .as_array()
                .ok_or_else(|| bad(format!("group {name:?} is not a list of ranges")))?
            {
                let pair = r
                    .as_array()
                    .filter(|p| p.len() == 2)
                    .and_then(|p| Some((p[0].as_u64()?, p[1].as_u64()?)));
                let (a, b) = pair.filter(|(a, b)| a <= b).ok_or_else(|| {
                    bad(format!("group {name:?}: range {r} is not [first, last]"))
                })?;
                verts.extend(a as u32..=b as u32);
            }
            groups.insert(name.clone(), verts);
        }
        Ok(VertexGroups {
            path: path.to_path_buf(),
            groups,
        })
    }

    /// The vertices of group `name`, or an error naming the file and group.
    pub fn get(&self, name: &str) -> Result<&[u32]> {
        self.groups.get(name).map(Vec::as_slice).ok_or_else(|| {
            TrainError::malformed(&self.path, None, format!("missing vertex group {name:?}"))
        })
    }
}
