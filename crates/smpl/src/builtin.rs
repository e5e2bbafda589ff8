//! The built-in models `default` (gender-neutral), `default-female` and `default-male`: compact files
//! from `crates/smpl/data/`, built by `bodykit train default-model` from the CC0 MakeHuman assets,
//! embedded in the binary and decoded on first use.

use crate::compact;
use crate::error::SmplError;
use crate::model::Model;
use std::sync::OnceLock;

/// Names accepted by [`Model::load`] for the embedded models.
pub const NAMES: [&str; 3] = ["default", "default-female", "default-male"];

static BYTES: [&[u8]; 3] = [
    include_bytes!("../data/default.bkm"),
    include_bytes!("../data/default-female.bkm"),
    include_bytes!("../data/default-male.bkm"),
];

/// The built-in model `name`, or None when `name` is not a built-in name.
pub fn load(name: &str) -> Option<Result<Model, SmplError>> {
    static DECODED: [OnceLock<Result<Model, String>>; 3] =
        [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let i = NAMES.iter().position(|n| *n == name)?;
    let model =
        DECODED[i].get_or_init(|| compact::decode(BYTES[i], name).map_err(|e| e.to_string()));
    Some(
        model
            .clone()
            .map_err(|message| SmplError::format(name, message)),
    )
}
