//! The values an unpickled file consists of: scalars inline, containers in an arena.
//!
//! Containers refer to each other by arena index, not by owning pointers, so neither deep
//! nesting nor reference cycles (both legal in a pickle) put anything on the call stack: no
//! code here or in its users recurses over the value graph, and dropping the arena is flat.

use std::borrow::Cow;
use std::cell::Cell;
use std::rc::Rc;

/// The sparse layouts scipy pickles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SparseFormat {
    Csc,
    Csr,
}

/// An allowed global.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Global {
    Set,
    FrozenSet,
    Object,
    /// `copy_reg._reconstructor(cls, object, None)`: protocol 0/1 instances.
    Reconstructor,
    /// `_codecs.encode(str, 'latin1')`: Python 3's protocol 0–2 form of `bytes`.
    CodecsEncode,
    NdArray,
    /// `numpy.core.multiarray._reconstruct(ndarray, (0,), b'b')`, then `BUILD`.
    Reconstruct,
    /// `numpy.core.numeric._frombuffer(buf, dtype, shape, order)`: protocol 5 arrays.
    FromBuffer,
    Dtype,
    /// `numpy.core.multiarray.scalar(dtype, bytes)`: a numpy scalar.
    Scalar,
    Sparse(SparseFormat, &'static str),
    /// A chumpy class, by module and name.
    Chumpy(&'static str, &'static str),
}

/// One pickle value. Containers are `Node` indices into the [`Arena`].
#[derive(Debug, Clone)]
pub(super) enum Value {
    None,
    Bool(bool),
    /// Python ints; wider than 128 bits are refused when read.
    Int(i128),
    Float(f64),
    Bytes(Rc<[u8]>),
    Str(Rc<str>),
    /// An allowed global (class or function), never executed.
    Global(Global),
    Node(usize),
}

/// A container or object, owned by the arena.
#[derive(Debug)]
pub(super) enum Node {
    Tuple(Vec<Value>),
    List(Vec<Value>),
    /// In insertion order; a later duplicate key wins, as in Python.
    Dict(Vec<(Value, Value)>),
    Set(Vec<Value>),
    FrozenSet(Vec<Value>),
    Object(Object),
}

/// An instance of an allowed class, or an allowed call's result that is decoded only when a
/// field needs it (numpy arrays, so errors name the field): the class or function, its
/// arguments and its `BUILD` state; nothing is run.
#[derive(Debug)]
pub(super) struct Object {
    pub class: Global,
    pub args: Vec<Value>,
    pub state: Option<Value>,
}

/// Owner of all containers, with the allowance that bounds data derived from the file.
pub(super) struct Arena {
    nodes: Vec<Node>,
    /// Elements/bytes that derived data (decoded strings and arrays, copies) may still take.
    /// See [`DERIVED_PER_BYTE`].
    allowance: Cell<usize>,
}

/// Derived data allowed per byte of the file. A model file derives at most about 2 units per
/// byte (its array data encoded once in Python 3's form, decoded once into a field); memo
/// aliases that repeat one large value to amplify memory need far more.
const DERIVED_PER_BYTE: usize = 4;

impl Arena {
    pub fn new(file_len: usize) -> Self {
        Arena {
            nodes: Vec::new(),
            allowance: Cell::new(file_len.saturating_mul(DERIVED_PER_BYTE)),
        }
    }

    pub fn push(&mut self, node: Node) -> Value {
        self.nodes.push(node);
        Value::Node(self.nodes.len() - 1)
    }

    /// The node a value refers to; `None` for scalars, strings and globals.
    pub fn node(&self, v: &Value) -> Option<&Node> {
        match v {
            Value::Node(i) => self.nodes.get(*i),
            _ => None,
        }
    }

    pub fn node_mut(&mut self, v: &Value) -> Option<&mut Node> {
        match v {
            Value::Node(i) => self.nodes.get_mut(*i),
            _ => None,
        }
    }

    /// Takes `n` units from the allowance, or says the file expands past its own size.
    pub fn charge(&self, n: usize) -> Result<(), String> {
        let left = self.allowance.get();
        if n > left {
            return Err(format!(
                "data derived from the file outgrows the file ({n} more elements, {left} of \
                 {DERIVED_PER_BYTE} per file byte left): a memo reference repeated to amplify memory?"
            ));
        }
        self.allowance.set(left - n);
        Ok(())
    }

    /// Items of a tuple, list, set or frozenset.
    pub fn items(&self, v: &Value) -> Option<&[Value]> {
        match self.node(v)? {
            Node::Tuple(x) | Node::List(x) | Node::Set(x) | Node::FrozenSet(x) => Some(x),
            _ => None,
        }
    }

    /// Items of a tuple only.
    pub fn tuple(&self, v: &Value) -> Option<&[Value]> {
        match self.node(v)? {
            Node::Tuple(x) => Some(x),
            _ => None,
        }
    }

    /// The value of string key `key` in a dict (the last one, as Python keeps); the scan is
    /// charged, so a large dict shared through the memo cannot be searched without bound.
    pub fn dict_get(&self, dict: &Value, key: &str) -> Result<Option<&Value>, String> {
        let Some(Node::Dict(entries)) = self.node(dict) else {
            return Ok(None);
        };
        self.charge(entries.len())?;
        Ok(entries
            .iter()
            .rev()
            .find(|(k, _)| text_is(k, key))
            .map(|(_, v)| v))
    }

    /// A string value as an owned `String` (charged), `None` for other values.
    pub fn owned_text(&self, v: &Value) -> Result<Option<String>, String> {
        let Some(s) = text(v) else {
            return Ok(None);
        };
        self.charge(s.len())?;
        Ok(Some(s.into_owned()))
    }
}

/// Whether `v` is the string `key` (as `str`, or as latin-1 `bytes`), without allocating.
fn text_is(v: &Value, key: &str) -> bool {
    match v {
        Value::Str(s) => s.as_ref() == key,
        Value::Bytes(b) => b.iter().map(|&c| c as char).eq(key.chars()),
        _ => false,
    }
}

/// A `str`, or `bytes` as Python 2 text (latin-1, which is what Python 3 reads it as).
pub(super) fn text(v: &Value) -> Option<Cow<'_, str>> {
    match v {
        Value::Str(s) => Some(Cow::Borrowed(s)),
        Value::Bytes(b) => Some(Cow::Owned(b.iter().map(|&c| c as char).collect())),
        _ => None,
    }
}

/// A non-negative int as `usize`.
pub(super) fn index(v: &Value) -> Option<usize> {
    match v {
        Value::Int(n) => usize::try_from(*n).ok(),
        _ => None,
    }
}
