//! Serialising a [`GltfDocument`]: a binary `.glb` container, or a `.gltf` JSON file with its
//! buffer in a `.bin` file beside it. Both are written atomically.

use std::path::Path;

use super::{extension, ExportError, GltfDocument};
use bodykit_io::atomic::write_bytes;

const GLB_MAGIC: u32 = 0x4654_6C67; // "glTF"
const GLB_VERSION: u32 = 2;
const CHUNK_JSON: u32 = 0x4E4F_534A; // "JSON"
const CHUNK_BIN: u32 = 0x004E_4942; // "BIN\0"

impl GltfDocument {
    /// The asset as one GLB container: header, JSON chunk (space padded), BIN chunk (zero padded).
    pub fn to_glb(&self) -> Result<Vec<u8>, ExportError> {
        let mut json = self.root.to_vec()?;
        pad(&mut json, b' ');
        let bin_len = self.bin.len().next_multiple_of(4);
        let total = 12 + 8 + json.len() + 8 + bin_len;
        let total32 = u32::try_from(total).map_err(|_| ExportError::TooLarge(total))?;
        let mut out = Vec::with_capacity(total);
        for word in [GLB_MAGIC, GLB_VERSION, total32] {
            out.extend_from_slice(&word.to_le_bytes());
        }
        for (kind, data, len) in [
            (CHUNK_JSON, &json, json.len()),
            (CHUNK_BIN, &self.bin, bin_len),
        ] {
            out.extend_from_slice(&(len as u32).to_le_bytes());
            out.extend_from_slice(&kind.to_le_bytes());
            out.extend_from_slice(data);
        }
        out.resize(total, 0);
        Ok(out)
    }

    /// Writes the asset to `path`: GLB for `.glb`; for `.gltf` the JSON there and the buffer
    /// in `<stem>.bin` beside it.
    pub fn write(&self, path: &Path) -> Result<(), ExportError> {
        match extension(path).as_str() {
            "glb" => {
                let glb = self.to_glb()?;
                write_bytes(path, &glb)?;
                Ok(())
            }
            "gltf" => {
                let bin_path = path.with_extension("bin");
                let mut root = self.root.clone();
                root.buffers[0].uri = bin_path
                    .file_name()
                    .map(|name| name.to_string_lossy().into_owned());
                let json = root.to_vec_pretty()?;
                write_bytes(&bin_path, &self.bin)?;
                write_bytes(path, &json)?;
                Ok(())
            }
            _ => Err(ExportError::UnknownFormat(path.to_path_buf())),
        }
    }
}

/// Pads `data` with `byte` to a multiple of 4 bytes, as GLB chunks require.
fn pad(data: &mut Vec<u8>, byte: u8) {
    while !data.len().is_multiple_of(4) {
        data.push(byte);
    }
}
