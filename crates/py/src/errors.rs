//! `bodykit.Error` and its subclasses, one per library, carrying the Rust error's message.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    bodykit,
    Error,
    PyException,
    "Base class of every error bodykit raises."
);
create_exception!(
    bodykit,
    ParameterError,
    Error,
    "An argument has the wrong shape, dtype or value."
);
create_exception!(
    bodykit,
    ModelError,
    Error,
    "A body model could not be loaded, evaluated or exported."
);
create_exception!(bodykit, C3dError, Error, "A C3D file could not be read.");
create_exception!(bodykit, MoshError, Error, "A MoSh fit failed.");
create_exception!(bodykit, FitError, Error, "An RGB-D fit failed.");

/// The error's message followed by those of its sources that it does not already include.
pub fn message(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let part = s.to_string();
        if !text.contains(&part) {
            text = format!("{text}: {part}");
        }
        source = s.source();
    }
    text
}

/// `map_err` helpers: a library error as the exception class of its library.
pub fn model_error(e: impl std::error::Error) -> PyErr {
    ModelError::new_err(message(&e))
}

/// A library error about the caller's parameters as [`ParameterError`].
pub fn parameter_error(e: impl std::error::Error) -> PyErr {
    ParameterError::new_err(message(&e))
}

/// A C3D reading error as [`C3dError`].
pub fn c3d_error(e: impl std::error::Error) -> PyErr {
    C3dError::new_err(message(&e))
}

/// A MoSh error as [`MoshError`].
pub fn mosh_error(e: impl std::error::Error) -> PyErr {
    MoshError::new_err(message(&e))
}

/// An RGB-D fit error as [`FitError`].
pub fn fit_error(e: impl std::error::Error) -> PyErr {
    FitError::new_err(message(&e))
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("C3dError", py.get_type::<C3dError>())?;
    m.add("MoshError", py.get_type::<MoshError>())?;
    m.add("FitError", py.get_type::<FitError>())?;
    Ok(())
}
