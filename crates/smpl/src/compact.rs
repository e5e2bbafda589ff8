//! bodykit's compact model format (`.bkm`), used for the embedded default models.
//!
//! Little-endian binary, f16 wherever the precision allows: template and regressor f32 (< 0.1 µm
//! at 1 m), shape/pose blend shapes and skin weights f16 (relative error ≤ 2⁻¹¹); pose blend shapes
//! and weights are stored sparse when that is smaller. Layout, in order:
//! `b"BKMODEL\0"`, u32 version, u8 gender, u32 N, F, K, |β|; K × (u16 len, UTF-8 joint name);
//! K × i32 parent (−1 = root); 3N × f32 template; u8 index width (2|4), 3F face indices;
//! 3N·|β| × f16 shapedirs; u8 posedirs kind (0 = sparse: u32 nnz, nnz × (u32 flat index, f16);
//! 1 = dense f16); N × (u8 count, count × (u8 joint, f16 weight)); K × (u32 count, count × (u32 vertex, f32)).
//! Weights are renormalised to sum to one on reading.

use crate::error::SmplError;
use crate::model::{Gender, Model};
use half::f16;
use std::io::Write;
use std::path::Path;

const MAGIC: &[u8; 8] = b"BKMODEL\0";
const VERSION: u32 = 1;

/// Encodes `model` (which must be valid) into the compact format.
pub fn encode(model: &Model) -> Result<Vec<u8>, SmplError> {
    model.validate()?;
    let src = model.source.as_str();
    let (n, k, nb) = (model.num_vertices(), model.num_joints(), model.num_betas);
    if k > 256 {
        return Err(SmplError::value(
            src,
            "weights",
            format!("{k} joints; the compact format stores at most 256"),
        ));
    }
    let mut out = Vec::with_capacity(64 + n * (12 + 6 * nb + 12));
    out.extend_from_slice(MAGIC);
    put_u32(&mut out, VERSION);
    out.push(match model.gender {
        Gender::Female => 0,
        Gender::Male => 1,
        Gender::Neutral => 2,
    });
    for x in [n, model.faces.len(), k, nb] {
        put_u32(&mut out, x as u32);
    }
    for name in &model.joint_names {
        let len = u16::try_from(name.len()).map_err(|_| {
            SmplError::value(
                src,
                "joint_names",
                format!("name of {} bytes is too long", name.len()),
            )
        })?;
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(name.as_bytes());
    }
    for p in &model.parents {
        out.extend_from_slice(&p.map_or(-1, |p| p as i32).to_le_bytes());
    }
    for &x in model.v_template.iter().flatten() {
        out.extend_from_slice(&(x as f32).to_le_bytes());
    }
    let narrow = n <= u16::MAX as usize + 1;
    out.push(if narrow { 2 } else { 4 });
    for &i in model.faces.iter().flatten() {
        if narrow {
            out.extend_from_slice(&(i as u16).to_le_bytes());
        } else {
            put_u32(&mut out, i);
        }
    }
    for &x in &model.shapedirs {
        put_f16(&mut out, src, "shapedirs", x)?;
    }
    let nnz = model.posedirs.iter().filter(|&&x| x != 0.0).count();
    if nnz * 6 + 4 < model.posedirs.len() * 2 {
        if model.posedirs.len() > u32::MAX as usize {
            return Err(SmplError::value(
                src,
                "posedirs",
                "too large for sparse u32 indices",
            ));
        }
        out.push(0);
        put_u32(&mut out, nnz as u32);
        for (i, &x) in model.posedirs.iter().enumerate().filter(|(_, &x)| x != 0.0) {
            put_u32(&mut out, i as u32);
            put_f16(&mut out, src, "posedirs", x)?;
        }
    } else {
        out.push(1);
        for &x in &model.posedirs {
            put_f16(&mut out, src, "posedirs", x)?;
        }
    }
    for row in model.weights.chunks_exact(k) {
        let nz: Vec<(usize, f64)> = row
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, w)| *w != 0.0)
            .collect();
        out.push(nz.len() as u8);
        for (j, w) in nz {
            out.push(j as u8);
            put_f16(&mut out, src, "weights", w)?;
        }
    }
    for row in &model.j_regressor {
        put_u32(&mut out, row.len() as u32);
        for &(v, w) in row {
            put_u32(&mut out, v);
            out.extend_from_slice(&(w as f32).to_le_bytes());
        }
    }
    Ok(out)
}

/// Decodes a compact model; `source` names it in errors and becomes `Model::source`.
pub fn decode(bytes: &[u8], source: &str) -> Result<Model, SmplError> {
    let mut r = Reader {
        bytes,
        pos: 0,
        src: source,
    };
    if r.take(8, "magic")? != MAGIC {
        return Err(SmplError::format(
            source,
            "not a bodykit compact model (bad magic)",
        ));
    }
    let version = r.u32("version")?;
    if version != VERSION {
        return Err(SmplError::format(
            source,
            format!("compact format version {version}, expected {VERSION}"),
        ));
    }
    let gender = match r.u8("gender")? {
        0 => Gender::Female,
        1 => Gender::Male,
        2 => Gender::Neutral,
        g => {
            return Err(SmplError::value(
                source,
                "gender",
                format!("code {g}, expected 0, 1 or 2"),
            ))
        }
    };
    let n = r.u32("N")? as usize;
    let f = r.u32("F")? as usize;
    let k = r.u32("K")? as usize;
    let nb = r.u32("num_betas")? as usize;
    // Refuse sizes the remaining bytes cannot possibly hold before allocating anything.
    let needed = 12 * n + 6 * f + 6 * n * nb + 4 * k;
    if needed > bytes.len() {
        return Err(SmplError::format(
            source,
            format!("header sizes need {needed} bytes, file has {}", bytes.len()),
        ));
    }
    let joint_names = (0..k)
        .map(|_| {
            let len = u16::from_le_bytes(r.array("joint_names")?) as usize;
            String::from_utf8(r.take(len, "joint_names")?.to_vec())
                .map_err(|_| SmplError::value(source, "joint_names", "not UTF-8"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let parents = (0..k)
        .map(|_| Ok(usize::try_from(i32::from_le_bytes(r.array("parents")?)).ok()))
        .collect::<Result<Vec<_>, SmplError>>()?;
    let mut v_template = vec![[0.0; 3]; n];
    for c in v_template.iter_mut().flatten() {
        *c = f32::from_le_bytes(r.array("v_template")?) as f64;
    }
    let width = r.u8("faces")?;
    let index = |r: &mut Reader| -> Result<u32, SmplError> {
        match width {
            2 => Ok(u16::from_le_bytes(r.array("faces")?) as u32),
            4 => r.u32("faces"),
            w => Err(SmplError::value(
                source,
                "faces",
                format!("index width {w}, expected 2 or 4"),
            )),
        }
    };
    let faces = (0..f)
        .map(|_| Ok([index(&mut r)?, index(&mut r)?, index(&mut r)?]))
        .collect::<Result<Vec<_>, SmplError>>()?;
    let shapedirs = (0..3 * n * nb)
        .map(|_| r.f16("shapedirs"))
        .collect::<Result<Vec<_>, _>>()?;
    let pose_len = 3 * n * 9 * k.saturating_sub(1);
    let posedirs = match r.u8("posedirs")? {
        0 => {
            let mut p = vec![0.0; pose_len];
            for _ in 0..r.u32("posedirs")? {
                let i = r.u32("posedirs")? as usize;
                let x = r.f16("posedirs")?;
                *p.get_mut(i).ok_or_else(|| {
                    SmplError::value(source, "posedirs", format!("index {i} ≥ {pose_len}"))
                })? = x;
            }
            p
        }
        1 => (0..pose_len)
            .map(|_| r.f16("posedirs"))
            .collect::<Result<Vec<_>, _>>()?,
        c => {
            return Err(SmplError::value(
                source,
                "posedirs",
                format!("storage code {c}, expected 0 or 1"),
            ))
        }
    };
    let mut weights = vec![0.0; n * k];
    for row in weights.chunks_exact_mut(k.max(1)).take(n) {
        for _ in 0..r.u8("weights")? {
            let j = r.u8("weights")? as usize;
            let w = r.f16("weights")?;
            *row.get_mut(j)
                .ok_or_else(|| SmplError::value(source, "weights", format!("joint {j} ≥ {k}")))? =
                w;
        }
        let sum: f64 = row.iter().sum();
        if sum > 0.0 {
            row.iter_mut().for_each(|w| *w /= sum);
        }
    }
    let j_regressor = (0..k)
        .map(|_| {
            let count = r.u32("J_regressor")? as usize;
            (0..count)
                .map(|_| {
                    Ok((
                        r.u32("J_regressor")?,
                        f32::from_le_bytes(r.array("J_regressor")?) as f64,
                    ))
                })
                .collect::<Result<Vec<_>, SmplError>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    if r.pos != bytes.len() {
        return Err(SmplError::format(
            source,
            format!("{} trailing bytes after the model", bytes.len() - r.pos),
        ));
    }
    Model::new(Model {
        v_template,
        faces,
        shapedirs,
        num_betas: nb,
        posedirs,
        j_regressor,
        weights,
        parents,
        joint_names,
        gender,
        source: source.to_string(),
    })
}

/// Writes `model` to `path` atomically (temporary file in the same folder, then rename).
pub fn save(model: &Model, path: &Path) -> Result<(), SmplError> {
    let bytes = encode(model)?;
    crate::atomic::write_with(path, |mut w| {
        w.write_all(&bytes)?;
        w.flush()
    })
}

/// Reads a compact model file.
pub fn load(path: &Path) -> Result<Model, SmplError> {
    let bytes = std::fs::read(path).map_err(|source| SmplError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode(&bytes, &path.display().to_string())
}

fn put_u32(out: &mut Vec<u8>, x: u32) {
    out.extend_from_slice(&x.to_le_bytes());
}

/// Appends `x` as f16, refusing values outside f16's finite range.
fn put_f16(out: &mut Vec<u8>, src: &str, key: &str, x: f64) -> Result<(), SmplError> {
    let h = f16::from_f64(x);
    if !h.is_finite() {
        return Err(SmplError::value(
            src,
            key,
            format!("value {x} does not fit in f16"),
        ));
    }
    out.extend_from_slice(&h.to_le_bytes());
    Ok(())
}

/// Cursor over the bytes; every read names the field it was for when the data runs out.
struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    src: &'a str,
}

impl<'a> Reader<'a> {
    fn take(&mut self, len: usize, key: &str) -> Result<&'a [u8], SmplError> {
        let end = self
            .pos
            .checked_add(len)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                SmplError::format(
                    self.src,
                    format!(
                        "truncated in `{key}` at byte {} (file has {})",
                        self.pos,
                        self.bytes.len()
                    ),
                )
            })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn array<const L: usize>(&mut self, key: &str) -> Result<[u8; L], SmplError> {
        Ok(self.take(L, key)?.try_into().expect("take returns L bytes"))
    }

    fn u8(&mut self, key: &str) -> Result<u8, SmplError> {
        Ok(self.array::<1>(key)?[0])
    }

    fn u32(&mut self, key: &str) -> Result<u32, SmplError> {
        Ok(u32::from_le_bytes(self.array(key)?))
    }

    fn f16(&mut self, key: &str) -> Result<f64, SmplError> {
        Ok(f16::from_le_bytes(self.array(key)?).to_f64())
    }
}
