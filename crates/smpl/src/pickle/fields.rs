//! The model's fields from the unpickled top-level dict: numpy arrays, chumpy `Ch` values,
//! scipy sparse matrices (CSR converted to CSC) and strings.

use std::collections::HashMap;

use super::numpy::array;
use super::value::{index, Arena, Global, Node, Object, SparseFormat, Value};
use crate::error::SmplError;
use bodykit_io::array::{Array, Csc, Field};

/// Every top-level entry a model could use (numbers as 0-d arrays); `None`, tuples, sets and
/// nested dicts are skipped.
pub(super) fn top_level(
    root: &Value,
    arena: &Arena,
    file: &str,
) -> Result<HashMap<String, Field>, SmplError> {
    let Some(Node::Dict(entries)) = arena.node(root) else {
        return Err(SmplError::format(file, "top-level object is not a dict"));
    };
    let mut out = HashMap::new();
    for (k, v) in entries {
        let key = arena
            .owned_text(k)
            .map_err(|m| SmplError::format(file, m))?
            .ok_or_else(|| SmplError::format(file, "top-level dict key is not a string"))?;
        if let Some(f) = field(v, arena).map_err(|m| SmplError::value(file, &key, m))? {
            out.insert(key, f);
        }
    }
    Ok(out)
}

fn field(v: &Value, arena: &Arena) -> Result<Option<Field>, String> {
    if let Some(s) = arena.owned_text(v)? {
        return Ok(Some(Field::Text(vec![s])));
    }
    let number = match v {
        Value::Bool(b) => Some(f64::from(u8::from(*b))),
        Value::Int(n) => Some(*n as f64),
        Value::Float(x) => Some(*x),
        _ => None,
    };
    if let Some(x) = number {
        return Ok(Some(Field::Array(Array {
            shape: Vec::new(),
            data: vec![x],
        })));
    }
    Ok(Some(match arena.node(v) {
        None | Some(Node::Tuple(_) | Node::Dict(_) | Node::Set(_) | Node::FrozenSet(_)) => {
            return Ok(None)
        }
        Some(Node::List(items)) => {
            let names = items
                .iter()
                .map(|x| arena.owned_text(x))
                .collect::<Result<Vec<_>, _>>()?;
            return Ok(names.into_iter().collect::<Option<_>>().map(Field::Text));
        }
        Some(Node::Object(o)) => match o.class {
            Global::Chumpy("chumpy.ch" | "chumpy", "Ch") => {
                let x = match &o.state {
                    Some(state) => arena.dict_get(state, "x")?,
                    None => None,
                }
                .ok_or("chumpy Ch without `x` in its state")?;
                Field::Array(array(x, arena).map_err(|e| format!("chumpy Ch `x`: {e}"))?)
            }
            Global::Chumpy(module, name) => {
                return Err(format!(
                    "a derived chumpy node `{module}.{name}`: its value is computed by chumpy, \
                     not stored in the file (re-save the model with plain arrays, e.g. with \
                     smplx's tools/clean_ch.py)"
                ))
            }
            Global::Sparse(format, _) => Field::Sparse(sparse(o, format, arena)?),
            Global::NdArray | Global::FromBuffer => Field::Array(array(v, arena)?),
            other => return Err(format!("unexpected {other} object")),
        },
    }))
}

/// A scipy `csc_matrix`/`csr_matrix` (or `_array`) from its `__dict__` state.
fn sparse(o: &Object, format: SparseFormat, arena: &Arena) -> Result<Csc, String> {
    let state = o.state.as_ref().ok_or("sparse matrix without state")?;
    let get = |name: &str| {
        arena
            .dict_get(state, name)?
            .ok_or_else(|| format!("sparse matrix without `{name}`"))
    };
    let arr = |name: &str| array(get(name)?, arena).map_err(|e| format!("sparse `{name}`: {e}"));
    let shape = get("_shape").or_else(|_| get("shape"))?;
    let (rows, cols) = match arena.tuple(shape) {
        Some([r, c]) => index(r).zip(index(c)),
        _ => None,
    }
    .ok_or("sparse matrix shape is not two non-negative ints")?;
    arena.charge(rows.saturating_add(cols))?;
    let to_idx = |a: Array, name: &str| -> Result<Vec<usize>, String> {
        a.data
            .into_iter()
            .map(|x| {
                (x >= 0.0 && x.fract() == 0.0 && x <= usize::MAX as f64)
                    .then_some(x as usize)
                    .ok_or_else(|| format!("sparse `{name}` entry {x} is not an index"))
            })
            .collect()
    };
    let stored = Csc {
        shape: match format {
            SparseFormat::Csc => (rows, cols),
            SparseFormat::Csr => (cols, rows),
        },
        data: arr("data")?.data,
        indices: to_idx(arr("indices")?, "indices")?,
        indptr: to_idx(arr("indptr")?, "indptr")?,
    };
    check_csc(&stored)?;
    Ok(match format {
        SparseFormat::Csc => stored,
        SparseFormat::Csr => transpose(&stored),
    })
}

/// Structural checks of a CSC matrix: indptr length and monotonicity, index ranges.
fn check_csc(m: &Csc) -> Result<(), String> {
    let (rows, cols) = m.shape;
    if m.indptr.len() != cols + 1 {
        return Err(format!(
            "indptr has {} entries, expected {}",
            m.indptr.len(),
            cols + 1
        ));
    }
    if m.indices.len() != m.data.len() {
        return Err(format!(
            "{} indices but {} values",
            m.indices.len(),
            m.data.len()
        ));
    }
    if m.indptr[0] != 0
        || m.indptr.windows(2).any(|w| w[0] > w[1])
        || m.indptr[cols] != m.data.len()
    {
        return Err("indptr is not a non-decreasing 0..nnz sequence".into());
    }
    if let Some(&r) = m.indices.iter().find(|&&r| r >= rows) {
        return Err(format!("row index {r} out of range for {rows} rows"));
    }
    Ok(())
}

/// The CSC form of `m`'s transpose; a CSR matrix's arrays are the CSC arrays of its transpose.
fn transpose(m: &Csc) -> Csc {
    let (rows, cols) = m.shape;
    let mut indptr = vec![0; rows + 1];
    for &r in &m.indices {
        indptr[r + 1] += 1;
    }
    for r in 0..rows {
        indptr[r + 1] += indptr[r];
    }
    let mut next = indptr.clone();
    let mut indices = vec![0; m.data.len()];
    let mut data = vec![0.0; m.data.len()];
    for c in 0..cols {
        for p in m.indptr[c]..m.indptr[c + 1] {
            let r = m.indices[p];
            indices[next[r]] = c;
            data[next[r]] = m.data[p];
            next[r] += 1;
        }
    }
    Csc {
        shape: (cols, rows),
        data,
        indices,
        indptr,
    }
}
