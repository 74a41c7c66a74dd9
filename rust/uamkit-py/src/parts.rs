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

/// A Python callable of the loop (a reference or loads) in a run: its first failure is
/// kept in `error`, and each call first runs the pending signal handlers.
pub(crate) struct PyPart {
    f: Py<PyAny>,
    error: ErrorSlot,
    signals: Signals,
}

impl PyPart {
    /// The callable `f` of a run whose failures go to `error` and whose signal state is
    /// `signals`.
    pub(crate) fn new(f: &Bound<'_, PyAny>, error: &ErrorSlot, signals: &Signals) -> Self {
        PyPart {
            f: f.clone().unbind(),
            error: error.clone(),
            signals: signals.clone(),
        }
    }

    /// `eval(py, f)`, or `failure()` when the callable raised (the exception is kept),
    /// had raised before, or a signal handler raised (kept by [`Signals`]): after a
    /// failure the callable is not called again.
    fn value<T>(
        &self,
        eval: impl FnOnce(Python<'_>, &Bound<'_, PyAny>) -> PyResult<T>,
        failure: impl Fn() -> T,
    ) -> T {
        if failed(&self.error) {
            return failure();
        }
        let out = Python::attach(|py| {
            if !self.signals.check(py) {
                return None;
            }
            Some(eval(py, self.f.bind(py)))
        });
        match out {
            Some(Ok(v)) => v,
            Some(Err(e)) => {
                keep(&self.error, e);
                failure()
            }
            None => failure(),
        }
    }
}

/// What a Python reference callable `f(t) -> RefPoint` returns.
fn reference_at(f: &Bound<'_, PyAny>, t: f64) -> PyResult<RefPoint> {
    let r = f.call1((t,))?;
    match r.cast::<PyRefPoint>() {
        Ok(p) => Ok(p.get().inner),
        Err(_) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "reference({t}) must return a uamkit.RefPoint, got {}",
            r.get_type().name()?
        ))),
    }
}

/// The scenario's trajectory or a Python callable.
pub(crate) enum AnyReference {
    Builtin(Trajectory),
    Python(PyPart),
}

impl Reference for AnyReference {
    fn at(&mut self, t: f64) -> RefPoint {
        match self {
            AnyReference::Builtin(tr) => tr.eval(t),
            AnyReference::Python(p) => p.value(
                |_, f| reference_at(f, t),
                || RefPoint::fixed(nan3(), f64::NAN),
            ),
        }
    }
}

/// What a Python loads callable `f(t, state) -> (f_ext[3] in W, N; tau_ext[3] in B, N·m)`
/// returns, read by [`vec3_arg`] (real, finite, 3 entries).
fn loads_at(py: Python<'_>, f: &Bound<'_, PyAny>, t: f64, x: &State) -> PyResult<(Vec3, Vec3)> {
    let r = f.call1((t, state_array(py, x)))?;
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

/// The scenario's disturbance or a Python callable.
#[allow(clippy::large_enum_variant)] // one per run, on the stack of the caller
pub(crate) enum AnyLoads {
    Builtin(Disturbance),
    Python(PyPart),
}

impl Loads for AnyLoads {
    fn loads(&mut self, t: f64, x: &State) -> (Vec3, Vec3) {
        match self {
            AnyLoads::Builtin(d) => d.loads(t, x),
            AnyLoads::Python(p) => p.value(|py, f| loads_at(py, f, t, x), || (nan3(), nan3())),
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
