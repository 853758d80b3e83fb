//! The exceptions raised into Python. The classes are defined in Python
//! (`python/stride/_errors.py`, with their docstrings and attributes); this module builds them:
//!
//! - `stride.InputError(message, field)`, a `ValueError`: malformed or non-physical input, with
//!   the dotted field it names (`actuation.k_ft`) or `None`;
//! - `stride.SolverError(message, status, iterations, residual, last_iterate, report)`, a
//!   `RuntimeError`: a solve that ended without a result, with its typed status as text, the
//!   last iterate and the whole report;
//! - `FileNotFoundError` / `OSError` for a file that cannot be read.

use pyo3::call::PyCallArgs;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use serde::de::DeserializeOwned;
use stride::problem::ProblemError;

/// An instance of the class `name` of `stride._errors`, called with `args`, as a `PyErr`.
fn raise<'py>(py: Python<'py>, name: &str, args: impl PyCallArgs<'py>) -> PyErr {
    let made = py
        .import("stride._errors")
        .and_then(|m| m.getattr(name))
        .and_then(|class| class.call1(args));
    match made {
        Ok(instance) => PyErr::from_value(instance),
        // Only if the package is broken (the native module imported on its own).
        Err(e) => PyRuntimeError::new_err(format!("stride._errors.{name} unavailable: {e}")),
    }
}

/// `stride.InputError(message, field)`.
pub fn input(py: Python<'_>, message: impl Into<String>, field: Option<&str>) -> PyErr {
    raise(py, "InputError", (message.into(), field))
}

/// What went wrong in a solve, for [`solver`].
pub struct Failure<'py> {
    /// The message (as the CLI prints it).
    pub message: String,
    /// The typed status as text (`"not converged: iteration limit"`).
    pub status: String,
    /// Iterations spent, where the solver counts them.
    pub iterations: Option<usize>,
    /// Residual at the last iterate, where the solver has one.
    pub residual: Option<f64>,
    /// The last iterate (a list of floats or a dict of named values).
    pub last_iterate: Option<Bound<'py, PyAny>>,
    /// The whole report the library returned, as a dict.
    pub report: Option<Bound<'py, PyAny>>,
}

/// `stride.SolverError` carrying the failure.
pub fn solver<'py>(py: Python<'py>, f: Failure<'py>) -> PyErr {
    raise(
        py,
        "SolverError",
        (
            f.message,
            f.status,
            f.iterations,
            f.residual,
            f.last_iterate,
            f.report,
        ),
    )
}

/// A problem that could not be loaded: `FileNotFoundError`/`OSError` for an unreadable file,
/// `InputError` (naming the field where the check does) otherwise.
pub fn problem(py: Python<'_>, e: ProblemError) -> PyErr {
    match &e {
        ProblemError::Io { path, source } => {
            let args = (
                source.raw_os_error().unwrap_or(0),
                source.to_string(),
                path.clone(),
            );
            if source.kind() == std::io::ErrorKind::NotFound {
                PyFileNotFoundError::new_err(args)
            } else {
                PyOSError::new_err(args)
            }
        }
        ProblemError::Parse { .. } => input(py, e.to_string(), None),
        ProblemError::Invalid { field, .. } => input(py, e.to_string(), Some(field)),
    }
}

/// Any library error, prefixed by `origin` when it is not empty: `InputError` naming the field
/// when [`stride::Error::is_input`] says it is bad input, `FileNotFoundError`/`OSError` for an
/// unreadable file, `SolverError` (status `"failed"`) otherwise.
pub fn library(py: Python<'_>, origin: &str, e: impl Into<stride::Error>) -> PyErr {
    let e = e.into();
    if let stride::Error::Problem(p) = e {
        return problem(py, p);
    }
    let message = if origin.is_empty() {
        e.to_string()
    } else {
        format!("{origin}: {e}")
    };
    if e.is_input() {
        return input(py, message, e.field());
    }
    solver(
        py,
        Failure {
            message,
            status: "failed".into(),
            iterations: None,
            residual: None,
            last_iterate: None,
            report: None,
        },
    )
}

/// A result that could not be turned into Python objects (a bug, never bad input).
pub fn conversion(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("stride: result conversion failed: {e}"))
}

/// A keyword's text value as the library's enum (serde names), or `InputError` naming `field`.
pub fn choice<T: DeserializeOwned>(
    py: Python<'_>,
    field: &str,
    value: Option<&str>,
    allowed: &str,
) -> PyResult<Option<T>> {
    value
        .map(|v| {
            serde_json::from_value(serde_json::Value::String(v.into())).map_err(|_| {
                input(
                    py,
                    format!("{field} must be {allowed}, got {v:?}"),
                    Some(field),
                )
            })
        })
        .transpose()
}
