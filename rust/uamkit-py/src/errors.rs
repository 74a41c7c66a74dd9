//! The mapping of core errors onto Python exceptions.
//!
//! The exception classes are plain Python classes in `uamkit.errors` (so that they
//! pickle with their attributes); this module imports them and raises instances with
//! the core error's message as `str(e)` and its numbers and names as attributes
//! (`DivergenceError.time/.variable/.value/.bound/.state`,
//! `ScenarioError.field/.value/.expected`, `ControllerError.time`).

use numpy::PyArray1;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::Error;

/// The Python module that defines the exception classes.
const ERRORS_MODULE: &str = "uamkit.errors";

/// Names of the exception classes, re-exported by `uamkit._core`.
const EXCEPTION_NAMES: [&str; 5] = [
    "UamkitError",
    "ScenarioError",
    "DivergenceError",
    "ControllerError",
    "NumericalError",
];

/// Adds the exception classes of `uamkit.errors` to the extension module.
pub(crate) fn add_exceptions(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let errors = m.py().import(ERRORS_MODULE)?;
    for name in EXCEPTION_NAMES {
        m.add(name, errors.getattr(name)?)?;
    }
    Ok(())
}

/// An instance of the `uamkit.errors` class `class` with message `message` and the
/// attributes `kwargs`, as a `PyErr`. Should the class be unavailable (a broken
/// installation), a plain `Exception` with the same message, caused by the import error.
fn new_error(py: Python<'_>, class: &str, message: String, kwargs: &Bound<'_, PyDict>) -> PyErr {
    let made = py
        .import(ERRORS_MODULE)
        .and_then(|m| m.getattr(class))
        .and_then(|cls| cls.call((message.as_str(),), Some(kwargs)));
    match made {
        Ok(exc) => PyErr::from_value(exc),
        Err(cause) => {
            let err = PyException::new_err(message);
            err.set_cause(py, Some(cause));
            err
        }
    }
}

/// A `ControllerError` with `message`; `time` (s) of the failing update, if any.
pub(crate) fn controller_error(py: Python<'_>, message: String, time: Option<f64>) -> PyErr {
    let kwargs = PyDict::new(py);
    if let Err(e) = kwargs.set_item("time", time) {
        return e;
    }
    new_error(py, "ControllerError", message, &kwargs)
}

/// Maps a core error to its Python exception (message `str(e)` = the core's Display).
pub(crate) fn to_py(e: Error) -> PyErr {
    let message = e.to_string();
    to_py_with_message(e, message)
}

/// Maps a core error to its Python exception, with `prefix` before the message
/// (e.g. `scenario #3: `); the attributes are those of the error.
pub(crate) fn to_py_prefixed(e: Error, prefix: &str) -> PyErr {
    let message = format!("{prefix}{e}");
    to_py_with_message(e, message)
}

fn to_py_with_message(e: Error, message: String) -> PyErr {
    if let Error::Interrupted { .. } = e {
        // A cancelled run (the signal's own exception is raised where there is one).
        return pyo3::exceptions::PyKeyboardInterrupt::new_err(message);
    }
    Python::attach(|py| {
        let kwargs = PyDict::new(py);
        match attributes(py, e, &kwargs) {
            Ok(class) => new_error(py, class, message, &kwargs),
            Err(err) => err,
        }
    })
}

/// Sets the `field`, `value` and `expected` attributes of a `ScenarioError`.
fn scenario_error<'py>(
    kwargs: &Bound<'py, PyDict>,
    field: impl IntoPyObject<'py>,
    value: impl IntoPyObject<'py>,
    expected: impl IntoPyObject<'py>,
) -> PyResult<&'static str> {
    kwargs.set_item("field", field)?;
    kwargs.set_item("value", value)?;
    kwargs.set_item("expected", expected)?;
    Ok("ScenarioError")
}

/// Fills `kwargs` with the attributes of `e` and returns the exception class name.
fn attributes(py: Python<'_>, e: Error, kwargs: &Bound<'_, PyDict>) -> PyResult<&'static str> {
    Ok(match e {
        Error::Invalid {
            field,
            value,
            expected,
        } => scenario_error(kwargs, field, value, expected)?,
        Error::Unknown { kind, name, known } => scenario_error(kwargs, kind, name, known)?,
        Error::Io { path, .. } => {
            kwargs.set_item("value", path)?;
            "ScenarioError"
        }
        Error::Parse(_) => "ScenarioError",
        Error::Divergence {
            t,
            variable,
            value,
            bound,
            state,
        } => {
            kwargs.set_item("time", t)?;
            kwargs.set_item("variable", variable)?;
            kwargs.set_item("value", value)?;
            kwargs.set_item("bound", bound)?;
            kwargs.set_item("state", PyArray1::from_slice(py, state.as_slice()))?;
            "DivergenceError"
        }
        Error::Controller { t, .. } => {
            kwargs.set_item("time", t)?;
            "ControllerError"
        }
        Error::Numerical(_) => "NumericalError",
        // A kind added to the core later: the base class, message intact.
        _ => "UamkitError",
    })
}
