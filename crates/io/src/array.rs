//! The values a numpy file holds, independent of its container (npz here, a pickle in
//! bodykit-smpl): numeric arrays as f64, scipy sparse matrices and strings.

/// An n-d numeric array in C order, converted to f64 (exact for every integer a model holds).
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Size of each dimension; empty for a 0-d scalar.
    pub shape: Vec<usize>,
    /// The elements, row-major.
    pub data: Vec<f64>,
}

/// A sparse (rows, cols) matrix in compressed-sparse-column form, as scipy stores it.
#[derive(Debug, Clone, PartialEq)]
pub struct Csc {
    /// (rows, cols).
    pub shape: (usize, usize),
    /// The non-zero values, column by column.
    pub data: Vec<f64>,
    /// The row of each value.
    pub indices: Vec<usize>,
    /// Where each column starts in `data` (cols + 1 entries).
    pub indptr: Vec<usize>,
}

/// One named entry of a file.
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    /// A dense numeric array.
    Array(Array),
    /// A scipy sparse matrix (pickles only).
    Sparse(Csc),
    /// Strings: `bs_style`, `joint_names`, ...
    Text(Vec<String>),
}

impl Array {
    /// Shape as numpy prints it, e.g. `(6890, 3)`.
    pub fn shape_str(&self) -> String {
        shape_str(&self.shape)
    }
}

/// Formats a shape the numpy way: `(3,)`, `(24, 3)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

impl Field {
    /// Short description of the kind and shape, for error messages.
    pub fn describe(&self) -> String {
        match self {
            Field::Array(a) => a.shape_str(),
            Field::Sparse(s) => format!("sparse ({}, {})", s.shape.0, s.shape.1),
            Field::Text(t) => format!("text ({},)", t.len()),
        }
    }
}

/// Decodes raw array bytes of numpy type `descr` (e.g. "f8", "<i4") into f64, C order.
pub fn decode_array(
    descr: &str,
    endian: &str,
    shape: Vec<usize>,
    fortran: bool,
    raw: &[u8],
) -> Result<Array, String> {
    let (big, code) = match descr.as_bytes().first() {
        Some(b'<' | b'|' | b'=') => (false, &descr[1..]),
        Some(b'>') => (true, &descr[1..]),
        _ => (endian == ">", descr),
    };
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| "array shape overflows".to_string())?;
    let size: usize = code.get(1..).and_then(|s| s.parse().ok()).unwrap_or(0);
    let kind = code.as_bytes().first().copied().unwrap_or(b'?');
    if !matches!(
        (kind, size),
        (b'f', 4 | 8) | (b'i' | b'u', 1 | 2 | 4 | 8) | (b'b', 1)
    ) {
        return Err(format!("unsupported dtype `{descr}`"));
    }
    let expected = count
        .checked_mul(size)
        .ok_or_else(|| "array size overflows".to_string())?;
    if raw.len() != expected {
        return Err(format!(
            "declared shape {} of {descr} needs {expected} bytes, found {}",
            shape_str(&shape),
            raw.len()
        ));
    }
    let word = |c: &[u8]| -> [u8; 8] {
        let mut b = [0u8; 8];
        if big {
            b[8 - c.len()..].copy_from_slice(c);
            b.reverse();
        } else {
            b[..c.len()].copy_from_slice(c);
        }
        b
    };
    let mut data: Vec<f64> = raw
        .chunks_exact(size)
        .map(|c| {
            let b = word(c);
            match (kind, size) {
                (b'f', 8) => f64::from_le_bytes(b),
                (b'f', _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                (b'u' | b'b', _) => u64::from_le_bytes(b) as f64,
                _ => {
                    let shift = 64 - 8 * size as u32;
                    ((i64::from_le_bytes(b) << shift) >> shift) as f64
                }
            }
        })
        .collect();
    if fortran && shape.len() > 1 {
        data = fortran_to_c(&data, &shape);
    }
    Ok(Array { shape, data })
}

/// Reorders a column-major array into row-major.
fn fortran_to_c(data: &[f64], shape: &[usize]) -> Vec<f64> {
    let mut out = vec![0.0; data.len()];
    let nd = shape.len();
    let mut idx = vec![0usize; nd];
    for (f_pos, &x) in data.iter().enumerate() {
        let mut rem = f_pos;
        for d in 0..nd {
            idx[d] = rem % shape[d];
            rem /= shape[d];
        }
        let c_pos = idx.iter().zip(shape).fold(0, |acc, (&i, &s)| acc * s + i);
        out[c_pos] = x;
    }
    out
}
