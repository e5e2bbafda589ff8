//! Atomic file output: write to a temporary file beside the target, then rename over it.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::error::SmplError;

/// Calls `write` on a temporary file in `path`'s directory and renames it to `path` on success.
pub fn write_with(
    path: &Path,
    write: impl FnOnce(BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<(), SmplError> {
    let err = |source| SmplError::Io {
        path: path.to_owned(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut file = File::create(&tmp)?;
        write(BufWriter::new(&mut file))?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}
