//! `bodykit._native.fit_rgbd`: body shape, pose, albedo and light from colour + depth images
//! ([`bodykit_rgbd::fit`], as `bodykit fit rgbd` runs it), with progress and Ctrl-C.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::Arc;

use bodykit_rgbd::{fit, Capture, FitOptions, FitResult};
use bodykit_smpl::Model;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::to_numpy;
use crate::errors::{fit_error, model_error, Error};
use crate::progress::{self, Event};

/// Fits `model` to the views (`color[i]`, `depth[i]` PNGs), the background depth shot and the
/// cameras of `camera` (CAM.json). `progress(stage, iteration, max_iterations)` is called
/// as the solver goes. Returns betas, poses (views, 3K), trans (views, 3), albedo (N, 3),
/// sh (9), color_offset (3) and the stages (name, seconds, iterations, costs).
#[pyfunction]
#[pyo3(signature = (color, depth, background_depth, camera, model="default".to_string(), progress=None))]
pub fn fit_rgbd<'py>(
    py: Python<'py>,
    color: Vec<PathBuf>,
    depth: Vec<PathBuf>,
    background_depth: PathBuf,
    camera: PathBuf,
    model: String,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let body = py.detach(|| Model::load(&model)).map_err(model_error)?;
    let capture = py
        .detach(|| {
            let color: Vec<&Path> = color.iter().map(PathBuf::as_path).collect();
            let depth: Vec<&Path> = depth.iter().map(PathBuf::as_path).collect();
            Capture::load(&color, &depth, &background_depth, &camera)
        })
        .map_err(fit_error)?;
    let result = progress::run(
        py,
        move |tx, stop| {
            let ticks = tx.clone();
            let opts = FitOptions {
                progress: Some(Arc::new(move |stage: &str, done, total| {
                    // A closed channel means the caller has gone: the flag stops the fit.
                    let _ = ticks.send(Event::Progress((stage.to_string(), done, total)));
                    !stop.load(Ordering::Relaxed)
                })),
                ..FitOptions::default()
            };
            drop(tx.send(Event::Done(fit(&body, &capture, &opts).map_err(fit_error))));
        },
        |py, (stage, done, total)| match &progress {
            Some(callback) => callback.call1(py, (stage, done, total)).map(drop),
            None => Ok(()),
        },
    )?;
    if result.interrupted {
        return Err(Error::new_err("the fit was interrupted"));
    }
    result_dict(py, &result)
}

/// The fit's arrays and stage reports.
fn result_dict<'py>(py: Python<'py>, r: &FitResult) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let views = r.poses.len();
    out.set_item("betas", to_numpy(py, r.betas.to_vec(), &[r.betas.len()])?)?;
    let k3 = r.poses.first().map_or(0, Vec::len);
    out.set_item("poses", to_numpy(py, r.poses.concat(), &[views, k3])?)?;
    let trans = r.trans.iter().flat_map(|t| t.to_array()).collect();
    out.set_item("trans", to_numpy(py, trans, &[views, 3])?)?;
    let albedo = &r.appearance.albedo;
    out.set_item("albedo", to_numpy(py, albedo.concat(), &[albedo.len(), 3])?)?;
    out.set_item("sh", to_numpy(py, r.appearance.sh.to_vec(), &[9])?)?;
    out.set_item(
        "color_offset",
        to_numpy(py, r.color_offset.to_array().to_vec(), &[3])?,
    )?;
    let stages: Vec<(String, f64, usize, f64, f64)> = r
        .stages
        .iter()
        .map(|s| {
            let solve = &s.solve;
            (
                s.name.clone(),
                s.seconds,
                solve.iterations,
                solve.initial_cost,
                solve.final_cost,
            )
        })
        .collect();
    out.set_item("stages", stages)?;
    Ok(out)
}
