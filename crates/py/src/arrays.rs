//! Array arguments: float32 or float64 numpy arrays, read in place when they are float64 and
//! C-contiguous and converted otherwise, and results handed to numpy without a copy.

use std::borrow::Cow;

use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::ParameterError;

/// A float argument as numpy passed it.
pub enum Floats<'py> {
    /// float64.
    F64(PyReadonlyArrayDyn<'py, f64>),
    /// float32.
    F32(PyReadonlyArrayDyn<'py, f32>),
}

impl<'py> Floats<'py> {
    /// Reads argument `name`: a float32 or float64 numpy array.
    pub fn new(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Self> {
        if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'py, f64>>() {
            return Ok(Floats::F64(a));
        }
        if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'py, f32>>() {
            return Ok(Floats::F32(a));
        }
        Err(ParameterError::new_err(format!(
            "`{name}` must be a float32 or float64 numpy array, got {}",
            obj.get_type().name()?
        )))
    }

    /// The array's shape.
    pub fn shape(&self) -> &[usize] {
        match self {
            Floats::F64(a) => a.shape(),
            Floats::F32(a) => a.shape(),
        }
    }

    /// Elements in row-major order as f64: borrowed for a C-contiguous float64 array, else
    /// the one copy this argument costs.
    pub fn values(&self) -> Cow<'_, [f64]> {
        match self {
            Floats::F64(a) => match a.as_slice() {
                Ok(s) => Cow::Borrowed(s),
                Err(_) => Cow::Owned(a.as_array().iter().copied().collect()),
            },
            Floats::F32(a) => Cow::Owned(a.as_array().iter().map(|&x| f64::from(x)).collect()),
        }
    }
}

/// A (rows, width) table: a 2-D array, or a 1-D one as a single row.
pub struct Table<'py> {
    /// Argument name, for errors.
    pub name: &'static str,
    /// Number of rows.
    pub rows: usize,
    /// Row length.
    pub width: usize,
    array: Floats<'py>,
}

impl<'py> Table<'py> {
    /// Reads argument `name` as a table with rows of `width` numbers (`None`: any width).
    pub fn new(
        name: &'static str,
        obj: &Bound<'py, PyAny>,
        width: Option<usize>,
    ) -> PyResult<Self> {
        let array = Floats::new(name, obj)?;
        let (rows, found) = match *array.shape() {
            [w] => (1, w),
            [r, w] => (r, w),
            ref s => {
                return Err(ParameterError::new_err(format!(
                    "`{name}` must have shape (B, {}), got {s:?}",
                    width.map_or("n".into(), |w| w.to_string())
                )))
            }
        };
        if let Some(w) = width.filter(|&w| w != found) {
            return Err(ParameterError::new_err(format!(
                "`{name}` must have shape (B, {w}), got {:?}",
                array.shape()
            )));
        }
        Ok(Table {
            name,
            rows,
            width: found,
            array,
        })
    }

    /// The rows as f64 ([`Floats::values`]).
    pub fn values(&self) -> Cow<'_, [f64]> {
        self.array.values()
    }

    /// The rows for a batch of `b` bodies: as they are when there are `b`, a single row
    /// repeated `b` times (as smplx expands it).
    pub fn batch(&self, b: usize) -> PyResult<Cow<'_, [f64]>> {
        match self.rows {
            r if r == b => Ok(self.values()),
            1 => Ok(Cow::Owned(self.values().repeat(b))),
            r => Err(ParameterError::new_err(format!(
                "`{}` has {r} rows but the batch has {b} bodies",
                self.name
            ))),
        }
    }
}

/// The batch size of several tables: their largest row count (tables of one row broadcast).
pub fn batch_size(tables: &[&Table]) -> usize {
    tables.iter().map(|t| t.rows).max().unwrap_or(1)
}

/// `data` as a numpy array of `shape`, without a copy.
pub fn to_numpy<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    data.into_pyarray(py).reshape(shape)
}
