//! `Model::load` and `Model::save`: a model by file path (`.pkl`, `.npz`, `.bkm`) or built-in
//! name.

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

    /// Writes the model in the format its extension names ([`ModelFormat::of`]), atomically.
    pub fn save(&self, path: &Path) -> Result<(), SmplError> {
        match ModelFormat::of(path)? {
            ModelFormat::Npz => self.save_npz(path),
            ModelFormat::Pkl => self.save_pkl(path),
            ModelFormat::Compact => crate::compact::save(self, path),
        }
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

/// The model file formats [`Model::save`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelFormat {
    /// `.npz`: the smplx/AMASS layout, dense `J_regressor`.
    Npz,
    /// `.pkl`: a protocol-2 pickle of numpy arrays, as the official SMPL files hold.
    Pkl,
    /// `.bkm`: bodykit's compact format (f32, sparse), as the built-in models are stored.
    Compact,
}

impl ModelFormat {
    /// The format a path's extension names.
    pub fn of(path: &Path) -> Result<ModelFormat, SmplError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("npz") => Ok(ModelFormat::Npz),
            Some(e) if e.eq_ignore_ascii_case("pkl") => Ok(ModelFormat::Pkl),
            Some(e) if e.eq_ignore_ascii_case("bkm") => Ok(ModelFormat::Compact),
            _ => Err(SmplError::value(
                path.display().to_string(),
                "extension",
                "a model file must end in .npz, .pkl or .bkm (the extension picks the format)",
            )),
        }
    }
}
