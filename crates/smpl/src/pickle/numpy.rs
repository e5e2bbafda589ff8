//! numpy's pickled forms: dtypes, arrays (`__setstate__` tuples and protocol 5's
//! `_frombuffer`) and scalars, decoded from their raw bytes.

use super::value::{index, text, Arena, Global, Node, Object, Value};

/// A numpy array value: `_reconstruct` with its `BUILD` state, or protocol 5's `_frombuffer`.
pub(super) fn array(v: &Value, arena: &Arena) -> Result<Array, String> {
    match arena.node(v) {
        Some(Node::Object(Object {
            class: Global::NdArray,
            state: Some(state),
            ..
        })) => from_state(state, arena),
        Some(Node::Object(Object {
            class: Global::NdArray,
            state: None,
            ..
        })) => Err("numpy array without its state (BUILD)".into()),
        Some(Node::Object(Object {
            class: Global::FromBuffer,
            args,
            ..
        })) => from_buffer(args, arena),
        _ => Err("not a numpy array".into()),
    }
}
use bodykit_io::array::{decode_array, Array};

/// A dtype's type string (`f8`, `<i4`) and byte order (`<`, `>`, `|`).
fn dtype(v: &Value, arena: &Arena) -> Result<(String, String), String> {
    let Some(Node::Object(Object {
        class: Global::Dtype,
        args,
        state,
    })) = arena.node(v)
    else {
        return Err("array dtype is not a numpy.dtype".into());
    };
    let descr = args
        .first()
        .and_then(text)
        .ok_or("numpy.dtype without a type string")?;
    let endian = state
        .as_ref()
        .and_then(|s| arena.tuple(s))
        .and_then(|t| t.get(1))
        .and_then(text)
        .map_or_else(|| "<".to_string(), |e| e.into_owned());
    Ok((descr.into_owned(), endian))
}

/// A shape tuple of non-negative ints.
fn shape(v: &Value, arena: &Arena) -> Result<Vec<usize>, String> {
    arena
        .tuple(v)
        .ok_or("array shape is not a tuple")?
        .iter()
        .map(|d| index(d).ok_or_else(|| "array shape entry is not a non-negative int".into()))
        .collect()
}

/// Decodes `raw` (checked against the shape before anything is allocated).
fn decode(
    dtype_value: &Value,
    shape_value: &Value,
    fortran: bool,
    raw: &Value,
    arena: &Arena,
) -> Result<Array, String> {
    let (descr, endian) = dtype(dtype_value, arena)?;
    let shape = shape(shape_value, arena)?;
    let Value::Bytes(raw) = raw else {
        return Err(format!(
            "array of dtype {descr} has no raw data (object arrays are not supported)"
        ));
    };
    arena.charge(raw.len())?;
    decode_array(&descr, &endian, shape, fortran, raw)
}

/// `ndarray.__setstate__((version, shape, dtype, is_fortran, raw))` (or the 4-tuple form
/// without the version).
fn from_state(state: &Value, arena: &Arena) -> Result<Array, String> {
    let items = arena.tuple(state).ok_or("ndarray state is not a tuple")?;
    let (s, d, f, r) = match items {
        [Value::Int(_), s, d, f, r] | [s, d, f, r] => (s, d, f, r),
        _ => return Err("ndarray state is not (version, shape, dtype, fortran, data)".into()),
    };
    decode(d, s, matches!(f, Value::Bool(true)), r, arena)
}

/// `_frombuffer(buffer, dtype, shape, order)`: protocol 5's in-band array data.
fn from_buffer(args: &[Value], arena: &Arena) -> Result<Array, String> {
    let [buf, d, s, order] = args else {
        return Err("numpy _frombuffer other than (buffer, dtype, shape, order)".into());
    };
    let fortran = match text(order).as_deref() {
        Some("C") => false,
        Some("F") => true,
        _ => return Err("numpy _frombuffer order is neither 'C' nor 'F'".into()),
    };
    decode(d, s, fortran, buf, arena)
}

/// `scalar(dtype, raw)`: a numpy number as a plain Python value (ints exact to 2^53).
pub(super) fn scalar(args: &[Value], arena: &Arena) -> Result<Value, String> {
    let [d, raw] = args else {
        return Err("numpy scalar other than (dtype, data)".into());
    };
    let (descr, endian) = dtype(d, arena)?;
    let Value::Bytes(bytes) = raw else {
        return Err(format!("numpy scalar of dtype {descr} has no raw data"));
    };
    let x = decode_array(&descr, &endian, Vec::new(), false, bytes)?.data[0];
    Ok(
        match descr
            .trim_start_matches(['<', '>', '|', '='])
            .bytes()
            .next()
        {
            Some(b'f') => Value::Float(x),
            Some(b'b') => Value::Bool(x != 0.0),
            _ => Value::Int(x as i128),
        },
    )
}
