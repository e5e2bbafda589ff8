//! Loading the CC0 MakeHuman assets that `scripts/deps` fetches into `.cache/makehuman/` (see
//! its FORMAT.md, also in `testdata/makehuman/`).
//!
//! Everything is converted on load: decimetres → metres, 1-based OBJ indices → 0-based.

mod groups;
mod macros;
mod obj;
mod skin;
mod target;

pub use groups::VertexGroups;
pub use macros::{Factor, MacroParams, MacroTarget};
pub use obj::BaseMesh;
pub use skin::BoneWeights;
pub use target::Target;

use crate::error::{Result, TrainError};
use std::io::Read;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// MakeHuman lengths are decimetres; bodykit uses metres.
pub const DM_TO_M: f64 = 0.1;

/// The raw assets a default model is built from.
pub struct Assets {
    /// Folder the assets were read from.
    pub dir: PathBuf,
    /// The hm08 base mesh (`3dobjs/base.obj.gz`).
    pub mesh: BaseMesh,
    /// Vertex groups (`mesh_metadata/basemesh_vertex_groups.json.gz`): which vertices are body, eyes, helpers.
    pub groups: VertexGroups,
    /// The game_engine rig's skin weights (`rigs/standard/weights.game_engine.json.gz`).
    pub weights: BoneWeights,
    /// Macro targets whose weight can be non-zero for the requested parameters.
    pub targets: Vec<MacroTarget>,
}

impl Assets {
    /// Loads mesh, vertex groups, game_engine skin weights and the macro targets (`macrodetails/`,
    /// `height/`, `proportions/`) for which `keep` returns true (e.g. only adult ones).
    /// `progress(done, total)` is called after each target file; `Break` stops loading with
    /// [`TrainError::Interrupted`].
    pub fn load(
        dir: &Path,
        keep: impl Fn(&[Factor]) -> bool,
        progress: &(dyn Fn(usize, usize) -> ControlFlow<()> + Sync),
    ) -> Result<Assets> {
        let mesh = BaseMesh::parse(&dir.join("3dobjs/base.obj.gz"))?;
        let groups = VertexGroups::load(&dir.join("mesh_metadata/basemesh_vertex_groups.json.gz"))?;
        let weights = BoneWeights::load(&dir.join("rigs/standard/weights.game_engine.json.gz"))?;
        let targets = macros::load_targets(
            &dir.join("targets/macrodetails"),
            mesh.vertices.len(),
            keep,
            progress,
        )?;
        Ok(Assets {
            dir: dir.to_path_buf(),
            mesh,
            groups,
            weights,
            targets,
        })
    }
}

/// Reads a whole file, gunzipping it when its name ends in `.gz`.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let io = |source| TrainError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut text = String::new();
    if path.extension().is_some_and(|e| e == "gz") {
        flate2::read::GzDecoder::new(std::io::BufReader::new(file))
            .read_to_string(&mut text)
            .map_err(io)?;
    } else {
        std::io::BufReader::new(file)
            .read_to_string(&mut text)
            .map_err(io)?;
    }
    Ok(text)
}

/// Parses a whole (gzipped) JSON file.
pub(crate) fn read_json(path: &Path) -> Result<serde_json::Value> {
    serde_json::from_str(&read_text(path)?)
        .map_err(|e| TrainError::malformed(path, Some(e.line()), e.to_string()))
}
