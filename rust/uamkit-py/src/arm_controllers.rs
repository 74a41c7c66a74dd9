//! Python arm controllers driven from the Rust loop (`PyArmController`, SPEC §11).
//!
//! A Python arm controller is any object with one method
//! `update(measured, reference, model, dt) -> tau_cmd`, called at the inner rate:
//!
//! - `measured`: dict `theta` (rad), `theta_dot` (rad/s), the encoders, arrays `(n,)`;
//! - `reference`: dict `theta`, `theta_dot`, `theta_ddot` (rad, rad/s, rad/s²), `(n,)`;
//! - `model`: dict of the nominal model terms it asked for (see below): `inertia`
//!   (`M̂_aa`, kg·m², `(n, n)`), `velocity` (`n̂`, N·m, `(n,)`), `gravity` (`ĝ`, N·m, `(n,)`);
//! - `dt`: the update period, s;
//! - returns the `n` commanded joint torques `τ_cmd` (N·m, finite).
//!
//! Optional: `reset()` (called before the run) and an attribute `model_terms`, one of
//! `"none"`, `"gravity"` or `"full"` (default `"full"`): the terms the caller computes and
//! passes (`"none"`: an empty dict; `"gravity"`: `gravity` only). Its failures surface as
//! the flight controller's do ([`crate::controllers`]): the exception is kept, the loop
//! stops with a controller error, and a `KeyboardInterrupt` (or the CLI's `Terminated`)
//! comes out as itself.

use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use uamkit_core::uamkit_control::arm::{ArmController, JointInput, ModelTerms, MAX_ARM_JOINTS};
use uamkit_core::uamkit_control::{Error, Result};

use crate::controllers::call_reset;
use crate::convert::floats;
use crate::errors::controller_error;
use crate::interrupt::Signals;

/// The accepted values of a Python arm controller's `model_terms` attribute.
const MODEL_TERMS: &str = "\"none\", \"gravity\" or \"full\"";

/// An arm controller written in Python, driven from the Rust loop.
pub(crate) struct PyArmController {
    obj: Py<PyAny>,
    terms: ModelTerms,
    /// The first failure (an update or `reset()`): raised by the caller after the run.
    pub(crate) error: Option<PyErr>,
    /// The run's signal state: every update first runs the pending handlers.
    signals: Signals,
}

impl PyArmController {
    /// A Python arm controller `obj` in a run whose signal state is `signals`: it must
    /// have an `update` method; `model_terms`, if present, must be one of
    /// [`MODEL_TERMS`].
    pub(crate) fn new(obj: &Bound<'_, PyAny>, signals: Signals) -> PyResult<Self> {
        let py = obj.py();
        if !obj.hasattr("update")? {
            return Err(controller_error(
                py,
                format!(
                    "arm controller object {} has no `update` method (needs \
                     update(measured, reference, model, dt) -> tau_cmd)",
                    obj.repr()?
                ),
                None,
            ));
        }
        let terms = match obj.getattr_opt("model_terms")? {
            None => ModelTerms::Full,
            Some(v) => {
                let s: Option<String> = v.extract().ok();
                match s.as_deref() {
                    Some("none") => ModelTerms::None,
                    Some("gravity") => ModelTerms::Gravity,
                    Some("full") => ModelTerms::Full,
                    _ => {
                        return Err(PyValueError::new_err(format!(
                            "arm controller model_terms must be {MODEL_TERMS}, got {}",
                            v.repr()?
                        )))
                    }
                }
            }
        };
        Ok(PyArmController {
            obj: obj.clone().unbind(),
            terms,
            error: None,
            signals,
        })
    }

    /// Keeps the Python exception (the caller reports it as the cause) and tells the loop
    /// that the controller failed.
    fn fail(&mut self, e: PyErr) -> Error {
        if self.error.is_none() {
            self.error = Some(e);
        }
        Error::External
    }

    /// `update(...)` of the Python object, its result checked: `n` real numbers.
    fn call_update(&self, py: Python<'_>, input: &JointInput, dt: f64) -> PyResult<Vec<f64>> {
        let JointInput {
            meas,
            reference,
            model,
        } = input;
        let n = model.n;
        let vec = |v: &[f64; MAX_ARM_JOINTS]| v[..n].to_vec().into_pyarray(py);
        let m = PyDict::new(py);
        m.set_item("theta", vec(&meas.theta))?;
        m.set_item("theta_dot", vec(&meas.theta_dot))?;
        let r = PyDict::new(py);
        r.set_item("theta", vec(&reference.theta))?;
        r.set_item("theta_dot", vec(&reference.theta_dot))?;
        r.set_item("theta_ddot", vec(&reference.theta_ddot))?;
        let md = PyDict::new(py);
        if self.terms != ModelTerms::None {
            md.set_item("gravity", vec(&model.gravity))?;
        }
        if self.terms == ModelTerms::Full {
            let rows: Vec<Vec<f64>> = model.inertia[..n].iter().map(|r| r[..n].to_vec()).collect();
            md.set_item("inertia", PyArray2::from_vec2(py, &rows)?)?;
            md.set_item("velocity", vec(&model.velocity))?;
        }
        let res = self.obj.bind(py).call_method1("update", (m, r, md, dt))?;
        let name = "arm controller update() joint torques";
        let tau = floats(name, &res).map_err(|e| {
            if e.is_instance_of::<PyTypeError>(py) {
                PyTypeError::new_err(format!(
                    "{name} must be a sequence of {n} real numbers, got {}",
                    res.get_type()
                        .name()
                        .map_or_else(|_| "?".into(), |n| n.to_string())
                ))
            } else {
                e
            }
        })?;
        if tau.len() != n {
            return Err(PyValueError::new_err(format!(
                "{name} must have {n} entries (one per joint), got {}",
                tau.len()
            )));
        }
        Ok(tau)
    }
}

impl ArmController for PyArmController {
    fn reset(&mut self) {
        if let Err(e) = call_reset(&self.obj) {
            self.fail(e);
        }
    }

    fn model_terms(&self) -> ModelTerms {
        self.terms
    }

    fn update(&mut self, input: &JointInput, dt: f64, tau_cmd: &mut [f64]) -> Result<()> {
        let n = input.model.n;
        if self.error.is_some() {
            return Err(Error::External);
        }
        let max = MAX_ARM_JOINTS.min(tau_cmd.len());
        if n == 0 || n > max {
            return Err(Error::JointCount { n, max });
        }
        let out = Python::attach(|py| -> Option<PyResult<Vec<f64>>> {
            if !self.signals.check(py) {
                return None;
            }
            Some(self.call_update(py, input, dt))
        });
        let tau = match out {
            Some(Ok(tau)) => tau,
            Some(Err(e)) => return Err(self.fail(e)),
            None => return Err(Error::External),
        };
        if let Some(j) = tau.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "arm joint torque command",
                index: Some(j),
                value: tau[j],
            });
        }
        tau_cmd[..n].copy_from_slice(&tau);
        Ok(())
    }

    fn state_len(&self) -> usize {
        0
    }

    fn save_state(&self, _out: &mut [f64]) {}

    fn restore_state(&mut self, state: &[f64]) -> Result<()> {
        if state.is_empty() {
            Ok(())
        } else {
            Err(Error::StateLength {
                expected: 0,
                got: state.len(),
            })
        }
    }
}
