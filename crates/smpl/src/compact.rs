//! bodykit's compact model format (`.bkm`), used for the embedded default models.
//!
//! Little-endian binary, f16 wherever the precision allows: template and regressor f32 (< 0.1 µm
//! at 1 m), shape/pose blend shapes and skin weights f16 (relative error ≤ 2⁻¹¹); pose blend shapes
//! and weights are stored sparse when that is smaller. Layout, in order:
//! `b"BKMODEL\0"`, u32 version, u8 gender, u32 N, F, K, |β|; K × (u16 len, UTF-8 joint name);
//! K × i32 parent (−1 = root); 3N × f32 template; u8 index width (2|4), 3F face indices;
//! 3N·|β| × f16 shapedirs; u8 posedirs kind, then the pose blend shapes 𝒫 (see below);
//! N × (u8 count, count × (u8 joint, f16 weight)); K × (u32 count, count × (u32 vertex, f32)).
//! Weights are renormalised to sum to one on reading. Reading checks the header's sizes against
//! the file's length (and K ≤ 256) before allocating, so a file of L bytes expands to at most
//! ~4 KB per byte (dense 𝒫 of ≤ 255 joints for each vertex's ≥ 13 bytes).
//!
//! Posedirs kinds: 1 = dense, 3N·9(K−1) × f16; 2 (version ≥ 2) = joint blocks, as Sparse SMPL
//! (thesis Sec 5.5.2) stores them: N × u8 block count, then each vertex's blocks' u8 joints
//! (1..K, increasing), then per block its 27 f16 values (x, y, z rows × the joint's 9 pose
//! features); every other entry is zero. 0 (version 1 only, read but no longer written) = u32 nnz,
//! nnz × (u32 flat index, f16). Version 1 files (kinds 0, 1) still load.

use crate::error::SmplError;
use crate::model::{Gender, Model};
use half::f16;
use std::path::Path;

const MAGIC: &[u8; 8] = b"BKMODEL\0";
const VERSION: u32 = 2;
/// Values in one joint block of a vertex's pose blend shapes: 3 coordinates × 9 features.
const BLOCK: usize = 27;
/// Most joints a file can have: weights and posedirs blocks name joints by one byte.
const MAX_JOINTS: usize = 256;

/// Encodes `model` (which must be valid) into the compact format.
pub fn encode(model: &Model) -> Result<Vec<u8>, SmplError> {
    model.validate()?;
    let src = model.source.as_str();
    let (n, k, nb) = (model.num_vertices(), model.num_joints(), model.num_betas);
    if k > MAX_JOINTS {
        return Err(SmplError::value(
            src,
            "weights",
            format!("{k} joints; the compact format stores at most {MAX_JOINTS}"),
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
    for &x in crate::points::flat(&model.v_template) {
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
    encode_posedirs(&mut out, model)?;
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
    if !(1..=VERSION).contains(&version) {
        return Err(SmplError::format(
            source,
            format!("compact format version {version}, expected 1 to {VERSION}"),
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
    if k > MAX_JOINTS {
        return Err(SmplError::value(
            source,
            "K",
            format!("{k} joints; the compact format stores at most {MAX_JOINTS}"),
        ));
    }
    // Refuse sizes the file cannot possibly hold before allocating anything.
    let needed = min_len(n, f, k, nb);
    if needed.is_none_or(|need| need > bytes.len()) {
        return Err(SmplError::format(
            source,
            format!(
                "header sizes N = {n}, F = {f}, K = {k}, |β| = {nb} need {} bytes, file has {}",
                needed.map_or("more than 2^64".into(), |need| format!("at least {need}")),
                bytes.len()
            ),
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
    let mut v_template = vec![glam::DVec3::ZERO; n];
    for c in crate::points::flat_mut(&mut v_template) {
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
    let posedirs = decode_posedirs(&mut r, version, n, k)?;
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
        family: Default::default(),
    })
}

/// Fewest bytes a file with these header sizes takes (`None` on overflow): the fixed header, per
/// joint a name length, parent and regressor count, per vertex its template, weight count and
/// shape blend shapes, per face 3 two-byte indices, the index width and posedirs kind.
fn min_len(n: usize, f: usize, k: usize, nb: usize) -> Option<usize> {
    let per_vertex = nb.checked_mul(6)?.checked_add(12 + 1)?;
    n.checked_mul(per_vertex)?
        .checked_add(f.checked_mul(6)?)?
        .checked_add(k * 10 + 29 + 2)
}

/// Writes 𝒫 as joint blocks (kind 2) or dense (kind 1), whichever is smaller.
fn encode_posedirs(out: &mut Vec<u8>, model: &Model) -> Result<(), SmplError> {
    let src = model.source.as_str();
    let npf = model.num_pose_features();
    // Per vertex, the joints (1..K) whose 27 values are not all zero.
    let blocks: Vec<Vec<usize>> = (0..model.num_vertices())
        .map(|v| {
            let rows = &model.posedirs[3 * npf * v..3 * npf * (v + 1)];
            (1..model.num_joints())
                .filter(|&j| {
                    rows.chunks_exact(npf)
                        .any(|row| row[9 * (j - 1)..9 * j].iter().any(|&x| x != 0.0))
                })
                .collect()
        })
        .collect();
    let count: usize = blocks.iter().map(Vec::len).sum();
    if npf == 0 || model.num_vertices() + count * (1 + 2 * BLOCK) < 2 * model.posedirs.len() {
        out.push(2);
        for b in &blocks {
            out.push(b.len() as u8);
        }
        for &j in blocks.iter().flatten() {
            out.push(j as u8);
        }
        for (v, b) in blocks.iter().enumerate() {
            let rows = &model.posedirs[3 * npf * v..3 * npf * (v + 1)];
            for &j in b {
                for row in rows.chunks_exact(npf) {
                    for &x in &row[9 * (j - 1)..9 * j] {
                        put_f16(out, src, "posedirs", x)?;
                    }
                }
            }
        }
    } else {
        out.push(1);
        for &x in &model.posedirs {
            put_f16(out, src, "posedirs", x)?;
        }
    }
    Ok(())
}

/// Reads 𝒫 in any storage kind `version` allows and expands it to the dense (3N, 9(K−1)) layout.
fn decode_posedirs(
    r: &mut Reader,
    version: u32,
    n: usize,
    k: usize,
) -> Result<Vec<f64>, SmplError> {
    let src = r.src;
    let npf = 9 * k.saturating_sub(1);
    let pose_len = 3 * n * npf;
    match r.u8("posedirs")? {
        0 if version == 1 => {
            let mut p = vec![0.0; pose_len];
            for _ in 0..r.u32("posedirs")? {
                let i = r.u32("posedirs")? as usize;
                let x = r.f16("posedirs")?;
                *p.get_mut(i).ok_or_else(|| {
                    SmplError::value(src, "posedirs", format!("index {i} ≥ {pose_len}"))
                })? = x;
            }
            Ok(p)
        }
        1 => {
            if 2 * pose_len > r.bytes.len() - r.pos {
                return Err(SmplError::format(
                    src,
                    format!(
                        "dense posedirs need {} bytes, {} left",
                        2 * pose_len,
                        r.bytes.len() - r.pos
                    ),
                ));
            }
            (0..pose_len).map(|_| r.f16("posedirs")).collect()
        }
        2 if version >= 2 => {
            let counts = r.take(n, "posedirs block counts")?;
            let total: usize = counts.iter().map(|&c| c as usize).sum();
            if let Some(v) = counts.iter().position(|&c| c as usize > npf / 9) {
                return Err(SmplError::value(
                    src,
                    "posedirs",
                    format!(
                        "vertex {v} has {} joint blocks, at most {} joints have pose features",
                        counts[v],
                        npf / 9
                    ),
                ));
            }
            let joints = r.take(total, "posedirs block joints")?;
            if 2 * BLOCK * total > r.bytes.len() - r.pos {
                return Err(SmplError::format(
                    src,
                    format!(
                        "{total} posedirs blocks need {} bytes, {} left",
                        2 * BLOCK * total,
                        r.bytes.len() - r.pos
                    ),
                ));
            }
            let mut p = vec![0.0; pose_len];
            let mut joint = joints.iter();
            for (v, &c) in counts.iter().enumerate() {
                let rows = &mut p[3 * npf * v..3 * npf * (v + 1)];
                let mut last = 0;
                for j in joint.by_ref().take(c as usize).map(|&j| j as usize) {
                    if j <= last || j >= k {
                        return Err(SmplError::value(
                            src,
                            "posedirs",
                            format!("vertex {v} has a block for joint {j}; need increasing joints within 1..{k}"),
                        ));
                    }
                    last = j;
                    for row in rows.chunks_exact_mut(npf) {
                        for x in &mut row[9 * (j - 1)..9 * j] {
                            *x = r.f16("posedirs")?;
                        }
                    }
                }
            }
            Ok(p)
        }
        c => Err(SmplError::value(
            src,
            "posedirs",
            format!("storage code {c}, not one of version {version}'s"),
        )),
    }
}

/// Writes `model` to `path` atomically (temporary file in the same folder, then rename).
pub fn save(model: &Model, path: &Path) -> Result<(), SmplError> {
    if model.family != crate::family::Family::default() {
        return Err(SmplError::value(
            path.display().to_string(),
            "family",
            "the compact format holds no expressions, hand PCA, landmarks or UVs; save the model as .npz",
        ));
    }
    let bytes = encode(model)?;
    Ok(bodykit_io::atomic::write_bytes(path, &bytes)?)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// 5 vertices, 3 joints (chain), 2 betas; pose blend shapes on the joints each vertex is
    /// weighted to, values exactly representable in f16.
    fn model(with_posedirs: bool) -> Model {
        let (n, k) = (5, 3);
        let npf = 9 * (k - 1);
        let weights: Vec<f64> = (0..n)
            .flat_map(|v| match v % 3 {
                0 => [1.0, 0.0, 0.0],
                1 => [0.5, 0.5, 0.0],
                _ => [0.0, 0.25, 0.75],
            })
            .collect();
        let mut posedirs = vec![0.0; 3 * n * npf];
        if with_posedirs {
            for v in 0..n {
                for j in (1..k).filter(|&j| weights[v * k + j] != 0.0) {
                    for c in 0..3 {
                        for e in 0..9 {
                            posedirs[(3 * v + c) * npf + 9 * (j - 1) + e] =
                                (v + c + e + j) as f64 / 64.0 - 0.25;
                        }
                    }
                }
            }
        }
        Model::new(Model {
            v_template: (0..n)
                .map(|v| glam::DVec3::new(v as f64 * 0.5, 1.0, -0.25))
                .collect(),
            faces: vec![[0, 1, 2], [2, 3, 4]],
            shapedirs: (0..3 * n * 2).map(|i| i as f64 / 128.0).collect(),
            num_betas: 2,
            posedirs,
            j_regressor: vec![vec![(0, 0.5), (1, 0.5)], vec![(2, 1.0)], vec![(4, 1.0)]],
            weights,
            parents: vec![None, Some(0), Some(1)],
            joint_names: vec!["root".into(), "a".into(), "b".into()],
            gender: Gender::Female,
            source: "test".into(),
            family: Default::default(),
        })
        .unwrap()
    }

    /// Byte offset of the posedirs kind in `encode(m)`'s output.
    fn posedirs_offset(m: &Model) -> usize {
        let names: usize = m.joint_names.iter().map(|s| 2 + s.len()).sum();
        29 + names
            + 4 * m.num_joints()
            + 12 * m.num_vertices()
            + 1
            + 6 * m.faces.len()
            + 6 * m.num_vertices() * m.num_betas
    }

    #[test]
    fn round_trip_keeps_block_sparse_posedirs() {
        for with in [false, true] {
            let m = model(with);
            let bytes = encode(&m).unwrap();
            assert_eq!(bytes[posedirs_offset(&m)], 2, "joint-block storage");
            let back = decode(&bytes, "test").unwrap();
            assert_eq!(back, m);
        }
    }

    #[test]
    fn dense_posedirs_are_stored_dense_and_round_trip() {
        let mut m = model(false);
        for (i, x) in m.posedirs.iter_mut().enumerate() {
            *x = (i % 17) as f64 / 32.0 + 0.125;
        }
        let bytes = encode(&m).unwrap();
        assert_eq!(bytes[posedirs_offset(&m)], 1);
        assert_eq!(decode(&bytes, "test").unwrap(), m);
    }

    #[test]
    fn version_1_files_still_load() {
        let m = model(true);
        let v2 = encode(&m).unwrap();
        // Version 1 stored 𝒫 element-sparse (kind 0): u32 nnz, (u32 index, f16) pairs.
        let at = posedirs_offset(&m);
        let blocks_len = m.num_vertices()
            + 55 * m
                .posedirs
                .chunks_exact(9)
                .filter(|b| b.iter().any(|&x| x != 0.0))
                .count()
                / 3;
        let mut v1 = v2[..at].to_vec();
        v1[8..12].copy_from_slice(&1u32.to_le_bytes());
        v1.push(0);
        let nz: Vec<(usize, f64)> = m
            .posedirs
            .iter()
            .copied()
            .enumerate()
            .filter(|e| e.1 != 0.0)
            .collect();
        put_u32(&mut v1, nz.len() as u32);
        for (i, x) in nz {
            put_u32(&mut v1, i as u32);
            put_f16(&mut v1, "test", "posedirs", x).unwrap();
        }
        v1.extend_from_slice(&v2[at + 1 + blocks_len..]);
        assert_eq!(decode(&v1, "test").unwrap(), m);
        // Kind 2 did not exist in version 1.
        let mut bad = v2.clone();
        bad[8..12].copy_from_slice(&1u32.to_le_bytes());
        let err = decode(&bad, "test").unwrap_err().to_string();
        assert!(err.contains("storage code 2"), "{err}");
    }

    #[test]
    fn bad_blocks_give_clear_errors() {
        let m = model(true);
        let bytes = encode(&m).unwrap();
        let at = posedirs_offset(&m) + 1;
        // Vertex 0 claims 3 blocks, but only 2 joints have pose features.
        let mut b = bytes.clone();
        b[at] = 3;
        let err = decode(&b, "test").unwrap_err().to_string();
        assert!(err.contains("vertex 0 has 3 joint blocks"), "{err}");
        // Vertex 1's block names the root joint.
        let mut b = bytes.clone();
        let joints_at = at + m.num_vertices();
        b[joints_at] = 0;
        let err = decode(&b, "test").unwrap_err().to_string();
        assert!(err.contains("block for joint 0"), "{err}");
        // Truncated values.
        let err = decode(&bytes[..at + 40], "test").unwrap_err().to_string();
        assert!(err.contains("posedirs"), "{err}");
    }
}
