//! `Model::load`: a model by file path (`.pkl`, `.npz`) or built-in name.

use std::path::Path;

use crate::error::SmplError;
use crate::layout::model_from_fields;
use crate::model::Model;
use crate::{npz, pickle};

impl Model {
    /// Loads an official SMPL `.pkl`, an smplx/AMASS `.npz`, or a built-in model by name.
    pub fn load(path_or_builtin_name: &str) -> Result<Model, SmplError> {
        let path = Path::new(path_or_builtin_name);
        if let Some(builtin) = crate::builtin::load(path_or_builtin_name) {
            return builtin;
        }
        if !path.is_file() {
            return Err(SmplError::UnknownModel(path_or_builtin_name.to_string()));
        }
        Model::load_file(path)
    }

    /// Loads a model file, choosing the reader by content (zip magic → npz, `BK` → compact,
    /// a pickle's first opcode → pickle, protocols 0–5).
    pub fn load_file(path: &Path) -> Result<Model, SmplError> {
        let file = path.display().to_string();
        let mut magic = [0u8; 2];
        let head = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut magic))
            .map_err(|source| SmplError::Io {
                path: path.to_owned(),
                source,
            })?;
        let fields = match &magic[..head] {
            b"PK" => bodykit_io::npz::read_npz(path)?,
            b"BK" => return crate::compact::load(path),
            [first, ..] if pickle::starts_like_pickle(*first) => pickle::read_pickle(path)?,
            _ => {
                return Err(SmplError::format(
                    &file,
                    "neither a pickle (.pkl) nor a zip archive (.npz)",
                ))
            }
        };
        model_from_fields(&fields, &file)
    }

    /// Writes the model as an `.npz` in the smplx/AMASS layout (atomically).
    pub fn save_npz(&self, path: &Path) -> Result<(), SmplError> {
        npz::write_model_npz(self, path)
    }

    /// Writes the model as an SMPL `.pkl` that smplx and the official SMPL code load (atomically).
    pub fn save_pkl(&self, path: &Path) -> Result<(), SmplError> {
        crate::pickle_write::write_model_pkl(self, path)
    }
}
