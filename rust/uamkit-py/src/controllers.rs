//! Python controllers driven from the Rust loop (`PyController`), and what they and the
//! native controllers of [`crate::native`] share (argument and failure conversions).

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use uamkit_core::control::{Controller, Estimates, Measured, OuterCommand};
use uamkit_core::math::Vec3;
use uamkit_core::plant::State;
use uamkit_core::trajectory::RefPoint;
use uamkit_core::Error;

use crate::convert::{real, state_array, vec3_arg};
use crate::errors::to_py;
use crate::interrupt::Signals;
use crate::refpoint::PyRefPoint;

/// A controller written in Python, driven from the Rust loop.
pub(crate) struct PyController {
    pub(crate) obj: Py<PyAny>,
    pub(crate) name: String,
    pub(crate) error: Option<PyErr>,
    /// The failure of `estimates()` (called through `&self`): raised by the next update,
    /// or by the caller after the run (the last row's estimates).
    pub(crate) estimates_error: std::sync::Mutex<Option<PyErr>>,
    /// The run's signal state: every update first runs the pending handlers.
    pub(crate) signals: Signals,
}

impl PyController {
    /// A Python controller object `obj` (with `outer`/`inner` methods) in a run whose
    /// signal state is `signals`.
    pub(crate) fn new(obj: &Bound<'_, PyAny>, signals: Signals) -> PyResult<Self> {
        Ok(PyController {
            obj: obj.clone().unbind(),
            name: obj.get_type().name()?.to_string(),
            error: None,
            estimates_error: std::sync::Mutex::new(None),
            signals,
        })
    }

    /// The first failure of the controller (an update, `reset()` or `estimates()`).
    pub(crate) fn take_error(&mut self) -> Option<PyErr> {
        self.error
            .take()
            .or_else(|| self.estimates_error.get_mut().map_or(None, |e| e.take()))
    }

    /// `estimates()` of the Python object, checked: two sequences of 3 finite reals.
    fn call_estimates(&self, py: Python<'_>) -> PyResult<Estimates> {
        let o = self.obj.bind(py);
        if !o.hasattr("estimates")? {
            return Ok(Estimates::default());
        }
        let res = o.call_method0("estimates").map_err(|e| {
            if crate::interrupt::is_control_flow(py, &e) {
                return e; // KeyboardInterrupt, SystemExit: as themselves
            }
            let named = pyo3::exceptions::PyRuntimeError::new_err(format!(
                "estimates() raised {}",
                e.to_string().replace('\n', " ")
            ));
            named.set_cause(py, Some(e));
            named
        })?;
        let shape_error = || {
            PyValueError::new_err(
                "estimates() must return (moment[3], internal[3]) of finite numbers",
            )
        };
        let items: Vec<Bound<'_, PyAny>> = if res.is_instance_of::<pyo3::types::PyString>() {
            return Err(shape_error());
        } else {
            res.try_iter()
                .map_err(|_| shape_error())?
                .collect::<PyResult<_>>()?
        };
        if items.len() != 2 {
            return Err(PyValueError::new_err(format!(
                "estimates() must return 2 items (moment[3], internal[3]), got {}",
                items.len()
            )));
        }
        Ok(Estimates {
            moment: vec3_arg("estimates()[0] (moment)", &items[0])?,
            internal: vec3_arg("estimates()[1] (internal)", &items[1])?,
        })
    }

    /// `outer()` of the Python object, its result checked: thrust and attitude (and
    /// rate) real, finite, of 3 entries.
    fn call_outer(
        &self,
        py: Python<'_>,
        m: &Measured,
        r: &RefPoint,
        dt: f64,
    ) -> PyResult<OuterCommand> {
        let rp = Py::new(py, PyRefPoint { inner: *r })?;
        let res = self
            .obj
            .bind(py)
            .call_method1("outer", (m.t, measured_args(py, m), rp, dt))?;
        let items: Vec<Bound<'_, PyAny>> = res.extract().map_err(|_| {
            PyValueError::new_err("outer() must return (thrust, attitude[3]) or (thrust, attitude[3], attitude_rate[3])")
        })?;
        if !(items.len() == 2 || items.len() == 3) {
            return Err(PyValueError::new_err(format!(
                "outer() must return 2 or 3 items (thrust, attitude[, attitude_rate]), got {}",
                items.len()
            )));
        }
        let thrust = real("outer() thrust", &items[0])?;
        let att = vec3_arg("outer() attitude", &items[1])?;
        let rate = if items.len() == 3 {
            vec3_arg("outer() attitude_rate", &items[2])?
        } else {
            Vec3::zeros()
        };
        if !thrust.is_finite() {
            return Err(PyValueError::new_err(format!(
                "outer() thrust must be finite, got {thrust}"
            )));
        }
        Ok(OuterCommand {
            thrust,
            attitude: att,
            attitude_rate: rate,
        })
    }

    /// Keeps the Python exception (the caller reports it, with its message, as the
    /// cause) and tells the loop that the controller failed.
    fn fail(&mut self, e: PyErr) -> uamkit_core::control::Error {
        self.error = Some(e);
        uamkit_core::control::Error::External
    }
}

/// The loop's error for a failed Python controller whose exception is `cause`: the
/// controller error at its time, with the exception's message (on one line).
pub(crate) fn python_failure(e: Error, cause: &PyErr) -> Error {
    match e {
        Error::Controller { t, .. } => Error::Controller {
            t,
            message: cause.to_string().replace('\n', " "),
        },
        other => other,
    }
}

/// A native controller's error at time `t` (s), as the Python exception.
pub(crate) fn native_failure(e: uamkit_core::control::Error, t: f64) -> PyErr {
    to_py(match Error::from(e) {
        Error::Controller { message, .. } => Error::Controller { t, message },
        other => other,
    })
}

/// Calls `obj.reset()` if the Python controller (flight or arm) has that optional method.
pub(crate) fn call_reset(obj: &Py<PyAny>) -> PyResult<()> {
    Python::attach(|py| {
        let o = obj.bind(py);
        if o.hasattr("reset")? {
            o.call_method0("reset")?;
        }
        Ok(())
    })
}

pub(crate) fn measured_args<'py>(py: Python<'py>, m: &Measured) -> Bound<'py, PyArray1<f64>> {
    let s = State {
        x: m.x,
        v: m.v,
        q: m.q,
        omega: m.omega,
    };
    state_array(py, &s)
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        if let Err(e) = call_reset(&self.obj) {
            self.error = Some(e);
        }
    }

    fn outer(
        &mut self,
        m: &Measured,
        r: &RefPoint,
        dt: f64,
    ) -> uamkit_core::control::Result<OuterCommand> {
        if let Some(e) = self.take_error() {
            return Err(self.fail(e));
        }
        let out = Python::attach(|py| -> Option<PyResult<OuterCommand>> {
            if !self.signals.check(py) {
                return None;
            }
            Some(self.call_outer(py, m, r, dt))
        });
        match out {
            Some(out) => out.map_err(|e| self.fail(e)),
            None => Err(uamkit_core::control::Error::External),
        }
    }

    fn inner(&mut self, m: &Measured, dt: f64) -> uamkit_core::control::Result<Vec3> {
        if let Some(e) = self.take_error() {
            return Err(self.fail(e));
        }
        let out = Python::attach(|py| -> Option<PyResult<Vec3>> {
            if !self.signals.check(py) {
                return None;
            }
            let res = self
                .obj
                .bind(py)
                .call_method1("inner", (m.t, measured_args(py, m), dt));
            Some(res.and_then(|res| vec3_arg("inner() torque", &res)))
        });
        match out {
            Some(out) => out.map_err(|e| self.fail(e)),
            None => Err(uamkit_core::control::Error::External),
        }
    }

    fn estimates(&self) -> Estimates {
        // A failure is kept (the first one) and logged as NaN, never as zeros; the next
        // update (or the caller, after the last row) raises it.
        let mut slot = self
            .estimates_error
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        if slot.is_some() {
            return Estimates {
                moment: Vec3::repeat(f64::NAN),
                internal: Vec3::repeat(f64::NAN),
            };
        }
        Python::attach(|py| self.call_estimates(py)).unwrap_or_else(|e| {
            *slot = Some(e);
            Estimates {
                moment: Vec3::repeat(f64::NAN),
                internal: Vec3::repeat(f64::NAN),
            }
        })
    }
}

/// `(thrust, attitude reference, its rate)` as returned to Python.
pub(crate) type OuterOut<'py> = (f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
