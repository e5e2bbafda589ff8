//! Writes a model as an SMPL `.pkl` that smplx (`smplx.create(path, model_type='smpl')`) and the
//! official SMPL code load as they are: a protocol-2 pickle of a dict of numpy arrays with
//! `J_regressor` a scipy `csc_matrix`, in the bytes Python 3 writes with `pickle.dump(d, f, 2)`
//! (binary data as `_codecs.encode(text, 'latin1')`, so any `encoding=` loads it, Python 2 too),
//! minus the memo. numpy's module path is the official files' (`numpy.core.multiarray`), which
//! numpy 1.x and 2.x resolve; the matrix class is scipy's public `scipy.sparse.csc_matrix`, which
//! every scipy resolves without the deprecation warning of the files' `scipy.sparse.csc` (≥ 1.8).

use std::io::{self, Write};
use std::path::Path;

use crate::error::SmplError;
use crate::model::Model;

/// Root parent in `kintree_table`, as the official files store it (uint32 −1 in an int64 array).
const ROOT_PARENT: i64 = 4294967295;

/// The element types a model file needs, with numpy's type strings.
enum Data<'a> {
    F64(&'a [f64]),
    U32(&'a [u32]),
    I32(&'a [i32]),
    I64(&'a [i64]),
}

impl Data<'_> {
    fn len(&self) -> usize {
        match self {
            Data::F64(d) => d.len(),
            Data::U32(d) => d.len(),
            Data::I32(d) => d.len(),
            Data::I64(d) => d.len(),
        }
    }

    /// numpy's dtype string (little-endian, as the dtype's state says).
    fn descr(&self) -> &'static str {
        match self {
            Data::F64(_) => "f8",
            Data::U32(_) => "u4",
            Data::I32(_) => "i4",
            Data::I64(_) => "i8",
        }
    }

    /// The raw little-endian bytes, C order.
    fn le_bytes(&self) -> Vec<u8> {
        match self {
            Data::F64(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::U32(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::I32(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Data::I64(d) => d.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
}

/// A numpy array to pickle: shape (C order) and elements.
struct NdArray<'a> {
    shape: Vec<usize>,
    data: Data<'a>,
}

/// A value of the top-level dict.
enum Entry<'a> {
    Array(NdArray<'a>),
    /// A `(rows, cols)` compressed-sparse-column matrix: `indptr` (cols + 1), `indices`, `data`.
    Csc {
        shape: (usize, usize),
        indptr: Vec<i32>,
        indices: Vec<i32>,
        data: Vec<f64>,
    },
    Str(&'a str),
    StrList(&'a [String]),
}

/// Writes `model` as an smplx-readable SMPL `.pkl` at `path`, atomically; an inconsistent
/// model is an error naming the field, and nothing is written.
pub fn write_model_pkl(model: &Model, path: &Path) -> Result<(), SmplError> {
    model.validate()?;
    let n = model.num_vertices();
    let k = model.num_joints();
    let kintree: Vec<i64> = model
        .parents
        .iter()
        .map(|p| p.map_or(ROOT_PARENT, |p| p as i64))
        .chain(0..k as i64)
        .collect();
    let faces: Vec<u32> = model.faces.iter().flatten().copied().collect();
    let joints = model.regress_joints(&model.v_template);
    let regressor = csc_from_rows(&model.j_regressor, n, &model.source)?;
    let f64_array = |shape: Vec<usize>, data| {
        Entry::Array(NdArray {
            shape,
            data: Data::F64(data),
        })
    };
    let mut entries = vec![
        (
            "v_template",
            f64_array(vec![n, 3], crate::points::flat(&model.v_template)),
        ),
        (
            "shapedirs",
            f64_array(vec![n, 3, model.num_betas], &model.shapedirs),
        ),
        (
            "posedirs",
            f64_array(vec![n, 3, model.num_pose_features()], &model.posedirs),
        ),
        ("weights", f64_array(vec![n, k], &model.weights)),
        ("J_regressor", regressor),
        (
            "kintree_table",
            Entry::Array(NdArray {
                shape: vec![2, k],
                data: Data::I64(&kintree),
            }),
        ),
        (
            "f",
            Entry::Array(NdArray {
                shape: vec![model.faces.len(), 3],
                data: Data::U32(&faces),
            }),
        ),
        ("J", f64_array(vec![k, 3], crate::points::flat(&joints))),
        ("bs_style", Entry::Str("lbs")),
        ("bs_type", Entry::Str("lrotmin")),
        ("joint_names", Entry::StrList(&model.joint_names)),
        ("gender", Entry::Str(model.gender.as_str())),
    ];
    let family = &model.family;
    let index = |idx: &[u32]| idx.iter().map(|&i| i64::from(i)).collect::<Vec<i64>>();
    let i64_array = |shape: Vec<usize>, data| {
        Entry::Array(NdArray {
            shape,
            data: Data::I64(data),
        })
    };
    if let Some([l, r]) = &family.hands {
        for (hand, components, mean) in [
            (l, "hands_componentsl", "hands_meanl"),
            (r, "hands_componentsr", "hands_meanr"),
        ] {
            let c = hand.num_components();
            entries.push((components, f64_array(vec![c, 45], &hand.components)));
            entries.push((mean, f64_array(vec![45], &hand.mean)));
        }
    }
    let (lmk_idx, dyn_idx) = family
        .landmarks
        .as_ref()
        .map_or_else(Default::default, |l| {
            (index(&l.faces_idx), index(&l.dynamic_faces_idx))
        });
    if let Some(lmk) = &family.landmarks {
        let count = lmk.faces_idx.len();
        entries.push(("lmk_faces_idx", i64_array(vec![count], &lmk_idx)));
        entries.push((
            "lmk_bary_coords",
            f64_array(vec![count, 3], lmk.bary_coords.as_flattened()),
        ));
        if !dyn_idx.is_empty() {
            let (bins, c) = lmk.dynamic_shape;
            entries.push(("dynamic_lmk_faces_idx", i64_array(vec![bins, c], &dyn_idx)));
            entries.push((
                "dynamic_lmk_bary_coords",
                f64_array(vec![bins, c, 3], lmk.dynamic_bary_coords.as_flattened()),
            ));
        }
    }
    let ft = family.tex_coords.as_ref().map_or_else(Vec::new, |tc| {
        index(&tc.ft.iter().flatten().copied().collect::<Vec<u32>>())
    });
    if let Some(tc) = &family.tex_coords {
        entries.push(("vt", f64_array(vec![tc.vt.len(), 2], tc.vt.as_flattened())));
        entries.push(("ft", i64_array(vec![tc.ft.len(), 3], &ft)));
    }
    Ok(bodykit_io::atomic::write_with(path, |out| {
        write_dict(out, &entries)
    })?)
}

/// `J_regressor`'s K sparse rows (vertices already checked `< n`) as a (K, N) CSC matrix:
/// sorted row indices per column, duplicates summed, exact zeros dropped (scipy's canonical form).
fn csc_from_rows(
    rows: &[Vec<(u32, f64)>],
    n: usize,
    source: &str,
) -> Result<Entry<'static>, SmplError> {
    let mut columns: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (j, row) in rows.iter().enumerate() {
        for &(v, w) in row {
            let column = &mut columns[v as usize];
            match column.last_mut() {
                Some((last, sum)) if *last == j => *sum += w,
                _ => column.push((j, w)),
            }
        }
    }
    let nnz: usize = columns.iter().map(Vec::len).sum();
    if i32::try_from(nnz).is_err() || i32::try_from(rows.len()).is_err() {
        return Err(SmplError::value(
            source,
            "J_regressor",
            format!("{nnz} entries do not fit scipy's int32 indices"),
        ));
    }
    let mut indptr = Vec::with_capacity(n + 1);
    let mut indices = Vec::with_capacity(nnz);
    let mut data = Vec::with_capacity(nnz);
    indptr.push(0);
    for column in columns {
        for (j, w) in column.into_iter().filter(|&(_, w)| w != 0.0) {
            indices.push(j as i32);
            data.push(w);
        }
        indptr.push(indices.len() as i32);
    }
    Ok(Entry::Csc {
        shape: (rows.len(), n),
        indptr,
        indices,
        data,
    })
}

/// The whole pickle: `PROTO 2`, the dict, `STOP`.
fn write_dict(out: &mut (impl Write + ?Sized), entries: &[(&str, Entry)]) -> io::Result<()> {
    out.write_all(&[0x80, 2, b'}'])?;
    if !entries.is_empty() {
        out.write_all(b"(")?;
        for (key, value) in entries {
            write_str(out, key)?;
            match value {
                Entry::Array(a) => write_ndarray(out, a)?,
                Entry::Csc {
                    shape,
                    indptr,
                    indices,
                    data,
                } => write_csc(out, *shape, indptr, indices, data)?,
                Entry::Str(s) => write_str(out, s)?,
                Entry::StrList(items) => {
                    out.write_all(b"]")?;
                    if !items.is_empty() {
                        out.write_all(b"(")?;
                        for s in items.iter() {
                            write_str(out, s)?;
                        }
                        out.write_all(b"e")?;
                    }
                }
            }
        }
        out.write_all(b"u")?;
    }
    out.write_all(b".")
}

/// A scipy `csc_matrix` as scipy pickles it at protocol 2: `NEWOBJ` of the class, then `BUILD`
/// with its `__dict__` (`_shape`, `maxprint`, `indptr`, `indices`, `data`).
fn write_csc(
    out: &mut (impl Write + ?Sized),
    (rows, cols): (usize, usize),
    indptr: &[i32],
    indices: &[i32],
    data: &[f64],
) -> io::Result<()> {
    write_global(out, "scipy.sparse", "csc_matrix")?;
    out.write_all(&[b')', 0x81, b'}', b'('])?;
    write_str(out, "_shape")?;
    write_int(out, rows)?;
    write_int(out, cols)?;
    out.write_all(&[0x86])?;
    write_str(out, "maxprint")?;
    write_int(out, 50)?;
    write_str(out, "indptr")?;
    write_ndarray(out, &vector(Data::I32(indptr)))?;
    write_str(out, "indices")?;
    write_ndarray(out, &vector(Data::I32(indices)))?;
    write_str(out, "data")?;
    write_ndarray(out, &vector(Data::F64(data)))?;
    out.write_all(b"ub")
}

/// A 1-d array of `data`.
fn vector(data: Data) -> NdArray {
    NdArray {
        shape: vec![data.len()],
        data,
    }
}

/// A numpy array as `ndarray.__reduce__` gives it: `_reconstruct(ndarray, (0,), b'b')`, then
/// `BUILD` with `(1, shape, dtype, is_fortran=False, raw bytes)`.
fn write_ndarray(out: &mut (impl Write + ?Sized), array: &NdArray) -> io::Result<()> {
    let count = array
        .shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d));
    if count != Some(array.data.len()) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "array of shape {:?} holds {} values",
                array.shape,
                array.data.len()
            ),
        ));
    }
    write_global(out, "numpy.core.multiarray", "_reconstruct")?;
    write_global(out, "numpy", "ndarray")?;
    write_int(out, 0)?;
    out.write_all(&[0x85])?;
    write_bytes(out, b"b")?;
    out.write_all(&[0x87, b'R', b'('])?;
    write_int(out, 1)?;
    write_tuple_of_ints(out, &array.shape)?;
    write_dtype(out, array.data.descr())?;
    out.write_all(&[0x89])?;
    write_bytes(out, &array.data.le_bytes())?;
    out.write_all(b"tb")
}

/// `numpy.dtype(descr, False, True)` with its `BUILD` state `(3, '<', None, None, None, -1, -1, 0)`.
fn write_dtype(out: &mut (impl Write + ?Sized), descr: &str) -> io::Result<()> {
    write_global(out, "numpy", "dtype")?;
    write_str(out, descr)?;
    out.write_all(&[0x89, 0x88, 0x87, b'R', b'('])?;
    write_int(out, 3)?;
    write_str(out, "<")?;
    out.write_all(b"NNN")?;
    for _ in 0..2 {
        out.write_all(b"J")?;
        out.write_all(&(-1i32).to_le_bytes())?;
    }
    write_int(out, 0)?;
    out.write_all(b"tb")
}

/// `GLOBAL module name`.
fn write_global(out: &mut (impl Write + ?Sized), module: &str, name: &str) -> io::Result<()> {
    write!(out, "c{module}\n{name}\n")
}

/// A tuple of non-negative ints (`EMPTY_TUPLE`, `TUPLE1..3`, or `MARK … TUPLE`).
fn write_tuple_of_ints(out: &mut (impl Write + ?Sized), items: &[usize]) -> io::Result<()> {
    if items.len() > 3 {
        out.write_all(b"(")?;
    }
    for &i in items {
        write_int(out, i)?;
    }
    out.write_all(match items.len() {
        0 => b")",
        1 => &[0x85],
        2 => &[0x86],
        3 => &[0x87],
        _ => b"t",
    })
}

/// A non-negative int the way Python picks its opcode: `BININT1`, `BININT2`, `BININT`, `LONG1`.
fn write_int(out: &mut (impl Write + ?Sized), value: usize) -> io::Result<()> {
    match value {
        0..=0xff => out.write_all(&[b'K', value as u8]),
        0x100..=0xffff => {
            out.write_all(b"M")?;
            out.write_all(&(value as u16).to_le_bytes())
        }
        _ if value <= i32::MAX as usize => {
            out.write_all(b"J")?;
            out.write_all(&(value as i32).to_le_bytes())
        }
        _ => {
            // Minimal two's-complement little-endian bytes of a positive number.
            let mut bytes = (value as u64).to_le_bytes().to_vec();
            while bytes.len() > 1 && bytes[bytes.len() - 1] == 0 && bytes[bytes.len() - 2] < 0x80 {
                bytes.pop();
            }
            out.write_all(&[0x8a, bytes.len() as u8])?;
            out.write_all(&bytes)
        }
    }
}

/// `BINUNICODE`: a u32 byte length and UTF-8.
fn write_str(out: &mut (impl Write + ?Sized), s: &str) -> io::Result<()> {
    let len = u32::try_from(s.len()).map_err(|_| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("a {} byte string does not fit a protocol-2 pickle", s.len()),
        )
    })?;
    out.write_all(b"X")?;
    out.write_all(&len.to_le_bytes())?;
    out.write_all(s.as_bytes())
}

/// Bytes as Python 3 pickles them at protocol 2: `_codecs.encode(latin-1 text, 'latin1')`.
fn write_bytes(out: &mut (impl Write + ?Sized), bytes: &[u8]) -> io::Result<()> {
    write_global(out, "_codecs", "encode")?;
    let text: String = bytes.iter().map(|&b| char::from(b)).collect();
    write_str(out, &text)?;
    write_str(out, "latin1")?;
    out.write_all(&[0x86, b'R'])
}

#[cfg(test)]
mod tests {
    //! Bytes against what CPython 3.11 writes at protocol 2 without a memo (`Pickler.fast`),
    //! for numpy arrays with numpy 1.26, whose module paths are the official files'.
    use super::*;

    fn bytes(write: impl FnOnce(&mut Vec<u8>) -> io::Result<()>) -> Vec<u8> {
        let mut out = Vec::new();
        write(&mut out).unwrap();
        out
    }

    #[test]
    fn ints_use_pythons_opcodes() {
        let cases: [(usize, &[u8]); 8] = [
            (0, b"K\x00"),
            (255, b"K\xff"),
            (256, b"M\x00\x01"),
            (65535, b"M\xff\xff"),
            (65536, b"J\x00\x00\x01\x00"),
            (2147483647, b"J\xff\xff\xff\x7f"),
            (2147483648, b"\x8a\x05\x00\x00\x00\x80\x00"),
            (1 << 40, b"\x8a\x06\x00\x00\x00\x00\x00\x01"),
        ];
        for (value, python) in cases {
            assert_eq!(bytes(|o| write_int(o, value)), python, "{value}");
        }
    }

    #[test]
    fn tuples_strings_and_bytes_match_python() {
        assert_eq!(
            bytes(|o| write_tuple_of_ints(o, &[2, 3, 4, 5])),
            b"(K\x02K\x03K\x04K\x05t"
        );
        assert_eq!(bytes(|o| write_str(o, "é")), b"X\x02\x00\x00\x00\xc3\xa9");
        assert_eq!(
            bytes(|o| write_bytes(o, b"\x00\xff")),
            b"c_codecs\nencode\nX\x03\x00\x00\x00\x00\xc3\xbfX\x06\x00\x00\x00latin1\x86R"
        );
    }

    #[test]
    fn arrays_match_numpys_bytes() {
        let cases: [(NdArray, &[u8]); 3] = [
            (
                NdArray {
                    shape: vec![2, 3],
                    data: Data::F64(&[0.5, -1.0, 2.0, 3.25, 4.0, 1e-3]),
                },
                b"cnumpy.core.multiarray\x0a_reconstruct\x0acnumpy\x0andarray\x0aK\x00\x85c_codecs\x0aencode\x0aX\x01\x00\x00\x00bX\x06\x00\x00\x00latin1\x86R\x87R(K\x01K\x02K\x03\x86cnumpy\x0adtype\x0aX\x02\x00\x00\x00f8\x89\x88\x87R(K\x03X\x01\x00\x00\x00<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb\x89c_codecs\x0aencode\x0aX7\x00\x00\x00\x00\x00\x00\x00\x00\x00\xc3\xa0?\x00\x00\x00\x00\x00\x00\xc3\xb0\xc2\xbf\x00\x00\x00\x00\x00\x00\x00@\x00\x00\x00\x00\x00\x00\x0a@\x00\x00\x00\x00\x00\x00\x10@\xc3\xbc\xc2\xa9\xc3\xb1\xc3\x92MbP?X\x06\x00\x00\x00latin1\x86Rtb",
            ),
            (
                NdArray {
                    shape: vec![2, 2],
                    data: Data::I64(&[ROOT_PARENT, 0, 0, 1]),
                },
                b"cnumpy.core.multiarray\x0a_reconstruct\x0acnumpy\x0andarray\x0aK\x00\x85c_codecs\x0aencode\x0aX\x01\x00\x00\x00bX\x06\x00\x00\x00latin1\x86R\x87R(K\x01K\x02K\x02\x86cnumpy\x0adtype\x0aX\x02\x00\x00\x00i8\x89\x88\x87R(K\x03X\x01\x00\x00\x00<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb\x89c_codecs\x0aencode\x0aX$\x00\x00\x00\xc3\xbf\xc3\xbf\xc3\xbf\xc3\xbf\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00X\x06\x00\x00\x00latin1\x86Rtb",
            ),
            (
                NdArray {
                    shape: vec![2],
                    data: Data::U32(&[7, 1]),
                },
                b"cnumpy.core.multiarray\x0a_reconstruct\x0acnumpy\x0andarray\x0aK\x00\x85c_codecs\x0aencode\x0aX\x01\x00\x00\x00bX\x06\x00\x00\x00latin1\x86R\x87R(K\x01K\x02\x85cnumpy\x0adtype\x0aX\x02\x00\x00\x00u4\x89\x88\x87R(K\x03X\x01\x00\x00\x00<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb\x89c_codecs\x0aencode\x0aX\x08\x00\x00\x00\x07\x00\x00\x00\x01\x00\x00\x00X\x06\x00\x00\x00latin1\x86Rtb",
            ),
        ];
        for (array, numpy) in cases {
            assert_eq!(bytes(|o| write_ndarray(o, &array)), numpy);
        }
    }
}
