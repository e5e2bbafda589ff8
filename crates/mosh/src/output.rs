//! MoSh results on disk: an AMASS-compatible `.npz` (poses, trans, betas, gender, markers) and
//! the `--report` JSON, both written with [`bodykit_io::atomic`].

use bodykit_io::npz::{Compression, NpzWriter};
use glam::DVec3;
use serde::Serialize;

use crate::energy::CM;
use crate::pipeline::{marker_errors, MarkerData, MoshResult};
use crate::stage2::FrameFit;
use crate::MoshError;

/// One array of an `.npz`: its shape and data.
#[derive(Clone, Debug, PartialEq)]
pub enum NpyArray {
    /// `<f8` data, row-major.
    F64 {
        /// The array's dimensions.
        shape: Vec<usize>,
        /// Its elements, row-major; as many as the product of `shape`.
        data: Vec<f64>,
    },
    /// `<U{n}` strings (`shape` empty for a 0-d scalar string).
    Str {
        /// The array's dimensions.
        shape: Vec<usize>,
        /// Its strings, row-major.
        data: Vec<String>,
    },
}

impl NpyArray {
    /// A float array; `data.len()` must equal the product of `shape`.
    pub fn f64(shape: &[usize], data: Vec<f64>) -> Self {
        debug_assert_eq!(shape.iter().product::<usize>(), data.len());
        NpyArray::F64 {
            shape: shape.to_vec(),
            data,
        }
    }

    /// A 1-d string array.
    pub fn strings(data: &[String]) -> Self {
        NpyArray::Str {
            shape: vec![data.len()],
            data: data.to_vec(),
        }
    }

    /// A 0-d string, as numpy saves `np.array("female")`.
    pub fn scalar_str(s: &str) -> Self {
        NpyArray::Str {
            shape: vec![],
            data: vec![s.to_string()],
        }
    }

    /// Adds this array to `npz` as `name.npy` (`<f8`, or `<U` as wide as the longest string).
    fn write_to<W: std::io::Write + std::io::Seek>(
        &self,
        npz: &mut NpzWriter<W>,
        name: &str,
    ) -> std::io::Result<()> {
        let dims = |shape: &[usize]| shape.iter().map(|&d| d as u64).collect::<Vec<u64>>();
        match self {
            NpyArray::F64 { shape, data } => npz.array(name, &dims(shape), data),
            NpyArray::Str { shape, data } => npz.strings(name, &dims(shape), data),
        }
    }
}

/// Bytes of a deflated `.npz` holding `arrays` as `name.npy` members.
pub fn npz_bytes(arrays: &[(&str, NpyArray)]) -> Result<Vec<u8>, MoshError> {
    let mut npz = NpzWriter::new(std::io::Cursor::new(Vec::new()), Compression::Deflated);
    let written = arrays
        .iter()
        .try_for_each(|(name, array)| array.write_to(&mut npz, name))
        .and_then(|()| npz.finish());
    match written {
        Ok(cursor) => Ok(cursor.into_inner()),
        Err(source) => Err(MoshError::Io {
            path: "npz".into(),
            source,
        }),
    }
}

/// Stage timings (seconds).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Stage I (shape and latent markers).
    pub stage1: f64,
    /// Stage II (per-frame pose).
    pub stage2: f64,
}

/// The `--report` JSON.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Mean distance between observed and simulated markers over markers and frames (cm).
    pub observed_error_cm: f64,
    /// Mean error per fitted marker label (cm).
    pub per_marker_error_cm: std::collections::BTreeMap<String, f64>,
    /// RMS marker error of each frame (cm); null for skipped frames.
    pub per_frame_rms_cm: Vec<Option<f64>>,
    /// Mean error of the held-out labels (cm), null without `--holdout`.
    pub heldout_error_cm: Option<f64>,
    /// Mean error per held-out label (cm).
    pub per_heldout_error_cm: std::collections::BTreeMap<String, f64>,
    /// C3D labels not used, with the reason.
    pub ignored_labels: Vec<String>,
    /// Markers judged mislabelled or moved and down-weighted.
    pub suspect_labels: Vec<String>,
    /// Frames skipped for having too few observed markers.
    pub skipped_frames: Vec<usize>,
    /// Gender used and how it was chosen.
    pub gender: String,
    /// Stage timings.
    pub timings_s: Timings,
    /// Stage II throughput.
    pub frames_per_s: f64,
    /// Frames used in stage I.
    pub stage1_frames: Vec<usize>,
    /// The layout chosen and the markers attached when none was given; empty when one was.
    pub layout: String,
    /// Physical markers left out as off the body or sliding over it, with the reason (listed in
    /// `ignored_labels` too).
    pub left_out_labels: Vec<String>,
}

/// What a run assumed when no layout was given: the layout chosen and why, and the markers left
/// out of it as off the body.
#[derive(Clone, Debug, Default)]
pub struct Assumed {
    /// The layout chosen and why; empty when one was given.
    pub layout: String,
    /// Markers left out as off the body, each as "label (why)".
    pub left_out: Vec<String>,
}

impl Report {
    /// The report saying what its run `assumed`.
    pub fn assuming(self, assumed: Assumed) -> Report {
        Report {
            layout: assumed.layout,
            left_out_labels: assumed.left_out,
            ..self
        }
    }

    /// Pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("report serialises")
    }
}

/// The AMASS-style arrays of a MoSh result (skipped frames take their nearest fitted frame).
pub fn amass_arrays(
    result: &MoshResult,
    fit: &MarkerData,
    gender: &str,
    framerate: f64,
) -> Vec<(&'static str, NpyArray)> {
    let t = fit.num_frames();
    let m = fit.labels.len();
    let fits: Vec<&FrameFit> = (0..t)
        .map(|i| {
            result
                .fit_or_nearest(i)
                .expect("stage II fitted at least one frame")
        })
        .collect();
    let np = fits.first().map_or(0, |f| f.pose.len());
    let nb = result.shape.betas.len();
    let flat3 = |v: &mut Vec<f64>, p: DVec3| v.extend_from_slice(p.as_ref());
    let mut trans = Vec::with_capacity(3 * t);
    let mut sim = Vec::with_capacity(3 * t * m);
    for f in &fits {
        flat3(&mut trans, f.trans);
        f.simulated.iter().for_each(|&p| flat3(&mut sim, p));
    }
    let mut observed = Vec::with_capacity(3 * t * m);
    for frame in &fit.frames {
        for o in frame {
            flat3(&mut observed, o.unwrap_or(DVec3::NAN));
        }
    }
    let mut latent = Vec::with_capacity(3 * m);
    result
        .shape
        .latent
        .iter()
        .for_each(|&p| flat3(&mut latent, p));
    let mut arrays = vec![
        (
            "poses",
            NpyArray::f64(
                &[t, np],
                fits.iter().flat_map(|f| f.pose.iter().copied()).collect(),
            ),
        ),
        ("trans", NpyArray::f64(&[t, 3], trans)),
        ("betas", NpyArray::f64(&[nb], result.shape.betas.to_vec())),
        ("gender", NpyArray::scalar_str(gender)),
        ("mocap_framerate", NpyArray::f64(&[], vec![framerate])),
        ("markers_latent", NpyArray::f64(&[m, 3], latent)),
        ("latent_labels", NpyArray::strings(&fit.labels)),
        ("marker_data", NpyArray::f64(&[t, m, 3], observed)),
        ("marker_labels", NpyArray::strings(&fit.labels)),
        ("markers_sim", NpyArray::f64(&[t, m, 3], sim)),
    ];
    if fits.iter().all(|f| f.betas_t.is_some()) && !fits.is_empty() {
        let bt = fits
            .iter()
            .flat_map(|f| f.betas_t.clone().unwrap_or_default())
            .collect();
        arrays.push(("betas_t", NpyArray::f64(&[t, nb], bt)));
    }
    arrays
}

/// Errors (cm) of a result against the observed fit markers and held-out markers.
pub fn report(
    result: &MoshResult,
    fit: &MarkerData,
    heldout: Option<&MarkerData>,
    ignored: Vec<String>,
    gender: String,
) -> Report {
    let sims: Vec<Vec<DVec3>> = result
        .fits
        .iter()
        .map(|f| {
            f.as_ref().map_or_else(
                || vec![DVec3::NAN; fit.labels.len()],
                |f| f.simulated.clone(),
            )
        })
        .collect();
    let (per_marker, mean) = marker_errors(&sims, &fit.frames);
    let per_label = |labels: &[String], per: &[Option<f64>]| {
        labels
            .iter()
            .zip(per)
            .filter_map(|(l, e)| e.map(|e| (l.clone(), e * CM)))
            .collect()
    };
    let per_frame_rms_cm = sims
        .iter()
        .zip(&fit.frames)
        .map(|(s, o)| {
            let d: Vec<f64> = s
                .iter()
                .zip(o)
                .filter_map(|(p, o)| o.filter(|_| p.is_finite()).map(|o| p.distance_squared(o)))
                .collect();
            (!d.is_empty()).then(|| (d.iter().sum::<f64>() / d.len() as f64).sqrt() * CM)
        })
        .collect();
    let (heldout_error_cm, per_heldout_error_cm) = match heldout {
        Some(h) => {
            let (per, mean) = marker_errors(&result.heldout_sim, &h.frames);
            (mean.map(|e| e * CM), per_label(&h.labels, &per))
        }
        None => (None, Default::default()),
    };
    let fitted = result.fits.iter().filter(|f| f.is_some()).count();
    Report {
        observed_error_cm: mean.map_or(f64::NAN, |e| e * CM),
        per_marker_error_cm: per_label(&fit.labels, &per_marker),
        per_frame_rms_cm,
        heldout_error_cm,
        per_heldout_error_cm,
        ignored_labels: ignored,
        suspect_labels: fit
            .labels
            .iter()
            .zip(&result.shape.suspect)
            .filter(|(_, &s)| s)
            .map(|(l, _)| l.clone())
            .collect(),
        skipped_frames: result.skipped_frames(),
        gender,
        timings_s: Timings {
            stage1: result.stage1_s,
            stage2: result.stage2_s,
        },
        frames_per_s: fitted as f64 / result.stage2_s.max(1e-9),
        stage1_frames: result.shape.frames.clone(),
        layout: String::new(),
        left_out_labels: Vec::new(),
    }
}
