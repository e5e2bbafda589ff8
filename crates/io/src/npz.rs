//! `.npz` archives: a bounded reader of every numeric and string array, and [`NpzWriter`], the
//! one writer of named arrays (numeric of any numpy dtype, and strings), through
//! [`crate::atomic`].
//!
//! Reading trusts no size: an entry may declare at most [`MAX_RATIO`]× its compressed size (and at
//! most [`MAX_ENTRY`] bytes), its `.npy` header's shape × item size must equal what the entry
//! declares, and no dimension may exceed the entry's byte count (which only a zero-size array's
//! could), all checked before allocating.

use std::collections::HashMap;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use npyz::WriterBuilder;

use crate::array::{Array, Field};
use crate::atomic::{self, Sink};
use crate::npy::read_npy;
use crate::Error;

/// Largest ratio of an entry's declared size to its compressed size; deflate (the only method
/// read) cannot exceed 1032:1, so only a lying header goes over.
pub const MAX_RATIO: u64 = 1100;
/// Largest `.npy` member read, 4 GiB: far above any model or motion file.
pub const MAX_ENTRY: u64 = 1 << 32;

/// Reads every array of an `.npz` archive; object arrays are skipped (they hold pickles).
pub fn read_npz(path: &Path) -> Result<HashMap<String, Field>, Error> {
    let io = |source| Error::io(path, source);
    let f = std::fs::File::open(path).map_err(io)?;
    let file_len = f.metadata().map_err(io)?.len();
    read_archive(
        std::io::BufReader::new(f),
        file_len,
        &path.display().to_string(),
    )
}

/// [`read_npz`] on the bytes of an archive; `file` names it in errors.
pub fn parse_npz(bytes: &[u8], file: &str) -> Result<HashMap<String, Field>, Error> {
    read_archive(std::io::Cursor::new(bytes), bytes.len() as u64, file)
}

/// The arrays of the `file_len`-byte archive `archive`: no entry may declare more than
/// [`MAX_RATIO`] times its compressed size (nor [`MAX_ENTRY`]), checked before it is read.
fn read_archive(
    archive: impl std::io::Read + std::io::Seek,
    file_len: u64,
    file: &str,
) -> Result<HashMap<String, Field>, Error> {
    let mut zip = zip::ZipArchive::new(archive)
        .map_err(|e| Error::format(file, format!("not a zip/npz archive: {e}")))?;
    let mut out = HashMap::new();
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .map_err(|e| Error::format(file, format!("zip entry {i}: {e}")))?;
        let Some(key) = entry.name().strip_suffix(".npy").map(str::to_string) else {
            continue;
        };
        let (size, packed) = (entry.size(), entry.compressed_size());
        let cap = packed
            .min(file_len)
            .saturating_mul(MAX_RATIO)
            .min(MAX_ENTRY);
        if size > cap {
            return Err(Error::format(
                file,
                format!(
                    "`{key}`: zip entry declares {size} bytes uncompressed from {packed} \
                     compressed (archive of {file_len} bytes); at most {cap} are read"
                ),
            ));
        }
        if let Some(field) = read_npy(&mut entry, size, file, &key)? {
            out.insert(key, field);
        }
    }
    Ok(out)
}

/// Field `key` of `fields` (read from `file`), or an error naming both.
pub fn expect_field<'a>(
    fields: &'a HashMap<String, Field>,
    file: &str,
    key: &str,
) -> Result<&'a Field, Error> {
    fields.get(key).ok_or_else(|| Error::MissingKey {
        file: file.to_string(),
        key: key.to_string(),
    })
}

/// Field `key` of `fields` (read from `file`) as a numeric array, or an error naming both.
pub fn expect_array<'a>(
    fields: &'a HashMap<String, Field>,
    file: &str,
    key: &str,
) -> Result<&'a Array, Error> {
    match expect_field(fields, file, key)? {
        Field::Array(a) => Ok(a),
        other => Err(Error::Shape {
            file: file.to_string(),
            key: key.to_string(),
            expected: "a numeric array".to_string(),
            found: other.describe(),
        }),
    }
}

/// How the members of a written archive are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compression {
    /// As they are (`np.savez`): fastest, for large model files.
    Stored,
    /// Deflated (`np.savez_compressed`).
    Deflated,
}

/// Writes `.npy` members (format 1.0, little-endian, C order) into a zip archive.
pub struct NpzWriter<W: Write + Seek> {
    zip: zip::ZipWriter<W>,
    compression: Compression,
}

impl<W: Write + Seek> NpzWriter<W> {
    /// An archive written to `out`.
    pub fn new(out: W, compression: Compression) -> Self {
        Self {
            zip: zip::ZipWriter::new(out),
            compression,
        }
    }

    /// Adds `name.npy` holding `data` (row-major) of `shape` (empty for a 0-d scalar), in
    /// `T`'s numpy dtype (`<f4`, `<f8`, `<i4`, `<i8`, `|u1`, ...).
    pub fn array<T: npyz::AutoSerialize + Copy>(
        &mut self,
        name: &str,
        shape: &[u64],
        data: &[T],
    ) -> std::io::Result<()> {
        let bytes = std::mem::size_of_val(data);
        let dtype = npyz::WriteOptions::<T>::new().default_dtype();
        self.member(name, bytes, |out| {
            let mut w = dtype.shape(shape).writer(out).begin_nd()?;
            w.extend(data.iter().copied())?;
            w.finish()
        })
    }

    /// Adds `name.npy` holding `items` of `shape` as a numpy `<U` string array (what
    /// `np.array(list_of_str)` gives), as wide as the longest item.
    pub fn strings(
        &mut self,
        name: &str,
        shape: &[u64],
        items: &[impl AsRef<str>],
    ) -> std::io::Result<()> {
        let width = items
            .iter()
            .map(|s| s.as_ref().chars().count())
            .max()
            .unwrap_or(0)
            .max(1);
        let dtype = npyz::DType::Plain(format!("<U{width}").parse().expect("valid type string"));
        self.member(name, 4 * width * items.len(), |out| {
            let mut w = npyz::WriteOptions::<str>::new()
                .dtype(dtype)
                .shape(shape)
                .writer(out)
                .begin_nd()?;
            for s in items {
                w.push(s.as_ref())?;
            }
            w.finish()
        })
    }

    /// Ends the archive (its central directory) and gives back the output.
    pub fn finish(self) -> std::io::Result<W> {
        self.zip.finish().map_err(zip_io)
    }

    /// Starts member `name.npy` of about `bytes` and lets `write` fill it through a buffer;
    /// errors name the member.
    fn member(
        &mut self,
        name: &str,
        bytes: usize,
        write: impl FnOnce(&mut BufWriter<&mut zip::ZipWriter<W>>) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let method = match self.compression {
            Compression::Stored => zip::CompressionMethod::Stored,
            Compression::Deflated => zip::CompressionMethod::Deflated,
        };
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(method)
            .large_file(bytes as u64 > u32::MAX as u64 / 2);
        let named = |e: std::io::Error| std::io::Error::new(e.kind(), format!("`{name}`: {e}"));
        self.zip
            .start_file(format!("{name}.npy"), options)
            .map_err(|e| named(zip_io(e)))?;
        let mut out = BufWriter::new(&mut self.zip);
        write(&mut out).and_then(|()| out.flush()).map_err(named)
    }
}

/// zip's error as the I/O error it wraps, if any, so that its message (`File too large`) is
/// kept: zip's own says only "i/o error".
fn zip_io(e: zip::result::ZipError) -> std::io::Error {
    match e {
        zip::result::ZipError::Io(e) => e,
        other => std::io::Error::other(other),
    }
}

/// Writes an `.npz` to `path` (`-` for stdout) atomically ([`atomic::write_with`]): `fill`
/// adds the arrays, the archive is finished here.
pub fn write_npz(
    path: &Path,
    compression: Compression,
    fill: impl FnOnce(&mut NpzWriter<&mut dyn Sink>) -> std::io::Result<()>,
) -> Result<(), Error> {
    atomic::write_with(path, |out| {
        let mut npz = NpzWriter::new(out, compression);
        fill(&mut npz)?;
        npz.finish().map(drop)
    })
}

/// Writes named f32 arrays (`(name, shape, data)`, e.g. `vertices`, `joints`) as a stored
/// `.npz` ([`write_npz`]).
pub fn write_f32_npz(path: &Path, arrays: &[(&str, &[u64], &[f32])]) -> Result<(), Error> {
    write_npz(path, Compression::Stored, |npz| {
        arrays
            .iter()
            .try_for_each(|(name, shape, data)| npz.array(name, shape, data))
    })
}
