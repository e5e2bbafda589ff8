//! Atomic file output, the one writer of every file bodykit makes: write a temporary file
//! beside the target, flush and fsync it, then rename it over the target, so a crash or an
//! error leaves either the old file or the complete new one, never a part.
//!
//! The temporary name is unique per process and call (`.NAME.PID.N.tmp`, created exclusively),
//! so concurrent writers never share one; it is removed on any failure. A target that exists
//! but is not a regular file (a device such as `/dev/null`, a directory) is refused rather than
//! replaced.
//!
//! The path `-` means stdout (as coreutils read it): the output is made in memory and written
//! out whole only once `write` has succeeded, then flushed, with no temporary file. A closed
//! stdout is an error here (`BrokenPipe`) for a program that ignores SIGPIPE; a program that
//! restores SIGPIPE's default ends quietly at that write, as coreutils do.

use std::fs::OpenOptions;
use std::io::{BufWriter, Cursor, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::Error;

/// What [`write_with`]'s `write` writes to: a buffered temporary file, or memory for stdout.
/// Both seek, so that zip (npz) writers work on either.
pub trait Sink: Write + Seek {}

impl<T: Write + Seek> Sink for T {}

/// Whether `path` is `-`, which [`write_with`] takes for stdout.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Calls `write` on a buffered temporary file in `path`'s directory, then flushes, fsyncs and
/// renames it to `path`; for `path` `-`, on memory then written to stdout. Every I/O error, the
/// final flush's included, is returned.
pub fn write_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Sink) -> std::io::Result<()>,
) -> Result<(), Error> {
    let err = |source| Error::io(path, source);
    if is_stdout(path) {
        return to_stdout(write).map_err(err);
    }
    let tmp = temporary_beside(path).map_err(err)?;
    let result = (|| {
        let mut file = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        let mut out = BufWriter::new(&mut file);
        write(&mut out)?;
        out.flush()?;
        drop(out);
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// `write`'s whole output, then a flush, on stdout.
fn to_stdout(write: impl FnOnce(&mut dyn Sink) -> std::io::Result<()>) -> std::io::Result<()> {
    let mut buf = Cursor::new(Vec::new());
    write(&mut buf)?;
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(buf.get_ref())?;
    stdout.flush()
}

/// Writes `bytes` to `path` (`-` for stdout) atomically ([`write_with`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_with(path, |out| out.write_all(bytes))
}

/// Checks, before long work, that [`write_with`] could write `path`: its directory exists and
/// takes a new file (a probe file is created and removed), and `path` is not something other
/// than a regular file. Stdout (`-`) always passes.
pub fn check_writable(path: &Path) -> Result<(), Error> {
    if is_stdout(path) {
        return Ok(());
    }
    let err = |source| Error::io(path, source);
    let probe = temporary_beside(path).map_err(err)?;
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(err)?;
    std::fs::remove_file(&probe).map_err(err)
}

/// [`check_writable`] for each of a job's outputs, of which at most one may be stdout (`-`):
/// two outputs on one stream would interleave.
pub fn check_outputs<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<(), Error> {
    let mut stdout = None;
    for path in paths {
        if is_stdout(path) {
            if let Some(first) = stdout.replace(path) {
                let both = std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "only one output can be stdout (`-`)",
                );
                return Err(Error::io(first, both));
            }
        }
        check_writable(path)?;
    }
    Ok(())
}

/// Refuses `-` for an output of several files (a folder, or files named after this one):
/// stdout holds one.
pub fn check_not_stdout(path: &Path) -> Result<(), Error> {
    if is_stdout(path) {
        let folder = std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "this output is several files, so not stdout: give a path",
        );
        return Err(Error::io(path, folder));
    }
    Ok(())
}

/// A fresh temporary path in `path`'s directory; refuses a `path` that names no file or
/// exists as something other than a regular file.
fn temporary_beside(path: &Path) -> std::io::Result<PathBuf> {
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let invalid = |msg: &str| std::io::Error::new(std::io::ErrorKind::InvalidInput, msg);
    let name = path
        .file_name()
        .ok_or_else(|| invalid("not a file path"))?
        .to_string_lossy();
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Err(invalid(
            "exists and is not a regular file; refusing to replace it",
        ));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let n = CALLS.fetch_add(1, Ordering::Relaxed);
    Ok(dir.join(format!(".{name}.{}.{n}.tmp", std::process::id())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_whole_files_and_leaves_no_temporary_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_bytes(&path, b"first").unwrap();
        write_bytes(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let failed = write_with(&path, |out| {
            out.write_all(b"partial")?;
            Err(std::io::Error::other("disk on fire"))
        });
        assert!(failed.unwrap_err().to_string().contains("disk on fire"));
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "a temporary file was left behind");
    }

    #[test]
    fn check_writable_finds_a_missing_folder_and_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        check_writable(&dir.path().join("out.npz")).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        let missing = dir.path().join("no/such/folder/out.npz");
        let err = check_writable(&missing).unwrap_err().to_string();
        assert!(err.contains("no/such/folder/out.npz"), "{err}");
        assert!(check_writable(dir.path()).is_err());
    }

    #[test]
    fn refuses_to_replace_what_is_not_a_regular_file() {
        let dir = tempfile::tempdir().unwrap();
        let err = write_bytes(dir.path(), b"x").unwrap_err().to_string();
        assert!(err.contains("not a regular file"), "{err}");
        assert!(dir.path().is_dir());
    }

    /// `-o /dev/null` or `/dev/full` (as root) must not replace the device node (#23).
    #[cfg(unix)]
    #[test]
    fn refuses_to_replace_device_nodes() {
        use std::os::unix::fs::FileTypeExt;
        for dev in ["/dev/null", "/dev/full"] {
            let err = write_bytes(Path::new(dev), b"x").unwrap_err().to_string();
            assert!(
                err.contains("not a regular file") && err.contains(dev),
                "{err}"
            );
            assert!(check_writable(Path::new(dev)).is_err());
            let kind = std::fs::metadata(dev).unwrap().file_type();
            assert!(kind.is_char_device(), "{dev} was replaced");
        }
    }
}
