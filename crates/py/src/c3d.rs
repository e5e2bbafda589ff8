//! `bodykit._native.read_c3d`: a C3D file's points, analog channel names, events and
//! parameters as Python objects.

use bodykit_c3d::{C3d, Parameter, Parameters};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::to_numpy;
use crate::errors::c3d_error;

/// Reads `path`: points (T, N, 3) metres with NaN where missing, labels, rate, units,
/// analog channel labels and rate, events (labels, times in seconds, contexts), every
/// parameter by group, and the reader's warnings.
#[pyfunction]
pub fn read_c3d<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let c3d = py.detach(|| C3d::read(&path)).map_err(c3d_error)?;
    let p = &c3d.points;
    let out = PyDict::new(py);
    let flat = p.positions.iter().flatten().copied().collect();
    out.set_item(
        "points",
        to_numpy(py, flat, &[p.n_frames, p.n_points(), 3])?,
    )?;
    out.set_item("labels", &p.labels)?;
    out.set_item("descriptions", &p.descriptions)?;
    let kinds: Vec<String> = p.kinds.iter().map(ToString::to_string).collect();
    out.set_item("kinds", kinds)?;
    out.set_item("rate", p.rate)?;
    out.set_item("units", "m")?;
    out.set_item("file_units", &p.units)?;
    out.set_item("first_frame", p.first_frame)?;
    out.set_item("declared_frames", p.declared_frames)?;
    let params = &c3d.parameters;
    let analog = PyDict::new(py);
    analog.set_item("labels", texts(params, "ANALOG", "LABELS"))?;
    analog.set_item("units", texts(params, "ANALOG", "UNITS"))?;
    analog.set_item("rate", first(params, "ANALOG", "RATE"))?;
    out.set_item("analog", analog)?;
    out.set_item("events", events(py, params)?)?;
    out.set_item("parameters", parameters(py, params)?)?;
    out.set_item("warnings", &c3d.warnings)?;
    Ok(out)
}

/// A text parameter's strings (empty when absent).
fn texts(params: &Parameters, group: &str, name: &str) -> Vec<String> {
    params.get(group, name).map(texts_of).unwrap_or_default()
}

/// A numeric parameter's first value.
fn first(params: &Parameters, group: &str, name: &str) -> Option<f64> {
    params.get(group, name).and_then(Parameter::first_number)
}

/// EVENT:LABELS, CONTEXTS and TIMES (stored as minutes, seconds pairs) in seconds.
fn events<'py>(py: Python<'py>, params: &Parameters) -> PyResult<Bound<'py, PyDict>> {
    let times: Vec<f64> = params
        .get("EVENT", "TIMES")
        .and_then(Parameter::numbers)
        .unwrap_or_default()
        .chunks_exact(2)
        .map(|mt| 60.0 * mt[0] + mt[1])
        .collect();
    let events = PyDict::new(py);
    events.set_item("labels", texts(params, "EVENT", "LABELS"))?;
    events.set_item("contexts", texts(params, "EVENT", "CONTEXTS"))?;
    events.set_item("times", times)?;
    Ok(events)
}

/// `{group: {name: value}}`, a value being its numbers or strings as a list, as ezc3d's
/// `c3d["parameters"][group][name]["value"]` holds them (flattened).
fn parameters<'py>(py: Python<'py>, params: &Parameters) -> PyResult<Bound<'py, PyDict>> {
    let groups = PyDict::new(py);
    for g in &params.groups {
        let group = PyDict::new(py);
        for p in &g.parameters {
            let value = match p.numbers() {
                Some(n) => PyList::new(py, n)?,
                None => PyList::new(py, texts_of(p))?,
            };
            group.set_item(&p.name, value)?;
        }
        groups.set_item(&g.name, group)?;
    }
    Ok(groups)
}

/// A parameter's strings (empty for numbers).
fn texts_of(p: &Parameter) -> Vec<String> {
    let strings = p.strings().unwrap_or_default();
    strings
        .iter()
        .map(|b| String::from_utf8_lossy(b).into_owned())
        .collect()
}
