//! The C3D parameter section: groups of typed, multi-dimensional parameters.
//!
//! Every record is bounds-checked against the file before anything is allocated, so a corrupt
//! section gives a [`Problem`] and never a panic or a huge allocation.

use crate::header::BLOCK;
use crate::{Problem, Processor};

/// All groups of a file's parameter section.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameters {
    /// The groups in file order, each with its parameters.
    pub groups: Vec<Group>,
}

/// A named group (POINT, ANALOG, TRIAL, ...) and its parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// The group's number, which its parameters' records carry.
    pub id: u8,
    /// Name as stored (trimmed), e.g. "POINT".
    pub name: String,
    /// Free text stored with the group.
    pub description: String,
    /// The group's parameters in file order.
    pub parameters: Vec<Parameter>,
}

/// One parameter: dimensions (first varies fastest) and values.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Name as stored (trimmed), e.g. "LABELS".
    pub name: String,
    /// Dimensions, first varying fastest; empty for a scalar.
    pub dims: Vec<usize>,
    /// The values, flattened.
    pub value: Value,
    /// Free text stored with the parameter.
    pub description: String,
}

/// A parameter's values, flattened.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Type -1: bytes of text; with dims `[len, n...]`, strings of `len` bytes.
    Char(Vec<u8>),
    /// Type 1.
    Byte(Vec<u8>),
    /// Type 2.
    Int(Vec<i16>),
    /// Type 4.
    Float(Vec<f32>),
}

impl Value {
    /// The C3D type code: -1, 1, 2 or 4 (also the element size in bytes).
    pub fn type_code(&self) -> i8 {
        match self {
            Value::Char(_) => -1,
            Value::Byte(_) => 1,
            Value::Int(_) => 2,
            Value::Float(_) => 4,
        }
    }
}

impl Parameters {
    /// Reads the parameter section starting at 1-based `block`; returns its processor too.
    pub fn parse(file: &[u8], block: u8) -> Result<(Parameters, Processor), Problem> {
        let start = (block as usize).saturating_sub(1) * BLOCK;
        if block == 0 || start + 4 > file.len() {
            return Err(Problem::ParametersPastEnd {
                block,
                len: file.len(),
            });
        }
        let code = file[start + 3];
        let processor = Processor::from_code(code).ok_or(Problem::UnknownProcessor { code })?;
        let mut groups = Vec::new();
        let mut loose: Vec<(u8, Parameter)> = Vec::new();
        let mut pos = start + 4;
        while let Some(record) = Record::read(file, pos, processor)? {
            match record.body {
                Body::Group { description } => groups.push(Group {
                    id: record.id,
                    name: record.name,
                    description,
                    parameters: Vec::new(),
                }),
                Body::Parameter {
                    dims,
                    value,
                    description,
                } => loose.push((
                    record.id,
                    Parameter {
                        name: record.name,
                        dims,
                        value,
                        description,
                    },
                )),
            }
            match record.next {
                Some(next) => pos = next,
                None => break,
            }
        }
        for (id, parameter) in loose {
            // A parameter whose group was never declared is unreachable by name: dropped.
            if let Some(group) = groups.iter_mut().find(|g| g.id == id) {
                group.parameters.push(parameter);
            }
        }
        Ok((Parameters { groups }, processor))
    }

    /// The group of that name (ASCII case ignored).
    pub fn group(&self, name: &str) -> Option<&Group> {
        self.groups
            .iter()
            .find(|g| g.name.eq_ignore_ascii_case(name))
    }

    /// The parameter `group:name` (ASCII case ignored).
    pub fn get(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.group(group)?
            .parameters
            .iter()
            .find(|p| p.name.eq_ignore_ascii_case(name))
    }
}

impl Parameter {
    /// Numeric values as f64 (integers read as unsigned 16-bit, as C3D counts are); `None` for text.
    pub fn numbers(&self) -> Option<Vec<f64>> {
        match &self.value {
            Value::Char(_) => None,
            Value::Byte(v) => Some(v.iter().map(|&x| x as f64).collect()),
            Value::Int(v) => Some(v.iter().map(|&x| x as u16 as f64).collect()),
            Value::Float(v) => Some(v.iter().map(|&x| x as f64).collect()),
        }
    }

    /// The first numeric value, if any.
    pub fn first_number(&self) -> Option<f64> {
        self.numbers()?.first().copied()
    }

    /// Text values split into strings (trailing blanks and NULs removed); `None` for numbers.
    pub fn strings(&self) -> Option<Vec<&[u8]>> {
        let Value::Char(bytes) = &self.value else {
            return None;
        };
        let len = match self.dims.first() {
            Some(&len) if self.dims.len() > 1 => len,
            // Zero or one dimension: a single string.
            _ => bytes.len(),
        };
        if len == 0 {
            return Some(Vec::new());
        }
        Some(bytes.chunks(len).map(trim_text).collect())
    }
}

/// Removes trailing spaces and NULs.
fn trim_text(s: &[u8]) -> &[u8] {
    let end = s
        .iter()
        .rposition(|&c| c != b' ' && c != 0)
        .map_or(0, |i| i + 1);
    &s[..end]
}

/// One parameter-section record, as read.
struct Record {
    id: u8,
    name: String,
    body: Body,
    /// Start of the next record, `None` after the last.
    next: Option<usize>,
}

enum Body {
    Group {
        description: String,
    },
    Parameter {
        dims: Vec<usize>,
        value: Value,
        description: String,
    },
}

/// Bounds-checked reads from the file.
struct Cursor<'a> {
    file: &'a [u8],
    pos: usize,
    record: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], Problem> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.file.len())
            .ok_or(Problem::ParameterPastEnd {
                offset: self.record,
                len: self.file.len(),
            })?;
        let out = &self.file[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn byte(&mut self) -> Result<u8, Problem> {
        Ok(self.take(1)?[0])
    }
}

impl Record {
    /// Reads the record at `pos`; `None` at the section's end marker (name length or id 0).
    fn read(file: &[u8], pos: usize, p: Processor) -> Result<Option<Record>, Problem> {
        if pos + 2 > file.len() {
            // Ran off the end without an end marker: the section simply ends there.
            return Ok(None);
        }
        let mut c = Cursor {
            file,
            pos,
            record: pos,
        };
        let name_len = c.byte()? as i8;
        let id = c.byte()? as i8;
        if name_len == 0 || id == 0 {
            return Ok(None);
        }
        let name = String::from_utf8_lossy(c.take(name_len.unsigned_abs() as usize)?)
            .trim()
            .to_string();
        let offset_pos = c.pos;
        let offset = p.i16(c.take(2)?.try_into().expect("2 bytes"));
        let next = match offset {
            0 => None,
            o if o < 0 => None,
            o => Some(offset_pos + o as usize),
        };
        let body = if id < 0 {
            Body::Group {
                description: description(&mut c),
            }
        } else {
            let code = c.byte()? as i8;
            let ndims = c.byte()? as usize;
            let dims: Vec<usize> = c.take(ndims)?.iter().map(|&d| d as usize).collect();
            let size = match code {
                -1 | 1 => 1usize,
                2 => 2,
                4 => 4,
                _ => {
                    return Err(Problem::ParameterType {
                        name,
                        code,
                        offset: pos,
                    })
                }
            };
            // `take` refuses what the file lacks before anything is allocated.
            let bytes = dims
                .iter()
                .try_fold(size, |acc, &d| acc.checked_mul(d))
                .unwrap_or(usize::MAX);
            let raw = c.take(bytes)?;
            let value = match code {
                -1 => Value::Char(raw.to_vec()),
                1 => Value::Byte(raw.to_vec()),
                2 => Value::Int(raw.chunks_exact(2).map(|b| p.i16([b[0], b[1]])).collect()),
                _ => Value::Float(
                    raw.chunks_exact(4)
                        .map(|b| p.f32([b[0], b[1], b[2], b[3]]))
                        .collect(),
                ),
            };
            Body::Parameter {
                dims,
                value,
                description: description(&mut c),
            }
        };
        Ok(Some(Record {
            id: id.unsigned_abs(),
            name,
            body,
            next,
        }))
    }
}

/// A record's trailing description; absent or cut short at the end of the file reads as empty.
fn description(c: &mut Cursor<'_>) -> String {
    let Ok(len) = c.byte() else {
        return String::new();
    };
    c.take(len as usize)
        .map(|d| String::from_utf8_lossy(d).trim().to_string())
        .unwrap_or_default()
}
