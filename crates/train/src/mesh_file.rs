//! Vertex positions of one registration file, in file order: OBJ `v` lines, or the `x y z`
//! properties of a PLY's vertex element (ASCII or binary, any numeric type). Faces are not read:
//! a registration has the template's topology, so only the vertex order matters (`tobj`
//! renumbers vertices by first use in the faces, which would scramble that order).

use std::path::Path;

use glam::DVec3;

use crate::error::{Result, TrainError};

/// Reads the vertices of an `.obj` or `.ply` file.
pub fn read_vertices(path: &Path) -> Result<Vec<DVec3>> {
    let bytes = std::fs::read(path).map_err(|source| TrainError::Io {
        path: path.to_owned(),
        source,
    })?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj") => obj_vertices(path, &bytes),
        Some("ply") => ply_vertices(path, &bytes),
        _ => Err(TrainError::malformed(
            path,
            None,
            "unknown mesh format (expected .obj or .ply)",
        )),
    }
}

/// The `v x y z [w]` lines of an OBJ file.
fn obj_vertices(path: &Path, bytes: &[u8]) -> Result<Vec<DVec3>> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| TrainError::malformed(path, None, format!("not UTF-8 text: {e}")))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        let mut p = DVec3::ZERO;
        for c in p.as_mut() {
            *c = words
                .next()
                .and_then(|w| w.parse().ok())
                .ok_or_else(|| TrainError::malformed(path, Some(i + 1), "expected `v x y z`"))?;
        }
        out.push(p);
    }
    Ok(out)
}

/// Storage of a PLY scalar property.
#[derive(Clone, Copy)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// Decodes one value from `b` (exactly `size()` bytes) in the given byte order.
    fn decode(self, b: &[u8], big: bool) -> f64 {
        macro_rules! num {
            ($t:ty) => {{
                let a = b.try_into().unwrap_or_default();
                (if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => num!(i16),
            Scalar::U16 => num!(u16),
            Scalar::I32 => num!(i32),
            Scalar::U32 => num!(u32),
            Scalar::F32 => num!(f32),
            Scalar::F64 => num!(f64),
        }
    }
}

/// The vertex element of a PLY file (it must come first: registrations are vertex-first).
fn ply_vertices(path: &Path, bytes: &[u8]) -> Result<Vec<DVec3>> {
    let bad = |what: String| TrainError::malformed(path, None, what);
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .ok_or_else(|| bad("no `end_header` line".into()))?;
    let header = std::str::from_utf8(&bytes[..end])
        .map_err(|_| bad("header is not ASCII".into()))?
        .replace('\r', "");
    let body = &bytes[end + 11..];
    let mut lines = header.lines();
    if lines.next() != Some("ply") {
        return Err(bad("missing the `ply` magic line".into()));
    }
    let mut format = None;
    let mut count = None;
    let mut props: Vec<(String, Scalar)> = Vec::new();
    let mut in_vertex = false;
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["format", f, _] => format = Some(f.to_string()),
            ["element", "vertex", n] if count.is_none() => {
                count = Some(
                    n.parse::<usize>()
                        .map_err(|_| bad(format!("bad `{line}`")))?,
                );
                in_vertex = true;
            }
            ["element", ..] => {
                if count.is_none() {
                    return Err(bad("the vertex element must come first".into()));
                }
                in_vertex = false;
            }
            ["property", "list", ..] if in_vertex => {
                return Err(bad("list properties on vertices are not supported".into()))
            }
            ["property", ty, name] if in_vertex => {
                let ty = Scalar::parse(ty)
                    .ok_or_else(|| bad(format!("unknown property type in `{line}`")))?;
                props.push((name.to_string(), ty));
            }
            _ => {}
        }
    }
    let count = count.ok_or_else(|| bad("no `element vertex`".into()))?;
    let slot = |name: &str| {
        props
            .iter()
            .position(|(n, _)| n == name)
            .ok_or_else(|| bad(format!("the vertex element has no `{name}` property")))
    };
    let xyz = [slot("x")?, slot("y")?, slot("z")?];
    match format.as_deref() {
        Some("ascii") => {
            let text = std::str::from_utf8(body).map_err(|_| bad("body is not ASCII".into()))?;
            let mut rows = text.lines().filter(|l| !l.trim().is_empty());
            (0..count)
                .map(|v| {
                    let vals: Vec<f64> = rows
                        .next()
                        .map(|l| {
                            l.split_whitespace()
                                .filter_map(|s| s.parse().ok())
                                .collect()
                        })
                        .unwrap_or_default();
                    if vals.len() < props.len() {
                        return Err(bad(format!("vertex {v}: expected {} numbers", props.len())));
                    }
                    Ok(DVec3::from(xyz.map(|i| vals[i])))
                })
                .collect()
        }
        Some(f @ ("binary_little_endian" | "binary_big_endian")) => {
            let big = f == "binary_big_endian";
            let offsets: Vec<usize> = props
                .iter()
                .scan(0, |o, (_, t)| {
                    let at = *o;
                    *o += t.size();
                    Some(at)
                })
                .collect();
            let stride: usize = props.iter().map(|(_, t)| t.size()).sum();
            if body.len() < count * stride {
                return Err(bad(format!(
                    "{count} vertices need {} bytes, the file has {}",
                    count * stride,
                    body.len()
                )));
            }
            Ok(body
                .chunks_exact(stride)
                .take(count)
                .map(|row| {
                    DVec3::from(xyz.map(|i| {
                        let t = props[i].1;
                        t.decode(&row[offsets[i]..offsets[i] + t.size()], big)
                    }))
                })
                .collect())
        }
        other => Err(bad(format!("unsupported PLY format {other:?}"))),
    }
}
