//! Python callables as the loop's open parts: a reference `t -> RefPoint` and loads
//! `(t, state) -> (F_ext, τ_ext)`, plugged into the core's `Reference`/`LoadModel`
//! traits. A callable that raises ends the run: it returns NaN to the loop (which then
//! stops at that time) and keeps the exception, which the caller raises in its place.
//! Each call first runs the pending signal handlers ([`Signals::check`]); after a
//! handler raised, the callable is not called again.

use pyo3::prelude::*;

use uamkit_core::disturbance::Disturbance;
use uamkit_core::math::Vec3;
use uamkit_core::plant::{Loads, State};
use uamkit_core::sim::{LoadModel, Reference};
use uamkit_core::trajectory::{RefPoint, Trajectory};

use crate::convert::{state_array, vec3_arg};
use crate::interrupt::{keep, ErrorSlot, Signals};
use crate::refpoint::PyRefPoint;

fn nan3() -> Vec3 {
    Vec3::repeat(f64::NAN)
}

fn failed(slot: &ErrorSlot) -> bool {
    slot.lock().map(|e| e.is_some()).unwrap_or(true)
}

/// A Python reference callable `f(t) -> RefPoint`.
pub(crate) struct PyReference {
    pub(crate) f: Py<PyAny>,
    pub(crate) error: ErrorSlot,
    pub(crate) signals: Signals,
}

impl PyReference {
    /// `None`: a signal handler raised (kept by [`Signals`]).
    fn call(&self, t: f64) -> Option<PyResult<RefPoint>> {
        Python::attach(|py| {
            if !self.signals.check(py) {
                return None;
            }
            Some(self.eval(py, t))
        })
    }

    fn eval(&self, py: Python<'_>, t: f64) -> PyResult<RefPoint> {
        let r = self.f.bind(py).call1((t,))?;
        match r.cast::<PyRefPoint>() {
            Ok(p) => Ok(p.get().inner),
            Err(_) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "reference({t}) must return a uamkit.RefPoint, got {}",
                r.get_type().name()?
            ))),
        }
    }
}

/// The scenario's trajectory or a Python callable.
pub(crate) enum AnyReference {
    Builtin(Trajectory),
    Python(PyReference),
}

impl Reference for AnyReference {
    fn at(&mut self, t: f64) -> RefPoint {
        match self {
            AnyReference::Builtin(tr) => tr.eval(t),
            AnyReference::Python(p) => {
                if failed(&p.error) {
                    return RefPoint::fixed(nan3(), f64::NAN);
                }
                match p.call(t) {
                    Some(Ok(r)) => r,
                    Some(Err(e)) => {
                        keep(&p.error, e);
                        RefPoint::fixed(nan3(), f64::NAN)
                    }
                    None => RefPoint::fixed(nan3(), f64::NAN),
                }
            }
        }
    }
}

/// A Python loads callable `f(t, state) -> (f_ext[3] in W, N; tau_ext[3] in B, N·m)`.
pub(crate) struct PyLoads {
    pub(crate) f: Py<PyAny>,
    pub(crate) error: ErrorSlot,
    pub(crate) signals: Signals,
}

impl PyLoads {
    /// `None`: a signal handler raised (kept by [`Signals`]).
    fn call(&self, t: f64, x: &State) -> Option<PyResult<(Vec3, Vec3)>> {
        Python::attach(|py| {
            if !self.signals.check(py) {
                return None;
            }
            Some(self.eval(py, t, x))
        })
    }

    /// The loads the callable returns, read by [`vec3_arg`] (real, finite, 3 entries).
    fn eval(&self, py: Python<'_>, t: f64, x: &State) -> PyResult<(Vec3, Vec3)> {
        let r = self.f.bind(py).call1((t, state_array(py, x)))?;
        let (f, tau): (Bound<'_, PyAny>, Bound<'_, PyAny>) = r.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "disturbance({t}, state) must return (f_ext[3], tau_ext[3])"
            ))
        })?;
        Ok((
            vec3_arg("disturbance() f_ext", &f)?,
            vec3_arg("disturbance() tau_ext", &tau)?,
        ))
    }
}

/// The scenario's disturbance or a Python callable.
#[allow(clippy::large_enum_variant)] // one per run, on the stack of the caller
pub(crate) enum AnyLoads {
    Builtin(Disturbance),
    Python(PyLoads),
}

impl Loads for AnyLoads {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        match self {
            AnyLoads::Builtin(d) => d.loads(t, x),
            AnyLoads::Python(p) => {
                if failed(&p.error) {
                    return (nan3(), nan3());
                }
                match p.call(t, x) {
                    Some(Ok(l)) => l,
                    Some(Err(e)) => {
                        keep(&p.error, e);
                        (nan3(), nan3())
                    }
                    None => (nan3(), nan3()),
                }
            }
        }
    }
}

impl LoadModel for AnyLoads {
    fn events(&self) -> Vec<f64> {
        match self {
            AnyLoads::Builtin(d) => d.events(),
            AnyLoads::Python(_) => Vec::new(),
        }
    }
}
