//! The globals a model pickle may name, and what calling or instantiating each one yields.
//!
//! Nothing is executed: a class becomes an inert [`Object`] record, and the few functions
//! numpy and Python's pickle machinery reference (`set`, `_codecs.encode`, numpy's array and
//! scalar reconstructors) are interpreted by their documented effect on plain data.

use std::rc::Rc;

use super::numpy;
use super::value::{text, Arena, Global, Node, Object, SparseFormat, Value};

/// Python's and numpy's allowed globals: (module paths, name, global).
const PYTHON: &[(&[&str], &str, Global)] = &[
    (&["__builtin__", "builtins"], "set", Global::Set),
    (&["__builtin__", "builtins"], "frozenset", Global::FrozenSet),
    (&["__builtin__", "builtins"], "object", Global::Object),
    (
        &["copy_reg", "copyreg"],
        "_reconstructor",
        Global::Reconstructor,
    ),
    (&["_codecs"], "encode", Global::CodecsEncode),
    (&["numpy"], "ndarray", Global::NdArray),
    (&["numpy"], "dtype", Global::Dtype),
    (
        &["numpy.core.multiarray", "numpy._core.multiarray"],
        "_reconstruct",
        Global::Reconstruct,
    ),
    (
        &["numpy.core.multiarray", "numpy._core.multiarray"],
        "scalar",
        Global::Scalar,
    ),
    (
        &["numpy.core.numeric", "numpy._core.numeric"],
        "_frombuffer",
        Global::FromBuffer,
    ),
];

/// scipy's modules of each sparse class, old and new (`scipy.sparse._arrays` is 1.8–1.10), and
/// the public `scipy.sparse` itself.
const SCIPY: &[(&[&str], &[&str], SparseFormat)] = &[
    (
        &[
            "scipy.sparse",
            "scipy.sparse.csc",
            "scipy.sparse._csc",
            "scipy.sparse._arrays",
        ],
        &["csc_matrix", "csc_array"],
        SparseFormat::Csc,
    ),
    (
        &[
            "scipy.sparse",
            "scipy.sparse.csr",
            "scipy.sparse._csr",
            "scipy.sparse._arrays",
        ],
        &["csr_matrix", "csr_array"],
        SparseFormat::Csr,
    ),
];

/// chumpy's picklable node classes (chumpy 0.70 / chumpy-fixed 0.71). Only `Ch` holds its
/// value; the others are derived nodes whose value chumpy computes.
const CHUMPY: &[(&str, &[&str])] = &[
    ("chumpy.ch", &["Ch", "MatVecMult"]),
    ("chumpy", &["Ch"]),
    (
        "chumpy.ch_ops",
        &[
            "absolute",
            "add",
            "amax",
            "amin",
            "arccos",
            "arcsin",
            "arctan",
            "ceil",
            "clip",
            "cos",
            "Cross",
            "cumsum",
            "divide",
            "dot",
            "equal",
            "exp",
            "floor",
            "greater",
            "greater_equal",
            "less",
            "less_equal",
            "log",
            "maximum",
            "mean",
            "minimum",
            "multiply",
            "nan_to_num",
            "NanDivide",
            "nanmax",
            "nanmin",
            "negative",
            "not_equal",
            "power",
            "reciprocal",
            "sign",
            "sin",
            "sqrt",
            "square",
            "subtract",
            "sum",
            "SumOfSquares",
            "tan",
        ],
    ),
    (
        "chumpy.reordering",
        &[
            "AtleastNd",
            "Concatenate",
            "Diag",
            "DiagFlat",
            "Permute",
            "Reorder",
            "Repeat",
            "Reshape",
            "Roll",
            "rollaxis",
            "Rot90",
            "Select",
            "Sort",
            "swapaxes",
            "Tile",
            "transpose",
        ],
    ),
    (
        "chumpy.linalg",
        &[
            "Det",
            "Inv",
            "LogAbsDet",
            "Pinv",
            "SignLogAbsDet",
            "SvdD",
            "SvdU",
            "SvdV",
        ],
    ),
];

impl Global {
    /// The allowed global `module.name`, or the refusal naming it.
    pub fn resolve(module: &str, name: &str) -> Result<Global, String> {
        let python = PYTHON
            .iter()
            .find(|(ms, n, _)| *n == name && ms.contains(&module))
            .map(|&(_, _, g)| g);
        let scipy = || {
            SCIPY.iter().find_map(|(ms, ns, f)| {
                let n = ns.iter().find(|&&n| n == name)?;
                ms.contains(&module).then_some(Global::Sparse(*f, n))
            })
        };
        let chumpy = || {
            CHUMPY.iter().find_map(|&(m, ns)| {
                let n = ns.iter().find(|&&n| n == name)?;
                (m == module).then_some(Global::Chumpy(m, n))
            })
        };
        python.or_else(scipy).or_else(chumpy).ok_or_else(|| {
            format!(
                "refusing global `{module}.{name}` (not a class numpy, scipy or chumpy model \
                 files use; this reader executes nothing)"
            )
        })
    }

    /// Whether instances are plain records (`NEWOBJ`, `copy_reg._reconstructor`).
    fn is_record_class(self) -> bool {
        matches!(self, Global::Sparse(..) | Global::Chumpy(..))
    }
}

impl std::fmt::Display for Global {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Global::Sparse(_, name) => write!(f, "scipy.sparse.{name}"),
            Global::Chumpy(module, name) => write!(f, "{module}.{name}"),
            Global::Set => f.write_str("builtins.set"),
            Global::FrozenSet => f.write_str("builtins.frozenset"),
            Global::Object => f.write_str("builtins.object"),
            Global::Reconstructor => f.write_str("copyreg._reconstructor"),
            Global::CodecsEncode => f.write_str("_codecs.encode"),
            Global::NdArray => f.write_str("numpy.ndarray"),
            Global::Reconstruct => f.write_str("numpy _reconstruct"),
            Global::FromBuffer => f.write_str("numpy _frombuffer"),
            Global::Dtype => f.write_str("numpy.dtype"),
            Global::Scalar => f.write_str("numpy scalar"),
        }
    }
}

/// `cls.__new__(cls, *args)` (`NEWOBJ`, `NEWOBJ_EX`): a record of an allowed class.
pub(super) fn instantiate(
    class: Global,
    args: Vec<Value>,
    arena: &mut Arena,
) -> Result<Value, String> {
    if !class.is_record_class() {
        return Err(format!("{class} cannot be instantiated by NEWOBJ"));
    }
    Ok(arena.push(Node::Object(Object {
        class,
        args,
        state: None,
    })))
}

/// `callable(*args)` (`REDUCE`, `INST`, `OBJ`), by the callable's documented effect.
pub(super) fn call(callable: Global, args: Vec<Value>, arena: &mut Arena) -> Result<Value, String> {
    match callable {
        Global::Set | Global::FrozenSet => {
            let items = match args.as_slice() {
                [] => Vec::new(),
                [iterable] => {
                    let items = arena
                        .items(iterable)
                        .ok_or_else(|| format!("{callable} of a non-sequence"))?;
                    arena.charge(items.len())?;
                    items.to_vec()
                }
                _ => return Err(format!("{callable} takes one iterable")),
            };
            Ok(arena.push(if callable == Global::Set {
                Node::Set(items)
            } else {
                Node::FrozenSet(items)
            }))
        }
        Global::Reconstructor => match args.as_slice() {
            [Value::Global(class), Value::Global(Global::Object), Value::None] => {
                instantiate(*class, Vec::new(), arena)
            }
            _ => Err("copy_reg._reconstructor other than (class, object, None)".into()),
        },
        Global::CodecsEncode => match args.as_slice() {
            [Value::Str(s), Value::Str(encoding)] if encoding.as_ref() == "latin1" => {
                arena.charge(s.len())?;
                let bytes: Option<Vec<u8>> =
                    s.chars().map(|c| u8::try_from(c as u32).ok()).collect();
                bytes
                    .map(|b| Value::Bytes(Rc::from(b)))
                    .ok_or_else(|| "_codecs.encode of a non-latin-1 string".into())
            }
            _ => Err("_codecs.encode other than (str, 'latin1')".into()),
        },
        Global::Reconstruct => match args.first() {
            Some(Value::Global(Global::NdArray)) => Ok(arena.push(Node::Object(Object {
                class: Global::NdArray,
                args: Vec::new(),
                state: None,
            }))),
            _ => Err("numpy _reconstruct of a class other than numpy.ndarray".into()),
        },
        Global::FromBuffer => Ok(arena.push(Node::Object(Object {
            class: Global::FromBuffer,
            args,
            state: None,
        }))),
        Global::Scalar => numpy::scalar(&args, arena),
        Global::Dtype => match args.first().and_then(text) {
            Some(_) => Ok(arena.push(Node::Object(Object {
                class: Global::Dtype,
                args,
                state: None,
            }))),
            None => Err("numpy.dtype without a type string".into()),
        },
        class if class.is_record_class() => instantiate(class, args, arena),
        other => Err(format!("{other} is not callable in a model file")),
    }
}

/// `BUILD`: the object keeps its state, as its `__setstate__` would (arrays decode it later).
pub(super) fn build(target: &Value, state: Value, arena: &mut Arena) -> Result<(), String> {
    match arena.node_mut(target) {
        Some(Node::Object(o)) => {
            o.state = Some(state);
            Ok(())
        }
        other => Err(format!("BUILD on {}", describe(other.map(|n| &*n)))),
    }
}

/// What kind of node a value is, for errors.
pub(super) fn describe(node: Option<&Node>) -> &'static str {
    match node {
        None => "a scalar",
        Some(Node::Tuple(_)) => "a tuple",
        Some(Node::List(_)) => "a list",
        Some(Node::Dict(_)) => "a dict",
        Some(Node::Set(_) | Node::FrozenSet(_)) => "a set",
        Some(Node::Object(_)) => "an object",
    }
}
