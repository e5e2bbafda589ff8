//! The native half of the `bodykit` Python package (`bodykit._native`): body models on numpy
//! arrays, C3D, MoSh, measurements and RGB-D fits. The Python half (python/bodykit) gives it
//! smplx's keyword API, docstrings, progress bars and the torch module.

mod arrays;
mod c3d;
mod errors;
mod fit;
mod model;
mod mosh;
mod progress;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<model::NativeModel>()?;
    m.add("KEYWORDS", bodykit_smpl::family_params::KEYWORDS.to_vec())?;
    m.add_function(wrap_pyfunction!(c3d::read_c3d, m)?)?;
    m.add_function(wrap_pyfunction!(mosh::mosh, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit_rgbd, m)?)?;
    Ok(())
}
