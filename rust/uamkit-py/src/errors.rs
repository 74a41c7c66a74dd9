//! Python exception types and the mapping of core errors onto them.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;

use uamkit_core::Error;

pyo3::create_exception!(
    _core,
    UamkitError,
    PyException,
    "Base class of every uamkit error."
);
pyo3::create_exception!(
    _core,
    ScenarioError,
    UamkitError,
    "An invalid, unknown or unparsable scenario field or name."
);
pyo3::create_exception!(
    _core,
    DivergenceError,
    UamkitError,
    "The simulation diverged (non-finite or out-of-bound state)."
);
pyo3::create_exception!(
    _core,
    ControllerError,
    UamkitError,
    "A controller failed or returned a bad command."
);
pyo3::create_exception!(
    _core,
    NumericalError,
    UamkitError,
    "A numerical failure (singular matrix, step underflow)."
);

/// Maps a core error to its Python exception.
pub(crate) fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Invalid { .. } | Error::Parse(_) | Error::Unknown { .. } | Error::Io { .. } => {
            ScenarioError::new_err(msg)
        }
        Error::Divergence { .. } => DivergenceError::new_err(msg),
        Error::Controller { .. } => ControllerError::new_err(msg),
        Error::Numerical(_) => NumericalError::new_err(msg),
    }
}
