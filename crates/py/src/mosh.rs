//! `bodykit._native.mosh`: a MoSh run exactly as `bodykit mosh` does it
//! ([`bodykit_mosh::job::Job`]), on a C3D file or on marker arrays, its log lines relayed to
//! a Python callback.

use std::path::PathBuf;

use bodykit_c3d::{C3d, Points, WriteOptions};
use bodykit_mosh::input;
use bodykit_mosh::job::{GenderChoice, Job};
use bodykit_mosh::pipeline::MoshOptions;
use bodykit_smpl::export::Up;
use pyo3::prelude::*;

use crate::arrays::Floats;
use crate::errors::{c3d_error, mosh_error, ParameterError};
use crate::progress::{self, Event};

/// Markers given as arrays: (T, M, 3) metres with NaN where missing, their labels and rate.
fn capture_of(points: &Floats, labels: Vec<String>, rate: f64) -> PyResult<C3d> {
    let shape = points.shape();
    if shape.len() != 3 || shape[2] != 3 || shape[1] != labels.len() {
        return Err(ParameterError::new_err(format!(
            "`markers` must have shape (T, {}, 3) for {} labels, got {shape:?}",
            labels.len(),
            labels.len()
        )));
    }
    let positions = points
        .values()
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    // Through the C3D writer and reader, so arrays and files take the same path.
    let bytes = bodykit_c3d::write_bytes(
        &Points::markers(labels, rate, positions),
        &WriteOptions::default(),
    )
    .map_err(c3d_error)?;
    C3d::from_bytes(&bytes).map_err(c3d_error)
}

/// Fits a capture (`c3d` path, or `markers` with `labels` and `rate`) and writes the
/// AMASS-layout `npz` (and the JSON `report`); returns the report JSON. `progress` gets each
/// log line.
#[pyfunction]
#[pyo3(signature = (npz, report, c3d=None, markers=None, labels=None, rate=None, markerset=None,
    model="default".to_string(), gender="auto", holdout=Vec::new(), soft_tissue=false,
    frames=None, shape_frames=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn mosh(
    py: Python<'_>,
    npz: PathBuf,
    report: Option<PathBuf>,
    c3d: Option<PathBuf>,
    markers: Option<&Bound<'_, PyAny>>,
    labels: Option<Vec<String>>,
    rate: Option<f64>,
    markerset: Option<String>,
    model: String,
    gender: &str,
    holdout: Vec<String>,
    soft_tissue: bool,
    frames: Option<String>,
    shape_frames: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let capture = match (c3d, markers, labels, rate) {
        (Some(path), None, None, None) => py.detach(|| C3d::read(&path)).map_err(c3d_error)?,
        (None, Some(m), Some(labels), Some(rate)) => {
            capture_of(&Floats::new("markers", m)?, labels, rate)?
        }
        _ => {
            return Err(ParameterError::new_err(
                "give either a C3D path, or markers with labels and rate",
            ))
        }
    };
    let gender: GenderChoice = gender.parse().map_err(ParameterError::new_err)?;
    let frames = frames
        .map(|spec| input::parse_frames(&spec, capture.points.n_frames))
        .transpose()
        .map_err(mosh_error)?;
    let mut options = MoshOptions::default();
    if let Some(n) = shape_frames {
        options.stage1.num_frames = n;
    }
    options.stage2.soft_tissue = soft_tissue;
    let job = Job {
        markerset,
        model,
        gender,
        frames,
        holdout,
        options,
        up: Up::Auto,
        npz,
        report,
        glb: None,
        png: None,
    };
    progress::run(
        py,
        move |tx, _stop| {
            let mut log = |line: &str| drop(tx.send(Event::Progress(line.to_string())));
            let result = job.run(&capture, &mut log).map_err(mosh_error);
            drop(tx.send(Event::Done(result.map(|r| r.to_json()))));
        },
        |py, line| match &progress {
            Some(callback) => callback.call1(py, (line,)).map(drop),
            None => Ok(()),
        },
    )
}
