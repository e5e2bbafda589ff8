//! The pickle virtual machine: every opcode of protocols 0–5 except persistent ids, the
//! extension registry and out-of-band buffers, none of which a model file can use.
//! Every declared length is checked against the bytes left before anything is allocated.

use std::collections::HashMap;
use std::rc::Rc;

use super::globals;
use super::text;
use super::value::{Arena, Global, Node, Value};
use crate::error::SmplError;

/// The highest protocol this machine reads (Python 3.8+'s `pickle.HIGHEST_PROTOCOL`).
const HIGHEST_PROTOCOL: u8 = 5;

/// Runs a pickle to its `STOP`, returning the root value and the arena holding its nodes.
pub(super) fn run(data: &[u8], file: &str) -> Result<(Value, Arena), SmplError> {
    let mut m = Machine {
        data,
        pos: 0,
        file,
        stack: Vec::new(),
        marks: Vec::new(),
        memo: HashMap::new(),
        arena: Arena::new(data.len()),
    };
    let root = m.run()?;
    Ok((root, m.arena))
}

struct Machine<'a> {
    data: &'a [u8],
    pos: usize,
    file: &'a str,
    stack: Vec<Value>,
    marks: Vec<usize>,
    memo: HashMap<u64, Value>,
    arena: Arena,
}

impl<'a> Machine<'a> {
    fn err(&self, msg: impl std::fmt::Display) -> SmplError {
        SmplError::format(self.file, format!("pickle byte {}: {msg}", self.pos))
    }

    /// The next `n` bytes, or a "truncated" error if the file holds fewer.
    fn take(&mut self, n: usize) -> Result<&'a [u8], SmplError> {
        let left = self.data.len() - self.pos;
        if n > left {
            return Err(self.err(format!(
                "truncated: {n} more bytes declared, {left} present"
            )));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], SmplError> {
        let mut a = [0; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }

    fn u8(&mut self) -> Result<u8, SmplError> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<usize, SmplError> {
        Ok(u32::from_le_bytes(self.array()?) as usize)
    }

    /// A signed 4-byte length (`BINSTRING`, `LONG4`): negative is corrupt.
    fn i32_len(&mut self) -> Result<usize, SmplError> {
        let n = i32::from_le_bytes(self.array()?);
        usize::try_from(n).map_err(|_| self.err(format!("negative length {n}")))
    }

    fn u64_len(&mut self) -> Result<usize, SmplError> {
        let n = u64::from_le_bytes(self.array()?);
        usize::try_from(n).map_err(|_| self.err(format!("length {n} exceeds the address space")))
    }

    /// The bytes up to the next newline (protocol 0 arguments), without it.
    fn line(&mut self) -> Result<&'a [u8], SmplError> {
        let rest = &self.data[self.pos..];
        let n = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| self.err("truncated: unterminated line"))?;
        self.pos += n + 1;
        Ok(&rest[..n])
    }

    fn text_line(&mut self) -> Result<&'a str, SmplError> {
        let line = self.line()?;
        std::str::from_utf8(line).map_err(|_| self.err("non-UTF-8 text argument"))
    }

    fn pop(&mut self) -> Result<Value, SmplError> {
        self.stack.pop().ok_or_else(|| self.err("stack underflow"))
    }

    /// The values pushed since the last `MARK`, which is consumed.
    fn pop_mark(&mut self) -> Result<Vec<Value>, SmplError> {
        let m = self.marks.pop().ok_or_else(|| self.err("no MARK"))?;
        if m > self.stack.len() {
            return Err(self.err("MARK above the stack"));
        }
        Ok(self.stack.split_off(m))
    }

    fn top(&self) -> Result<&Value, SmplError> {
        self.stack.last().ok_or_else(|| self.err("empty stack"))
    }

    fn push_node(&mut self, node: Node) {
        let v = self.arena.push(node);
        self.stack.push(v);
    }

    fn bytes(&mut self, n: usize) -> Result<(), SmplError> {
        let b = self.take(n)?;
        self.stack.push(Value::Bytes(Rc::from(b)));
        Ok(())
    }

    fn utf8(&mut self, n: usize) -> Result<(), SmplError> {
        let b = self.take(n)?;
        let s = std::str::from_utf8(b).map_err(|_| self.err("invalid UTF-8 string"))?;
        self.stack.push(Value::Str(Rc::from(s)));
        Ok(())
    }

    /// A little-endian two's-complement int of `n` bytes (`LONG1`, `LONG4`).
    fn long(&mut self, n: usize) -> Result<(), SmplError> {
        if n > 16 {
            return Err(self.err(format!("integer of {n} bytes exceeds 128 bits")));
        }
        let b = self.take(n)?;
        let fill = if b.last().is_some_and(|&x| x & 0x80 != 0) {
            0xff
        } else {
            0
        };
        let mut buf = [fill; 16];
        buf[..n].copy_from_slice(b);
        self.stack.push(Value::Int(i128::from_le_bytes(buf)));
        Ok(())
    }

    fn global(&self, module: &str, name: &str) -> Result<Global, SmplError> {
        Global::resolve(module, name).map_err(|e| self.err(e))
    }

    fn memo_put(&mut self, id: u64) -> Result<(), SmplError> {
        let v = self.top()?.clone();
        self.memo.insert(id, v);
        Ok(())
    }

    fn memo_get(&mut self, id: u64) -> Result<(), SmplError> {
        let v = self
            .memo
            .get(&id)
            .cloned()
            .ok_or_else(|| self.err(format!("memo {id} undefined")))?;
        self.stack.push(v);
        Ok(())
    }

    fn text_id(&mut self) -> Result<u64, SmplError> {
        let line = self.text_line()?;
        line.parse()
            .map_err(|_| self.err(format!("memo id `{line}` is not a number")))
    }

    fn call(&mut self, callable: Value, args: Vec<Value>) -> Result<(), SmplError> {
        let Value::Global(g) = callable else {
            return Err(self.err("call of a value that is not an allowed global"));
        };
        let v = globals::call(g, args, &mut self.arena).map_err(|e| self.err(e))?;
        self.stack.push(v);
        Ok(())
    }

    fn instantiate(&mut self, class: Value, args: Value) -> Result<(), SmplError> {
        let Value::Global(g) = class else {
            return Err(self.err("NEWOBJ of a value that is not an allowed class"));
        };
        let args = self.tuple_items(&args)?;
        let v = globals::instantiate(g, args, &mut self.arena).map_err(|e| self.err(e))?;
        self.stack.push(v);
        Ok(())
    }

    /// A copy of the arguments tuple (charged: the tuple may be shared through the memo).
    fn tuple_items(&self, v: &Value) -> Result<Vec<Value>, SmplError> {
        let items = self
            .arena
            .tuple(v)
            .ok_or_else(|| self.err("call arguments are not a tuple"))?;
        self.arena.charge(items.len()).map_err(|e| self.err(e))?;
        Ok(items.to_vec())
    }

    /// Appends to the list (or, for `ADDITEMS`, the set) on top of the stack.
    fn extend(&mut self, items: Vec<Value>, set: bool) -> Result<(), SmplError> {
        let top = self.top()?.clone();
        match (self.arena.node_mut(&top), set) {
            (Some(Node::List(l)), false) | (Some(Node::Set(l)), true) => {
                l.extend(items);
                Ok(())
            }
            (other, _) => {
                let what = globals::describe(other.map(|n| &*n));
                Err(self.err(format!("adding items to {what}")))
            }
        }
    }

    fn set_items(&mut self, items: Vec<Value>) -> Result<(), SmplError> {
        if !items.len().is_multiple_of(2) {
            return Err(self.err("odd number of dict items"));
        }
        let top = self.top()?.clone();
        let Some(Node::Dict(d)) = self.arena.node_mut(&top) else {
            return Err(self.err("SETITEM on a non-dict"));
        };
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            d.push((k, v));
        }
        Ok(())
    }

    fn run(&mut self) -> Result<Value, SmplError> {
        loop {
            let op = self.u8()?;
            match op {
                0x80 => {
                    let proto = self.u8()?;
                    if proto > HIGHEST_PROTOCOL {
                        return Err(self.err(format!(
                            "pickle protocol {proto} (this reader knows 0 to {HIGHEST_PROTOCOL})"
                        )));
                    }
                }
                0x95 => {
                    // FRAME: a length hint; the frame must lie within the file.
                    let n = self.u64_len()?;
                    let left = self.data.len() - self.pos;
                    if n > left {
                        return Err(
                            self.err(format!("truncated: frame of {n} bytes, {left} present"))
                        );
                    }
                }
                b'.' => return self.pop(),
                b'(' => self.marks.push(self.stack.len()),
                b'0' => {
                    // POP with nothing above the last MARK removes the MARK (as Python's
                    // unpickler does: protocol 0/1 recursive tuples end this way).
                    if self.marks.last() == Some(&self.stack.len()) {
                        self.marks.pop();
                    } else {
                        self.pop()?;
                    }
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let v = self.top()?.clone();
                    self.stack.push(v);
                }

                // Scalars.
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'I' => {
                    let v = text::int(self.text_line()?).map_err(|e| self.err(e))?;
                    self.stack.push(v);
                }
                b'L' => {
                    let v = text::long(self.text_line()?).map_err(|e| self.err(e))?;
                    self.stack.push(v);
                }
                b'F' => {
                    let v = text::float(self.text_line()?).map_err(|e| self.err(e))?;
                    self.stack.push(v);
                }
                b'K' => {
                    let v = self.u8()?;
                    self.stack.push(Value::Int(v.into()));
                }
                b'M' => {
                    let v = u16::from_le_bytes(self.array()?);
                    self.stack.push(Value::Int(v.into()));
                }
                b'J' => {
                    let v = i32::from_le_bytes(self.array()?);
                    self.stack.push(Value::Int(v.into()));
                }
                0x8a => {
                    let n = self.u8()?.into();
                    self.long(n)?;
                }
                0x8b => {
                    let n = self.i32_len()?;
                    self.long(n)?;
                }
                b'G' => {
                    let v = f64::from_be_bytes(self.array()?);
                    self.stack.push(Value::Float(v));
                }

                // Byte and text strings.
                b'S' => {
                    let line = self.line()?;
                    let b = text::string_literal(line).map_err(|e| self.err(e))?;
                    self.stack.push(Value::Bytes(Rc::from(b)));
                }
                b'V' => {
                    let line = self.line()?;
                    let s = text::raw_unicode_escape(line).map_err(|e| self.err(e))?;
                    self.stack.push(Value::Str(Rc::from(s)));
                }
                b'U' | b'C' => {
                    let n = self.u8()?.into();
                    self.bytes(n)?;
                }
                b'T' => {
                    let n = self.i32_len()?;
                    self.bytes(n)?;
                }
                b'B' => {
                    let n = self.u32()?;
                    self.bytes(n)?;
                }
                0x8e | 0x96 => {
                    // BINBYTES8, BYTEARRAY8 (protocol 5's in-band writable buffers).
                    let n = self.u64_len()?;
                    self.bytes(n)?;
                }
                0x8c => {
                    let n = self.u8()?.into();
                    self.utf8(n)?;
                }
                b'X' => {
                    let n = self.u32()?;
                    self.utf8(n)?;
                }
                0x8d => {
                    let n = self.u64_len()?;
                    self.utf8(n)?;
                }
                0x98 => {
                    // READONLY_BUFFER: in-band data is immutable here anyway.
                    self.top()?;
                }
                0x97 => {
                    return Err(
                        self.err("out-of-band buffer (NEXT_BUFFER): its data is not in the file")
                    )
                }

                // Containers.
                b'}' => self.push_node(Node::Dict(Vec::new())),
                b']' => self.push_node(Node::List(Vec::new())),
                b')' => self.push_node(Node::Tuple(Vec::new())),
                0x8f => self.push_node(Node::Set(Vec::new())),
                b'd' => {
                    let items = self.pop_mark()?;
                    self.push_node(Node::Dict(Vec::new()));
                    self.set_items(items)?;
                }
                b'l' => {
                    let items = self.pop_mark()?;
                    self.push_node(Node::List(items));
                }
                b't' => {
                    let items = self.pop_mark()?;
                    self.push_node(Node::Tuple(items));
                }
                0x91 => {
                    let items = self.pop_mark()?;
                    self.push_node(Node::FrozenSet(items));
                }
                0x85..=0x87 => {
                    let n = usize::from(op - 0x84);
                    if self.stack.len() < n {
                        return Err(self.err("stack underflow"));
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.push_node(Node::Tuple(items));
                }
                b'a' => {
                    let v = self.pop()?;
                    self.extend(vec![v], false)?;
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    self.extend(items, false)?;
                }
                0x90 => {
                    let items = self.pop_mark()?;
                    self.extend(items, true)?;
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    self.set_items(vec![k, v])?;
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    self.set_items(items)?;
                }

                // Memo.
                b'p' => {
                    let id = self.text_id()?;
                    self.memo_put(id)?;
                }
                b'q' => {
                    let id = self.u8()?.into();
                    self.memo_put(id)?;
                }
                b'r' => {
                    let id = self.u32()? as u64;
                    self.memo_put(id)?;
                }
                0x94 => {
                    let id = self.memo.len() as u64;
                    self.memo_put(id)?;
                }
                b'g' => {
                    let id = self.text_id()?;
                    self.memo_get(id)?;
                }
                b'h' => {
                    let id = self.u8()?.into();
                    self.memo_get(id)?;
                }
                b'j' => {
                    let id = self.u32()? as u64;
                    self.memo_get(id)?;
                }

                // Globals and objects: resolved against the allow-list, never executed.
                b'c' => {
                    let module = self.text_line()?;
                    let name = self.text_line()?;
                    let g = self.global(module, name)?;
                    self.stack.push(Value::Global(g));
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    let (Value::Str(module), Value::Str(name)) = (module, name) else {
                        return Err(self.err("STACK_GLOBAL of non-string names"));
                    };
                    let g = self.global(&module, &name)?;
                    self.stack.push(Value::Global(g));
                }
                b'i' => {
                    let module = self.text_line()?;
                    let name = self.text_line()?;
                    let g = self.global(module, name)?;
                    let args = self.pop_mark()?;
                    self.call(Value::Global(g), args)?;
                }
                b'o' => {
                    let mut items = self.pop_mark()?.into_iter();
                    let class = items
                        .next()
                        .ok_or_else(|| self.err("OBJ without a class"))?;
                    self.call(class, items.collect())?;
                }
                b'R' => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let args = self.tuple_items(&args)?;
                    self.call(callable, args)?;
                }
                0x81 => {
                    let args = self.pop()?;
                    let class = self.pop()?;
                    self.instantiate(class, args)?;
                }
                0x92 => {
                    // NEWOBJ_EX: keyword arguments must be a dict; no allowed class takes any.
                    let kwargs = self.pop()?;
                    if !matches!(self.arena.node(&kwargs), Some(Node::Dict(_))) {
                        return Err(self.err("NEWOBJ_EX keyword arguments are not a dict"));
                    }
                    let args = self.pop()?;
                    let class = self.pop()?;
                    self.instantiate(class, args)?;
                }
                b'b' => {
                    let state = self.pop()?;
                    let target = self.top()?.clone();
                    globals::build(&target, state, &mut self.arena).map_err(|e| self.err(e))?;
                }

                b'P' | b'Q' => {
                    return Err(self.err("persistent id (PERSID/BINPERSID): not in model files"))
                }
                0x82..=0x84 => {
                    return Err(self.err("extension registry code (EXT1/2/4): not in model files"))
                }
                _ => return Err(self.err(format!("unknown pickle opcode 0x{op:02x}"))),
            }
        }
    }
}
