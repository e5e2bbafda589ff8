//! One `.npy` member of an npz: its header (a Python dict literal) parsed by hand, so that the
//! declared shape can be checked against the member's size before any data is allocated.

use std::io::Read;

use crate::array::{decode_array, shape_str, Field};
use crate::Error;

/// Initial buffer for an entry's data; a larger one grows (doubling) only as the data actually
/// arrives, so a size the header claims costs nothing until the bytes are there.
const FIRST_CHUNK: usize = 1 << 16;

/// Reads one `.npy` member of `size` bytes (numeric or `U`/`S` string arrays) from `r`, checking
/// its header against `size` before reading the data, and that the data ends there.
pub(crate) fn read_npy(
    r: &mut impl Read,
    size: u64,
    file: &str,
    key: &str,
) -> Result<Option<Field>, Error> {
    let bad = |m: String| Error::format(file, format!("`{key}`: {m}"));
    let mut read = |len: usize, what: &str| -> Result<Vec<u8>, Error> {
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
            .map_err(|message| Error::Value {
                file: file.into(),
                key: key.into(),
                message,
            }),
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
