//! 3D point trajectories: labels, rate, frame range, units, and positions in metres decoded
//! from the data section (float or scaled integer words; negative residual = missing).

use std::fmt;

use rayon::prelude::*;

use crate::header::{Header, BLOCK};
use crate::parameters::{Parameters, Value};
use crate::{Problem, Processor};

/// What a C3D point holds: a marker position or a model output stored as a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    /// A marker position (listed in none of the parameters below).
    Marker,
    /// Listed in POINT:ANGLES.
    Angle,
    /// Listed in POINT:FORCES.
    Force,
    /// Listed in POINT:MOMENTS.
    Moment,
    /// Listed in POINT:POWERS.
    Power,
    /// Listed in POINT:SCALARS.
    Scalar,
    /// Listed in POINT:REACTIONS.
    Reaction,
}

/// The POINT parameters listing model outputs, with the kind each lists.
pub(crate) const KIND_PARAMETERS: &[(&str, PointKind)] = &[
    ("ANGLES", PointKind::Angle),
    ("FORCES", PointKind::Force),
    ("MOMENTS", PointKind::Moment),
    ("POWERS", PointKind::Power),
    ("SCALARS", PointKind::Scalar),
    ("REACTIONS", PointKind::Reaction),
];

impl fmt::Display for PointKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            PointKind::Marker => "marker",
            PointKind::Angle => "angle",
            PointKind::Force => "force",
            PointKind::Moment => "moment",
            PointKind::Power => "power",
            PointKind::Scalar => "scalar",
            PointKind::Reaction => "reaction",
        };
        f.write_str(name)
    }
}

/// The points of a C3D file.
#[derive(Clone, Debug, PartialEq)]
pub struct Points {
    /// POINT:LABELS, LABELS2, ... (trailing blanks removed; empty where the file has none).
    pub labels: Vec<String>,
    /// POINT:DESCRIPTIONS, ... (empty where the file has none).
    pub descriptions: Vec<String>,
    /// Per point: marker, or the kind of model output the file lists it as.
    pub kinds: Vec<PointKind>,
    /// Frames per second (POINT:RATE, else the header's when there are points, else 0).
    pub rate: f64,
    /// Number of the first frame, 0-based (the header's 1-based number minus one, as ezc3d).
    pub first_frame: u32,
    /// Number of frames read.
    pub n_frames: usize,
    /// Number of frames the file declares; more than `n_frames` when the file is cut short.
    pub declared_frames: usize,
    /// POINT:UNITS as stored ("mm" when absent or empty).
    pub units: String,
    /// Positions in metres, frame-major (`n_frames × n_points`); NaN where the sample is invalid.
    pub positions: Vec<[f64; 3]>,
}

impl Points {
    /// Markers only, from frame 0, stored in millimetres: `positions` frame-major in metres,
    /// `positions.len() / labels.len()` frames.
    pub fn markers(labels: Vec<String>, rate: f64, positions: Vec<[f64; 3]>) -> Points {
        let m = labels.len();
        let n_frames = positions.len().checked_div(m).unwrap_or(0);
        Points {
            descriptions: vec![String::new(); m],
            kinds: vec![PointKind::Marker; m],
            rate,
            first_frame: 0,
            n_frames,
            declared_frames: n_frames,
            units: "mm".into(),
            positions,
            labels,
        }
    }

    /// Number of points per frame.
    pub fn n_points(&self) -> usize {
        self.labels.len()
    }

    /// Number of the last frame (`first_frame + n_frames - 1`; `first_frame` when empty).
    pub fn last_frame(&self) -> u32 {
        let n = u32::try_from(self.n_frames).unwrap_or(u32::MAX);
        self.first_frame.saturating_add(n.saturating_sub(1))
    }

    /// All points of frame `t` (0-based within the file).
    pub fn frame(&self, t: usize) -> &[[f64; 3]] {
        let m = self.n_points();
        &self.positions[t * m..(t + 1) * m]
    }

    /// Position of point `i` at frame `t`, `None` if invalid or out of range.
    pub fn get(&self, t: usize, i: usize) -> Option<[f64; 3]> {
        if t >= self.n_frames || i >= self.n_points() {
            return None;
        }
        let p = self.positions[t * self.n_points() + i];
        (!p[0].is_nan()).then_some(p)
    }

    /// Fraction of invalid samples over all points and frames (0 when there are none).
    pub fn invalid_fraction(&self) -> f64 {
        if self.positions.is_empty() {
            return 0.0;
        }
        let invalid = self.positions.iter().filter(|p| p[0].is_nan()).count();
        invalid as f64 / self.positions.len() as f64
    }

    /// Fraction of invalid frames for each point.
    pub fn invalid_fraction_per_point(&self) -> Vec<f64> {
        let m = self.n_points();
        let mut counts = vec![0usize; m];
        for frame in self.positions.chunks_exact(m.max(1)) {
            for (c, p) in counts.iter_mut().zip(frame) {
                *c += p[0].is_nan() as usize;
            }
        }
        counts
            .into_iter()
            .map(|c| c as f64 / self.n_frames.max(1) as f64)
            .collect()
    }
}

/// Metres per unit for a POINT:UNITS value.
pub fn metres_per_unit(units: &str) -> Option<f64> {
    match units.trim().to_ascii_lowercase().as_str() {
        "mm" | "" => Some(1e-3),
        "cm" => Some(1e-2),
        "dm" => Some(1e-1),
        "m" => Some(1.0),
        _ => None,
    }
}

/// How point words are stored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Storage {
    /// 32-bit floats already in POINT:UNITS.
    Float,
    /// 16-bit integers; multiply by the scale to get POINT:UNITS.
    Integer {
        /// POINT:SCALE, POINT:UNITS per integer step (positive).
        scale: f32,
    },
}

/// Frames per second, 0-based first frame and frame count, from header and parameters.
pub fn frame_range(header: &Header, params: &Parameters) -> (f64, u32, usize) {
    // Without POINT:RATE the header's rate stands, unless there are no points (then, as for
    // ezc3d, there is no point rate: 0).
    let header_rate = if header.point_count > 0 {
        header.frame_rate as f64
    } else {
        0.0
    };
    let rate = params
        .get("POINT", "RATE")
        .and_then(|p| p.first_number())
        .unwrap_or(header_rate);
    let first = header.first_frame.saturating_sub(1) as u32;
    let header_count =
        (header.last_frame as usize + 1).saturating_sub(header.first_frame.max(1) as usize);
    // TRIAL:ACTUAL_START_FIELD/END_FIELD: 32-bit 1-based frame numbers as two 16-bit words.
    let field = |name| {
        let v = params.get("TRIAL", name)?.numbers()?;
        (v.len() >= 2).then(|| v[0] as u32 + ((v[1] as u32) << 16))
    };
    let trial = match (field("ACTUAL_START_FIELD"), field("ACTUAL_END_FIELD")) {
        // `end = start - 1`: no frames.
        (Some(start), Some(end)) if start >= 1 && end as u64 + 1 >= start as u64 => {
            Some((start - 1, (end as u64 + 1 - start as u64) as usize))
        }
        _ => None,
    };
    let count = |name| {
        let p = params.get("POINT", name)?;
        let n = p.first_number().filter(|n| n.is_finite() && *n >= 0.0)?;
        Some((
            n as usize,
            matches!(p.value, Value::Int(_)) && n as u16 == u16::MAX,
        ))
    };
    // As c3d.org recommends, the count is POINT:FRAMES (as ezc3d reads it), or Qualisys'
    // float POINT:LONG_FRAMES; a 16-bit count or header that saturated at 65535 defers to
    // the TRIAL fields (Vicon's long files).
    let header_saturated = header.first_frame == u16::MAX || header.last_frame == u16::MAX;
    let first = match trial {
        Some((start, _)) if header_saturated => start,
        _ => first,
    };
    let n = match (count("LONG_FRAMES"), count("FRAMES")) {
        (Some((n, _)), _) | (None, Some((n, false))) => n,
        (None, Some((n, true))) => trial.map_or(n, |t| t.1),
        (None, None) if header_saturated => trial.map_or(header_count, |t| t.1),
        (None, None) => header_count,
    };
    (rate, first, n)
}

/// Decodes the points section of `file`; what was read with a repair (non-UTF-8 labels) is
/// said in `warnings`.
pub fn read_points(
    file: &[u8],
    header: &Header,
    params: &Parameters,
    p: Processor,
    warnings: &mut Vec<String>,
) -> Result<Points, Problem> {
    let n_points = header.point_count as usize;
    if let Some(used) = params.get("POINT", "USED").and_then(|u| u.first_number()) {
        if used != n_points as f64 {
            return Err(Problem::PointCount {
                header: header.point_count,
                used,
            });
        }
    }
    let (rate, first_frame, n_frames) = frame_range(header, params);
    let labels = strings(params, "LABELS", n_points, warnings);
    let descriptions = strings(params, "DESCRIPTIONS", n_points, &mut Vec::new());
    let kinds = point_kinds(params, &labels);
    let units = params
        .get("POINT", "UNITS")
        .and_then(|u| {
            u.strings()?
                .first()
                .map(|s| String::from_utf8_lossy(s).trim().to_string())
        })
        .filter(|u| !u.is_empty())
        .unwrap_or_else(|| "mm".to_string());
    let scale = params
        .get("POINT", "SCALE")
        .and_then(|s| s.first_number())
        .filter(|s| *s != 0.0)
        .unwrap_or(header.scale as f64) as f32;
    if !scale.is_finite() || scale == 0.0 {
        return Err(Problem::BadScale { scale });
    }
    let storage = if scale < 0.0 {
        Storage::Float
    } else {
        Storage::Integer { scale }
    };
    let mut points = Points {
        labels,
        descriptions,
        kinds,
        rate,
        first_frame,
        n_frames,
        declared_frames: n_frames,
        units,
        positions: Vec::new(),
    };
    if n_points == 0 {
        return Ok(points);
    }
    let to_metres = metres_per_unit(&points.units).ok_or_else(|| Problem::Units {
        units: points.units.clone(),
    })?;
    let word = match storage {
        Storage::Float => 4,
        Storage::Integer { .. } => 2,
    };
    let frame_bytes = (4 * n_points + header.analog_per_frame as usize) * word;
    let start = data_start(header, params);
    if start > file.len() {
        return Err(Problem::DataPastEnd {
            start,
            len: file.len(),
        });
    }
    // A file cut short holds fewer frames than it declares: read the whole ones (as ezc3d),
    // unless not even one is there.
    let available = file.len() - start;
    points.n_frames = n_frames.min(available / frame_bytes);
    if points.n_frames == 0 && n_frames > 0 {
        return Err(Problem::NoFrames {
            declared: n_frames,
            frame_bytes,
            available,
        });
    }
    let needed = points.n_frames * frame_bytes;
    // Bounded by the file size, checked just above.
    points.positions = vec![[0.0; 3]; points.n_frames * n_points];
    let data = &file[start..start + needed];
    decode(
        data,
        &mut points.positions,
        frame_bytes,
        n_points,
        storage,
        to_metres,
        p,
    )
    .map_err(|(frame, point)| Problem::NonFinite {
        label: points.labels[point].clone(),
        frame,
    })?;
    Ok(points)
}

/// Byte offset of the data section (header block pointer, else POINT:DATA_START).
fn data_start(header: &Header, params: &Parameters) -> usize {
    let block = match header.data_block {
        0 => params
            .get("POINT", "DATA_START")
            .and_then(|d| d.first_number())
            .unwrap_or(1.0) as usize,
        b => b as usize,
    };
    block.saturating_sub(1) * BLOCK
}

/// The first `n` strings of POINT:`base`, `base`2, `base`3, ... (padded with empty strings).
/// Non-UTF-8 text is decoded lossily (U+FFFD), with a warning naming the entry and its bytes.
fn strings(params: &Parameters, base: &str, n: usize, warnings: &mut Vec<String>) -> Vec<String> {
    let mut out = Vec::with_capacity(n);
    for k in 1.. {
        if out.len() >= n {
            break;
        }
        let name = if k == 1 {
            base.to_string()
        } else {
            format!("{base}{k}")
        };
        let Some(values) = params.get("POINT", &name).and_then(|p| p.strings()) else {
            break;
        };
        for (i, s) in values.into_iter().enumerate().take(n - out.len()) {
            let text = String::from_utf8_lossy(s).into_owned();
            if std::str::from_utf8(s).is_err() {
                let hex: Vec<String> = s.iter().map(|b| format!("{b:02X}")).collect();
                warnings.push(format!(
                    "POINT:{name} entry {i} is not UTF-8 (bytes {}); read as {text:?}",
                    hex.join(" ")
                ));
            }
            out.push(text);
        }
    }
    out.resize(n, String::new());
    out
}

/// Marks the points that POINT:ANGLES, FORCES, ... list as model outputs.
fn point_kinds(params: &Parameters, labels: &[String]) -> Vec<PointKind> {
    let mut kinds = vec![PointKind::Marker; labels.len()];
    for (name, kind) in KIND_PARAMETERS {
        let Some(listed) = params.get("POINT", name).and_then(|p| p.strings()) else {
            continue;
        };
        for (label, k) in labels.iter().zip(kinds.iter_mut()) {
            if !label.is_empty() && listed.contains(&label.as_bytes()) {
                *k = *kind;
            }
        }
    }
    kinds
}

/// Frames decoded per parallel task.
const FRAMES_PER_TASK: usize = 512;

/// Decodes `data` (whole frames) into `out`, metres with NaN for invalid samples. Returns the
/// first (frame, point) with a non-finite coordinate in a valid sample as the error.
fn decode(
    data: &[u8],
    out: &mut [[f64; 3]],
    frame_bytes: usize,
    n_points: usize,
    storage: Storage,
    to_metres: f64,
    p: Processor,
) -> Result<(), (usize, usize)> {
    let point_bytes = match storage {
        Storage::Float => 16,
        Storage::Integer { .. } => 8,
    };
    let layout = Layout {
        frame_bytes,
        point_bytes,
        n_points,
    };
    // One monomorphised loop per word format keeps the byte decoding inlined.
    match (storage, p) {
        (Storage::Float, Processor::Intel) => {
            layout.decode(data, out, |w| floats(w, f32::from_le_bytes, to_metres))
        }
        (Storage::Float, Processor::Mips) => {
            layout.decode(data, out, |w| floats(w, f32::from_be_bytes, to_metres))
        }
        (Storage::Float, Processor::Dec) => {
            layout.decode(data, out, |w| floats(w, |b| p.f32(b), to_metres))
        }
        (Storage::Integer { scale }, _) => {
            let scale = scale as f64 * to_metres;
            layout.decode(data, out, |w| integers(w, p, scale))
        }
    }
}

/// A point record as (x, y, z) in metres, and whether it is valid (residual >= 0).
type Sample = ([f64; 3], bool);

#[inline(always)]
fn floats(w: &[u8], f: impl Fn([u8; 4]) -> f32, to_metres: f64) -> Sample {
    let v = |i: usize| f([w[4 * i], w[4 * i + 1], w[4 * i + 2], w[4 * i + 3]]) as f64;
    (
        [v(0) * to_metres, v(1) * to_metres, v(2) * to_metres],
        v(3) >= 0.0,
    )
}

#[inline(always)]
fn integers(w: &[u8], p: Processor, scale: f64) -> Sample {
    let v = |i: usize| p.i16([w[2 * i], w[2 * i + 1]]);
    let xyz = [
        v(0) as f64 * scale,
        v(1) as f64 * scale,
        v(2) as f64 * scale,
    ];
    (xyz, v(3) >= 0)
}

/// Shape of the data section.
struct Layout {
    frame_bytes: usize,
    /// A point record: 4 words (x, y, z, residual); analog words follow the records.
    point_bytes: usize,
    n_points: usize,
}

impl Layout {
    fn decode(
        &self,
        data: &[u8],
        out: &mut [[f64; 3]],
        sample: impl Fn(&[u8]) -> Sample + Sync,
    ) -> Result<(), (usize, usize)> {
        let (m, frame_bytes, point_bytes) = (self.n_points, self.frame_bytes, self.point_bytes);
        let first_bad = out
            .par_chunks_mut(m * FRAMES_PER_TASK)
            .zip(data.par_chunks(frame_bytes * FRAMES_PER_TASK))
            .enumerate()
            .filter_map(|(task, (chunk, bytes))| {
                let mut bad = None;
                let frames = chunk
                    .chunks_exact_mut(m)
                    .zip(bytes.chunks_exact(frame_bytes));
                for (dt, (frame, fbytes)) in frames.enumerate() {
                    for (i, (dst, w)) in frame
                        .iter_mut()
                        .zip(fbytes.chunks_exact(point_bytes))
                        .enumerate()
                    {
                        let (xyz, valid) = sample(w);
                        *dst = if valid { xyz } else { [f64::NAN; 3] };
                        if valid && bad.is_none() && !xyz.iter().all(|c| c.is_finite()) {
                            bad = Some((task * FRAMES_PER_TASK + dt, i));
                        }
                    }
                }
                bad
            })
            .min();
        first_bad.map_or(Ok(()), Err)
    }
}
