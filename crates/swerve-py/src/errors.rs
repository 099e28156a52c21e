//! The library's errors as Python exceptions.
//!
//! Bad input of any kind (a value out of its domain, a degenerate geometry, a file that does
//! not follow its format) is a `ValueError` carrying the library's message, which names the
//! input; a file that cannot be read is an `OSError` (its `errno` set, so Python raises the
//! matching subclass such as `FileNotFoundError`) with the path as `filename`; an iterative
//! method that did not converge is a `RuntimeError`.

use pyo3::PyErr;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};

/// The Python exception of a library error.
pub fn to_py(error: swerve::Error) -> PyErr {
    match error {
        swerve::Error::Io { path, source } => {
            let message = source.to_string();
            let path = path.display().to_string();
            match source.raw_os_error() {
                Some(errno) => PyOSError::new_err((errno, message, path)),
                None => PyOSError::new_err(format!("{path}: {message}")),
            }
        }
        swerve::Error::NoConvergence { .. } => PyRuntimeError::new_err(error.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// `map_err(to_py)` on library results, as `.py_err()`.
pub trait ToPyResult<T> {
    /// The result with a library error turned into its Python exception.
    fn py_err(self) -> pyo3::PyResult<T>;
}

impl<T> ToPyResult<T> for swerve::Result<T> {
    fn py_err(self) -> pyo3::PyResult<T> {
        self.map_err(to_py)
    }
}

/// A `ValueError` naming the input `what` and what was expected of it.
pub fn invalid(what: &str, why: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("invalid {what}: {why}"))
}
