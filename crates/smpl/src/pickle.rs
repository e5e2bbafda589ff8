//! Reader for the official SMPL `.pkl` files: a protocol-2 pickle of a dict holding chumpy `Ch`
//! objects, numpy arrays and a scipy `csc_matrix`. A pickle is untrusted input: this unpickler
//! executes nothing, knows exactly those classes (Python 2 and 3 module paths), refuses every
//! other global and checks every declared size against the bytes present.

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use crate::array::{Array, Csc, Field};
use crate::error::SmplError;

/// The globals a SMPL pickle may name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Reconstruct,
    NdArray,
    Dtype,
    Ch,
    CscMatrix,
    CopyRegReconstructor,
    Object,
    CodecsEncode,
}

impl Class {
    fn resolve(module: &str, name: &str) -> Option<Class> {
        Some(match (module, name) {
            ("numpy.core.multiarray" | "numpy._core.multiarray", "_reconstruct") => {
                Class::Reconstruct
            }
            ("numpy", "ndarray") => Class::NdArray,
            ("numpy", "dtype") => Class::Dtype,
            ("chumpy.ch" | "chumpy", "Ch") => Class::Ch,
            ("scipy.sparse.csc" | "scipy.sparse._csc", "csc_matrix") => Class::CscMatrix,
            ("copy_reg" | "copyreg", "_reconstructor") => Class::CopyRegReconstructor,
            ("__builtin__" | "builtins", "object") => Class::Object,
            ("_codecs", "encode") => Class::CodecsEncode,
            _ => return None,
        })
    }
}

/// An object under construction: its class, constructor arguments and `BUILD` state.
#[derive(Debug)]
struct Obj {
    class: Class,
    args: Vec<Value>,
    state: Option<Value>,
}

/// A pickle value. Objects are shared (`Rc`) because `BUILD` mutates what the memo refers to.
#[derive(Debug, Clone)]
enum Value {
    None,
    Bool(bool),
    Int(i64),
    /// A float (models never need one; its value is dropped).
    Float,
    Bytes(Rc<Vec<u8>>),
    Str(Rc<str>),
    Tuple(Rc<Vec<Value>>),
    List(Rc<RefCell<Vec<Value>>>),
    Dict(Rc<RefCell<Vec<(Value, Value)>>>),
    Global(Class),
    Obj(Rc<RefCell<Obj>>),
}

/// Reads a SMPL pickle file into its named fields.
pub fn read_pickle(path: &std::path::Path) -> Result<HashMap<String, Field>, SmplError> {
    let bytes = std::fs::read(path).map_err(|source| SmplError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_pickle(&bytes, &path.display().to_string())
}

/// Parses pickle bytes; `file` names the source in errors.
pub fn parse_pickle(bytes: &[u8], file: &str) -> Result<HashMap<String, Field>, SmplError> {
    let root = Machine::new(bytes, file).run()?;
    let Value::Dict(items) = root else {
        return Err(SmplError::format(file, "top-level object is not a dict"));
    };
    let mut out = HashMap::new();
    for (k, v) in items.borrow().iter() {
        let key = match k {
            Value::Str(s) => s.to_string(),
            Value::Bytes(b) => String::from_utf8_lossy(b).into_owned(),
            _ => return Err(SmplError::format(file, "dict key is not a string")),
        };
        if let Some(field) = to_field(v, file, &key)? {
            out.insert(key, field);
        }
    }
    Ok(out)
}

/// The pickle virtual machine, restricted to the opcodes protocol 2 uses for these files.
struct Machine<'a> {
    data: &'a [u8],
    pos: usize,
    file: &'a str,
    stack: Vec<Value>,
    marks: Vec<usize>,
    memo: HashMap<u32, Value>,
}

impl<'a> Machine<'a> {
    fn new(data: &'a [u8], file: &'a str) -> Self {
        Machine {
            data,
            pos: 0,
            file,
            stack: Vec::new(),
            marks: Vec::new(),
            memo: HashMap::new(),
        }
    }

    fn err(&self, msg: impl std::fmt::Display) -> SmplError {
        SmplError::format(self.file, format!("pickle byte {}: {msg}", self.pos))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], SmplError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                self.err(format!(
                    "truncated: {n} more bytes declared, {} present",
                    self.data.len() - self.pos
                ))
            })?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u8(&mut self) -> Result<u8, SmplError> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<u32, SmplError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }

    fn line(&mut self) -> Result<&'a str, SmplError> {
        let rest = &self.data[self.pos..];
        let n = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| self.err("unterminated line"))?;
        let s = std::str::from_utf8(&rest[..n]).map_err(|_| self.err("non-UTF-8 global name"))?;
        self.pos += n + 1;
        Ok(s)
    }

    fn pop(&mut self) -> Result<Value, SmplError> {
        self.stack.pop().ok_or_else(|| self.err("stack underflow"))
    }

    fn pop_mark(&mut self) -> Result<Vec<Value>, SmplError> {
        let m = self.marks.pop().ok_or_else(|| self.err("no MARK"))?;
        if m > self.stack.len() {
            return Err(self.err("MARK above stack"));
        }
        Ok(self.stack.split_off(m))
    }

    fn top(&mut self) -> Result<&mut Value, SmplError> {
        let pos = self.pos;
        let file = self.file;
        self.stack
            .last_mut()
            .ok_or_else(|| SmplError::format(file, format!("pickle byte {pos}: empty stack")))
    }

    fn run(mut self) -> Result<Value, SmplError> {
        loop {
            let op = self.u8()?;
            match op {
                0x80 => {
                    let proto = self.u8()?;
                    if proto > 2 {
                        return Err(self.err(format!("pickle protocol {proto}, expected 2")));
                    }
                }
                b'.' => return self.pop(),
                b'(' => self.marks.push(self.stack.len()),
                b'}' => self.stack.push(Value::Dict(Rc::default())),
                b']' => self.stack.push(Value::List(Rc::default())),
                b')' => self.stack.push(Value::Tuple(Rc::default())),
                b't' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::Tuple(Rc::new(items)));
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    if self.stack.len() < n {
                        return Err(self.err("stack underflow"));
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.stack.push(Value::Tuple(Rc::new(items)));
                }
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'K' => {
                    let v = self.u8()?;
                    self.stack.push(Value::Int(v as i64));
                }
                b'M' => {
                    let b = self.take(2)?;
                    self.stack
                        .push(Value::Int(u16::from_le_bytes([b[0], b[1]]) as i64));
                }
                b'J' => {
                    let v = self.u32()? as i32;
                    self.stack.push(Value::Int(v as i64));
                }
                0x8a => {
                    let n = self.u8()? as usize;
                    let b = self.take(n)?;
                    if n > 8 {
                        return Err(self.err(format!("LONG1 of {n} bytes does not fit 64 bits")));
                    }
                    let mut buf = if b.last().is_some_and(|&x| x & 0x80 != 0) {
                        [0xff; 8]
                    } else {
                        [0; 8]
                    };
                    buf[..n].copy_from_slice(b);
                    self.stack.push(Value::Int(i64::from_le_bytes(buf)));
                }
                b'G' => {
                    self.take(8)?;
                    self.stack.push(Value::Float);
                }
                b'U' | b'T' | b'C' | b'B' => {
                    let n = if op == b'U' || op == b'C' {
                        self.u8()? as usize
                    } else {
                        self.u32()? as usize
                    };
                    let b = self.take(n)?;
                    self.stack.push(Value::Bytes(Rc::new(b.to_vec())));
                }
                b'X' | 0x8c => {
                    let n = if op == b'X' {
                        self.u32()? as usize
                    } else {
                        self.u8()? as usize
                    };
                    let b = self.take(n)?;
                    let s = std::str::from_utf8(b).map_err(|_| self.err("invalid UTF-8 string"))?;
                    self.stack.push(Value::Str(Rc::from(s)));
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    let class = Class::resolve(module, name).ok_or_else(|| {
                        self.err(format!("refusing global `{module}.{name}` (not one of the classes a SMPL model file uses)"))
                    })?;
                    self.stack.push(Value::Global(class));
                }
                b'q' | b'r' => {
                    let id = if op == b'q' {
                        self.u8()? as u32
                    } else {
                        self.u32()?
                    };
                    let v = self.top()?.clone();
                    self.memo.insert(id, v);
                }
                b'h' | b'j' => {
                    let id = if op == b'h' {
                        self.u8()? as u32
                    } else {
                        self.u32()?
                    };
                    let v = self
                        .memo
                        .get(&id)
                        .cloned()
                        .ok_or_else(|| self.err(format!("memo {id} undefined")))?;
                    self.stack.push(v);
                }
                b'R' | 0x81 => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let v = self.call(callable, args, op == 0x81)?;
                    self.stack.push(v);
                }
                b'b' => {
                    let state = self.pop()?;
                    match self.top()? {
                        Value::Obj(o) => o.borrow_mut().state = Some(state),
                        _ => return Err(self.err("BUILD on a non-object")),
                    }
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    self.dict_insert(vec![k, v])?;
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    self.dict_insert(items)?;
                }
                b'a' => {
                    let v = self.pop()?;
                    self.list_extend(vec![v])?;
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    self.list_extend(items)?;
                }
                _ => return Err(self.err(format!("unsupported pickle opcode 0x{op:02x}"))),
            }
        }
    }

    fn dict_insert(&mut self, items: Vec<Value>) -> Result<(), SmplError> {
        if !items.len().is_multiple_of(2) {
            return Err(self.err("odd number of dict items"));
        }
        let Value::Dict(d) = self.top()? else {
            return Err(self.err("SETITEM on a non-dict"));
        };
        let d = d.clone();
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            d.borrow_mut().push((k, v));
        }
        Ok(())
    }

    fn list_extend(&mut self, items: Vec<Value>) -> Result<(), SmplError> {
        let Value::List(l) = self.top()? else {
            return Err(self.err("APPEND on a non-list"));
        };
        l.borrow_mut().extend(items);
        Ok(())
    }

    /// REDUCE / NEWOBJ: only object construction of the known classes, nothing is executed.
    fn call(&self, callable: Value, args: Value, newobj: bool) -> Result<Value, SmplError> {
        let Value::Global(class) = callable else {
            return Err(self.err("call of a non-class value"));
        };
        let Value::Tuple(args) = args else {
            return Err(self.err("call arguments are not a tuple"));
        };
        let args = args.as_ref().clone();
        let obj = |class| {
            Value::Obj(Rc::new(RefCell::new(Obj {
                class,
                args: args.clone(),
                state: None,
            })))
        };
        match (class, newobj) {
            (Class::Reconstruct, false) => Ok(obj(Class::NdArray)),
            (Class::Dtype, false) => Ok(obj(Class::Dtype)),
            (Class::Ch | Class::CscMatrix | Class::NdArray, true) => Ok(obj(class)),
            (Class::CopyRegReconstructor, false) => match args.first() {
                Some(Value::Global(c @ (Class::Ch | Class::CscMatrix))) => Ok(obj(*c)),
                _ => Err(self.err("copy_reg._reconstructor of an unexpected class")),
            },
            (Class::CodecsEncode, false) => match args.as_slice() {
                [Value::Str(s), Value::Str(enc)] if enc.as_ref() == "latin1" => {
                    let bytes: Option<Vec<u8>> =
                        s.chars().map(|c| u8::try_from(c as u32).ok()).collect();
                    bytes
                        .map(|b| Value::Bytes(Rc::new(b)))
                        .ok_or_else(|| self.err("_codecs.encode of a non-latin1 string"))
                }
                _ => Err(self.err("unexpected _codecs.encode arguments")),
            },
            _ => Err(self.err(format!("{class:?} cannot be called this way"))),
        }
    }
}

/// Interprets a top-level dict value; `None` for values a model never needs (numbers, None).
fn to_field(v: &Value, file: &str, key: &str) -> Result<Option<Field>, SmplError> {
    let bad = |m: &str| SmplError::value(file, key, m.to_string());
    match v {
        Value::Str(s) => Ok(Some(Field::Text(vec![s.to_string()]))),
        Value::Bytes(b) => Ok(Some(Field::Text(vec![
            String::from_utf8_lossy(b).into_owned()
        ]))),
        Value::List(l) => {
            let names: Option<Vec<String>> = l
                .borrow()
                .iter()
                .map(|x| match x {
                    Value::Str(s) => Some(s.to_string()),
                    Value::Bytes(b) => Some(String::from_utf8_lossy(b).into_owned()),
                    _ => None,
                })
                .collect();
            Ok(names.map(Field::Text))
        }
        Value::Obj(o) => {
            let o = o.borrow();
            match o.class {
                Class::NdArray => Ok(Some(Field::Array(ndarray(&o, file, key)?))),
                Class::Ch => {
                    let x = dict_get(o.state.as_ref(), "x")
                        .ok_or_else(|| bad("chumpy Ch without `x` state"))?;
                    match x {
                        Value::Obj(a) if a.borrow().class == Class::NdArray => {
                            Ok(Some(Field::Array(ndarray(&a.borrow(), file, key)?)))
                        }
                        _ => Err(bad("chumpy Ch whose `x` is not an array")),
                    }
                }
                Class::CscMatrix => Ok(Some(Field::Sparse(csc(&o, file, key)?))),
                _ => Err(bad("unexpected object")),
            }
        }
        _ => Ok(None),
    }
}

fn dict_get(state: Option<&Value>, name: &str) -> Option<Value> {
    let Some(Value::Dict(d)) = state else {
        return None;
    };
    d.borrow()
        .iter()
        .find(|(k, _)| match k {
            Value::Str(s) => s.as_ref() == name,
            Value::Bytes(b) => b.as_slice() == name.as_bytes(),
            _ => false,
        })
        .map(|(_, v)| v.clone())
}

/// Decodes numpy's `__setstate__` tuple `(version, shape, dtype, fortran, raw bytes)`.
fn ndarray(o: &Obj, file: &str, key: &str) -> Result<Array, SmplError> {
    let bad = |m: String| SmplError::value(file, key, m);
    let Some(Value::Tuple(st)) = &o.state else {
        return Err(bad("ndarray without state".into()));
    };
    let (shape, dtype, fortran, raw) = match st.as_slice() {
        [Value::Int(_), s, d, f, r] => (s, d, f, r),
        _ => {
            return Err(bad(
                "ndarray state is not (version, shape, dtype, fortran, data)".into(),
            ))
        }
    };
    let Value::Tuple(shape) = shape else {
        return Err(bad("ndarray shape is not a tuple".into()));
    };
    let shape: Vec<usize> = shape
        .iter()
        .map(|d| match d {
            Value::Int(n) if *n >= 0 => Ok(*n as usize),
            _ => Err(bad("ndarray shape entry is not a non-negative int".into())),
        })
        .collect::<Result<_, _>>()?;
    let Value::Obj(dt) = dtype else {
        return Err(bad("ndarray dtype is not a numpy.dtype".into()));
    };
    let dt = dt.borrow();
    let descr = match dt.args.first() {
        Some(Value::Str(s)) => s.to_string(),
        Some(Value::Bytes(b)) => String::from_utf8_lossy(b).into_owned(),
        _ => return Err(bad("numpy.dtype without a type string".into())),
    };
    let endian = match &dt.state {
        Some(Value::Tuple(t)) => match t.get(1) {
            Some(Value::Str(s)) => s.to_string(),
            Some(Value::Bytes(b)) => String::from_utf8_lossy(b).into_owned(),
            _ => "<".into(),
        },
        _ => "<".into(),
    };
    let Value::Bytes(raw) = raw else {
        return Err(bad(format!(
            "ndarray of dtype {descr} has non-byte data (object arrays are not supported)"
        )));
    };
    let fortran = matches!(fortran, Value::Bool(true));
    crate::array::decode_array(&descr, &endian, shape, fortran, raw).map_err(bad)
}

/// Decodes a scipy csc_matrix state dict.
fn csc(o: &Obj, file: &str, key: &str) -> Result<Csc, SmplError> {
    let bad = |m: &str| SmplError::value(file, key, m.to_string());
    let arr = |name: &str| -> Result<Array, SmplError> {
        match dict_get(o.state.as_ref(), name) {
            Some(Value::Obj(a)) if a.borrow().class == Class::NdArray => {
                ndarray(&a.borrow(), file, key)
            }
            _ => Err(bad(&format!("csc_matrix without `{name}` array"))),
        }
    };
    let shape = dict_get(o.state.as_ref(), "_shape")
        .or_else(|| dict_get(o.state.as_ref(), "shape"))
        .ok_or_else(|| bad("csc_matrix without shape"))?;
    let shape = match shape {
        Value::Tuple(t) => match t.as_slice() {
            [Value::Int(r), Value::Int(c)] if *r >= 0 && *c >= 0 => (*r as usize, *c as usize),
            _ => return Err(bad("csc_matrix shape is not two ints")),
        },
        _ => return Err(bad("csc_matrix shape is not a tuple")),
    };
    let to_idx = |a: Array| a.data.into_iter().map(|x| x as usize).collect::<Vec<_>>();
    let m = Csc {
        shape,
        data: arr("data")?.data,
        indices: to_idx(arr("indices")?),
        indptr: to_idx(arr("indptr")?),
    };
    check_csc(&m).map_err(|e| bad(&e))?;
    Ok(m)
}

/// Structural checks of a CSC matrix: indptr length and monotonicity, index ranges.
pub(crate) fn check_csc(m: &Csc) -> Result<(), String> {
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
