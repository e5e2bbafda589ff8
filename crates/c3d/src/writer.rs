//! Writes [`Points`] as a C3D file: header, POINT/ANALOG/TRIAL parameters and the points
//! section (no analog data). Files with more than 65535 frames carry their range in
//! TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD and a float POINT:FRAMES, as c3d.org recommends.

use std::path::Path;

use crate::header::{Header, BLOCK, KEY};
use crate::parameters::Value;
use crate::points::{metres_per_unit, Points, Storage, KIND_PARAMETERS};
use crate::{C3dError, Problem, Processor};

/// How to store the points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriteOptions {
    /// Byte order and float format of the file.
    pub processor: Processor,
    /// Float or scaled integer point words.
    pub storage: Storage,
}

impl Default for WriteOptions {
    /// Intel floats, what current capture software writes.
    fn default() -> Self {
        WriteOptions {
            processor: Processor::Intel,
            storage: Storage::Float,
        }
    }
}

/// Writes `points` to `path` atomically: a temporary file beside it (named by this process),
/// fsynced, then renamed; removed on failure. A `path` that exists as something other than a
/// regular file (a device, a directory) is refused, not replaced.
pub fn write(path: &Path, points: &Points, options: &WriteOptions) -> Result<(), C3dError> {
    let bytes = write_bytes(points, options).map_err(|p| C3dError::new(path, p))?;
    let io = |e| C3dError::new(path, Problem::Io(e));
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "exists and is not a regular file; refusing to replace it",
        )));
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", std::process::id()));
    let tmp = Path::new(&tmp);
    let result = (|| {
        let mut file = std::fs::File::create(tmp)?;
        std::io::Write::write_all(&mut file, &bytes)?;
        file.sync_all()?;
        std::fs::rename(tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result.map_err(io)
}

/// Encodes `points` as the bytes of a C3D file.
pub fn write_bytes(points: &Points, options: &WriteOptions) -> Result<Vec<u8>, Problem> {
    let p = options.processor;
    let (m, n) = (points.n_points(), points.n_frames);
    let fail = |what: String| Err(Problem::Unwritable(what));
    if points.positions.len() != m * n {
        return fail(format!(
            "{} positions for {n} frames of {m} points",
            points.positions.len()
        ));
    }
    let Some(to_metres) = metres_per_unit(&points.units) else {
        return Err(Problem::Units {
            units: points.units.clone(),
        });
    };
    let Ok(point_count) = u16::try_from(m) else {
        return fail(format!("{m} points, at most 65535 fit"));
    };
    let scale = match options.storage {
        Storage::Float => -1.0,
        Storage::Integer { scale } if scale.is_finite() && scale > 0.0 => scale,
        Storage::Integer { scale } => return Err(Problem::BadScale { scale }),
    };

    let params = parameter_section(points, scale, p)?;
    let data_block = 2 + params.len() / BLOCK;
    let Ok(data_block16) = u16::try_from(data_block) else {
        return fail("parameter section too long".into());
    };
    let pointer = |block: usize| -> u16 { block.min(u16::MAX as usize) as u16 };
    let header = Header {
        parameter_block: 2,
        point_count,
        analog_per_frame: 0,
        first_frame: pointer(points.first_frame as usize + 1),
        last_frame: pointer(points.first_frame as usize + n),
        max_gap: 0,
        scale,
        data_block: data_block16,
        analog_samples_per_frame: 0,
        frame_rate: points.rate as f32,
    };
    let word = if scale < 0.0 { 4 } else { 2 };
    let mut out = Vec::with_capacity(BLOCK * data_block + m * n * 4 * word);
    out.extend_from_slice(&header.to_block(p));
    out.extend_from_slice(&params);
    for (k, pos) in points.positions.iter().enumerate() {
        let valid = !pos.iter().any(|c| c.is_nan());
        if valid && !pos.iter().all(|c| c.is_finite()) {
            return fail(format!(
                "point {:?} at frame {} is not finite: {pos:?}",
                points.labels[k % m],
                k / m
            ));
        }
        let units = pos.map(|c| c / to_metres);
        match options.storage {
            Storage::Float => {
                let (xyz, residual) = if valid {
                    (units, 0.0)
                } else {
                    ([0.0; 3], -1.0)
                };
                for v in [xyz[0], xyz[1], xyz[2], residual] {
                    out.extend_from_slice(&p.f32_bytes(v as f32));
                }
            }
            Storage::Integer { .. } => {
                let mut words = [0i16, 0, 0, -1];
                if valid {
                    for (w, v) in words.iter_mut().zip(units) {
                        let q = (v / scale as f64).round();
                        if q.abs() > i16::MAX as f64 {
                            return fail(format!(
                                "point {:?} at frame {}: {v} {} does not fit a 16-bit integer at scale {scale}",
                                points.labels[k % m],
                                k / m,
                                points.units
                            ));
                        }
                        *w = q as i16;
                    }
                    words[3] = 0;
                }
                for w in words {
                    out.extend_from_slice(&p.u16_bytes(w as u16));
                }
            }
        }
    }
    Ok(out)
}

/// The parameter section, padded to whole blocks.
fn parameter_section(points: &Points, scale: f32, p: Processor) -> Result<Vec<u8>, Problem> {
    let (m, n) = (points.n_points(), points.n_frames);
    let mut w = RecordWriter::new(p);
    w.group(1, "POINT");
    w.param(1, "USED", Value::Int(vec![m as u16 as i16]), vec![])?;
    w.param(1, "SCALE", Value::Float(vec![scale]), vec![])?;
    w.param(1, "RATE", Value::Float(vec![points.rate as f32]), vec![])?;
    // A 16-bit count (read unsigned) where it fits, as ezc3d requires; else a float.
    let frames = match u16::try_from(n) {
        Ok(f) => Value::Int(vec![f as i16]),
        Err(_) => Value::Float(vec![n as f32]),
    };
    w.param(1, "FRAMES", frames, vec![])?;
    w.param(
        1,
        "UNITS",
        Value::Char(points.units.as_bytes().to_vec()),
        vec![points.units.len()],
    )?;
    w.strings(1, "LABELS", &points.labels)?;
    w.strings(1, "DESCRIPTIONS", &points.descriptions)?;
    for &(name, kind) in KIND_PARAMETERS {
        let listed: Vec<String> = points
            .labels
            .iter()
            .zip(&points.kinds)
            .filter(|(_, k)| **k == kind)
            .map(|(l, _)| l.clone())
            .collect();
        if !listed.is_empty() {
            w.strings(1, name, &listed)?;
        }
    }
    w.group(2, "ANALOG");
    w.param(2, "USED", Value::Int(vec![0]), vec![])?;
    w.group(3, "TRIAL");
    let end = u32::try_from(points.first_frame as u64 + n as u64)
        .map_err(|_| Problem::Unwritable(format!("frame numbers past {}", u32::MAX)))?;
    let start = end.saturating_sub(n as u32).saturating_add(1);
    let field = |v: u32| Value::Int(vec![v as u16 as i16, (v >> 16) as u16 as i16]);
    w.param(3, "ACTUAL_START_FIELD", field(start), vec![2])?;
    w.param(3, "ACTUAL_END_FIELD", field(end), vec![2])?;
    w.finish()
}

/// Appends parameter records and links them by their next-record offsets.
struct RecordWriter {
    p: Processor,
    bytes: Vec<u8>,
    /// Start and offset-field position of each record.
    records: Vec<(usize, usize)>,
}

impl RecordWriter {
    fn new(p: Processor) -> Self {
        RecordWriter {
            p,
            // Section preamble: reserved, key, block count, processor code.
            bytes: vec![1, KEY, 0, p.code()],
            records: Vec::new(),
        }
    }

    fn start(&mut self, id: i8, name: &str) {
        let start = self.bytes.len();
        self.bytes.push(name.len() as u8);
        self.bytes.push(id as u8);
        self.bytes.extend_from_slice(name.as_bytes());
        self.records.push((start, self.bytes.len()));
        self.bytes.extend_from_slice(&[0, 0]);
    }

    fn group(&mut self, id: u8, name: &str) {
        self.start(-(id as i8), name);
        self.bytes.push(0);
    }

    fn param(
        &mut self,
        group: u8,
        name: &str,
        value: Value,
        dims: Vec<usize>,
    ) -> Result<(), Problem> {
        if let Some(d) = dims.iter().find(|&&d| d > u8::MAX as usize) {
            return Err(Problem::Unwritable(format!(
                "POINT:{name}: dimension {d} exceeds 255"
            )));
        }
        self.start(group as i8, name);
        self.bytes.push(value.type_code() as u8);
        self.bytes.push(dims.len() as u8);
        self.bytes.extend(dims.iter().map(|&d| d as u8));
        match value {
            Value::Char(v) | Value::Byte(v) => self.bytes.extend_from_slice(&v),
            Value::Int(v) => {
                for x in v {
                    self.bytes.extend_from_slice(&self.p.u16_bytes(x as u16));
                }
            }
            Value::Float(v) => {
                for x in v {
                    self.bytes.extend_from_slice(&self.p.f32_bytes(x));
                }
            }
        }
        self.bytes.push(0);
        Ok(())
    }

    /// A list of strings as `NAME`, `NAME2`, ... of at most 255 entries each.
    fn strings(&mut self, group: u8, name: &str, values: &[String]) -> Result<(), Problem> {
        let chunks: Vec<&[String]> = if values.is_empty() {
            vec![&[]]
        } else {
            values.chunks(u8::MAX as usize).collect()
        };
        for (k, chunk) in chunks.into_iter().enumerate() {
            let len = chunk.iter().map(|s| s.len()).max().unwrap_or(0);
            let mut bytes = Vec::with_capacity(len * chunk.len());
            for s in chunk {
                bytes.extend_from_slice(s.as_bytes());
                bytes.resize(bytes.len() + len - s.len(), b' ');
            }
            let name = if k == 0 {
                name.to_string()
            } else {
                format!("{name}{}", k + 1)
            };
            self.param(group, &name, Value::Char(bytes), vec![len, chunk.len()])?;
        }
        Ok(())
    }

    /// Links the records (the last one's offset stays 0) and pads to whole blocks.
    fn finish(mut self) -> Result<Vec<u8>, Problem> {
        for pair in self.records.windows(2) {
            let (offset_field, next) = (pair[0].1, pair[1].0);
            let offset = u16::try_from(next - offset_field)
                .ok()
                .filter(|&o| o <= i16::MAX as u16)
                .ok_or_else(|| Problem::Unwritable("parameter record longer than 32 KiB".into()))?;
            let b = self.p.u16_bytes(offset);
            self.bytes[offset_field..offset_field + 2].copy_from_slice(&b);
        }
        let blocks = self.bytes.len().div_ceil(BLOCK);
        if blocks > u8::MAX as usize {
            return Err(Problem::Unwritable(
                "parameter section over 255 blocks".into(),
            ));
        }
        self.bytes.resize(blocks * BLOCK, 0);
        self.bytes[2] = blocks as u8;
        Ok(self.bytes)
    }
}
