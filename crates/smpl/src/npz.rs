//! `.npz` model files: smplx-style and AMASS SMPL+H `model.npz` in, smplx layout out.
//!
//! Reading trusts no size: an entry may declare at most [`MAX_RATIO`]× its compressed size (and at
//! most [`MAX_ENTRY`] bytes), its `.npy` header's shape × item size must equal what the entry
//! declares, and no dimension may exceed the entry's byte count (which only a zero-size array's
//! could), all checked before allocating.

use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::Path;

use npyz::WriterBuilder;

use crate::array::{decode_array, shape_str, Array, Field};
use crate::error::SmplError;
use crate::model::Model;

/// Largest ratio of an entry's declared size to its compressed size; deflate (the only method
/// read) cannot exceed 1032:1, so only a lying header goes over.
pub const MAX_RATIO: u64 = 1100;
/// Largest `.npy` member read, 4 GiB: far above any model or motion file.
pub const MAX_ENTRY: u64 = 1 << 32;
/// Initial buffer for an entry's data; a larger one grows only as the data actually arrives.
const FIRST_CHUNK: usize = 1 << 26;

/// Reads every array of an `.npz` archive; object arrays are skipped (they hold pickles).
pub fn read_npz(path: &Path) -> Result<HashMap<String, Field>, SmplError> {
    let file = path.display().to_string();
    let io = |source| SmplError::Io {
        path: path.to_owned(),
        source,
    };
    let f = std::fs::File::open(path).map_err(io)?;
    let file_len = f.metadata().map_err(io)?.len();
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(f))
        .map_err(|e| SmplError::format(&file, format!("not a zip/npz archive: {e}")))?;
    let mut out = HashMap::new();
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .map_err(|e| SmplError::format(&file, format!("zip entry {i}: {e}")))?;
        let Some(key) = entry.name().strip_suffix(".npy").map(str::to_string) else {
            continue;
        };
        let bad = |m: String| SmplError::format(&file, format!("`{key}`: {m}"));
        let (size, packed) = (entry.size(), entry.compressed_size());
        let cap = packed
            .min(file_len)
            .saturating_mul(MAX_RATIO)
            .min(MAX_ENTRY);
        if size > cap {
            return Err(bad(format!(
                "zip entry declares {size} bytes uncompressed from {packed} compressed \
                 (archive of {file_len} bytes); at most {cap} are read"
            )));
        }
        if let Some(field) = read_npy(&mut entry, size, &file, &key)? {
            out.insert(key, field);
        }
    }
    Ok(out)
}

/// Reads one `.npy` member of `size` bytes (numeric or `U`/`S` string arrays) from `r`, checking
/// its header against `size` before reading the data, and that the data ends there.
fn read_npy(
    r: &mut impl Read,
    size: u64,
    file: &str,
    key: &str,
) -> Result<Option<Field>, SmplError> {
    let bad = |m: String| SmplError::format(file, format!("`{key}`: {m}"));
    let mut read = |len: usize, what: &str| -> Result<Vec<u8>, SmplError> {
        let mut buf = Vec::with_capacity(len.min(FIRST_CHUNK));
        r.take(len as u64)
            .read_to_end(&mut buf)
            .map_err(|e| bad(format!("{what}: {e}")))?;
        if buf.len() != len {
            return Err(bad(format!(
                "{what} ends after {} of {len} bytes",
                buf.len()
            )));
        }
        Ok(buf)
    };
    let prefix = read(8, "npy header")?;
    if &prefix[..6] != b"\x93NUMPY" {
        return Err(bad("not an npy array (bad magic)".into()));
    }
    let len_bytes = if prefix[6] == 1 { 2 } else { 4 };
    let header_len = read(len_bytes, "npy header")?
        .iter()
        .rev()
        .fold(0u64, |a, &b| a << 8 | b as u64);
    let data_len = size
        .checked_sub(8 + len_bytes as u64 + header_len)
        .ok_or_else(|| {
            bad(format!(
                "npy header of {header_len} bytes is longer than the entry's {size}"
            ))
        })?;
    let text = read(header_len as usize, "npy header")?;
    let header = std::str::from_utf8(&text)
        .map_err(|_| "header is not text".to_string())
        .and_then(parse_header)
        .map_err(|m| bad(format!("bad npy header: {m}")))?;
    let (code, width) = header.item().map_err(bad)?;
    // Object arrays hold pickles of arbitrary Python objects: never needed for a model, skipped.
    if code == b'O' {
        return Ok(None);
    }
    let shape = header.shape;
    if let Some(&d) = shape.iter().find(|&&d| d as u64 > size) {
        return Err(bad(format!(
            "dimension {d} of shape {} exceeds the entry's {size} bytes",
            shape_str(&shape)
        )));
    }
    let unit = if code == b'U' { 4 } else { 1 };
    let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    let need = count.and_then(|c| c.checked_mul(width)?.checked_mul(unit));
    if need.map(|n| n as u64) != Some(data_len) {
        return Err(bad(format!(
            "declared shape {} of `{}` needs {} bytes, the entry holds {data_len}",
            shape_str(&shape),
            header.descr,
            need.map_or("more than 2^64".into(), |n| n.to_string())
        )));
    }
    let raw = read(data_len as usize, "npy data")?;
    // Reading past the end also makes the zip reader check the entry's CRC.
    match r.read(&mut [0]) {
        Ok(0) => {}
        Ok(_) => {
            return Err(bad(format!(
                "entry holds more than its declared {size} bytes"
            )))
        }
        Err(e) => return Err(bad(format!("npy data: {e}"))),
    }
    match code {
        b'U' | b'S' => Ok(Some(Field::Text(
            raw.chunks_exact((width * unit).max(1))
                .take(count.unwrap_or(0))
                .map(|c| decode_string(c, unit))
                .collect(),
        ))),
        _ => decode_array(&header.descr, "<", shape, header.fortran, &raw)
            .map(|a| Some(Field::Array(a)))
            .map_err(|m| SmplError::value(file, key, m)),
    }
}

/// One fixed-width numpy string: UTF-32 code units (`unit` 4) or bytes, NUL-padded.
fn decode_string(c: &[u8], unit: usize) -> String {
    if unit == 4 {
        c.chunks_exact(4)
            .map(|u| u32::from_le_bytes([u[0], u[1], u[2], u[3]]))
            .take_while(|&u| u != 0)
            .filter_map(char::from_u32)
            .collect()
    } else {
        String::from_utf8_lossy(c)
            .trim_end_matches('\0')
            .to_string()
    }
}

/// The three keys of an `.npy` header dict.
struct NpyHeader {
    descr: String,
    fortran: bool,
    shape: Vec<usize>,
}

impl NpyHeader {
    /// The dtype's kind letter and its size field (`<f8` → (`f`, 8), `<U5` → (`U`, 5)).
    fn item(&self) -> Result<(u8, usize), String> {
        let code = self.descr.trim_start_matches(['<', '>', '|', '=']);
        let width = code.get(1..).and_then(|s| s.parse().ok());
        match (code.as_bytes().first(), width) {
            (Some(b'O'), _) => Ok((b'O', 0)),
            (Some(&c), Some(w)) => Ok((c, w)),
            _ => Err(format!("unsupported dtype `{}`", self.descr)),
        }
    }
}

/// Parses the Python dict literal of an `.npy` header, e.g.
/// `{'descr': '<f8', 'fortran_order': False, 'shape': (6890, 3), }` (Python 2's `3L` too).
fn parse_header(text: &str) -> Result<NpyHeader, String> {
    let mut s = text
        .trim_start()
        .strip_prefix('{')
        .ok_or("not a dict literal")?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        s = s.trim_start();
        if s.starts_with('}') {
            break;
        }
        let (key, rest) = quoted(s)?;
        s = rest
            .trim_start()
            .strip_prefix(':')
            .ok_or("expected `:` after a key")?
            .trim_start();
        match key {
            "descr" => {
                let (d, rest) = quoted(s).map_err(|_| "structured dtypes are not supported")?;
                (descr, s) = (Some(d.to_string()), rest);
            }
            "fortran_order" => {
                let (b, rest) = match (s.strip_prefix("True"), s.strip_prefix("False")) {
                    (Some(rest), _) => (true, rest),
                    (_, Some(rest)) => (false, rest),
                    _ => return Err("`fortran_order` is not True or False".into()),
                };
                (fortran, s) = (Some(b), rest);
            }
            "shape" => {
                let (inner, rest) = s
                    .strip_prefix('(')
                    .and_then(|t| t.split_once(')'))
                    .ok_or("`shape` is not a tuple")?;
                let dims = inner
                    .split(',')
                    .map(str::trim)
                    .filter(|d| !d.is_empty())
                    .map(|d| {
                        d.trim_end_matches('L')
                            .parse()
                            .map_err(|_| format!("shape entry `{d}` is not a size"))
                    })
                    .collect::<Result<Vec<usize>, _>>()?;
                (shape, s) = (Some(dims), rest);
            }
            other => return Err(format!("unexpected key `{other}`")),
        }
        s = s.trim_start();
        s = s.strip_prefix(',').unwrap_or(s);
    }
    Ok(NpyHeader {
        descr: descr.ok_or("missing `descr`")?,
        fortran: fortran.ok_or("missing `fortran_order`")?,
        shape: shape.ok_or("missing `shape`")?,
    })
}

/// Splits a leading `'...'` or `"..."` string off `s`: (its contents, the rest).
fn quoted(s: &str) -> Result<(&str, &str), String> {
    let q = s
        .chars()
        .next()
        .filter(|c| matches!(c, '\'' | '"'))
        .ok_or("expected a quoted string")?;
    let (inner, rest) = s[1..].split_once(q).ok_or("unterminated string")?;
    Ok((inner, rest))
}

/// Writes `model` as an `.npz` in the smplx / AMASS layout, atomically.
pub fn write_model_npz(model: &Model, path: &Path) -> Result<(), SmplError> {
    let n = model.num_vertices() as u64;
    let k = model.num_joints() as u64;
    let nb = model.num_betas as u64;
    let mut dense_j = vec![0.0; (k * n) as usize];
    for (j, row) in model.j_regressor.iter().enumerate() {
        for &(v, w) in row {
            dense_j[j * n as usize + v as usize] += w;
        }
    }
    let parents: Vec<i64> = model
        .parents
        .iter()
        .map(|p| p.map_or(4294967295, |p| p as i64))
        .chain(0..k as i64)
        .collect();
    let faces: Vec<i64> = model.faces.iter().flatten().map(|&i| i as i64).collect();
    let mut entries: Vec<(&str, Vec<u8>)> = vec![
        ("v_template", npy(&[n, 3], model.v_template.as_flattened())?),
        ("f", npy(&[model.faces.len() as u64, 3], &faces)?),
        ("shapedirs", npy(&[n, 3, nb], &model.shapedirs)?),
        (
            "posedirs",
            npy(&[n, 3, model.num_pose_features() as u64], &model.posedirs)?,
        ),
        ("J_regressor", npy(&[k, n], &dense_j)?),
        ("weights", npy(&[n, k], &model.weights)?),
        ("kintree_table", npy(&[2, k], &parents)?),
    ];
    entries.push(("joint_names", npy_strings(&model.joint_names)?));
    entries.push(("gender", npy_strings(&[model.gender.as_str().to_string()])?));
    write_npz_entries(path, &entries)
}

/// Writes named f32 arrays (e.g. `vertices`, `joints`) as an `.npz`, atomically.
pub fn write_f32_npz(path: &Path, arrays: &[(&str, &[u64], &[f32])]) -> Result<(), SmplError> {
    let entries = arrays
        .iter()
        .map(|(name, shape, data)| Ok((*name, npy(shape, data)?)))
        .collect::<Result<Vec<_>, SmplError>>()?;
    write_npz_entries(path, &entries)
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SmplError + '_ {
    move |source| SmplError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Serialises one numeric array as `.npy` bytes.
fn npy<T: npyz::AutoSerialize + Copy>(shape: &[u64], data: &[T]) -> Result<Vec<u8>, SmplError> {
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(&mut buf)
        .begin_nd()
        .map_err(io_err(Path::new("<npy>")))?;
    w.extend(data.iter().copied())
        .map_err(io_err(Path::new("<npy>")))?;
    w.finish().map_err(io_err(Path::new("<npy>")))?;
    Ok(buf)
}

/// Serialises strings as a numpy `<U` array (what `np.array(list_of_str)` gives).
fn npy_strings(items: &[String]) -> Result<Vec<u8>, SmplError> {
    let width = items
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(0)
        .max(1);
    let dtype = npyz::DType::Plain(format!("<U{width}").parse().expect("valid type string"));
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::<str>::new()
        .dtype(dtype)
        .shape(&[items.len() as u64])
        .writer(&mut buf)
        .begin_nd()
        .map_err(io_err(Path::new("<npy>")))?;
    for s in items {
        w.push(s.as_str()).map_err(io_err(Path::new("<npy>")))?;
    }
    w.finish().map_err(io_err(Path::new("<npy>")))?;
    Ok(buf)
}

/// Zips `.npy` members into `path` via a temporary file in the same directory + rename.
fn write_npz_entries(path: &Path, entries: &[(&str, Vec<u8>)]) -> Result<(), SmplError> {
    crate::atomic::write_with(path, |file| {
        let mut zip = zip::ZipWriter::new(file);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .large_file(
                entries.iter().map(|(_, b)| b.len()).sum::<usize>() > u32::MAX as usize / 2,
            );
        for (name, bytes) in entries {
            zip.start_file(format!("{name}.npy"), opts)
                .map_err(std::io::Error::other)?;
            zip.write_all(bytes)?;
        }
        zip.finish().map_err(std::io::Error::other)?.flush()
    })
}

/// Field as a numeric array or a shape error naming `key`.
pub fn expect_array<'a>(
    fields: &'a HashMap<String, Field>,
    file: &str,
    key: &str,
) -> Result<&'a Array, SmplError> {
    match fields.get(key) {
        Some(Field::Array(a)) => Ok(a),
        Some(other) => Err(SmplError::shape(
            file,
            key,
            "a numeric array",
            other.describe(),
        )),
        None => Err(SmplError::MissingKey {
            file: file.to_string(),
            key: key.to_string(),
        }),
    }
}
