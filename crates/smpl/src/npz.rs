//! `.npz` model files: smplx-style and AMASS SMPL+H `model.npz` in, smplx layout out.

use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::Path;

use npyz::WriterBuilder;

use crate::array::{decode_array, shape_str, Array, Field};
use crate::error::SmplError;
use crate::model::Model;

/// Reads every array of an `.npz` archive; object arrays are skipped (they hold pickles).
pub fn read_npz(path: &Path) -> Result<HashMap<String, Field>, SmplError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|source| SmplError::Io {
        path: path.to_owned(),
        source,
    })?;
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
        let mut bytes = Vec::with_capacity(entry.size() as usize);
        entry
            .read_to_end(&mut bytes)
            .map_err(|e| SmplError::format(&file, format!("`{key}`: {e}")))?;
        if let Some(field) = parse_npy(&bytes, &file, &key)? {
            out.insert(key, field);
        }
    }
    Ok(out)
}

/// Parses one `.npy` member: numeric arrays and `U`/`S` string arrays.
fn parse_npy(bytes: &[u8], file: &str, key: &str) -> Result<Option<Field>, SmplError> {
    let bad = |m: String| SmplError::format(file, format!("`{key}`: {m}"));
    // Object arrays hold pickles of arbitrary Python objects: never needed for a model, skipped.
    let head = &bytes[..bytes.len().min(256)];
    if head.windows(4).any(|w| w == b"'|O'") {
        return Ok(None);
    }
    let mut cursor = std::io::Cursor::new(bytes);
    let header = npyz::NpyHeader::from_reader(&mut cursor)
        .map_err(|e| bad(format!("bad npy header: {e}")))?;
    let raw = &bytes[cursor.position() as usize..];
    let shape: Vec<usize> = header.shape().iter().map(|&d| d as usize).collect();
    let fortran = header.order() == npyz::Order::Fortran;
    let npyz::DType::Plain(ts) = header.dtype() else {
        return Err(bad("structured dtypes are not supported".into()));
    };
    let descr = ts.to_string();
    let count: usize = shape.iter().product();
    match ts.type_char() {
        npyz::TypeChar::UnicodeStr | npyz::TypeChar::ByteStr => {
            let width = ts.size_field() as usize;
            let unit = if ts.type_char() == npyz::TypeChar::UnicodeStr {
                4
            } else {
                1
            };
            if raw.len() != count * width * unit {
                return Err(bad(format!(
                    "string array {} needs {} bytes, found {}",
                    shape_str(&shape),
                    count * width * unit,
                    raw.len()
                )));
            }
            let strings = raw
                .chunks_exact((width * unit).max(1))
                .take(count)
                .map(|c| {
                    let s: String = if unit == 4 {
                        c.chunks_exact(4)
                            .map(|u| u32::from_le_bytes([u[0], u[1], u[2], u[3]]))
                            .take_while(|&u| u != 0)
                            .filter_map(char::from_u32)
                            .collect()
                    } else {
                        String::from_utf8_lossy(c)
                            .trim_end_matches('\0')
                            .to_string()
                    };
                    s
                })
                .collect();
            Ok(Some(Field::Text(strings)))
        }
        _ => decode_array(&descr, "<", shape, fortran, raw)
            .map(|a| Some(Field::Array(a)))
            .map_err(|m| SmplError::value(file, key, m)),
    }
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
