//! Reader for SMPL `.pkl` model files: a pickled dict of chumpy `Ch` objects, numpy arrays and
//! a scipy sparse matrix, as the official files (chumpy, Python 2, protocol 2) and Python 3
//! re-saves of them (smplx's `clean_ch.py`, SMPLify's converted models: protocol 4 or 5) are.
//!
//! A pickle is untrusted input. This reader executes nothing: it runs the pickle machine of
//! protocols 0–5 over inert values, resolves each global against the list below and refuses
//! every other one by name ("refusing global `os.system`"), and interprets the few functions
//! on it by their documented effect on data. Accepted globals, old and new module paths alike:
//!
//! - `__builtin__`/`builtins`: `set`, `frozenset`, `object` (chumpy's `_dirty_vars` is a set);
//! - `copy_reg`/`copyreg`: `_reconstructor` (protocol 0/1 instances);
//! - `_codecs.encode` (Python 3's protocol 0–2 `bytes`);
//! - `numpy`: `ndarray`, `dtype`; `numpy.core.multiarray`/`numpy._core.multiarray`:
//!   `_reconstruct`, `scalar`; `numpy.core.numeric`/`numpy._core.numeric`: `_frombuffer`
//!   (protocol 5 arrays, data in band);
//! - `scipy.sparse` and its modules `csc`/`_csc`/`csr`/`_csr`/`_arrays`: `csc_matrix`,
//!   `csr_matrix`, `csc_array`, `csr_array` (CSR is converted to CSC);
//! - chumpy's node classes in `chumpy.ch`, `chumpy.ch_ops`, `chumpy.reordering`,
//!   `chumpy.linalg`. Only a `Ch` stores its value (`x`); a derived node at the top level is
//!   an error, since its value exists only by running chumpy.
//!
//! Bounds: every declared length (strings, bytes, frames, array shapes × item size, checked
//! arithmetic) is checked against the bytes present before anything is allocated, and data
//! derived from other data (decoded strings and arrays, copies of sequences, text fields, dict
//! lookups) is capped at a few units per byte of the file, so memo references repeating one
//! value cannot amplify memory or time.
//! Values live in an arena, so arbitrarily deep nesting and reference cycles, which Python
//! accepts too, cost no stack: nesting depth needs no limit. Not supported, with a clear
//! error: persistent ids, the extension registry, out-of-band buffers, ints over 128 bits.

mod fields;
mod globals;
mod machine;
mod numpy;
mod text;
mod value;

use std::collections::HashMap;
use std::path::Path;

use crate::error::SmplError;
use bodykit_io::array::Field;

/// Reads a model pickle file into its named fields.
pub fn read_pickle(path: &Path) -> Result<HashMap<String, Field>, SmplError> {
    let bytes = std::fs::read(path).map_err(|source| SmplError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_pickle(&bytes, &path.display().to_string())
}

/// Parses pickle bytes; `file` names the source in errors.
pub fn parse_pickle(bytes: &[u8], file: &str) -> Result<HashMap<String, Field>, SmplError> {
    let (root, arena) = machine::run(bytes, file)?;
    fields::top_level(&root, &arena, file)
}

/// Whether a file starting with `first` is a pickle: protocol 2+ starts with `PROTO` (0x80);
/// protocol 0/1 with the opcode that opens its root value (a dict's `(` or `}`, ...).
pub fn starts_like_pickle(first: u8) -> bool {
    matches!(
        first,
        0x80 | b'(' | b'}' | b']' | b')' | b'c' | b'N' | b'I' | b'L' | b'F' | b'S' | b'V'
    )
}
