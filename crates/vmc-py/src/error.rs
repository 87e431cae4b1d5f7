//! One place that maps every core error to a typed Python exception.
//!
//! Bad input becomes [`InvalidInputError`], a `ValueError` subclass, so callers
//! may catch either; a solver failure the caller asked to raise becomes
//! [`SolverError`].

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use vmc_core::bspline::BSplineError;
use vmc_core::collocation::CollocationError;

create_exception!(
    vmc,
    InvalidInputError,
    PyValueError,
    "An argument was rejected by validation (a ValueError)."
);
create_exception!(
    vmc,
    SolverError,
    PyRuntimeError,
    "A solve failed and the caller asked for an exception instead of a status."
);

/// Maps a core error to its Python exception.
pub trait IntoPyErr {
    /// The Python exception for this error.
    fn into_py_err(self) -> PyErr;
}

impl IntoPyErr for CollocationError {
    fn into_py_err(self) -> PyErr {
        InvalidInputError::new_err(self.to_string())
    }
}

impl IntoPyErr for BSplineError {
    fn into_py_err(self) -> PyErr {
        InvalidInputError::new_err(self.to_string())
    }
}

/// `result.map_err(IntoPyErr::into_py_err)` in one call.
pub fn py_err<T, E: IntoPyErr>(result: Result<T, E>) -> PyResult<T> {
    result.map_err(IntoPyErr::into_py_err)
}

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InvalidInputError", py.get_type::<InvalidInputError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    Ok(())
}
